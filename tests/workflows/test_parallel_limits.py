"""workflows/parallel.py: --jobs and --scheduler are checked before anything starts; workers ignore Ctrl-C."""

from __future__ import annotations

import os

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.parallel import check_jobs, check_scheduler, local_map, max_jobs, run_tasks


@pytest.mark.parametrize("jobs", [0, -2, max_jobs() + 1, 10**20, True, 2.0, "2", 1.5])
def test_jobs_out_of_range(jobs):
    with pytest.raises(ConfigError, match=r"must be a positive integer up to \d+ .* or -1 \(all cores\)"):
        check_jobs(jobs)
    with pytest.raises(ConfigError):
        run_tasks(abs, [1, 2], jobs=jobs)


def test_jobs_in_range():
    assert check_jobs(-1) == (os.cpu_count() or 1) and check_jobs(1) == 1 and check_jobs(max_jobs()) == max_jobs()


@pytest.mark.parametrize("address", ["foo", "tcp://host", "tcp://host:0", "tcp://host:70000", "ftp://h:1", "", 5])
def test_scheduler_addresses_are_checked(address):
    with pytest.raises(ConfigError):
        check_scheduler(address)
    check_scheduler("tcp://127.0.0.1:8786")
    check_scheduler("inproc://192.0.2.2/1234/1")


def _blocked(_):
    import signal

    return signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, [])


def test_workers_start_with_sigint_blocked():
    assert run_tasks(_blocked, [1, 2, 3, 4], jobs=2) == [True] * 4
    import signal

    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # the parent's mask is restored


def test_local_map_workers_have_sigint_blocked_and_share_the_pool():
    """Whichever starts loky's pool first (local_map: the figures; or the runner), its workers ignore Ctrl-C."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)  # a fresh pool, started by local_map
    assert local_map(_blocked, [1, 2, 3], jobs=2) == [True] * 3
    assert run_tasks(_blocked, [1, 2, 3, 4], jobs=2) == [True] * 4
    assert local_map(abs, [-3, 2, -1], jobs=2) == [3, 2, 1]  # in task order
