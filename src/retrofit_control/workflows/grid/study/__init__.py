"""``retrofit grid study``: retrofit control at every generator of a grid, N−1 tables and a fault.

For every generator k (the grid split at k, :mod:`retrofit_control.model.power.linearize`):

* ‖Ḡ‖∞ and the modeling errors ‖Ḡ − Ḡ_apx‖∞ of the static model and of balanced truncations of order
  2, 4, 8, 16 (Section 4);
* H∞ retrofit designs (α = :data:`~retrofit_control.workflows.grid.export.GRID_ALPHA`) with the models of
  :data:`DESIGN_MODELS`: ‖T_zd‖∞ of the retrofit loop, of the simple controller of the same K̂ (eq. worec)
  and without control, z = Δω_k, d = ΔP_m,k;
* the damping ratios of the least damped inter-area modes (0.1–1 Hz) without control, with the retrofit
  controller (the same modes: the retrofit loop is a cascade whose downstream block is the pre-existing
  grid, eq. sstzd, so it keeps every pre-existing eigenvalue; what changes is how much d excites them,
  measured by the peak abs(T_zd) over the band) and with the simple controller (which moves them).

The generators with the largest benefit (no-control norm / retrofit norm, model :data:`HEADLINE_MODEL`)
get the N−1 sweep (:mod:`retrofit_control.workflows.grid.contingencies`), the first of them the nonlinear
fault simulation (:mod:`retrofit_control.analysis.grid_simulation`) with and without its controllers and,
without ``quick``, a scan of fault durations until synchronism is lost; then, at that generator, the
machine's own ΔP_m events and the faults with the retrofit variants behind a limit
(:mod:`retrofit_control.workflows.grid.events`, results key ``"events"``; quick: :data:`QUICK_EVENTS`).

The study's shape (:class:`~retrofit_control.workflows.study.Study`): :mod:`.config` (the models, counts and
tolerances, :class:`GridStudyConfig`), :mod:`.tasks` (the four stages), :mod:`.judge` (one task of any stage),
:mod:`.results`.
"""

from __future__ import annotations

import os
from collections.abc import Callable

from retrofit_control.model.power.grid import Grid
from retrofit_control.workflows.grid.events.judge import fault_scenarios
from retrofit_control.workflows.grid.export import GRID_ALPHA
from retrofit_control.workflows.grid.study import judge, results, tasks
from retrofit_control.workflows.grid.study.config import (
    DESIGN_MODELS,
    ERROR_MODELS,
    FAULT_DURATIONS,
    FAULT_U_LIMIT,
    HEADLINE_MODEL,
    INTER_AREA_BAND,
    QUICK_DESIGN_MODELS,
    QUICK_EVENTS,
    GridStudyConfig,
)
from retrofit_control.workflows.grid.study.judge import band_peak, environment_model, inter_area_modes
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study
from retrofit_control.workflows.study import run_study as _run_study

#: ``retrofit grid study`` as a study.
STUDY = Study("grid study", GridStudyConfig, tasks.tasks, judge.judge_task, results.results, "grid_report.write_study")


def run_study(
    source: str | os.PathLike | Grid = "ieee68",
    *,
    quick: bool = False,
    jobs: int = 2,
    alpha: float = GRID_ALPHA,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run the study (module docstring) and return its results (``results.json`` plus arrays for the figures).

    Parameters
    ----------
    source : str, path-like or Grid
        The grid.
    quick : bool
        Design models :data:`QUICK_DESIGN_MODELS`, two N−1 sweeps, no duration scan, the events of
        :data:`QUICK_EVENTS`.
    jobs : int
        Worker processes.
    alpha : float
        Control weight α of the designs.
    progress : callable, optional
        Called with 1 per finished task (generator, contingency, simulation).
    total : callable, optional
        Called with the number of tasks known so far (it grows with each stage).
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready except the key ``"_arrays"`` (fault trajectories, written to ``fault.npz``).
    """
    config = GridStudyConfig(source, quick=quick, alpha=alpha)
    return _run_study(STUDY, config, runner=runner, total=total, jobs=jobs, progress=progress)


__all__ = [
    "DESIGN_MODELS",
    "ERROR_MODELS",
    "FAULT_DURATIONS",
    "FAULT_U_LIMIT",
    "HEADLINE_MODEL",
    "INTER_AREA_BAND",
    "QUICK_DESIGN_MODELS",
    "QUICK_EVENTS",
    "STUDY",
    "GridStudyConfig",
    "band_peak",
    "environment_model",
    "fault_scenarios",
    "inter_area_modes",
    "run_study",
]
