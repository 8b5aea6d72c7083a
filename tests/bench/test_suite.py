"""The benchmark suite (bench/suite.py) runs and checks itself.

Speed is measured by ``retrofit bench``, never asserted here: these tests run each case on tiny sizes and
check its ``verified`` flag and the JSON contract.
"""

import json

import numpy as np
import pytest

from retrofit_control.bench import suite as bench

KEYS = {"name", "ours_s", "baseline", "baseline_s", "speedup", "verified"}


def test_hinf_synthesis_case_is_verified():
    r = bench.bench_hinf_synthesis(reps=1, order=2, default_threads=False)
    assert KEYS <= set(r) and r["name"] == "hinf_synthesis"
    assert r["verified"] and r["states"] == 14
    assert r["gamma_check"] == pytest.approx(r["gamma"], rel=1e-8)
    assert r["ours_s"] > 0 and r["baseline_s"] > 0


def test_hinf_norm_case_is_verified():
    r = bench.bench_hinf_norm_closed_loop(reps=1, order=2, default_threads=False)
    assert KEYS <= set(r) and r["verified"]
    assert r["value"] == pytest.approx(r["baseline_value"], rel=1e-6)
    assert r["control_norm_unprojected"] == np.inf  # the hidden common-angle mode
    assert r["projected_states"] == r["states"] - 1
    # the cold (cache cleared), whole-loop modal and AB13DD-path timings are reported alongside
    for key in ("ours_cold_s", "generic_modal_s", "ab13dd_path_s"):
        assert r[key] > 0
    assert r["speedup_cold"] == pytest.approx(r["baseline_s"] / r["ours_cold_s"])


def test_ill_conditioned_norm_case_is_verified():
    r = bench.bench_hinf_norm_ill_conditioned(count=4, reps=1)
    assert KEYS <= set(r) and r["verified"] and r["systems"] == 4
    assert 0 <= r["verification_triggered"] <= 4 and 0 <= r["ab13dd_fallbacks"] <= 4 and r["ab13dd_path_s"] > 0


def test_sweep_case_is_verified():
    r = bench.bench_sweep(jobs=1, kcs=(10.0,), alphas=(0.2,), models=("static",), baseline_kcs=None)
    assert KEYS <= set(r) and r["verified"]
    assert r["points"] == 1 and r["tasks"] == 2 and not r["baseline_extrapolated"]


def test_scale_case_is_verified():
    r = bench.bench_scale(grids=((5, 6),), reps=1)
    assert KEYS <= set(r) and r["verified"]
    (row,) = r["sizes"]
    assert row["states"] == 112 and row["dense_simulate_max_diff"] <= 1e-6 and row["baseline_max_diff"] <= 1e-6


@pytest.mark.slow
def test_cli_json_contract(tmp_path, capsys):
    from retrofit_control.cli import main

    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--cases", "scale", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    (case,) = data["cases"]
    assert KEYS <= set(case) and case["name"] == "scale" and case["verified"] is True
    assert [s["nodes"] for s in case["sizes"]] == [30, 300]
    assert "scale" in capsys.readouterr().out


def test_unknown_case_is_refused():
    from retrofit_control.errors import ConfigError

    with pytest.raises(ConfigError):
        bench.run_benchmarks(["nope"])
