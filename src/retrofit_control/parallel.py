"""Run independent sweep points serially, on local processes (joblib) or on a Dask cluster.

Results come back in the order of the tasks, identical to the serial run whatever the backend.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

from .errors import ConfigError

T = TypeVar("T")
R = TypeVar("R")


_CONTROLLER: Any = None


def _limit_blas_threads() -> Any:
    """Pin BLAS to one thread: small dense problems (SB10AD, AB13DD) run much faster so.

    The threadpoolctl controller is created once per process (scanning the loaded libraries costs
    about 0.4 ms; re-using the controller makes entering the limit about 0.01 ms).
    """
    global _CONTROLLER
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover
        return None
    if _CONTROLLER is None:
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


def single_blas_thread() -> Any:
    """Context manager pinning BLAS to one thread (a no-op without threadpoolctl).

    Examples
    --------
    >>> with single_blas_thread():
    ...     pass
    """
    return _limit_blas_threads() or contextlib.nullcontext()


def _call_pinned(func: Callable[[T], R], task: T) -> R:
    with single_blas_thread():
        return func(task)


def blas_pinned(func: Callable[..., R]) -> Callable[..., R]:
    """Decorator: run ``func`` with BLAS on one thread (see :func:`single_blas_thread`).

    For the small dense problems of this package (SB10AD, AB13DD, Schur forms of up to a few hundred
    states) one thread is much faster than two: a 20-state SB10AD run was measured 10× slower on two
    OpenBLAS threads, and worse when the cores are shared.
    """
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with single_blas_thread():
            return func(*args, **kwargs)

    return wrapper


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
    for r in parallel(delayed(_call_pinned)(func, t) for t in tasks):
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
        futures = client.map(_call_pinned, [func] * len(tasks), tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list = [None] * len(tasks)
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            tick(1)
        return results
    finally:
        if own:
            client.close()
