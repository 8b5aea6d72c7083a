"""The small-signal report of a grid split at one generator: modes of the grid without control, with the retrofit
controller and with the simple controller; participation factors and the generator's share (``retrofit grid modes``).

:func:`grid_modes` splits the grid at the generator of a bus (:func:`~retrofit_control.workflows.grid_export.grid_split`),
designs the default grid case (H∞ on G⁺ with the balanced truncation of order 8 of Ḡ, α =
:data:`~retrofit_control.workflows.grid_export.GRID_ALPHA`, as ``retrofit grid export`` writes it) unless a
controller is given, and tabulates the least damped oscillatory modes of each loop
(:func:`retrofit_control.analysis.small_signal.loop_modes`): frequency, damping ratio, the states that participate
most, and the share of the generator's states, of the rest of the grid and of the controller.

What the table shows is Theorem 3.2's cascade: the retrofit loop's spectrum is the pre-existing grid's together with
the upstream block's (G⁺ closed with K̂); :func:`grid_modes` measures both (``preexisting_kept``: the largest
relative distance of a pre-existing eigenvalue to the retrofit loop's). A retrofit controller therefore does not
move the grid's inter-area modes; it shapes the response d → z through the upstream block. The simple controller
(same K̂, no rectifier, eq. worec) does move them.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence

import numpy as np

from retrofit_control.analysis.small_signal import kept_eigenvalues, loop_modes
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ConfigError
from retrofit_control.files.matrices import read_controller
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.power.linearize import linearize
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.version import __version__
from retrofit_control.workflows.grid_export import GRID_ALPHA, GRID_ORDER, grid_split, nominal_system

#: Least damped oscillatory modes listed per loop.
N_MODES = 10
#: Dominant states listed per mode.
TOP_STATES = 3


def _names(split) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """State names of G and of Ḡ (the grid's state names in the split's order)."""
    names = linearize(split.system).names
    return tuple(split.state_names), tuple(str(names[i]) for i in split.environment_states)


@blas_pinned
def grid_modes(
    source: str | os.PathLike = "ieee68",
    generator: int = 13,
    *,
    controller=None,
    n_modes: int = N_MODES,
    band_hz: tuple[float, float] | None = None,
    order: int = GRID_ORDER,
    alpha: float = GRID_ALPHA,
) -> dict:
    """The small-signal tables of the grid split at the generator of bus ``generator`` (module docstring).

    Parameters
    ----------
    source : str or path-like
        ``"ieee68"`` or a folder of grid CSV files.
    generator : int
        Bus number of the generator.
    controller : RetrofitController, LTI, path-like or None
        The controller to judge (inputs (y, w, v) of the split's G, u = +K(y, w, v)), or its file (``controller.npz``
        of ``retrofit design``); default: the retrofit and simple controllers of the default grid design.
    n_modes : int
        Least damped oscillatory modes listed per loop.
    band_hz : (float, float), optional
        Only modes in this frequency band (Hz), e.g. the inter-area band (0.1, 1.0).
    order : int
        Order of the balanced truncation of the default design.
    alpha : float
        α of the default design.

    Returns
    -------
    dict
        ``grid``, ``generator_bus``, ``loops`` (name → rows of
        :meth:`~retrofit_control.analysis.small_signal.LoopModes.table`),
        ``generator_share_no_control`` (the generator's share in each least damped mode of the grid),
        ``preexisting_kept`` (cascade check, see the module docstring), ``timing``.

    Raises
    ------
    ConfigError
        ``n_modes`` is not a positive integer, or no machine sits at that bus.
    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, int | np.integer) or not 1 <= n_modes <= 200:
        raise ConfigError(f"--modes {n_modes!r}: give how many modes to list, an integer from 1 to 200")
    t0 = time.perf_counter()
    ps = nominal_system(source)
    split = grid_split(ps, generator)
    G, E = split.subsystem, split.environment
    sn, en = _names(split)
    loops = {"no control": loop_modes(G, E, subsystem_names=sn, environment_names=en, name="no control")}
    if controller is None:
        model = balanced_truncation(E, order).model
        Kh = design_hinf(G, model, alpha=alpha)
        loops["retrofit"] = loop_modes(G, E, retrofit_controller(G, Kh, model), subsystem_names=sn,
                                       environment_names=en, name="retrofit")  # fmt: skip
        loops["simple"] = loop_modes(G, E, simple_controller(G, Kh), subsystem_names=sn, environment_names=en,
                                     name="simple")  # fmt: skip
        design = {"model": f"balanced truncation of order {order}", "method": "hinf", "alpha": alpha,
                  "module_controller_states": Kh.lti.n_states}  # fmt: skip
    else:
        shown = None
        if isinstance(controller, str | os.PathLike):
            shown = os.fspath(controller)
            controller = read_controller(controller, G, source=f"--controller {shown}")
        loops["controller"] = loop_modes(G, E, controller, subsystem_names=sn, environment_names=en, name="controller")
        design = {"model": f"the controller of {shown}" if shown else "given controller"}
    pre = np.array([m.eigenvalue for m in loops["no control"].modes])
    kept = {name: kept_eigenvalues(pre, np.array([m.eigenvalue for m in lm.modes]))
            for name, lm in loops.items() if name != "no control"}
    tables = {name: lm.table(n_modes, band_hz=band_hz, top=TOP_STATES) for name, lm in loops.items()}
    return {
        "grid": ps.grid.name,
        "generator_bus": split.bus_number,
        "states": {"subsystem": G.n, "environment": E.n_states},
        "design": design,
        "band_hz": list(band_hz) if band_hz is not None else None,
        "loops": tables,
        "generator_share_no_control": [row["share"]["subsystem"] for row in tables["no control"]],
        "preexisting_kept": kept,
        "retrofit_control_version": __version__,
        "timing": {"total_seconds": time.perf_counter() - t0},
    }


def check_band(band: Sequence[float] | None) -> tuple[float, float] | None:
    """``--band LOW HIGH`` (Hz) checked: two finite numbers with 0 ≤ LOW < HIGH.

    Parameters
    ----------
    band : sequence of float or None
        The option's values.

    Raises
    ------
    ConfigError
        Not two numbers with 0 ≤ LOW < HIGH.
    """
    if band is None:
        return None
    lo, hi = (float(x) for x in band)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 <= lo < hi):
        raise ConfigError(f"--band {lo:g} {hi:g}: give a frequency band LOW HIGH in Hz with 0 ≤ LOW < HIGH, e.g. 0.1 1")
    return lo, hi


__all__ = ["N_MODES", "TOP_STATES", "check_band", "grid_modes"]
