"""N−1 contingencies as the environments of a retrofitted generator (``retrofit grid contingencies``).

Every single-branch outage, and a load step, changes the environment Ḡ of generator k.  For each one the
post-contingency operating point is solved with generator k's operating point held (its bus keeps its
voltage phasor and injection; a shunt compensator at its strongest neighbour supplies the reactive power
that takes, :func:`~retrofit_control.model.power.network.power_flow` with ``hold``), so that G, linearized
there, is exactly the nominal G and only Ḡ changes: the setting of Definition 2.1.  A contingency is

* inadmissible, and not judged, when it islands the grid, has no power flow, or leaves the pre-existing
  grid (G closed with the new Ḡ, no control) unstable;
* otherwise admissible: the loops with the retrofit controller, with the simple controller of the same
  K̂ (eq. worec) and without control are judged (stability up to marginal modes hidden from z, ‖T_zd‖∞).

By Theorem 3.3 the retrofit loop is stable on every admissible contingency.

**The standard N−1** is reported beside it (``ContingencyRow.standard``): the power flow re-solved as engineers
solve it (no held operating point, no compensator), G re-linearized at the new operating point of generator k,
and the same controllers evaluated on that loop as it really is (the angle reference, arbitrary, placed where
generator k's bus voltage keeps its nominal angle).  G changes there (``g_change``: the largest
relative change of its matrices), so Definition 2.1 and Theorem 3.3 do not apply: the standard variant is a
check, not a guarantee.  The compensation the held variant needs (``compensation``, p.u. of reactive power) says
how far the two are apart.

**A case read by ANDES** (``GRID`` a ``.raw`` + ``.dyr``, ``.xlsx`` or ``.json``: an
:class:`~retrofit_control.model.power.andes_case.AndesCase`): each task carries the case's files and one branch
(:func:`~retrofit_control.workflows.grid.contingencies.tasks.andes_contingency_tasks`), the worker loads the case with
that branch out of service, ANDES re-solves the power flow, and the DAE is split again at generator k
(:func:`judge_andes_contingency`).  Held: the nominal G with the new Ḡ (Definition 2.1; Theorem 3.3 a guarantee
where admissible); the change of generator k's operating point (``point_change``: ΔP, ΔQ, ΔV, Δθ, Δδ) is the
compensation that loop assumes.  Standard: the new G with the new Ḡ, as in the GUILDA sweep a check.  The signals
y, w, v, u, z are physical in both splits (:func:`physical_subsystem`), so the controller designed on the nominal
case is carried over unchanged.

The study's shape (:class:`~retrofit_control.workflows.study.Study`): :mod:`.config`
(:class:`ContingenciesConfig`), :mod:`.tasks` (one stage: :func:`contingency_tasks`), :mod:`.judge` (one
contingency: :func:`judge_contingency`), :mod:`.results` (:class:`ContingencySweep`, :func:`format_table`).
"""

from __future__ import annotations

import os
from collections.abc import Callable

from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.andes_case import AndesCase
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import GridSplit
from retrofit_control.workflows.grid.contingencies import results, tasks
from retrofit_control.workflows.grid.contingencies.config import DEFAULT_LOAD_STEP, ContingenciesConfig
from retrofit_control.workflows.grid.contingencies.judge import (
    AndesContingencyTask,
    ContingencyRow,
    ContingencyTask,
    StandardN1,
    Verdict,
    contingency_environment,
    islanded,
    judge_andes_contingency,
    judge_contingency,
    physical_subsystem,
    standard_n1,
)
from retrofit_control.workflows.grid.contingencies.results import ContingencySweep, format_table
from retrofit_control.workflows.grid.contingencies.tasks import (
    andes_contingency_tasks,
    contingency_tasks,
    largest_load_bus,
)
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study

#: ``retrofit grid contingencies`` as a study.
STUDY = Study("grid contingencies", ContingenciesConfig, tasks.tasks, judge_contingency, results.results)


def judge_contingencies(
    split: GridSplit,
    controller: LTI,
    simple: LTI | None = None,
    *,
    load_step: float = DEFAULT_LOAD_STEP,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> list[ContingencyRow]:
    """Judge the controllers on every contingency of generator ``split.generator`` (module docstring).

    Parameters
    ----------
    split : GridSplit
        The nominal split (its G is the one the controllers were designed for).
    controller, simple : LTI
        u = K(y, w, v) (inputs ordered y, w, v); the simple controller is optional.
    load_step : float
        Relative load step at the largest load (0: none).
    jobs : int
        Worker processes.
    progress : callable, optional
        Called with 1 per finished contingency.
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    list of ContingencyRow
        The nominal environment first, then the outages in branch order, then the load step.
    """
    config = ContingenciesConfig(controller=controller, simple=simple, load_step=load_step, split=split)
    return _run(config, jobs, progress, runner)["_sweep"].rows


def contingency_sweep(
    source: str | os.PathLike | Grid | PowerSystem | AndesCase,
    generator: int | str,
    controller: str | os.PathLike,
    *,
    simple: str | os.PathLike | None = None,
    load_step: float = DEFAULT_LOAD_STEP,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> ContingencySweep:
    """``retrofit grid contingencies``: read the controllers and judge them on every contingency.

    Parameters
    ----------
    source : str, path-like, Grid, PowerSystem or AndesCase
        The grid (a case read by ANDES: an ``AndesCase``, or its ``.xlsx``/``.json`` file).
    generator : int or str
        Bus number of the retrofitted machine (a case read by ANDES: also its idx, ``"idx:NAME"``).
    controller : path-like
        ``controller.npz``/``.mat`` of ``retrofit design`` on that generator's exported case.
    simple : path-like, optional
        The simple controller (default: ``simple_controller.npz`` beside ``controller`` when present).
    load_step, jobs, progress, runner
        As :func:`judge_contingencies`.

    Returns
    -------
    ContingencySweep

    Raises
    ------
    InputFileError, ShapeError, NonFiniteError
        A controller file is missing, unreadable, or does not fit the generator's subsystem.
    ConfigError
        No generator at that bus, or a load step of −100 % or less.
    InadmissibleEnvironmentError
        A case read by ANDES whose nominal grid is not proven stable (the controller was designed for it).
    """
    config = ContingenciesConfig(source=source, generator=generator, controller=os.fspath(controller),
                                 simple=simple, load_step=load_step)  # fmt: skip
    return _run(config, jobs, progress, runner)["_sweep"]


def _run(config: ContingenciesConfig, jobs: int, progress, runner: StudyRunner | None) -> dict:
    """:func:`~retrofit_control.workflows.study.run_study` on ``runner`` (or on one of ``jobs`` workers)."""
    return run_study(STUDY, config, runner=runner, jobs=jobs, progress=progress)


__all__ = [
    "DEFAULT_LOAD_STEP",
    "STUDY",
    "AndesContingencyTask",
    "ContingenciesConfig",
    "ContingencyRow",
    "ContingencySweep",
    "ContingencyTask",
    "StandardN1",
    "Verdict",
    "andes_contingency_tasks",
    "contingency_environment",
    "contingency_sweep",
    "contingency_tasks",
    "format_table",
    "islanded",
    "judge_andes_contingency",
    "judge_contingencies",
    "judge_contingency",
    "largest_load_bus",
    "physical_subsystem",
    "standard_n1",
]
