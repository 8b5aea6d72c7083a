"""The study runner with a task cache and a Dask cluster (workflows/parallel.py): resume, order, counts."""

import time

import numpy as np
import pytest

from retrofit_control.errors import ConfigError, TaskCacheWarning
from retrofit_control.workflows.parallel import StudyRunner, check_scheduler, run_tasks

CALLS = []


def _work(task):
    """A task whose result depends on all of its arguments; every call is counted."""
    CALLS.append(task["i"])
    if task.get("stop_at") == task["i"]:
        raise KeyboardInterrupt  # an interruption in the middle of the run
    rng = np.random.default_rng(task["i"])
    m = rng.standard_normal((4, 4)) + task["shift"] * np.eye(4)
    return {"i": task["i"], "eig": sorted(np.linalg.eigvals(m).real.tolist()), "norm": float(np.linalg.norm(m, 2))}


def _slow(task):
    time.sleep(task["sleep"])
    return task["i"] ** 2


def _tasks(n, shift=0.5, **extra):
    return [{"i": i, "shift": shift, **extra} for i in range(n)]


def test_resume_computes_only_the_missing_tasks(tmp_path):
    reference = run_tasks(_work, _tasks(12))  # no cache, serial
    cache = tmp_path / "cache"
    CALLS.clear()
    with StudyRunner(cache=cache) as r:
        first = r.map(_work, _tasks(12)[:5])  # the first half of the study
    assert CALLS == list(range(5)) and r.computed_tasks == 5 and r.cached_tasks == 0
    CALLS.clear()
    ticks = []
    with StudyRunner(cache=cache, progress=ticks.append) as r:
        full = r.map(_work, _tasks(12))
    assert CALLS == list(range(5, 12))
    assert r.timing() == {"jobs": 1, "scheduler": None, "cached_tasks": 5, "computed_tasks": 7}
    assert sum(ticks) == 12
    assert full == reference and first == reference[:5]


def test_an_interrupted_run_keeps_its_finished_tasks(tmp_path):
    cache = tmp_path / "cache"
    CALLS.clear()
    with pytest.raises(KeyboardInterrupt):
        run_tasks(_work, _tasks(10, stop_at=6), cache=cache)
    assert CALLS == list(range(7))
    CALLS.clear()
    resumed = run_tasks(_work, _tasks(10, stop_at=-1), cache=cache)
    assert CALLS == list(range(10))  # another argument (stop_at): every key differs, nothing is reused
    CALLS.clear()
    with pytest.raises(KeyboardInterrupt):
        run_tasks(_work, _tasks(10, shift=2.0, stop_at=4), cache=cache)
    CALLS.clear()
    with StudyRunner(cache=cache) as r:
        again = r.map(_work, _tasks(10, shift=2.0, stop_at=4)[:4] + _tasks(10, stop_at=-1)[4:])
    assert CALLS == [] and r.cached_tasks == 10
    assert again[:4] == run_tasks(_work, _tasks(4, shift=2.0)) and again[4:] == resumed[4:]


def test_a_changed_argument_misses_and_a_corrupt_entry_is_recomputed(tmp_path):
    cache = tmp_path / "cache"
    run_tasks(_work, _tasks(3), cache=cache)
    CALLS.clear()
    changed = run_tasks(_work, _tasks(3, shift=0.5 + 1e-12), cache=cache)
    assert CALLS == [0, 1, 2]
    assert changed != run_tasks(_work, _tasks(3))
    for entry in sorted(cache.glob("??/*.pkl"))[:2]:
        entry.write_bytes(entry.read_bytes()[:20])
    CALLS.clear()
    with pytest.warns(TaskCacheWarning, match="corrupt"):
        again = run_tasks(_work, _tasks(3) + _tasks(3, shift=0.5 + 1e-12), cache=cache)
    assert len(CALLS) == 2
    assert again == run_tasks(_work, _tasks(3)) + changed


def test_results_in_task_order_on_dask(tmp_path):
    distributed = pytest.importorskip("distributed", reason="dask.distributed is not installed (extra 'dask')")
    tasks = [{"i": i, "sleep": 0.15 if i % 3 == 0 else 0.0} for i in range(9)]  # they finish out of order
    serial = [t["i"] ** 2 for t in tasks]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with StudyRunner(scheduler=cl.scheduler_address, cache=tmp_path / "c") as r:
            assert r.map(_slow, tasks) == serial
            assert r.map(_slow, tasks) == serial  # the second time from the cache
        assert r.timing() == {"jobs": 2, "scheduler": "cluster", "cached_tasks": 9, "computed_tasks": 9}


@pytest.mark.slow
def test_results_in_task_order_on_local_processes(tmp_path):
    tasks = [{"i": i, "sleep": 0.15 if i % 3 == 0 else 0.0} for i in range(9)]
    with StudyRunner(jobs=2, cache=tmp_path / "c") as r:
        assert r.map(_slow, tasks) == [t["i"] ** 2 for t in tasks]
    assert r.timing()["computed_tasks"] == 9


def test_local_cluster_addresses():
    check_scheduler("local:1")
    for bad in ("local:0", "local:-1", "local:x", "local:100000"):
        with pytest.raises(ConfigError, match="local"):
            check_scheduler(bad)
