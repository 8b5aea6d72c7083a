"""Run independent sweep points serially, on local processes (joblib) or on a Dask cluster.

Results come back in the order of the tasks, identical to the serial run whatever the backend.

Worker processes never outlive the run: when the run is interrupted (Ctrl-C, or SIGTERM, which the
CLI turns into the same exception) or a task fails, joblib kills the workers before the exception
propagates.  The workers are started with SIGINT blocked, so a Ctrl-C at the terminal (which the
terminal sends to every process of the group) reaches only the parent, which stops the workers: no
worker prints a traceback.
"""

from __future__ import annotations

import os
import re
import signal
from collections.abc import Callable, Iterable, Sequence
from typing import TypeVar

from retrofit_control.defaults import JOBS_PER_CORE
from retrofit_control.errors import ConfigError
from retrofit_control.linalg.blas import call_pinned, single_blas_thread

T = TypeVar("T")
R = TypeVar("R")

#: Dask scheduler addresses accepted by ``scheduler``: ``protocol://host:port`` (or an in-process ``inproc://``).
SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})/?$")
INPROC_ADDRESS = re.compile(r"^inproc://\S+$")


def max_jobs() -> int:
    """The largest ``jobs`` accepted: :data:`~retrofit_control.defaults.JOBS_PER_CORE` × the CPU cores."""
    return JOBS_PER_CORE * (os.cpu_count() or 1)


def check_jobs(jobs: object, *, name: str = "jobs") -> int:
    """``jobs`` checked: -1 (one worker per core) or an integer from 1 to :func:`max_jobs`.

    Parameters
    ----------
    jobs : object
        The value given.
    name : str
        How to name it in the message (``"--jobs"`` on the command line).

    Returns
    -------
    int
        The number of worker processes to use.

    Raises
    ------
    ConfigError
        Not an integer, 0, below -1 or above :func:`max_jobs` (more processes than the machine can run
        usefully, and each needs its own memory).
    """
    top = max_jobs()
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not (jobs == -1 or 1 <= jobs <= top):
        raise ConfigError(
            f"{name} must be a positive integer up to {top} ({JOBS_PER_CORE} × the {os.cpu_count() or 1} cores of "
            f"this machine) or -1 (all cores), got {jobs!r}"
        )
    return (os.cpu_count() or 1) if jobs == -1 else jobs


def check_scheduler(scheduler: object) -> None:
    """Refuse a Dask scheduler address that is not ``protocol://host:port`` (a ``distributed.Client`` passes).

    Parameters
    ----------
    scheduler : str or distributed.Client
        The address (``--scheduler``) or a client.

    Raises
    ------
    ConfigError
        The address is malformed (e.g. no port), naming it and the expected form.
    """
    if isinstance(scheduler, str):
        if INPROC_ADDRESS.match(scheduler):
            return
        m = SCHEDULER_ADDRESS.match(scheduler)
        if not m or not 0 < int(m.group(3)) < 65536:
            raise ConfigError(
                f"--scheduler {scheduler!r} is not a Dask scheduler address; give protocol://host:port, "
                "e.g. tcp://127.0.0.1:8786"
            )
        return
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover
        Client = ()  # noqa: N806
    if not isinstance(scheduler, Client):
        raise ConfigError(f"scheduler must be an address (tcp://host:port) or a distributed.Client, got {scheduler!r}")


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

    Raises
    ------
    ConfigError
        A bad ``jobs`` (:func:`check_jobs`) or ``scheduler`` (:func:`check_scheduler`), or a scheduler
        that cannot be reached.
    """
    tasks = list(tasks)
    tick = progress or (lambda k: None)
    if scheduler is not None:
        check_scheduler(scheduler)
        return _run_dask(func, tasks, scheduler, tick)
    n_jobs = 1 if jobs is None else check_jobs(jobs)
    if n_jobs == 1 or len(tasks) <= 1:
        out = []
        with single_blas_thread():
            for t in tasks:
                out.append(func(t))
                tick(1)
        return out
    from joblib import Parallel, delayed

    results: list[R] = []
    parallel = Parallel(n_jobs=n_jobs, backend="loky", return_as="generator")
    with _sigint_blocked():  # the workers start here: they inherit the blocked SIGINT
        outputs = parallel(delayed(call_pinned)(func, t) for t in tasks)
    for r in outputs:  # an exception here (KeyboardInterrupt included) makes joblib kill the workers
        results.append(r)
        tick(1)
    return results


class _sigint_blocked:  # noqa: N801 - a context manager used like a function
    """Block SIGINT in this thread while worker processes are started (they keep it blocked).

    The resource trackers are started first: the standard library's unblocks SIGINT after starting its
    own process (``pthread_sigmask(SIG_UNBLOCK)``), which would undo the block for the workers after it.
    """

    def __enter__(self):
        self.old = None
        if hasattr(signal, "pthread_sigmask"):
            import multiprocessing.resource_tracker

            from joblib.externals.loky.backend import resource_tracker

            multiprocessing.resource_tracker.ensure_running()
            resource_tracker.ensure_running()
            self.old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        return self

    def __exit__(self, *exc):
        if self.old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self.old)
        return False


def _run_dask(func, tasks, scheduler, tick):
    try:
        from distributed import Client, as_completed
    except ImportError as exc:  # pragma: no cover
        raise ConfigError("--scheduler needs dask.distributed: pip install 'retrofit-control[dask]'") from exc
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout="10s") if own else scheduler
    except (OSError, ValueError, TypeError) as exc:  # unreachable, refused, malformed
        reason = " ".join(str(exc).split())
        raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {reason}") from exc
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
