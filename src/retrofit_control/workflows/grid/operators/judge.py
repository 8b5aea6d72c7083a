"""The judge of ``retrofit grid operators``: the owners' designs and every subset of their controllers on the grid
(:func:`judge_operators`), and, in the study's second stage, one contingency for the set of owners
(:func:`~retrofit_control.workflows.grid.operators.n1.judge_n1`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.multi import combination_loop
from retrofit_control.analysis.small_signal import kept_eigenvalues, least_damped, modes
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.power.andes_owners import AndesOwners
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.version import __version__
from retrofit_control.workflows.grid.export import generator_index
from retrofit_control.workflows.grid.operators.andes_n1 import AndesN1Row, AndesN1Task, judge_andes_n1
from retrofit_control.workflows.grid.operators.config import OperatorsConfig
from retrofit_control.workflows.grid.operators.n1 import N1Row, N1Task, judge_n1
from retrofit_control.workflows.operators import design_operators, network_point


@dataclass(frozen=True)
class OperatorsTask:
    """The one task of the study: the grid at its operating point and the options.

    Attributes
    ----------
    system : PowerSystem or AndesOwners
        The grid, or the owners of a case read by ANDES split by the plan (portable: no ANDES ``System``).
    config : OperatorsConfig
    """

    system: PowerSystem | AndesOwners
    config: OperatorsConfig


@blas_pinned
def judge_operators(task: OperatorsTask | N1Task | AndesN1Task) -> dict | N1Row | AndesN1Row:
    """Several owners on one grid (module docstring of :mod:`retrofit_control.workflows.grid.operators`).

    Parameters
    ----------
    task : OperatorsTask, N1Task or AndesN1Task
        The grid and the options (the first stage), or one contingency of the N−1 stage (of a case read by ANDES:
        :func:`~retrofit_control.workflows.grid.operators.andes_n1.judge_andes_n1`).

    Returns
    -------
    dict or N1Row
        The results without ``timing`` (:func:`~retrofit_control.workflows.grid.operators.grid_operators`) and,
        under ``"_case"`` the owners' network, retrofit and simple controllers, method and α (the N−1 stage's
        controllers, and written as a case for ``retrofit check``); or the row of the contingency
        (:func:`~retrofit_control.workflows.grid.operators.n1.judge_n1`).
    """
    if isinstance(task, N1Task):
        return judge_n1(task)
    if isinstance(task, AndesN1Task):
        return judge_andes_n1(task)
    ps, cfg = task.system, task.config
    buses, model, alpha, method, n_modes = cfg.generators, cfg.model, cfg.alpha, cfg.method, cfg.n_modes
    andes = isinstance(ps, AndesOwners)  # a case read by ANDES: the plan split it (model.power.andes_owners)
    owners = ps if andes else split_at_generators(ps, [generator_index(ps.grid, b) for b in buses])
    net = owners.network
    from retrofit_control.model.multi import network_lti
    from retrofit_control.model.power.linearize import linearize

    A_grid = ps.grid.A if andes else linearize(ps).A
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
               retrofit_control_version=__version__)  # fmt: skip
    # the owners' network and controllers: the N−1 stage's controllers, and a case for `retrofit check`
    # (reporting.grid_operators_report writes it)
    out["_case"] = {"network": net, "retrofit": tuple(d.retrofit for d in designs),
                    "simple": tuple(d.simple for d in designs), "alpha": float(alpha), "method": method}  # fmt: skip
    return out


__all__ = ["OperatorsTask", "judge_operators"]
