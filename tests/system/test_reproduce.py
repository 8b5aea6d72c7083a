"""`retrofit reproduce`: the sweep, its files, figures and claims.

Reference values of the network itself are in tests/system/test_paper_network.py.
"""

from __future__ import annotations

import csv
import io
import json
import math

import matplotlib.image as mpimg
import pytest

from retrofit_control.cli import main
from retrofit_control.reporting import figures
from retrofit_control.reporting.report import render_report, results_csv, results_json
from retrofit_control.workflows import reproduce
from retrofit_control.workflows.reproduce import SweepConfig, identification_claims, judge_claims, run_experiments
from retrofit_control.workflows.results import CSV_COLUMNS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


PERF_KEYS = {"kc", "alpha", "model", "design_gamma", "no_control_hinf", "retrofit", "simple"}


RETROFIT_KEYS = {"stable", "hinf", "gamma_hat", "gamma_check"}


ERROR_KEYS = {"kc", "model", "order", "hinf", "relative"}


CLAIM_KEYS = {"claim", "holds", "evidence"}


FIGURES = ("fig4a.png", "fig4b.png", "fig4c.png", "fig7.png", "fig8.png", "fig9a.png", "fig9b.png", "fig9c.png")


ID_FIGURES = ("identification_record_length.png", "identification_order.png", "identification_stress.png")


ID_CLAIMS = {
    "identified_retrofit_stable",
    "identified_approaches_bt",
    "identified_simple_unstable_stress",
    "identified_grounding_fixed",
}


def _strict_json(text: str):
    def bad(name):
        raise ValueError(f"non-finite JSON constant {name}")

    return json.loads(text, parse_constant=bad)


def _small_config(*, kcs, models) -> SweepConfig:
    """A small grid without responses or identification: one α, the static model error, one DC case."""
    return SweepConfig(
        kcs=kcs,
        alphas=(0.2,),
        models=models,
        error_models=("static",),
        sensitivity_eps=(1e-3,),
        sensitivity_kc=(1.0,),
        dc_models=("bt2",),
        dc_kc=(1.0,),
        responses=False,
        identification=None,
    )


@pytest.fixture(scope="module")
def tiny():
    """A tiny grid through the API: 2 k_c, one α, no model and bt2, with every table and figure."""
    cfg = SweepConfig(
        kcs=(1.0, 4.0),
        alphas=(0.2,),
        models=("none", "bt2"),
        error_models=("static", "bt2", "dc2"),
        sensitivity_eps=(1e-3,),
        sensitivity_kc=(1.0,),
        dc_models=("bt2", "dc2"),
        dc_kc=(1.0,),
        responses=True,
        identification="quick",
    )
    return run_experiments(cfg, jobs=1)


def _check_files(folder, results_text=None):
    data = _strict_json((folder / "results.json").read_text(encoding="utf-8"))
    for key in ("performance", "modeling_error", "claims"):
        assert data[key], key
    for row in data["performance"]:
        assert PERF_KEYS <= row.keys()
        assert RETROFIT_KEYS <= row["retrofit"].keys()
        assert {"stable", "hinf"} <= row["simple"].keys()
        if not row["simple"]["stable"]:
            assert row["simple"]["hinf"] is None
        assert row["model"] in ("none", "static") or row["model"][:2] in ("bt", "dc")
    for row in data["modeling_error"]:
        assert ERROR_KEYS <= row.keys()
    for row in data["claims"]:
        assert CLAIM_KEYS <= row.keys()
        assert row["holds"] in (True, False, None)
    rows = list(csv.DictReader(io.StringIO((folder / "results.csv").read_text(encoding="utf-8"))))
    assert len(rows) == len(data["performance"])
    assert tuple(rows[0].keys()) == CSV_COLUMNS
    for r in rows:
        float(r["kc"]), float(r["alpha"])
        assert r["retrofit_stable"] in ("True", "False")
    ident = data["identification"]
    assert {"record_length", "order", "stress", "grounding", "settings", "claims"} <= ident.keys()
    assert ident["record_length"]["rows"] and ident["stress"]["rows"] and ident["grounding"]["rows"]
    for row in ident["record_length"]["rows"]:
        assert {"kc", "length", "order", "modeling_error", "tzd", "retrofit_stable", "model_stable"} <= row.keys()
    assert {c["id"] for c in ident["claims"]} == ID_CLAIMS
    for c in ident["claims"]:
        assert CLAIM_KEYS <= c.keys() and c["holds"] in (True, False, None)
    for name in (*FIGURES, "fig_dc.png", *ID_FIGURES):
        raw = (folder / name).read_bytes()
        assert raw.startswith(PNG_MAGIC), name
        img = mpimg.imread(folder / name)
        assert img.shape[0] > 100 and img.shape[1] > 100
    report = (folder / "report.md").read_text(encoding="utf-8")
    for c in data["claims"]:
        assert c["claim"] in report
    assert "ε_n" in report and "Regularization sensitivity" in report
    assert "## Environment models from data (identification)" in report
    assert "### Stress cases (bad data)" in report
    for name in ID_FIGURES:
        assert f"]({name})" in report
    for c in ident["claims"]:
        assert c["claim"] in report
    return data, report


def test_every_retrofit_case_stable_and_bounds_hold(tiny):
    perf = tiny["performance"]
    assert len(perf) == 4
    for r in perf:
        assert r["retrofit"]["stable"], r
        assert r["retrofit"]["bounds_hold"], r
        g_hat, g_check, h = r["retrofit"]["gamma_hat"], r["retrofit"]["gamma_check"], r["retrofit"]["hinf"]
        assert abs(g_check - g_hat) <= h * (1 + 1e-6) and h <= (g_hat + g_check) * (1 + 1e-6)


def test_no_model_design_is_shared_across_kc(tiny):
    none = [r for r in tiny["performance"] if r["model"] == "none"]
    assert len({r["design_gamma"] for r in none}) == 1
    assert none[0]["j_alpha"] == pytest.approx(0.93, abs=0.01)  # the reference value of the original report


def test_reference_values_in_sweep(tiny):
    nc = {r["kc"]: r["no_control_hinf"] for r in tiny["performance"]}
    assert nc[1.0] == pytest.approx(3.5317, abs=1e-4)
    assert nc[4.0] == pytest.approx(2.5535, abs=1e-4)
    err = {(r["kc"], r["model"]): r for r in tiny["modeling_error"]}
    assert err[(1.0, "static")]["hinf"] == pytest.approx(1.2912, abs=1e-4)
    assert err[(1.0, "bt2")]["hinf"] == pytest.approx(0.5391, abs=1e-4)
    assert err[(1.0, "static")]["relative"] == pytest.approx(1.2912 / 1.3818, abs=1e-3)
    assert err[(1.0, "dc2")]["order"] == 2


def test_dc_formula_checked(tiny):
    chk = tiny["dc_check"]
    assert chk["cases"] == 6 and chk["holds"] in (True, False)
    bt = next(r for r in tiny["dc"] if r["model"] == "bt2")
    dc = next(r for r in tiny["dc"] if r["model"] == "dc2")
    assert dc["model_momentum"] < 1e-8 < bt["model_momentum"]  # DC-matched keeps 1ᵀḠ(0) = 0
    assert max(dc["zcheck0_norm"]) < 1e-6 < max(bt["zcheck0_norm"])


@pytest.mark.slow
def test_files_figures_report(tiny, tmp_path):
    names = figures.write_all(tiny, tmp_path)
    assert set(FIGURES) | {"fig_dc.png"} | set(ID_FIGURES) <= set(names)
    (tmp_path / "results.json").write_text(results_json(tiny), encoding="utf-8")
    (tmp_path / "results.csv").write_text(results_csv(tiny), encoding="utf-8")
    (tmp_path / "report.md").write_text(render_report(tiny, names), encoding="utf-8")
    _check_files(tmp_path)


def test_json_has_no_nonfinite_numbers(tiny):
    text = results_json(tiny)
    _strict_json(text)
    assert "NaN" not in text and "Infinity" not in text


def test_claims_are_judged_by_rules(tiny):
    claims = {c["id"]: c for c in tiny["claims"]}
    assert claims["retrofit_stable"]["holds"] is True
    assert claims["bounds"]["holds"] is True
    for c in claims.values():
        assert c["rule"] and c["evidence"]
    # A made-up unstable retrofit point must flip the verdict: the rule reads the numbers.
    fake = dict(tiny)
    bad = dict(tiny["performance"][0])
    bad["retrofit"] = {**bad["retrofit"], "stable": False}
    fake["performance"] = [bad, *tiny["performance"][1:]]
    assert {c["id"]: c for c in judge_claims(fake)}["retrofit_stable"]["holds"] is False


def test_identification_study_in_results(tiny):
    ident = tiny["identification"]
    assert ident["settings"]["quick"] is True
    claims = {c["id"]: c for c in ident["claims"]}
    # Theorem 3.3: every retrofit loop on an identified model is stable, unstable models included
    assert claims["identified_retrofit_stable"]["holds"] is True
    loops = [r for r in ident["record_length"]["rows"] + ident["stress"]["rows"] if r["design_ok"]]
    assert loops and all(r["retrofit_stable"] for r in loops)
    assert ident["stress"]["n_unstable_models"] >= 1  # the quick stress cases include an unstable model
    data = _strict_json(results_json(tiny))
    assert data["identification"]["claims"] == _strict_json(json.dumps(ident["claims"]))
    # the paper's claims and tables do not change with the study
    assert [c["id"] for c in data["claims"]] == [c["id"] for c in judge_claims(tiny)]
    assert not any(c["id"] in ID_CLAIMS for c in data["claims"])
    fake = json.loads(json.dumps(data["identification"]))
    fake["stress"]["rows"][0]["retrofit_stable"] = False  # the rule reads the numbers
    assert {c["id"]: c for c in identification_claims(fake)}["identified_retrofit_stable"]["holds"] is False


def test_sweep_without_identification():
    cfg = _small_config(kcs=(1.0,), models=("none",))
    res = run_experiments(cfg)
    assert res["identification"] is None
    assert "Environment models from data" not in render_report(res, [])
    with pytest.raises(ValueError):
        SweepConfig(identification="sometimes")
    assert SweepConfig.quick().identification == "quick" and SweepConfig().identification == "full"


def test_cli_rejects_bad_jobs(tmp_path, capsys):
    assert main(["reproduce", "--quick", "--out", str(tmp_path / "x"), "--jobs", "0"]) == 2
    assert "error" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_cli_quick_end_to_end(tmp_path):
    out = tmp_path / "quick"
    assert main(["reproduce", "--quick", "--out", str(out), "--jobs", "2"]) == 0
    data, report = _check_files(out)
    perf = data["performance"]
    assert {r["model"] for r in perf} == {"none", "static", "bt2", "bt8"}
    assert {r["kc"] for r in perf} == {1.0, 4.0, 10.0} and {r["alpha"] for r in perf} == {0.2, 0.01}
    assert all(r["retrofit"]["stable"] for r in perf)
    assert all(r["retrofit"]["bounds_hold"] for r in perf)
    for r in perf:
        for v in (r["retrofit"]["hinf"], r["retrofit"]["gamma_hat"], r["retrofit"]["gamma_check"]):
            assert v is not None and math.isfinite(v)
    assert data["timing"]["total_seconds"] < 60


@pytest.mark.slow
def test_jobs_do_not_change_numbers():
    cfg = _small_config(kcs=(1.0, 10.0), models=("none", "bt8"))

    def numbers(res):
        data = _strict_json(results_json(res))
        for r in data["performance"]:
            r.pop("seconds")
        return {k: data[k] for k in ("performance", "modeling_error", "sensitivity", "claims", "dc_check")}

    assert numbers(run_experiments(cfg, jobs=1)) == numbers(run_experiments(cfg, jobs=2))


def _tiny_units(results):
    """Two small figures through the real writer (save_figure, its formats), instead of the reproduction's 13."""
    from retrofit_control.reporting.plotting import plt, save_figure

    def draw(name, folder):
        fig, ax = plt.subplots(figsize=(2, 2))
        ax.plot([0, 1], [0, len(name)])
        return [save_figure(fig, folder, name)]

    return [(1.0, lambda folder: draw("fig7.png", folder)), (2.0, lambda folder: draw("fig8.png", folder))]


def test_pdf_only_on_request_and_a_folder_with_old_pdfs_is_replaced(tmp_path, monkeypatch, capsys):
    res = run_experiments(_small_config(kcs=(1.0,), models=("none",)))
    monkeypatch.setattr(reproduce, "run_experiments", lambda *a, **k: res)
    monkeypatch.setattr(figures, "figure_units", _tiny_units)
    out = tmp_path / "r"
    out.mkdir()
    for old in ("fig4a.pdf", "fig4a.png", "identification_stress.pdf", "results.json"):  # an older run's files
        (out / old).write_bytes(b"old")
    assert main(["reproduce", "--quick", "--out", str(out), "--jobs", "2"]) == 0
    files = sorted(p.name for p in out.iterdir())
    assert files == ["fig7.png", "fig8.png", "report.md", "results.csv", "results.json"]
    printed = capsys.readouterr().out
    assert f"wrote {len(files)} files" in printed
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "* fig8.png" in report and ".pdf" not in report
    assert main(["reproduce", "--quick", "--pdf", "--out", str(out)]) == 0
    files = sorted(p.name for p in out.iterdir())
    assert files == ["fig7.pdf", "fig7.png", "fig8.pdf", "fig8.png", "report.md", "results.csv", "results.json"]
    assert (out / "fig8.pdf").read_bytes().startswith(b"%PDF")
    assert f"wrote {len(files)} files" in capsys.readouterr().out
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "* fig8.png\n* fig8.pdf" in report and "](fig8.pdf)" not in report and "--pdf" in report
