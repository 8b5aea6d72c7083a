"""``retrofit grid``: export → design → check end to end, the N−1 sweep and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retrofit_control.cli import main


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    root = tmp_path_factory.mktemp("grid")
    assert main(["grid", "export", "ieee68", "--generator", "9", "--out", str(root / "case")]) == 0
    assert main(["design", str(root / "case" / "case.toml"), "--out", str(root / "design"), "--no-figures"]) == 0
    return root


def test_export_writes_a_case_that_design_takes_as_it_is(designed):
    case = designed / "case"
    assert sorted(p.name for p in case.iterdir()) == ["case.toml", "environment.npz", "subsystem.npz"]
    with np.load(case / "subsystem.npz") as f:
        assert f["A"].shape == (7, 7) and f["L"].shape == (7, 2) and f["Gamma"].shape == (2, 7)
        assert list(f["state_names"]) == ["delta[9]", "omega[9]", "E[9]", "Vfd[9]", "pss1[9]", "pss2[9]", "pss3[9]"]
        assert list(f["labels_z"]) == ["Δω9 [pu]"] and list(f["labels_d"]) == ["ΔP_m9 [pu]"]
    from retrofit_control.files.case import load_case

    labels = load_case(case / "case.toml").subsystem.labels  # the names reach the design (figures, controller)
    assert labels["z"] == ("Δω9 [pu]",) and labels["u"] == ("u_avr9 [pu]",) and len(set(labels["y"])) == 7
    with np.load(case / "environment.npz") as f:
        assert f["A"].shape == (105, 105) and f["D"].shape == (2, 2)
    report = json.loads((designed / "design" / "report.json").read_text())
    ev = report["evaluation"]
    assert report["model"]["kind"] == "balanced_truncation" and report["model"]["order"] == 8
    assert ev["retrofit"]["stable"] and ev["retrofit"]["bounds_hold"]
    # the retrofit controller improves on no control at this generator
    assert ev["retrofit"]["hinf"] < 0.8 * ev["no_control_hinf"]


def test_check_passes_the_retrofit_controller(designed, capsys):
    code = main(["check", str(designed / "case" / "case.toml"), "--controller", str(designed / "design" / "controller.npz"),
                 "--environments", "2"])  # fmt: skip
    assert code == 0
    assert "PASS" in capsys.readouterr().out


@pytest.mark.slow
def test_contingencies_keep_every_retrofit_loop_stable(designed, tmp_path, capsys):
    out = tmp_path / "n1.json"
    code = main(["grid", "contingencies", "ieee68", "--generator", "9", "--controller",
                 str(designed / "design" / "controller.npz"), "--json", str(out)])  # fmt: skip
    assert code == 0
    data = json.loads(out.read_text())
    s, rows = data["summary"], data["rows"]
    assert s["cases"] == 83 + 2 and s["admissible"] + s["inadmissible"] == s["cases"]
    assert s["retrofit_stable"] == s["admissible"] >= 50
    assert s["max_g_deviation"] < 1e-9  # G is the same in every environment: only Ḡ changes
    by_name = {r["name"]: r for r in rows}
    assert not by_name["outage 9-29"]["admissible"] and "islands" in by_name["outage 9-29"]["reason"]
    assert by_name["nominal"]["admissible"] and by_name["load 17 +10%"]["admissible"]
    assert data["simple_controller"].endswith("simple_controller.npz")
    assert "outage 18-49" in capsys.readouterr().out


def test_grid_refusals(tmp_path, capsys):
    assert main(["grid", "export", "ieee68", "--generator", "30", "--out", str(tmp_path / "x")]) == 2
    assert "no generator at bus 30" in capsys.readouterr().err
    assert main(["grid", "export", "ieee68", "--generator", "9", "--model", "bt", "--out", str(tmp_path / "x")]) == 2
    assert "--model 'bt' is unknown" in capsys.readouterr().err
    assert main(["grid", "export", str(tmp_path / "none"), "--generator", "9", "--out", str(tmp_path / "x")]) == 2
    assert "not a built-in grid" in capsys.readouterr().err
    # a MATPOWER case: no dynamics to split; refused with what to do, in every verb (before any work)
    m = tmp_path / "case14.m"
    m.write_text("function mpc = case14\n")
    for verb in (["export", str(m), "--generator", "1", "--out", str(tmp_path / "x")],
                 ["modes", str(m), "--generator", "1", "--out", str(tmp_path / "x")]):  # fmt: skip
        assert main(["grid", *verb]) == 2
        err = capsys.readouterr().err
        assert "MATPOWER" in err and "--convert-all xlsx" in err and err.count("\n") == 1
    assert not (tmp_path / "x").exists()
    assert main(["grid", "contingencies", "ieee68", "--generator", "9", "--controller", str(tmp_path / "k.npz")]) == 2
    assert "file not found" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_export_other_models(tmp_path):
    for model in ("none", "static"):
        assert main(["grid", "export", "ieee68", "--generator", "5", "--model", model, "--out", str(tmp_path / model)]) == 0
        assert f'kind = "{model}"' in (tmp_path / model / "case.toml").read_text()
