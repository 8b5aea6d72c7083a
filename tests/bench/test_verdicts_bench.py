"""The ``verdicts`` case of ``retrofit bench`` runs and verifies itself (speed is measured, never asserted)."""

import pytest

from retrofit_control.bench.verdicts import bench_verdicts

KEYS = {"name", "ours_s", "baseline", "baseline_s", "speedup", "verified"}


@pytest.mark.slow
def test_verdicts_case_is_verified():
    r = bench_verdicts(reps=1, quick=True, n_environments=2)
    assert KEYS <= set(r) and r["name"] == "verdicts" and r["verified"]
    assert set(r["certified_path"]) == {"preexisting", "upstream", "whole_loop"}
    assert all(c["status"] == "stable" and c["seconds"] > 0 for c in r["certified_path"].values())
    assert r["loops"]["retrofit"] == 2 * 3 and r["undecided"] == 0
    assert 0.0 <= r["certified_fraction"] <= 1.0
