"""The results of ``retrofit operators``: the claims judged on the tasks' results, JSON-ready (no file writing).

:func:`results` is the study's ``results``; :func:`run_operators_study` runs the whole study
(:data:`~retrofit_control.workflows.operators.STUDY`) on one runner and returns the same dict.
"""

from __future__ import annotations

from collections.abc import Callable

from retrofit_control.workflows.operators.claims import IDENTITY_TOL, judge
from retrofit_control.workflows.operators.config import OMEGA, OperatorsConfig
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.results import to_jsonable


def results(config: OperatorsConfig, value: dict) -> dict:
    """The study's results from its tasks' (:func:`~retrofit_control.workflows.operators.tasks.plan`).

    Parameters
    ----------
    config : OperatorsConfig
        The study's grid.
    value : dict
        ``exact``, ``identification`` and ``points`` (the plan's return value).

    Returns
    -------
    dict
        JSON-ready: ``settings``, ``points``, ``exact``, ``identification``, ``claims`` (judged by
        :func:`~retrofit_control.workflows.operators.claims.judge`).
    """
    points, ident, exact = value["points"], value["identification"], value["exact"]
    return to_jsonable({
        "settings": {**config.settings(), "identity_tol": IDENTITY_TOL,
                     "omega": [float(OMEGA[0]), float(OMEGA[-1]), len(OMEGA)]},
        "points": points, "exact": exact, "identification": ident, "claims": judge(points, ident, exact),
    })


def run_operators_study(
    config: OperatorsConfig | None = None,
    *,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    scheduler: str | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run the study: every point, the exact-model case and the identification check; judge the claims.

    Parameters
    ----------
    config : OperatorsConfig, optional
        Default :meth:`OperatorsConfig.full`.
    jobs : int
        Worker processes (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    progress, total : callable, optional
        ``progress(k)`` after each finished task; ``total(n)`` with the number of tasks.
    scheduler, cache : optional
        A Dask scheduler and a task cache folder (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready: ``settings``, ``points``, ``exact``, ``identification``, ``claims``, ``timing``.
    """
    from retrofit_control.workflows.operators import STUDY
    from retrofit_control.workflows.study import run_study

    cfg = config or OperatorsConfig.full()
    return to_jsonable(run_study(STUDY, cfg, runner=runner, total=total, jobs=jobs, scheduler=scheduler, cache=cache,
                                 progress=progress))  # fmt: skip


__all__ = ["results", "run_operators_study"]
