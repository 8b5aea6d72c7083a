"""run_tasks (workflows/parallel.py): every backend gives the serial results."""

import json

import pytest

from retrofit_control.bench import sweep as bench
from retrofit_control.workflows.parallel import run_tasks


def _tasks():
    return [("kc", kc, ("static", "bt2")) for kc in (1.0, 10.0)] + [("point", 4.0, 0.2, "static")]


def _same(a, b):
    assert json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


@pytest.fixture(scope="module")
def serial():
    return run_tasks(bench._ours_point, _tasks())


def test_joblib_identical_to_serial(serial):
    ticks = []
    _same(run_tasks(bench._ours_point, _tasks(), jobs=2, progress=ticks.append), serial)
    assert sum(ticks) == len(serial)


def test_dask_threads_identical_to_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        ticks = []
        _same(run_tasks(bench._ours_point, _tasks(), scheduler=cl.scheduler_address, progress=ticks.append), serial)
        assert sum(ticks) == len(serial)
        with distributed.Client(cl) as client:  # a Client is accepted too, and left open
            _same(run_tasks(bench._ours_point, _tasks(), scheduler=client), serial)
            assert client.status == "running"


@pytest.mark.slow
def test_dask_processes_identical_to_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        _same(run_tasks(bench._ours_point, _tasks(), scheduler=cl.scheduler_address), serial)


@pytest.mark.slow
def test_unreachable_scheduler_is_a_config_error():
    from retrofit_control.errors import ConfigError

    with pytest.raises(ConfigError):
        run_tasks(bench._ours_point, _tasks()[:1], scheduler="tcp://127.0.0.1:9")
