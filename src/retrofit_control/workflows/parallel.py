"""The one study runner: independent tasks serially, on local processes (joblib) or on a Dask cluster.

Every study verb (``reproduce``, ``topologies``, ``operators``, ``grid study|contingencies|events``,
``check``) runs its tasks through :class:`StudyRunner` (or :func:`run_tasks`, a one-call wrapper): tasks →
serial, local processes (``jobs``) or a Dask cluster (``scheduler``: an address, a client, or ``local:N``)
→ results in task order, identical to the serial run whatever the backend → the study's one atomic output
writer.  With ``cache`` (a folder, :class:`~retrofit_control.files.task_cache.TaskCache`) each finished
task's result is stored as soon as it arrives, under a content hash of (function, arguments, version), and
read back on a rerun: an interrupted or extended study computes only the tasks it has not finished.  The
runner counts ``cached_tasks`` and ``computed_tasks`` and knows the real number of workers
(:meth:`StudyRunner.timing`).

Worker processes never outlive the run: when the run is interrupted (Ctrl-C, or SIGTERM, which the
CLI turns into the same exception) or a task fails, joblib kills the workers before the exception
propagates.  The workers are started with SIGINT blocked, so a Ctrl-C at the terminal (which the
terminal sends to every process of the group) reaches only the parent, which stops the workers: no
worker prints a traceback.
"""

from __future__ import annotations

import logging
import os
import re
import signal
import time
import uuid
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import TypeVar

from retrofit_control.defaults import JOBS_PER_CORE
from retrofit_control.errors import ConfigError
from retrofit_control.files.task_cache import TaskCache, task_key
from retrofit_control.linalg.blas import call_pinned, single_blas_thread

T = TypeVar("T")
R = TypeVar("R")

#: Dask scheduler addresses accepted by ``scheduler``: ``protocol://host:port`` (or an in-process ``inproc://``).
SCHEDULER_ADDRESS = re.compile(r"^(tcp|tls|ucx|ws|wss)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9._-]+):(\d{1,5})/?$")
INPROC_ADDRESS = re.compile(r"^inproc://\S+$")
#: ``local:N``: a Dask ``LocalCluster`` of N single-threaded worker processes, started for the run.
LOCAL_CLUSTER = re.compile(r"^local:(\d+)$")
#: Seconds of work per Dask chunk (:meth:`StudyRunner._dask`): with the 38 ms a Dask task cost on the shared
#: 2-core machine (docs/guide/cluster.md), the scheduler's share stays under 10 %.
DASK_CHUNK_SECONDS = 0.5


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
    """Refuse a Dask scheduler that is not ``protocol://host:port``, ``local:N`` or a ``distributed.Client``.

    Parameters
    ----------
    scheduler : str or distributed.Client
        The address (``--scheduler``), ``local:N`` (a local cluster of N single-threaded workers, N from 1
        to :func:`max_jobs`) or a client.

    Raises
    ------
    ConfigError
        The address is malformed (e.g. no port), naming it and the expected form.
    """
    if isinstance(scheduler, str):
        if INPROC_ADDRESS.match(scheduler):
            return
        local = LOCAL_CLUSTER.match(scheduler)
        if local:
            if not 1 <= int(local.group(1)) <= max_jobs():
                raise ConfigError(
                    f"--scheduler {scheduler!r}: a local cluster needs 1 to {max_jobs()} workers on this machine, "
                    "e.g. local:2"
                )
            return
        m = SCHEDULER_ADDRESS.match(scheduler)
        if not m or not 0 < int(m.group(3)) < 65536:
            raise ConfigError(
                f"--scheduler {scheduler!r} is not a Dask scheduler address; give protocol://host:port, "
                "e.g. tcp://127.0.0.1:8786, or local:N for a local cluster of N workers"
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
    cache: str | os.PathLike | TaskCache | None = None,
    runner: StudyRunner | None = None,
) -> list[R]:
    """Map ``func`` over ``tasks`` (one :meth:`StudyRunner.map`).

    Parameters
    ----------
    func : callable
        A picklable (module-level) function of one task.
    tasks : sequence
        Independent work items.
    jobs : int
        Local worker processes (joblib, ``loky`` backend); 1 runs in this process. ``-1``: all cores.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``), ``local:N`` or a ``distributed.Client``;
        overrides ``jobs``.
    progress : callable, optional
        Called with the number of finished tasks as they complete (the cached ones at once).
    cache : path-like or TaskCache, optional
        A task cache folder (:mod:`retrofit_control.files.task_cache`): finished tasks are read from it,
        the others computed and stored.
    runner : StudyRunner, optional
        Run on this runner instead (``jobs``, ``scheduler``, ``progress`` and ``cache`` are then its own).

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
    if runner is not None:
        return runner.map(func, tasks)
    with StudyRunner(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress) as own:
        return own.map(func, tasks)


class StudyRunner:
    """The runner of a study: its backend, its task cache and its counts, shared by the study's stages.

    Used as a context manager, a Dask connection (and the ``local:N`` cluster) is opened once for all the
    :meth:`map` calls and closed at the end; otherwise each :meth:`map` opens and closes its own.

    Parameters
    ----------
    jobs : int
        Local worker processes (:func:`check_jobs`); 1 runs in this process.
    scheduler : str or distributed.Client, optional
        A Dask scheduler address, ``local:N`` or a client (:func:`check_scheduler`); overrides ``jobs``.
    cache : path-like or TaskCache, optional
        The task cache folder.
    progress : callable, optional
        Called with the number of tasks finished (computed or read from the cache).

    Attributes
    ----------
    dask_tasks : int
        Dask tasks sent so far (chunks of study tasks, :meth:`_dask`).
    """

    def __init__(
        self,
        *,
        jobs: int | None = 1,
        scheduler: object = None,
        cache: str | os.PathLike | TaskCache | None = None,
        progress: Callable[[int], None] | None = None,
    ) -> None:
        self.scheduler = scheduler
        if scheduler is not None:
            check_scheduler(scheduler)
            self.jobs = 1
        else:
            self.jobs = 1 if jobs is None else check_jobs(jobs)
        if cache is None or isinstance(cache, TaskCache):
            self.cache = cache
        else:
            self.cache = TaskCache(cache)
        self.progress = progress or (lambda k: None)
        self.cached_tasks = 0
        self.computed_tasks = 0
        self.workers = self.jobs if scheduler is None else None
        self.dask_tasks = 0
        self._client = None
        self._cluster = None
        self._entered = False

    # ------------------------------------------------------------------------------ lifetime
    def __enter__(self) -> StudyRunner:
        self._entered = True
        return self

    def __exit__(self, *exc) -> bool:
        self._entered = False
        self.close()
        return False

    def close(self) -> None:
        """Close the Dask connection and the ``local:N`` cluster this runner opened (a given client stays open)."""
        client, cluster = self._client, self._cluster
        self._client = self._cluster = None
        if client is not None and client is not self.scheduler:
            client.close()
        if cluster is not None:
            cluster.close()

    def timing(self, since: dict | None = None) -> dict:
        """The runner's part of a study's ``timing``.

        Parameters
        ----------
        since : dict, optional
            An earlier ``timing()``: count only the tasks since then (one study of several on a runner).

        Returns
        -------
        dict
            ``jobs`` (the real number of workers: the Dask worker threads under a scheduler), ``scheduler``
            (``None``, ``"local:N"`` or ``"cluster"``), ``cached_tasks`` and ``computed_tasks``.
        """
        kind = None if self.scheduler is None else (self.scheduler if isinstance(self.scheduler, str)
                                                    and LOCAL_CLUSTER.match(self.scheduler) else "cluster")  # fmt: skip
        since = since or {}
        return {"jobs": self.workers if self.workers is not None else self.jobs, "scheduler": kind,
                "cached_tasks": self.cached_tasks - since.get("cached_tasks", 0),
                "computed_tasks": self.computed_tasks - since.get("computed_tasks", 0)}  # fmt: skip

    # ---------------------------------------------------------------------------------- work
    def map(self, func: Callable[[T], R], tasks: Sequence[T] | Iterable[T]) -> list[R]:
        """``[func(t) for t in tasks]`` in task order: cached tasks read back, the others computed (and stored).

        Parameters
        ----------
        func : callable
            A picklable (module-level) function of one task.
        tasks : sequence
            Independent work items (picklable; hashable by
            :func:`~retrofit_control.files.task_cache.canonical_bytes` with a cache).

        Returns
        -------
        list
            The results, in task order.
        """
        tasks = list(tasks)
        results: list = [None] * len(tasks)
        todo = list(range(len(tasks)))
        keys: list[str] = []
        if self.cache is not None:
            keys = [task_key(func, t) for t in tasks]
            todo = []
            for i, k in enumerate(keys):
                hit, value = self.cache.get(k)
                if hit:
                    results[i] = value
                else:
                    todo.append(i)
            n_hit = len(tasks) - len(todo)
            self.cached_tasks += n_hit
            if n_hit:
                self.progress(n_hit)
        try:
            for j, r in self._compute(func, [tasks[i] for i in todo]):
                i = todo[j]
                results[i] = r
                if self.cache is not None:
                    self.cache.put(keys[i], func, r)  # at once: an interruption keeps every finished task
                self.computed_tasks += 1
                self.progress(1)
        finally:
            if not self._entered:
                self.close()
        return results

    def _compute(self, func, tasks) -> Iterator[tuple[int, object]]:
        """(index, result) pairs as the tasks finish (in any order)."""
        if not tasks:
            return
        if self.scheduler is not None:
            yield from self._dask(func, tasks)
            return
        if self.jobs == 1 or len(tasks) <= 1:
            with single_blas_thread():
                for j, t in enumerate(tasks):
                    yield j, func(t)
            return
        outputs = _loky(_indexed, ((func, j, t) for j, t in enumerate(tasks)), self.jobs,
                        return_as="generator_unordered")  # fmt: skip
        yield from outputs  # an exception here (KeyboardInterrupt included) makes joblib kill the workers

    def _connect(self):
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover
            raise ConfigError("--scheduler needs dask.distributed: pip install 'retrofit-control[dask]'") from exc
        if self._client is not None:
            return self._client
        scheduler = self.scheduler
        if isinstance(scheduler, Client):
            self._client = scheduler
        else:
            local = LOCAL_CLUSTER.match(scheduler)
            try:
                if local:
                    with _sigint_blocked(resource_trackers=False):  # the workers keep SIGINT blocked
                        self._cluster = LocalCluster(n_workers=int(local.group(1)), threads_per_worker=1,
                                                     processes=True, dashboard_address=None,
                                                     silence_logs=logging.ERROR)  # fmt: skip
                    self._client = Client(self._cluster)
                else:
                    self._client = Client(scheduler, timeout="10s")
            except (OSError, ValueError, TypeError) as exc:  # unreachable, refused, malformed
                self.close()
                reason = " ".join(str(exc).split())
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler!r}: {reason}") from exc
        return self._client

    def _dask(self, func, tasks) -> Iterator[tuple[int, object]]:
        """(index, result) pairs from the Dask cluster, the tasks sent in chunks of adaptive size.

        A Dask task costs a round of scheduler messages (measured 2–40 ms on a shared machine, against well under
        1 ms for joblib's batches of local processes), which dominates tasks of 0.1 s.  So, like joblib's automatic
        batching, consecutive tasks are sent together: the first two per worker thread one by one, then chunks
        sized from the measured cost per task so that a chunk takes about :data:`DASK_CHUNK_SECONDS`, never more
        tasks than leave every worker a share of the rest.  At most two chunks per worker thread are in flight;
        they are submitted in task order (a study's longest tasks first).  Results and the task cache stay per
        task; long tasks (a second or more) keep chunks of one.
        """
        from distributed import as_completed

        client = self._connect()
        n_threads = max(1, sum(client.nthreads().values()))
        self.workers = max(self.workers or 0, n_threads)
        token = uuid.uuid4().hex[:12]
        n = len(tasks)
        start = 0
        spent = done = 0.0

        sent = []

        def submit(lo: int, hi: int):
            self.dask_tasks += 1
            sent.append(client.submit(_timed_chunk, func, lo, tasks[lo:hi], key=f"retrofit-task-{token}-{lo:07d}",
                                      pure=False))  # fmt: skip
            return sent[-1]

        pending = as_completed(with_results=True)
        for _ in range(min(n, 2 * n_threads)):
            pending.add(submit(start, start + 1))
            start += 1
        try:
            for _fut, (lo, results, seconds) in pending:
                spent += seconds
                done += len(results)
                for k, result in enumerate(results):
                    yield lo + k, result
                if start < n:
                    size = chunk_size(spent / done, n - start, n_threads)
                    pending.add(submit(start, start + size))
                    start += size
        finally:
            pending.clear()
            client.cancel([f for f in sent if not f.done()])  # an interruption: the chunks not yet run are dropped


def chunk_size(seconds_per_task: float, remaining: int, workers: int, target: float | None = None) -> int:
    """Tasks in the next Dask chunk: about ``target`` seconds of work, and no more than ``remaining / workers``.

    Parameters
    ----------
    seconds_per_task : float
        The mean cost of the tasks finished so far.
    remaining : int
        Tasks not yet sent.
    workers : int
        Worker threads of the cluster.
    target : float, optional
        Seconds of work per chunk (default :data:`DASK_CHUNK_SECONDS`).

    Returns
    -------
    int
        At least 1.
    """
    target = DASK_CHUNK_SECONDS if target is None else target
    share = remaining // max(1, workers)
    by_cost = target / seconds_per_task if seconds_per_task > 0 else share  # a subnormal cost gives inf
    return max(1, int(min(by_cost, share)))


def _timed_chunk(func, lo: int, tasks) -> tuple[int, list, float]:
    """``(lo, [func(t) for t in tasks], seconds)`` with BLAS pinned to one thread: one Dask chunk."""
    with single_blas_thread():
        t0 = time.perf_counter()
        results = [func(t) for t in tasks]
        return lo, results, time.perf_counter() - t0


def local_map(func: Callable[[T], R], tasks: Sequence[T], jobs: int) -> list[R]:
    """``[func(t) for t in tasks]`` on ``jobs`` local worker processes (joblib's loky), in task order.

    The workers start as :class:`StudyRunner`'s do, with SIGINT blocked (a Ctrl-C reaches only the parent, which
    stops them), and loky's pool is shared with the runner's: whichever starts it first, every worker ignores
    Ctrl-C.  For work that is not a study's tasks (the figures of a reproduction, drawn at once).

    Parameters
    ----------
    func : callable
        A picklable (module-level) function of one task.
    tasks : sequence
        The tasks.
    jobs : int
        Worker processes (at most one per task are started).

    Returns
    -------
    list
        The results, in task order.
    """
    return list(_loky(func, ((t,) for t in tasks), max(1, min(jobs, len(tasks))), batch_size=1,
                      return_as="generator"))  # fmt: skip


def _loky(func, calls: Iterable[tuple], n_jobs: int, **options):
    """joblib's ``Parallel(backend="loky", **options)`` of ``func(*args)`` for each ``args`` of ``calls``, its
    workers started with SIGINT blocked (:class:`_sigint_blocked`): the outputs (a generator)."""
    from joblib import Parallel, delayed

    parallel = Parallel(n_jobs=n_jobs, backend="loky", **options)
    with _sigint_blocked():  # the workers start here: they inherit the blocked SIGINT
        return parallel(delayed(func)(*args) for args in calls)


def _indexed(func, j, task):
    """``(j, func(task))`` with BLAS pinned to one thread: a result of an unordered run, with its place."""
    return j, call_pinned(func, task)


class _sigint_blocked:  # noqa: N801 - a context manager used like a function
    """Block SIGINT in this thread while worker processes are started (they keep it blocked).

    The resource trackers are started first: the standard library's unblocks SIGINT after starting its
    own process (``pthread_sigmask(SIG_UNBLOCK)``), which would undo the block for the workers after it.
    """

    def __init__(self, resource_trackers: bool = True) -> None:
        self.resource_trackers = resource_trackers

    def __enter__(self):
        self.old = None
        if hasattr(signal, "pthread_sigmask"):
            if self.resource_trackers:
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


__all__ = [
    "DASK_CHUNK_SECONDS", "LOCAL_CLUSTER", "StudyRunner", "check_jobs", "check_scheduler", "chunk_size", "local_map",
    "max_jobs", "run_tasks",
]  # fmt: skip
