"""``retrofit design`` and ``retrofit check`` on real cases (issue 4, "Tests")."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from case_files import small_case
from retrofit_control import cli
from retrofit_control.analysis.evaluation import evaluate_controller
from retrofit_control.files.case import load_case
from retrofit_control.files.matrices import load_controller
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.check import check_controller
from retrofit_control.workflows.design import design_case

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oscillator"


def _strict_json(text: str) -> dict:
    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    """The example case designed once through the CLI and once through the Python API."""
    tmp = tmp_path_factory.mktemp("osc")
    for f in ("case.toml", "subsystem.npz", "environment.npz"):
        shutil.copy(EXAMPLE / f, tmp / f)
    out = tmp / "out"
    rc = cli.main(["design", str(tmp / "case.toml"), "--out", str(out)])
    assert rc == 0
    case = load_case(tmp / "case.toml")
    return {"tmp": tmp, "out": out, "case": case, "api": design_case(case)}


def test_example_files_are_the_paper_network():
    net = paper_network(4.0)
    sub = np.load(EXAMPLE / "subsystem.npz")
    env = np.load(EXAMPLE / "environment.npz")
    for k in ("A", "B", "L", "W", "Gamma", "S", "C"):
        np.testing.assert_array_equal(sub[k], getattr(net.subsystem, k))
    for k in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(env[k], getattr(net.environment, k))


def test_design_writes_every_file(oscillator):
    names = {p.name for p in oscillator["out"].iterdir()}
    assert {"controller.npz", "controller.mat", "simple_controller.npz", "report.json", "report.md"} <= names
    assert {"impulse.png", "bode.png"} <= names
    md = (oscillator["out"] / "report.md").read_text()
    assert "impulse.png" in md and "bode.png" in md and "Theorem 3.2" in md


def test_report_json_keys_and_cli_matches_api(oscillator):
    rep = _strict_json((oscillator["out"] / "report.json").read_text())
    api = oscillator["api"]
    m, mc, ev = rep["model"], rep["module_controller"], rep["evaluation"]
    assert m["kind"] == "balanced_truncation" and m["order"] == 2
    assert mc["method"] == "hinf" and mc["states"] == api.module_controller.n_states
    assert mc["gamma"] == pytest.approx(api.module_controller.gamma, rel=1e-9, abs=1e-9)
    assert m["modeling_error_hinf"] == pytest.approx(api.evaluation.modeling_error_hinf, rel=1e-9, abs=1e-9)
    r, a = ev["retrofit"], api.evaluation.retrofit
    assert set(r) >= {"stable", "hinf", "gamma_hat", "gamma_check", "bounds_hold"}
    assert r["stable"] is True and r["bounds_hold"] is True
    for k in ("hinf", "gamma_hat", "gamma_check"):
        assert r[k] == pytest.approx(getattr(a, k), rel=1e-9, abs=1e-9)
    assert ev["preexisting_stable"] is True
    assert ev["no_control_hinf"] == pytest.approx(api.evaluation.no_control_hinf, rel=1e-9, abs=1e-9)
    assert set(ev["simple"]) >= {"stable", "hinf"}
    # Theorem 3.2 (eq. Tul2) holds for the numbers written
    assert (
        abs(r["gamma_check"] - r["gamma_hat"]) <= r["hinf"] * (1 + 1e-6) <= (r["gamma_hat"] + r["gamma_check"]) * (1 + 1e-6)
    )


def test_api_matches_direct_library_calls(oscillator):
    """The case pipeline is the README's library pipeline."""
    net = paper_network(4.0)
    case = oscillator["case"]
    np.testing.assert_allclose(case.model.model.A, oscillator["api"].controller.model.A)
    khat = design_hinf(net.subsystem, case.model.model, alpha=0.2)
    assert khat.gamma == pytest.approx(oscillator["api"].module_controller.gamma, rel=1e-9)


def test_controller_npz_is_the_api_controller(oscillator):
    data = np.load(oscillator["out"] / "controller.npz")
    K = oscillator["api"].controller.lti
    for k in ("A", "B", "C", "D"):
        np.testing.assert_allclose(data[k], getattr(K, k), rtol=0, atol=1e-12)
    d = oscillator["case"].subsystem.dims
    names = list(data["inputs"])
    assert names[: d.y] == [f"y[{i}]" for i in range(d.y)]
    assert names[d.y : d.y + d.w] == [f"w[{i}]" for i in range(d.w)]
    assert names[d.y + d.w :] == [f"v[{i}]" for i in range(d.v)]
    assert list(data["outputs"]) == [f"u[{i}]" for i in range(d.u)]


def test_mat_round_trip(oscillator):
    mat = scipy.io.loadmat(oscillator["out"] / "controller.mat")
    npz = np.load(oscillator["out"] / "controller.npz")
    for k in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(mat[k], npz[k])
    assert [str(x[0]) for x in mat["inputs"].ravel()] == list(npz["inputs"])
    assert [str(x[0]) for x in mat["outputs"].ravel()] == list(npz["outputs"])
    # and the .mat file is accepted back as a controller
    K = load_controller(oscillator["out"] / "controller.mat", oscillator["case"])
    np.testing.assert_array_equal(K.A, npz["A"])


def test_simple_controller_file_has_zero_v_columns(oscillator):
    data = np.load(oscillator["out"] / "simple_controller.npz")
    d = oscillator["case"].subsystem.dims
    nv = d.v
    assert not np.any(data["B"][:, -nv:]) and not np.any(data["D"][:, -nv:])
    np.testing.assert_array_equal(data["A"], oscillator["api"].module_controller.lti.A)


def test_check_retrofit_passes_simple_fails(oscillator, capsys):
    tmp, out = oscillator["tmp"], oscillator["out"]
    capsys.readouterr()
    base = ["check", str(tmp / "case.toml"), "--environments", "5", "--seed", "0"]
    rc = cli.main([*base, "--controller", str(out / "controller.npz"), "--json", str(tmp / "check.json")])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "PASS" in text
    summary = _strict_json((tmp / "check.json").read_text())
    assert summary["environments"] == 6 and summary["stable"] == 6 and summary["worst_max_real"] < 0
    rc = cli.main([*base, "--controller", str(out / "simple_controller.npz")])
    text = capsys.readouterr().out
    assert rc == 1, text
    assert "FAIL" in text


def test_check_api_counts(oscillator):
    res = check_controller(oscillator["case"], oscillator["api"].simple, 5, seed=0)
    s = res.summary()
    assert s["environments"] == 6 and 0 < s["destabilized"] < 6 and s["worst_max_real"] > 0
    assert res.rows[0].family == "given"
    # the given environment's row is the plain closed-loop evaluation
    st, h, _ = evaluate_controller(oscillator["case"].subsystem, oscillator["case"].environment, oscillator["api"].simple)
    assert res.rows[0].stable == st and res.rows[0].hinf == pytest.approx(h, rel=1e-12)


def test_without_environment_report_has_nulls(tmp_path, capsys):
    case = small_case(tmp_path, 'kind = "none"', 'method = "hinf"\nalpha = 0.5\ngap = 0.01', env=False)
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o")]) == 0
    rep = _strict_json((tmp_path / "o" / "report.json").read_text())
    assert rep["evaluation"] is None and rep["environment"] is None
    assert rep["model"] == {**rep["model"], "kind": "none", "order": 0, "modeling_error_hinf": None}
    assert rep["module_controller"]["alpha"] == 0.5 and rep["module_controller"]["gap"] == 0.01
    # the default γ margin (applied only to a stiff optimum: this one is not); K̂'s conditioning is reported
    mc = rep["module_controller"]
    assert mc["gamma_margin"] == 0.01 and mc["gamma_margin_applied"] is False and mc["gamma"] == mc["gamma_optimal"]
    assert mc["conditioning"]["a_k_norm1"] > 0 and mc["conditioning"]["a_k_eigenvector_condition"] >= 1
    assert (tmp_path / "o" / "impulse.png").exists()


def test_gamma_margin_zero_designs_at_the_optimum(tmp_path):
    """``gamma_margin = 0`` designs at the optimum (γ = gamma_optimal); report.md shows the conditioning."""
    case = small_case(tmp_path, 'kind = "none"', 'method = "hinf"\nalpha = 0.01\ngamma_margin = 0', env=False)
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o")]) == 0
    r = _strict_json((tmp_path / "o" / "report.json").read_text())["module_controller"]
    assert r["gamma_margin"] == 0.0 and r["gamma"] == r["gamma_optimal"] and r["gamma_margin_applied"] is False
    assert r["conditioning"]["a_k_norm1"] > 0 and r["conditioning"]["loop_eigenvalue_condition"] >= 1
    assert "conditioning of K̂" in (tmp_path / "o" / "report.md").read_text()


def test_negative_gamma_margin_is_refused(tmp_path):
    case = small_case(tmp_path, 'kind = "none"', 'method = "hinf"\ngamma_margin = -0.1', env=False)
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o")]) == 2


@pytest.mark.slow
def test_check_many_environments_retrofit_always_passes(oscillator):
    res = check_controller(oscillator["case"], oscillator["api"].controller, 40, seed=7)
    assert res.passed and res.n_environments == 41
    simple = check_controller(oscillator["case"], oscillator["api"].simple, 40, seed=7)
    assert not simple.passed


def test_retrofit_and_simple_built_from_same_khat(oscillator):
    api = oscillator["api"]
    G = oscillator["case"].subsystem
    K = retrofit_controller(G, api.module_controller, api.case.model.model)
    S = simple_controller(G, api.module_controller)
    np.testing.assert_array_equal(K.lti.A, api.controller.lti.A)
    np.testing.assert_array_equal(S.lti.B, api.simple.lti.B)


def test_check_without_environment(tmp_path, capsys):
    case = small_case(tmp_path, 'kind = "none"', 'method = "h2"', env=False)
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    assert not (tmp_path / "o" / "impulse.png").exists()
    capsys.readouterr()
    rc = cli.main(["check", str(case), "--controller", str(tmp_path / "o" / "controller.mat"), "--environments", "6"])
    out = capsys.readouterr().out
    assert rc == 0 and "given" not in out and "PASS: all 6" in out


def test_report_names_the_slowest_mode_of_g_plus(oscillator):
    """report.json's design_model_slowest_mode: G⁺'s rightmost eigenvalue and the verdict of A⁺; one line in report.md."""
    from retrofit_control.synthesis.module_controller import design_model

    rep = _strict_json((oscillator["out"] / "report.json").read_text())
    slow = rep["design_model_slowest_mode"]
    lam = np.linalg.eigvals(design_model(oscillator["case"].subsystem, oscillator["case"].model.model).A)
    z = lam[np.argmax(lam.real)]
    assert slow["eigenvalue"] == pytest.approx([z.real, abs(z.imag)], rel=1e-9, abs=1e-12)
    assert z.real > 0 and slow["verdict"]["verdict"] == "unstable"  # BT 2 un-grounds the paper network's angle
    assert set(slow["verdict"]) >= {"verdict", "reason", "certified", "hidden_modes"}
    md = (oscillator["out"] / "report.md").read_text()
    assert "| slowest mode of G⁺ (eq. defGpls) | λ = " in md and "A⁺ unstable" in md


@pytest.mark.filterwarnings("ignore::retrofit_control.errors.TruncationWarning")
@pytest.mark.parametrize("kind", ["dc_matched", "grounded"])
def test_design_with_a_dc_matched_or_grounded_model(tmp_path, kind):
    """``retrofit design`` end to end with the two DC-matched kinds: the grounded one's G⁺ is proven Hurwitz at −σ,
    and Theorem 3.3 keeps the retrofit loop stable either way."""
    extra = "\nmargin = 0.02" if kind == "grounded" else ""
    case = small_case(tmp_path, f'kind = "{kind}"\norder = 2{extra}', 'method = "hinf"\nalpha = 0.5')
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--no-figures"]) == 0
    rep = _strict_json((tmp_path / "o" / "report.json").read_text())
    assert rep["model"]["kind"] == kind and rep["model"]["order"] == 2
    r = rep["evaluation"]["retrofit"]
    assert r["stable"] and r["verdict"] == "stable" and r["bounds_hold"]
    slow = rep["design_model_slowest_mode"]
    md = (tmp_path / "o" / "report.md").read_text()
    if kind == "grounded":
        g = rep["model"]["grounded"]
        assert g["margin"] == 0.02 and g["correction_norm"] > 0 and len(g["moved_modes"]) == 1
        assert slow["verdict"]["verdict"] == "stable"
        assert slow["eigenvalue"][0] == pytest.approx(-0.02, rel=1e-5) and slow["eigenvalue"][1] == 0
        assert "A⁺ stable" in md
    else:  # DC matching keeps the chain's common angle at 0 (up to rounding)
        assert "grounded" not in rep["model"] and abs(slow["eigenvalue"][0]) < 1e-9
    assert f"| environment model | {kind}, order 2 |" in md
