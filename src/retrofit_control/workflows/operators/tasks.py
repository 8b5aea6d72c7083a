"""The tasks of ``retrofit operators``: one stage (the exact-model case, the identification check, every point).

:func:`plan` is the study's ``tasks`` (:class:`~retrofit_control.workflows.study.Study`): it yields the stage
of ``(kind, settings)`` tasks, one per independent computation, and returns their results, in task order,
split into what :func:`~retrofit_control.workflows.operators.results.results` needs.
"""

from __future__ import annotations

from retrofit_control.workflows.operators.config import OperatorsConfig
from retrofit_control.workflows.study import Plan


def study_tasks(config: OperatorsConfig) -> list[tuple[str, dict]]:
    """The study's tasks: ``("exact", …)``, ``("identification", …)``, then ``("point", …)`` per point.

    Parameters
    ----------
    config : OperatorsConfig
        The study's grid.

    Returns
    -------
    list of (str, dict)
        Picklable tasks of :func:`~retrofit_control.workflows.operators.judge_task.run_task`.
    """
    n, kc, a = config.exact
    tasks = [("exact", {"n_operators": n, "kc": kc, "alpha": a, "rows": config.rows, "cols": config.cols}),
             ("identification", {**config.identification, "rows": config.rows, "cols": config.cols})]
    return tasks + [("point", t) for t in config.tasks()]


def plan(config: OperatorsConfig) -> Plan:
    """The study's plan: one stage of :func:`study_tasks`; returns ``{"exact", "identification", "points"}``.

    Parameters
    ----------
    config : OperatorsConfig
        The study's grid.

    Returns
    -------
    generator
        Yields the stage once, receives its results and returns them by kind.
    """
    done = yield study_tasks(config)
    return {"exact": done[0], "identification": done[1], "points": list(done[2:])}


__all__ = ["plan", "study_tasks"]
