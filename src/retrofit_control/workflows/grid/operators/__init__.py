"""Several owners on one grid (``retrofit grid operators``): each owner of a generator designs alone, every subset
of their retrofit controllers is certified together.

:func:`grid_operators` splits the grid at the owners' generators
(:func:`~retrofit_control.model.power.owners.split_at_generators`), lets each owner design from their own G_i and
their own model of their own environment (``model``, default the balanced truncation of order 8 of Ḡ_i: the others'
machines are part of Ḡ_i; H∞, α = :data:`~retrofit_control.workflows.grid.export.GRID_ALPHA`), and measures with
:func:`~retrofit_control.workflows.operators.network_point` what the several-operator study measures on oscillator
networks:

* every subset of the retrofit controllers: three-valued stability of the whole grid and ‖T_zd‖∞ (claim A);
* Ḡ_i unchanged by the others' retrofit controllers (claim B) and each owner's T_{z_i d_i} unchanged by them
  (claim C: ``claim_c.own_change``, the largest relative change over frequency);
* the simple controllers u_i = K̂_i(y_i, w_i) for contrast;

and adds the grid's least damped modes without control, with every retrofit and with every simple controller
(:func:`retrofit_control.analysis.small_signal.loop_modes` on the whole network).

Then **N−1 for the set** (:mod:`.n1`, the second stage, one task per contingency): every single-branch outage and
the load step, judged with every owner's retrofit controller in place, **held** (every owner's operating point
held by fictitious compensators, so that every G_i is the nominal one and only the rest R changes: Theorem 3.3
guarantees the loop on every admissible case) and **standard** (power flow re-solved, every G_i re-linearized, the
controllers as designed: a check, not a guarantee).  On a case read by ANDES (:mod:`.andes_n1`) each task loads the
case after the contingency and splits it again at every owner's machine: held is the nominal G_i with the outage's
rest R' (Theorem 3.3's setting where that pairing is admissible; each owner's ``point_change`` is the compensation it
assumes), standard the outage's G_i' with R'.

The study's shape (:class:`~retrofit_control.workflows.study.Study`): :mod:`.config` (:class:`OperatorsConfig`,
:func:`parse_generators`), :mod:`.tasks` (the grid and the owners' buses checked; the designs, then the
contingencies), :mod:`.judge` (the designs and every subset: :func:`judge_operators`; one contingency:
:func:`~retrofit_control.workflows.grid.operators.n1.judge_n1`), :mod:`.results` (:func:`n1_summary`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from retrofit_control.workflows.grid.export import GRID_ALPHA
from retrofit_control.workflows.grid.operators import results, tasks
from retrofit_control.workflows.grid.operators.andes_n1 import AndesN1Row, AndesN1Task, andes_n1_tasks, judge_andes_n1
from retrofit_control.workflows.grid.operators.config import N_MODES, OperatorsConfig, parse_generators
from retrofit_control.workflows.grid.operators.judge import OperatorsTask, judge_operators
from retrofit_control.workflows.grid.operators.n1 import N1Row, N1Task, N1Variant, judge_n1, n1_tasks
from retrofit_control.workflows.grid.operators.results import n1_summary
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study

#: ``retrofit grid operators`` as a study.
STUDY = Study("grid operators", OperatorsConfig, tasks.tasks, judge_operators, results.results,
              "grid_operators_report.write_operators")


def grid_operators(
    source: str | os.PathLike = "ieee68",
    generators: Sequence[int] = (13, 14, 15, 16),
    *,
    model: str = "bt8",
    alpha: float = GRID_ALPHA,
    method: str = "hinf",
    n_modes: int = N_MODES,
    n1: bool = True,
    outages: Sequence[int | str] | None = None,
    runner: StudyRunner | None = None,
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
    n1 : bool
        Run the N−1 stage for the set of owners (module docstring).
    outages : sequence of int or str, optional
        Only these outages in the N−1 stage: branch indices or labels ``"17-36"`` (of a case read by ANDES: the
        branches' idx, e.g. ``"Line_4"``, or the buses of their ends; default every branch).
    runner : StudyRunner, optional
        Where the tasks run (default: in this process).

    Returns
    -------
    dict
        :func:`~retrofit_control.workflows.operators.network_point`'s keys (``designs``, ``retrofit`` and
        ``simple`` per subset, ``simple_counts``, ``mixed``, ``claim_b``, ``claim_c``) plus ``grid``,
        ``buses``, ``closure`` (relative difference of the owners' network to the grid's state matrix),
        ``modes`` (``no control``, ``retrofit``, ``simple``), ``preexisting_kept``, ``gain`` (per owner: own
        ‖T_{z_i d_i}‖∞ without control / with the own controller), ``timing``; with ``n1``, ``n1`` (one row per
        contingency, :meth:`~retrofit_control.workflows.grid.operators.n1.N1Row.as_json`) and ``n1_summary``
        (:func:`n1_summary`).
    """
    config = OperatorsConfig(source, generators, model=model, alpha=alpha, method=method, n_modes=n_modes, n1=n1,
                             outages=outages)  # fmt: skip
    return run_study(STUDY, config, runner=runner)


__all__ = [
    "N_MODES",
    "STUDY",
    "AndesN1Row",
    "AndesN1Task",
    "N1Row",
    "N1Task",
    "N1Variant",
    "OperatorsConfig",
    "OperatorsTask",
    "andes_n1_tasks",
    "grid_operators",
    "judge_andes_n1",
    "judge_n1",
    "judge_operators",
    "n1_summary",
    "n1_tasks",
    "parse_generators",
]
