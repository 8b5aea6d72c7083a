"""End to end (issue 15): ``retrofit design`` and ``retrofit check`` on a case with [[operator]] tables, and
``retrofit operators``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from retrofit_control import cli
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.workflows.operators import OperatorsConfig, judge, operators_point, run_operators_study
from retrofit_control.workflows.results import to_jsonable

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
CASE = """
[rest]
file = "rest.npz"

[[operator]]
name = "west"
subsystem = "west.npz"
[operator.model]
kind = "static"

[[operator]]
name = "east"
subsystem = "east.npz"
[operator.model]
kind = "none"
"""
#: Keys of ``retrofit check --json`` for one subsystem; a multi-operator check keeps them all.
CHECK_KEYS = {"passed", "environments", "stable", "destabilized", "worst_max_real", "worst_eigenvalue",
              "worst_environment", "worst_hinf", "seed", "families", "rows"}


def run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("operators")
    net = operators_network(4.0, 2, rows=3, cols=3)
    for name, G in zip(net.names, net.subsystems):
        np.savez(tmp / f"{name}.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    np.savez(tmp / "rest.npz", A=net.rest.A, B=net.rest.B, C=net.rest.C, D=net.rest.D)
    (tmp / "case.toml").write_text(CASE, encoding="utf-8")
    assert cli.main(["design", str(tmp / "case.toml"), "--out", str(tmp / "out")]) == 0
    return tmp


def test_design_writes_one_controller_per_operator(designed):
    out = designed / "out"
    for name in ("west", "east"):
        for f in (f"controller_{name}.npz", f"controller_{name}.mat", f"simple_controller_{name}.npz"):
            assert (out / f).is_file()
    rep = json.loads((out / "report.json").read_text())
    assert [o["name"] for o in rep["operators"]] == ["west", "east"]
    assert rep["evaluation"]["all_retrofit_subsets_stable"] is True
    simple = {"+".join(c["controllers"]): c["stable"] for c in rep["evaluation"]["simple"]}
    assert simple["west"] is False and simple["east"] is True  # a static model makes the simple controller unstable
    assert "Every subset" in (out / "report.md").read_text()


def test_check_several_controllers(designed, capsys, tmp_path):
    out = designed / "out"
    rc, text, _ = run(["check", designed / "case.toml", "--controller", out / "controller_west.npz", "--controller",
                       out / "controller_east.npz", "--environments", "3", "--json", tmp_path / "c.json"], capsys)
    assert rc == 0 and "PASS" in text and "controllers: west = " in text
    rep = json.loads((tmp_path / "c.json").read_text())
    assert CHECK_KEYS <= set(rep) and rep["operators"] == ["west", "east"]
    assert rep["passed"] and rep["environments"] == 4 and rep["families"]["given"]["stable"] == 1
    assert all(r["controllers"] == ["west", "east"] for r in rep["rows"])


def test_check_subsets_and_named_controllers(designed, capsys, tmp_path):
    out = designed / "out"
    rc, text, _ = run(["check", designed / "case.toml", "--controllers", out / "controller_west.npz",
                       out / "controller_east.npz", "--subsets", "--environments", "2", "--json", tmp_path / "s.json"],
                      capsys)
    assert rc == 0
    rep = json.loads((tmp_path / "s.json").read_text())
    assert [s["controllers"] for s in rep["subsets"]] == [["west"], ["east"], ["west", "east"]]
    rc, text, _ = run(["check", designed / "case.toml", "--controller", f"east={out / 'simple_controller_east.npz'}",
                       "--environments", "2"], capsys)
    assert rc == 0 and "east = " in text and "west = " not in text


def test_check_simple_controllers_fail(designed, capsys):
    out = designed / "out"
    rc, text, _ = run(["check", designed / "case.toml", "--controllers", out / "simple_controller_west.npz",
                       out / "simple_controller_east.npz", "--environments", "2"], capsys)
    assert rc == 1 and "FAIL" in text


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (lambda d: ["--controller", d / "out" / "controller_west.npz"], ["1 controller file(s) for 2 operators"]),
        (lambda d: [], ["give the controller"]),
        (lambda d: ["--controller", d / "out" / "controller_east.npz", "--controller", d / "out" / "controller_west.npz",
                    "--controller", d / "out" / "controller_west.npz"], ["3 controller file(s)"]),
        (lambda d: ["--controllers", d / "bad.npz", d / "out" / "controller_east.npz"],
         ["bad.npz", "controller of operator west", "(y, w, v)"]),
    ],
)
def test_check_refusals(designed, capsys, args, words):
    np.savez(designed / "bad.npz", A=-np.eye(1), B=np.ones((1, 4)), C=np.ones((3, 1)), D=np.zeros((3, 4)))
    rc, _, err = run(["check", designed / "case.toml", *args(designed), "--environments", "1"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    for w in words:
        assert w in err


def test_single_subsystem_case_takes_one_controller(designed, capsys):
    case = EXAMPLES / "oscillator" / "case.toml"
    f = designed / "out" / "controller_west.npz"
    rc, _, err = run(["check", case, "--controller", f, "--controller", f], capsys)
    assert rc == 2 and "one subsystem" in err and "[[operator]]" in err


def test_study_point_and_claims():
    """One small point of the study: JSON-ready, and the claims it can judge come out as the cascade predicts."""
    p = to_jsonable(operators_point({"n_operators": 2, "kc": 4.0, "alpha": 0.2, "model": "none", "rows": 3, "cols": 3}))
    json.dumps(p, allow_nan=False)
    assert all(c["stable"] for c in p["retrofit"])
    assert p["claim_b"]["retrofit_env_change"] <= 1e-9 and p["claim_c"]["own_change"] <= 1e-9
    assert p["mixed"]["agree"] == p["mixed"]["assignments"] == 3**2 - 2**2  # the assignments with a retrofit one
    rows = {c["id"]: c for c in judge([p], {}, {})}
    for cid in ("A", "A-mixed", "B", "B-intinv", "C-own", "C-columns", "C-split"):
        assert rows[cid]["holds"] is True and rows[cid]["matches"] is True, rows[cid]
    assert rows["B-data"]["holds"] is None and rows["C-gap"]["holds"] is None


@pytest.mark.slow
def test_small_study_end_to_end():
    """run_operators_study on a tiny configuration: what the cascade says holds, holds, and the exact-model
    counterexample refutes the own-gap hypothesis (the other counterexamples need the larger grid)."""
    cfg = OperatorsConfig(points=((2, 4.0, 0.2, "static"), (3, 4.0, 0.01, "none")), rows=3, cols=3, exact=(2, 4.0, 0.2),
                          identification={"n_operators": 2, "durations": (100.0,), "ambient": (0.0,), "seeds": (1, 2)})
    res = run_operators_study(cfg)
    json.dumps(res, allow_nan=False)
    holds = {c["id"]: c["holds"] for c in res["claims"]}
    for cid in ("A", "A-mixed", "B", "B-intinv", "B-data", "C-own", "C-columns", "C-split"):
        assert holds[cid] is True, cid
    assert holds["C-gap"] is False


@pytest.mark.slow
def test_operators_cli_quick(tmp_path, capsys):
    rc, text, _ = run(["operators", "--quick", "--out", tmp_path / "ops", "--jobs", "2"], capsys)
    assert rc == 0 and "differ from the cascade prediction" not in text
    res = json.loads((tmp_path / "ops" / "results.json").read_text())
    assert all(c["matches"] is True for c in res["claims"])
    names = {p.name for p in (tmp_path / "ops").iterdir()}
    assert {"results.json", "report.md", "operators_norms.png", "operators_identification.png"} <= names


@pytest.mark.slow
def test_example_case_end_to_end(tmp_path, capsys):
    rc, _, _ = run(["design", EXAMPLES / "operators" / "case.toml", "--out", tmp_path / "o"], capsys)
    assert rc == 0
    ks = [tmp_path / "o" / f"controller_{n}.npz" for n in ("west", "east", "north")]
    rc, text, _ = run(["check", EXAMPLES / "operators" / "case.toml", "--controllers", *ks, "--environments", "3"], capsys)
    assert rc == 0 and "PASS" in text


def test_check_rows_carry_the_three_valued_verdict(designed, capsys, tmp_path):
    """Several controllers: each row has the proven verdict and its reason; a controller file with an appended
    state at +1 that nothing drives or reads is FAIL, whatever the others, and the reason names the eigenvalue."""
    out = designed / "out"
    rc, _, _ = run(["check", designed / "case.toml", "--controller", out / "controller_west.npz", "--controller",
                    out / "controller_east.npz", "--environments", "2", "--json", tmp_path / "ok.json"], capsys)
    rep = json.loads((tmp_path / "ok.json").read_text())
    assert rc == 0 and all(r["verdict"] == "stable" and r["reason"] for r in rep["rows"])
    k = np.load(out / "controller_east.npz")
    n, m, p = k["A"].shape[0], k["B"].shape[1], k["C"].shape[0]
    A = np.block([[k["A"], np.zeros((n, 1))], [np.zeros((1, n)), np.ones((1, 1))]])
    np.savez(tmp_path / "east_hidden.npz", A=A, B=np.vstack([k["B"], np.zeros((1, m))]),
             C=np.hstack([k["C"], np.zeros((p, 1))]), D=k["D"])
    rc, text, _ = run(["check", designed / "case.toml", "--controller", out / "controller_west.npz", "--controller",
                       tmp_path / "east_hidden.npz", "--environments", "2", "--json", tmp_path / "bad.json"], capsys)
    rep = json.loads((tmp_path / "bad.json").read_text())
    assert rc == 1 and "FAIL" in text
    assert all(r["verdict"] == "unstable" and "right half plane" in r["reason"] for r in rep["rows"]), rep["rows"][0]
