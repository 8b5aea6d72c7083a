"""Several owners on one grid (``retrofit grid operators``): each owner of a generator designs alone, every subset
of their retrofit controllers is certified together.

:func:`grid_operators` splits the grid at the owners' generators
(:func:`~retrofit_control.model.power.owners.split_at_generators`), lets each owner design from their own G_i and
their own model of their own environment (``model``, default the balanced truncation of order 8 of Ḡ_i: the others'
machines are part of Ḡ_i; H∞, α = :data:`~retrofit_control.workflows.grid_export.GRID_ALPHA`), and measures with
:func:`~retrofit_control.workflows.operators.network_point` what the several-operator study measures on oscillator
networks:

* every subset of the retrofit controllers: three-valued stability of the whole grid and ‖T_zd‖∞ (claim A);
* Ḡ_i unchanged by the others' retrofit controllers (claim B) and each owner's T_{z_i d_i} unchanged by them
  (claim C: ``claim_c.own_change``, the largest relative change over frequency);
* the simple controllers u_i = K̂_i(y_i, w_i) for contrast;

and adds the grid's least damped modes without control, with every retrofit and with every simple controller
(:func:`retrofit_control.analysis.small_signal.loop_modes` on the whole network).  N−1 for the set is not run here
(each outage would have to hold every owner's operating point; see docs/power-systems.md).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import numpy as np

from retrofit_control.analysis.multi import combination_loop
from retrofit_control.analysis.small_signal import kept_eigenvalues, least_damped, modes
from retrofit_control.errors import ConfigError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.version import __version__
from retrofit_control.workflows.grid_export import GRID_ALPHA, generator_index, nominal_system
from retrofit_control.workflows.operators import design_operators, network_point

#: Least damped oscillatory modes listed per loop.
N_MODES = 5


def parse_generators(text: str | Sequence[int]) -> tuple[int, ...]:
    """``--generators 13,14,15,16`` as bus numbers: at least two, distinct positive integers.

    Parameters
    ----------
    text : str or sequence of int
        Comma-separated bus numbers, or the numbers.

    Raises
    ------
    ConfigError
        Not at least two distinct positive integers.
    """
    parts = [p.strip() for p in text.split(",")] if isinstance(text, str) else list(text)
    try:
        buses = tuple(int(p) for p in parts)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"--generators {text!r}: give bus numbers separated by commas, e.g. 13,14,15,16") from exc
    if len(buses) < 2 or len(set(buses)) != len(buses) or min(buses) < 1:
        raise ConfigError(f"--generators {text!r}: give at least two different bus numbers, e.g. 13,14,15,16")
    return buses


@blas_pinned
def grid_operators(
    source: str | os.PathLike = "ieee68",
    generators: Sequence[int] = (13, 14, 15, 16),
    *,
    model: str = "bt8",
    alpha: float = GRID_ALPHA,
    method: str = "hinf",
    n_modes: int = N_MODES,
) -> dict:
    """Several owners on one grid (module docstring).

    Parameters
    ----------
    source : str, path-like or PowerSystem
        ``"ieee68"``, a folder of grid CSV files, or the grid at its operating point.
    generators : sequence of int
        Bus numbers of the owners' generators (at least two).
    model : str
        Each owner's model of their own environment: ``"bt<k>"``, ``"dc<k>"``, ``"static"``, ``"none"``,
        ``"exact"`` (:func:`~retrofit_control.workflows.operators.operator_model`).
    alpha : float
        Control weight of eq. (Jalp).
    method : {"hinf", "h2"}
        Synthesis of the module controllers.
    n_modes : int
        Least damped oscillatory modes listed per loop.

    Returns
    -------
    dict
        :func:`~retrofit_control.workflows.operators.network_point`'s keys (``designs``, ``retrofit`` and
        ``simple`` per subset, ``simple_counts``, ``mixed``, ``claim_b``, ``claim_c``) plus ``grid``,
        ``buses``, ``closure`` (relative difference of the owners' network to the grid's state matrix),
        ``modes`` (``no control``, ``retrofit``, ``simple``), ``preexisting_kept``, ``gain`` (per owner: own
        ‖T_{z_i d_i}‖∞ without control / with the own controller), ``timing``.
    """
    t0 = time.perf_counter()
    buses = parse_generators(generators)
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    owners = split_at_generators(ps, [generator_index(ps.grid, b) for b in buses])
    net = owners.network
    from retrofit_control.model.multi import network_lti
    from retrofit_control.model.power.linearize import linearize

    A_grid = linearize(ps).A
    p, s = owners.permutation(), owners.scaling
    A_ref = A_grid[np.ix_(p, p)] * s[None, :] / s[:, None]
    A_net = network_lti(net).A
    closure = float(np.max(np.abs(A_net - A_ref)) / max(np.max(np.abs(A_ref)), 1e-300))
    designs = design_operators(net, model, method=method, alpha=alpha)
    out = network_point(net, {"alpha": alpha, "model": model, "method": method, "cross": False}, designs)
    N = net.n_operators
    loops = {"no control": A_net,
             "retrofit": combination_loop(net, {k: d.retrofit for k, d in enumerate(designs)}).A,
             "simple": combination_loop(net, {k: d.simple for k, d in enumerate(designs)}).A}  # fmt: skip
    loop_modes = {name: modes(A) for name, A in loops.items()}  # one eigendecomposition per loop
    pre = np.array([m.eigenvalue for m in loop_modes["no control"]])
    kept = {name: kept_eigenvalues(pre, np.array([m.eigenvalue for m in loop_modes[name]]))
            for name in ("retrofit", "simple")}
    own = out["claim_c"]["own"]
    gain = [{"owner": net.names[k], "no_control": own[k]["no_control"], "alone": own[k]["alone"],
             "together": own[k]["together"],
             "gain": own[k]["no_control"] / own[k]["alone"] if own[k]["alone"] else None} for k in range(N)]  # fmt: skip
    out.update(grid=ps.grid.name, buses=list(buses), closure=closure,
               modes={name: [m.as_json() for m in least_damped(ms, n_modes)] for name, ms in loop_modes.items()},
               preexisting_kept=kept, gain=gain,
               retrofit_control_version=__version__, timing={"total_seconds": time.perf_counter() - t0})  # fmt: skip
    return out


__all__ = ["N_MODES", "grid_operators", "parse_generators"]
