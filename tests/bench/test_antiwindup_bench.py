"""The ``antiwindup`` case of ``retrofit bench`` runs and verifies itself (speed is measured, never asserted)."""

import pytest

from retrofit_control.bench.antiwindup import bench_antiwindup

KEYS = {"name", "ours_s", "baseline", "baseline_s", "speedup", "verified"}


@pytest.mark.slow
def test_antiwindup_case_is_verified():
    r = bench_antiwindup(reps=1, grid=True)
    assert KEYS <= set(r) and r["name"] == "antiwindup" and r["verified"]
    assert r["certificates"] == {"model_recovery": "global", "none": "regional", "grid_generator_9": "global"}
    assert r["simulation"]["max_relative_difference_z"] < 1e-2 and r["simulation"]["time_saturated_s"] > 1.0
