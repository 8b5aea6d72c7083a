"""The one shape of a study: configuration, tasks, judge, results, report, on one runner.

Every study verb (``reproduce``, ``topologies``, ``operators``, ``grid study|contingencies|events|operators``,
``check`` with many environments) is a :class:`Study`:

``configuration``
    A frozen dataclass of the study's options, checked when it is built (before any work), so that a bad
    option is refused with a :class:`~retrofit_control.errors.ConfigError` before the first task runs.
``tasks(config)``
    A generator of *stages*: it yields a list of independent, picklable tasks, receives their results (in
    task order) and yields the next stage, or returns the value the study's ``results`` needs.  A
    one-stage study yields once; a staged study (the topology enumeration: a first pass, then full claims
    on the survivors) decides each stage from the last.
``judge(task)``
    A module-level function of one task (the only code that runs on the workers): a design, a verdict, a
    norm.  It never writes a file.
``results(config, value)``
    The study's JSON-ready results from what ``tasks`` returned (tables, shares, claims); no file writing.
``report``
    The name of the study's writer in :mod:`retrofit_control.reporting` (the reporting stage sits above
    this one): the figures, ``report.md`` and the JSON/CSV, written whole by one atomic writer.

:func:`run_study` drives the stages on one :class:`~retrofit_control.workflows.parallel.StudyRunner`
(serial, local processes or a Dask cluster, with the task cache), adds the runner's counts to the
results' ``timing`` and returns them; the results do not depend on the backend (task order is kept).
A new study is written by filling in this shape (see the developer guide).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Sequence
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.parallel import StudyRunner

C = TypeVar("C")
T = TypeVar("T")
R = TypeVar("R")

#: The plan of a study: stages of tasks out, their results in, the value for ``results`` returned.
Plan = Generator[Sequence[Any], list[Any], Any]


@dataclass(frozen=True)
class Study(Generic[C, T, R]):
    """A study: its name, configuration type, staged tasks, judge of one task, results and report writer.

    Parameters
    ----------
    name : str
        The study (its verb: ``"topologies"``, ``"grid contingencies"``).
    configuration : type
        The frozen dataclass of its options (checked on construction).
    tasks : callable
        ``tasks(config)`` → a generator of stages (module docstring).
    judge : callable
        The module-level function of one task run by the workers.
    results : callable
        ``results(config, value)`` → the JSON-ready results dict, from the value ``tasks`` returned.
    report : str
        The name of the writer in :mod:`retrofit_control.reporting` that writes the study's output.
    """

    name: str
    configuration: type
    tasks: Callable[[C], Plan]
    judge: Callable[[T], R]
    results: Callable[[C, Any], dict]
    report: str = ""

    def __post_init__(self) -> None:
        for field in ("tasks", "judge", "results"):
            if not callable(getattr(self, field)):
                raise ConfigError(f"study {self.name!r}: {field} must be callable, got {getattr(self, field)!r}")
        if getattr(self.judge, "__qualname__", "").count("<locals>"):
            raise ConfigError(f"study {self.name!r}: judge must be a module-level function (the workers import it)")


def run_stages(study: Study, config: Any, runner: StudyRunner, *,
               total: Callable[[int], None] | None = None) -> Any:  # fmt: skip
    """Drive the stages of ``study.tasks(config)`` on ``runner``; return the value the plan returns.

    Parameters
    ----------
    study : Study
        The study.
    config : object
        Its configuration (an instance of ``study.configuration``).
    runner : StudyRunner
        Where the tasks run (serial, local processes or a Dask cluster; with its task cache).
    total : callable, optional
        Called with the number of tasks known so far, each time a stage adds tasks (a progress bar's total).

    Returns
    -------
    object
        The plan's return value (what ``study.results`` is given).

    Raises
    ------
    ConfigError
        ``config`` is not an instance of the study's configuration type.
    """
    if not isinstance(config, study.configuration):
        raise ConfigError(f"study {study.name!r} takes a {study.configuration.__name__}, got {type(config).__name__}")
    plan = study.tasks(config)
    known = 0
    try:
        stage = next(plan)
        while True:
            stage = list(stage)
            known += len(stage)
            if total is not None:
                total(known)
            stage = plan.send(runner.map(study.judge, stage))
    except StopIteration as stop:
        return stop.value


def run_study(
    study: Study,
    config: Any,
    *,
    runner: StudyRunner | None = None,
    total: Callable[[int], None] | None = None,
    jobs: int | None = 1,
    scheduler: object = None,
    cache: object = None,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """Run a study on one runner: its stages, then its results, with the runner's part of ``timing``.

    Parameters
    ----------
    study : Study
        The study.
    config : object
        Its configuration.
    runner : StudyRunner, optional
        Run on this runner (left open).  Default: one of ``jobs``, ``scheduler``, ``cache`` and ``progress``,
        opened for the study (one Dask connection for all its stages) and closed after it.
    total : callable, optional
        Called with the number of tasks known so far (:func:`run_stages`).
    jobs, scheduler, cache, progress : optional
        The options of the runner made when ``runner`` is not given
        (:class:`~retrofit_control.workflows.parallel.StudyRunner`).

    Returns
    -------
    dict
        ``study.results(config, value)`` with ``timing`` holding ``total_seconds`` (unless the results set it)
        and the runner's ``jobs``, ``scheduler``, ``cached_tasks`` and ``computed_tasks``
        (:meth:`~retrofit_control.workflows.parallel.StudyRunner.timing`).
    """
    if runner is None:
        with StudyRunner(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress) as own:
            return run_study(study, config, runner=own, total=total)
    t0 = time.perf_counter()
    since = runner.timing()
    value = run_stages(study, config, runner, total=total)
    out = study.results(config, value)
    timing = dict(out.get("timing") or {})
    timing.setdefault("total_seconds", time.perf_counter() - t0)
    timing.update(runner.timing(since))
    out["timing"] = timing
    return out


__all__ = ["Plan", "Study", "run_stages", "run_study"]
