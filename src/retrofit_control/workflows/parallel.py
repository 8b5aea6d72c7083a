"""Run independent sweep points serially, on local processes (joblib) or on a Dask cluster.

Results come back in the order of the tasks, identical to the serial run whatever the backend.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

from retrofit_control.errors import ConfigError
from retrofit_control.linalg.blas import call_pinned, single_blas_thread

T = TypeVar("T")
R = TypeVar("R")


def run_tasks(
    func: Callable[[T], R],
    tasks: Sequence[T] | Iterable[T],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> list[R]:
    """Map ``func`` over ``tasks``.

    Parameters
    ----------
    func : callable
        A picklable (module-level) function of one task.
    tasks : sequence
        Independent work items.
    jobs : int
        Local worker processes (joblib, ``loky`` backend); 1 runs in this process. ``-1``: all cores.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``) or a ``distributed.Client``;
        overrides ``jobs``.
    progress : callable, optional
        Called with the number of finished tasks (1 each time) as they complete.

    Returns
    -------
    list
        ``[func(t) for t in tasks]``, in task order.
    """
    tasks = list(tasks)
    tick = progress or (lambda k: None)
    if scheduler is not None:
        return _run_dask(func, tasks, scheduler, tick)
    if jobs is None or jobs == 1 or len(tasks) <= 1:
        out = []
        with single_blas_thread():
            for t in tasks:
                out.append(func(t))
                tick(1)
        return out
    if not isinstance(jobs, int) or jobs == 0 or jobs < -1:
        raise ConfigError(f"--jobs must be a positive integer or -1 (all cores), got {jobs!r}")
    from joblib import Parallel, delayed

    n_jobs = (os.cpu_count() or 1) if jobs == -1 else jobs
    results: list[R] = []
    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator")
    for r in parallel(delayed(call_pinned)(func, t) for t in tasks):
        results.append(r)
        tick(1)
    return results


def _run_dask(func, tasks, scheduler, tick):
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover
        raise ConfigError("--scheduler needs dask.distributed: pip install 'retrofit-control[dask]'") from exc
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="10s") if own else scheduler
    except OSError as exc:
        raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {exc}") from exc
    try:
        futures = client.map(call_pinned, [func] * len(tasks), tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(tasks)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            tick(1)
        return results
    finally:
        if own:
            client.close()
