"""The options every study verb shares: ``--jobs N``, ``--scheduler ADDRESS`` and ``--cache DIR``.

One registration (:func:`add_study_options`), one check before any work (:func:`check_study_options`)
and one runner (:func:`study_runner`, a :class:`~retrofit_control.workflows.parallel.StudyRunner`) for
``reproduce``, ``topologies``, ``operators``, ``grid study|contingencies|events`` and ``check``:

* ``--jobs N``: N local worker processes (-1: all cores);
* ``--scheduler ADDRESS``: the tasks run on a Dask cluster instead: ``tcp://host:port`` of a running
  scheduler (``dask-jobqueue``, ``dask-kubernetes``, ``dask scheduler``), or ``local:N`` for a local
  cluster of N single-threaded worker processes started for the run;
* ``--cache DIR``: every finished task is stored in DIR (:mod:`retrofit_control.files.task_cache`); a
  rerun with the same ``--cache`` (after an interruption, or with more tasks) computes only the missing
  ones.  DIR lies outside the output and holds none of the run's inputs.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterable


def add_study_options(parser: argparse.ArgumentParser, *, jobs: int | None = 1) -> None:
    """Add ``--jobs`` (unless ``jobs`` is None), ``--scheduler`` and ``--cache`` to a verb's parser.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The verb's parser.
    jobs : int or None
        The default of ``--jobs``; ``None``: the verb has no ``--jobs``.
    """
    if jobs is not None:
        parser.add_argument("--jobs", type=int, default=jobs, help=f"worker processes (-1: all cores; default {jobs})")
    parser.add_argument(
        "--scheduler", metavar="ADDRESS",
        help="run the tasks on a Dask cluster instead of --jobs: tcp://host:port of its scheduler, or local:N for a "
        "local cluster of N single-threaded workers",
    )  # fmt: skip
    parser.add_argument(
        "--cache", metavar="DIR",
        help="task cache folder (outside --out): finished tasks are stored there and a rerun computes only the "
        "missing ones",
    )  # fmt: skip


def check_study_options(
    args: argparse.Namespace,
    *,
    outputs: Iterable[object] = (),
    inputs: Iterable[object] = (),
) -> None:
    """Check ``--jobs``, ``--scheduler`` and ``--cache`` before any work.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``jobs``, ``scheduler``, ``cache``; absent ones are skipped).
    outputs : iterable of path-like
        The run's outputs (``--out``, ``--json``): the cache may not be inside one.
    inputs : iterable of path-like
        The run's inputs: the cache may hold none.

    Raises
    ------
    retrofit_control.errors.ConfigError
        A bad ``--jobs`` or ``--scheduler``.
    retrofit_control.errors.OutputFileError
        A bad ``--cache`` (:func:`~retrofit_control.files.task_cache.check_cache_dir`).
    """
    from retrofit_control.files.task_cache import check_cache_dir
    from retrofit_control.workflows.parallel import check_jobs, check_scheduler

    if getattr(args, "jobs", None) is not None:
        check_jobs(args.jobs, name="--jobs")
    if getattr(args, "scheduler", None) is not None:
        check_scheduler(args.scheduler)
    if getattr(args, "cache", None) is not None:
        check_cache_dir(args.cache, outputs=[o for o in outputs if o], inputs=list(inputs))


def study_runner(args: argparse.Namespace, progress: Callable[[int], None] | None = None):
    """The runner of the options (use it as a context manager: one Dask connection for the whole study).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``jobs``, ``scheduler``, ``cache``).
    progress : callable, optional
        The progress bar's ``update``.

    Returns
    -------
    retrofit_control.workflows.parallel.StudyRunner
    """
    from retrofit_control.workflows.parallel import StudyRunner

    return StudyRunner(jobs=getattr(args, "jobs", None) or 1, scheduler=getattr(args, "scheduler", None),
                       cache=getattr(args, "cache", None), progress=progress)  # fmt: skip


__all__ = ["add_study_options", "check_study_options", "study_runner"]
