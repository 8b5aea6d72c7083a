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
import sys
from collections.abc import Callable, Iterable
from pathlib import Path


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


def run_study_verb(
    args: argparse.Namespace,
    *,
    desc: str,
    owned: Iterable[str],
    compute: Callable[..., dict],
    write: Callable[[dict, Path], object],
    summary: Callable[[dict, object], str],
    owned_dirs: Iterable[str] = (),
    inputs: Iterable[object] = (),
    unit: str = "task",
) -> object:
    """The one path of every study verb: options and ``--out`` checked, the study run on one runner, the output
    written whole, one summary line printed.

    1. ``--jobs``, ``--scheduler``, ``--cache`` (:func:`check_study_options`) and ``--out``
       (:func:`~retrofit_control.files.atomic.check_output_dir`) are checked before any work;
    2. ``compute(runner, total)`` runs the study (:func:`~retrofit_control.workflows.study.run_study`) on the
       runner of the options, with a progress bar on stderr whose total grows with each stage;
    3. ``write(results, stage)`` writes the output into a staging folder that replaces ``--out`` whole
       (:func:`~retrofit_control.files.atomic.staged_directory`; nothing is replaced when it fails);
    4. ``summary(results, written)`` is printed (one line).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``jobs``, ``scheduler``, ``cache``).
    desc : str
        The progress bar's label (the verb).
    owned : iterable of str
        The files the verb may replace in an existing ``--out``.
    compute : callable
        ``compute(runner, total) -> results``.
    write : callable
        ``write(results, stage) -> written`` (what the summary reports, e.g. the figure names).
    summary : callable
        ``summary(results, written) -> str``.
    owned_dirs : iterable of str
        Sub-folders the verb may replace.
    inputs : iterable of path-like
        The run's input files (``--out`` and ``--cache`` may not resolve to one).
    unit : str
        The progress bar's unit.

    Returns
    -------
    object
        The results (for the verb's exit status).
    """
    from tqdm import tqdm

    from retrofit_control.errors import InputFileError
    from retrofit_control.files.atomic import check_output_dir, staged_directory

    inputs = [i for i in inputs if i]
    owned, owned_dirs = tuple(owned), tuple(owned_dirs)
    check_study_options(args, outputs=[args.out], inputs=inputs)
    label = f"--out {args.out}"
    check_output_dir(args.out, owned, label=label, owned_dirs=owned_dirs, inputs=inputs)
    bar = tqdm(total=0, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True)

    def total(n: int) -> None:
        bar.total = n
        bar.refresh()

    try:
        with study_runner(args, bar.update) as runner:
            results = compute(runner, total)
    finally:
        bar.close()
    try:
        with staged_directory(args.out, owned=owned, label=label, owned_dirs=owned_dirs, inputs=inputs) as stage:
            written = write(results, stage)
    except OSError as exc:
        raise InputFileError(f"{label}: cannot write the results ({exc.strerror or exc})") from exc
    print(summary(results, written))
    return results


__all__ = ["add_study_options", "check_study_options", "run_study_verb", "study_runner"]
