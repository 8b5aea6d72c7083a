"""Dask chunks of the study runner (workflows/parallel.py): short tasks sent together, long ones alone, results and
progress per task, in task order, identical to the serial run."""

import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.workflows.parallel import DASK_CHUNK_SECONDS, StudyRunner, chunk_size


@given(st.floats(0, 10), st.integers(1, 10_000), st.integers(1, 512))
@settings(max_examples=300, deadline=None)
def test_chunk_size_bounds(seconds, remaining, workers):
    size = chunk_size(seconds, remaining, workers)
    assert size >= 1
    assert size <= max(1, remaining // workers)  # every worker keeps a share of the rest
    if seconds > 0 and size > 1:
        assert size * seconds <= DASK_CHUNK_SECONDS * (1 + 1e-12)  # a chunk is about the target's work, not more


def _square(x):
    return x * x


def _slow(x):
    time.sleep(0.6)
    return -x


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        yield cl


def test_short_tasks_are_chunked_with_the_serial_results(cluster):
    ticks = []
    with StudyRunner(scheduler=cluster.scheduler_address, progress=ticks.append) as runner:
        out = runner.map(_square, range(300))
        assert out == [x * x for x in range(300)]
        assert sum(ticks) == 300
        assert runner.dask_tasks < 60  # 300 tasks of microseconds: a few probes, then chunks
        assert runner.timing()["computed_tasks"] == 300


def test_long_tasks_stay_alone(cluster):
    with StudyRunner(scheduler=cluster.scheduler_address) as runner:
        assert runner.map(_slow, range(5)) == [-x for x in range(5)]
        assert runner.dask_tasks == 5


def test_chunks_fill_the_cache_per_task(cluster, tmp_path):
    with StudyRunner(scheduler=cluster.scheduler_address, cache=tmp_path / "c") as runner:
        runner.map(_square, range(50))
    again = StudyRunner(cache=tmp_path / "c")
    assert again.map(_square, range(60)) == [x * x for x in range(60)]
    assert again.cached_tasks == 50 and again.computed_tasks == 10
