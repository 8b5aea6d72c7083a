"""``retrofit grid study`` on a case read by ANDES (Kundur's two-area system, as ANDES ships it)."""

import json

import numpy as np
import pytest

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

import retrofit_control.workflows.grid.events.andes as events_andes  # noqa: E402
from retrofit_control.cli import main  # noqa: E402
from retrofit_control.model.power.andes_case import andes_state_matrix, load_andes_grid  # noqa: E402
from retrofit_control.workflows.grid.study import inter_area_modes, run_study  # noqa: E402

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def kundur():
    return load_andes_grid(andes.get_case("kundur/kundur_full.xlsx"))


@pytest.fixture(scope="module")
def study(kundur):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(events_andes, "ANDES_T_END", 2.0)  # 2 s of ANDES's simulation per run: the stage, not the physics
        return run_study(kundur, quick=True, jobs=1)


def test_every_machine_with_an_exciter_is_studied_and_checked(kundur, study):
    with_exciter = [m for m in kundur.machines if m.exciter is not None]
    assert [g["machine"] for g in study["generators"]] == [f"{m.model} {m.idx}" for m in with_exciter]
    assert study["engine"] == "ANDES"
    for c in study["checks"]:
        assert c["closure"] <= 1e-9 and c["input_u"] <= 1e-6


def test_no_retrofit_loop_is_unstable_and_the_grid_modes_are_kept(study):
    for g in study["generators"]:
        for d in g["designs"].values():
            if d.get("designed"):
                assert d["retrofit_stable"]  # Theorem 3.3: the pre-existing grid is stable
                assert d["bounds_hold"]  # Theorem 3.2's bounds
        head = g["designs"]["bt8"]
        assert head["preexisting_eigs_kept"] <= 1e-6  # the cascade keeps every pre-existing eigenvalue


def test_held_n1_cases_keep_every_retrofit_loop_stable(study):
    # the held variant (nominal G, the contingency's Ḡ) is Theorem 3.3's setting
    assert study["n1"], "the generators with a benefit get an N−1 sweep"
    for rows in study["n1"].values():
        adm = [r for r in rows if r["admissible"]]
        assert adm and all(r["retrofit"]["stable"] for r in adm)
        assert all(r["reason"] for r in rows if not r["admissible"])  # each case set aside says why


def test_events_run_in_andes_own_simulation_at_the_generator_of_largest_benefit(study):
    ev = study["events"]
    best = max(study["generators"], key=lambda g: g["benefit"])
    assert ev["engine"] == "ANDES" and [g["bus"] for g in ev["generators"]] == [best["bus"]] == study["ranking"][:1]
    for per in ev["summary"].values():
        for r in per.values():
            assert r["faults"] >= 1  # every variant met the fault, judged by the events' no-harm rule


def test_preexisting_modes_are_those_of_andes_own_state_matrix(kundur, study):
    # independent: ANDES's EIG.calc_As on the states kept here
    ref = inter_area_modes(np.linalg.eigvals(andes_state_matrix(kundur)), n=5)
    got = study["preexisting_modes"]
    assert [round(m["frequency_hz"], 6) for m in got] == [round(m["frequency_hz"], 6) for m in ref]
    np.testing.assert_allclose([m["damping"] for m in got], [m["damping"] for m in ref], rtol=1e-6)


def test_cli_writes_the_report(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(events_andes, "ANDES_T_END", 2.0)
    out = tmp_path / "study"
    assert main(["grid", "study", andes.get_case("kundur/kundur_full.xlsx"), "--quick", "--no-figures",
                 "--jobs", "1", "--out", str(out)]) == 0  # fmt: skip
    res = json.loads((out / "results.json").read_text())
    assert res["engine"] == "ANDES" and len(res["generators"]) == 4
    text = (out / "report.md").read_text()
    assert "Case read by ANDES" in text and "## The splits" in text
