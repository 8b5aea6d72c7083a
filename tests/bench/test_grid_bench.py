"""The ``grid`` benchmark case runs and verifies itself (speed is reported by ``retrofit bench``, not asserted)."""

import pytest

from retrofit_control.bench import CASES
from retrofit_control.bench.grid import TARGETS, bench_grid


@pytest.mark.slow
def test_grid_case_is_verified():
    r = bench_grid(reps=1, jobs=1, quick=True)
    assert {"name", "ours_s", "baseline", "baseline_s", "speedup", "verified"} <= set(r)
    assert r["name"] == "grid" and r["verified"]
    assert r["finite_difference_relative_error"] < 1e-6 and r["closure_max_relative_error"] < 1e-9
    assert set(r["within_targets"]) == set(TARGETS) - {"study_quick_s"}
    assert r["contingencies"]["retrofit_stable"] == r["contingencies"]["admissible"]


def test_grid_is_a_benchmark_case():
    assert "grid" in CASES
