"""The ``andes_grids`` benchmark case: registered, skipped with the reason without ANDES, and its rows consistent
(each ratio is its step's seconds over the floor measured at the same size; speed is reported, not asserted)."""

import numpy as np
import pytest

from retrofit_control.bench import CASES, OPTIONAL_CASES
from retrofit_control.bench import andes_grids as ag
from retrofit_control.bench.suite import run_benchmarks
from retrofit_control.cli.bench import format_table


def test_andes_grids_is_an_optional_case():
    assert "andes_grids" in OPTIONAL_CASES and "andes_grids" not in CASES
    assert set(ag.QUICK_CASES) <= set(ag.ANDES_CASES)


def test_skipped_with_the_reason_without_andes(monkeypatch):
    import retrofit_control.model.power.andes_case as ac

    monkeypatch.setattr(ac, "andes_available", lambda: False)
    out = run_benchmarks(["andes_grids"], quick=True)
    (r,) = out["cases"]
    assert r["name"] == "andes_grids" and r["rows"] == [] and "pip install" in r["skipped"]
    assert r["skipped"] in format_table(out)


@pytest.mark.slow
def test_kundur_row_is_consistent():
    pytest.importorskip("andes")
    r = ag.bench_andes_case("kundur")
    assert r["closure"] <= 1e-9 and r["input_u"] <= 1e-6 and r["verdict"] == "stable"
    assert r["G_states"] + r["environment_states"] == r["states"]
    for step, ratio in r["ratios"].items():
        floor = r["design"]["loop_floor_s"] if step == "design" else r["floor_s"]
        assert np.isclose(ratio, r["seconds"][step] / floor)
    d = r["design"]
    assert d["loop_states"] == r["states"] + d["controller_states"] and d["retrofit_verdict"] == "stable"
    table = ag.markdown_table({"rows": [r]})
    assert table.count("\n") == 2 and "| kundur | 48 |" in table
