"""The judge of one task of ``retrofit operators`` (the only code that runs on the workers).

:func:`run_task` runs one ``(kind, settings)`` task of :func:`~retrofit_control.workflows.operators.tasks.plan`
with BLAS pinned to one thread and inside its own :func:`~retrofit_control.linalg.modal_cache.modal_cache`
(each state matrix of the task decomposed once; nothing is kept after the task).  It writes no file.
"""

from __future__ import annotations

from retrofit_control.errors import ConfigError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.workflows.operators.experiments import exact_model_case, identification_check
from retrofit_control.workflows.operators.point import operators_point

#: The kinds of task, and the function each runs.
KINDS = {"point": operators_point, "exact": lambda kw: exact_model_case(**kw),
         "identification": lambda kw: identification_check(**kw)}


@blas_pinned
def run_task(task: tuple) -> dict:
    """One task: a study point, the exact-model case or the identification check.

    Parameters
    ----------
    task : (str, dict)
        ``("point", task)`` (:func:`~retrofit_control.workflows.operators.point.operators_point`),
        ``("exact", settings)`` or ``("identification", settings)``
        (:mod:`retrofit_control.workflows.operators.experiments`).

    Returns
    -------
    dict
        The task's JSON-ready result.

    Raises
    ------
    ConfigError
        An unknown kind of task.
    """
    kind, kw = task
    if kind not in KINDS:
        raise ConfigError(f"unknown task kind {kind!r} of the operators study; use one of {', '.join(KINDS)}")
    with modal_cache():
        return KINDS[kind](kw)


__all__ = ["KINDS", "run_task"]
