"""``[model] kind = "identified"`` in a design case (issues 4 and 6): Ḡ_apx identified from measured (w, v)."""

from __future__ import annotations

import json
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from retrofit_control import cli
from retrofit_control.envmodels.identification import (
    generate_data,
    identify_environment,
    momentum_residual,
    simulate_experiment,
)
from retrofit_control.errors import ConfigError, DataError
from retrofit_control.files.case import load_case
from retrofit_control.model.oscillators import paper_network
from retrofit_control.workflows.design import design_case

KC = 4.0
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "identified"

CASE = """\
[subsystem]
file = "subsystem.npz"

[environment]
file = "environment.npz"

[model]
kind = "identified"
file = "data.npz"
{model}
"""


def _strict_json(text: str) -> dict:
    def refuse(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def net():
    return paper_network(KC)


def _write_case(folder: Path, net, w, v, dt, *, model: str = "order = 8", feedthrough: bool = True, **extra) -> Path:
    G, E = net.subsystem, net.environment
    np.savez(folder / "subsystem.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    np.savez(folder / "environment.npz", A=E.A, B=E.B, C=E.C, D=E.D)
    arrays = {"w": w, "v": v, "dt": np.array(dt), **extra}
    if feedthrough:
        arrays["feedthrough"] = E.D
    np.savez(folder / "data.npz", **arrays)
    case = folder / "case.toml"
    case.write_text(CASE.format(model=model))
    return case


@pytest.fixture(scope="module")
def record(net):
    """A short record (60 s at 0.1 s, 40 dB SNR) of the pre-existing network excited through u and d."""
    ex = simulate_experiment(net, duration=60.0, dt=0.1, snr_db=40.0, seed=1)
    return ex.w, ex.v, ex.dt


@pytest.fixture(scope="module")
def designed(tmp_path_factory, net, record):
    """The case designed once through the CLI and once through the Python API."""
    tmp = tmp_path_factory.mktemp("identified")
    case = _write_case(tmp, net, *record)
    out = tmp / "out"
    assert cli.main(["design", str(case), "--out", str(out), "--no-figures"]) == 0
    api = design_case(load_case(case))
    return {"tmp": tmp, "case": case, "out": out, "api": api}


def test_cli_design_writes_report_with_identification(designed):
    names = {p.name for p in designed["out"].iterdir()}
    assert {"controller.npz", "controller.mat", "simple_controller.npz", "report.json", "report.md"} <= names
    rep = _strict_json((designed["out"] / "report.json").read_text())
    m = rep["model"]
    assert m["kind"] == "identified" and m["order"] == 8 and m["file"].endswith("data.npz")
    ident = m["identification"]
    assert ident["method"] == "era" and ident["order_rule"] == "given" and ident["chosen_order"] == 8
    assert {"singular_values", "stable", "fit", "warnings", "hold", "dt"} <= ident.keys()
    sv = ident["singular_values"]
    assert 1 <= len(sv) <= 12 and all(a >= b for a, b in zip(sv, sv[1:]))
    assert ident["feedthrough_from_file"] is True and ident["dt"] == pytest.approx(0.1)
    assert len(ident["fit"]) == 3
    ev = rep["evaluation"]
    assert ev["retrofit"]["stable"] is True and ev["retrofit"]["bounds_hold"] is True
    if m["stable"]:
        assert m["modeling_error_hinf"] is not None and m["modeling_error_hinf"] > 0
    md = (designed["out"] / "report.md").read_text()
    assert "| identification | era, order 8 (given)" in md


def test_python_api_gives_the_same_numbers(designed, net, record):
    rep = _strict_json((designed["out"] / "report.json").read_text())
    api = designed["api"].report()
    assert api["model"]["identification"] == rep["model"]["identification"]
    for k in ("order", "modeling_error_hinf", "stable"):
        assert api["model"][k] == rep["model"][k]
    for k in ("hinf", "gamma_hat", "gamma_check"):
        assert api["evaluation"]["retrofit"][k] == pytest.approx(rep["evaluation"]["retrofit"][k], rel=1e-9)
    assert api["module_controller"]["gamma"] == pytest.approx(rep["module_controller"]["gamma"], rel=1e-9)
    # the case's model is identify_environment on the same arrays
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        direct = identify_environment(*record, order=8, method="era", feedthrough=net.environment.D)
    model = designed["api"].case.model.model
    for k in "ABCD":
        np.testing.assert_allclose(getattr(model, k), getattr(direct.model, k), rtol=1e-12, atol=1e-12)


def test_order_chosen_automatically_and_options(tmp_path, net, record):
    case = load_case(_write_case(tmp_path, net, *record, model=""))
    ident = case.model.info["identification"]
    assert ident["order_rule"] != "given" and ident["chosen_order"] >= 1
    assert case.model.order == case.model.model.n_states <= ident["chosen_order"]
    case = load_case(
        _write_case(tmp_path, net, *record, model='method = "n4sid"\norder = 6\ndc_constraint = "momentum"\nhold = "zoh"')
    )
    ident = case.model.info["identification"]
    assert ident["method"] == "n4sid" and ident["dc_constraint"] == "momentum" and ident["hold"] == "zoh"
    assert momentum_residual(case.model.model) < 1e-9
    case = load_case(_write_case(tmp_path, net, *record, model="order = 4\nrcond = 1e-4", feedthrough=False))
    ident = case.model.info["identification"]
    assert ident["rcond"] == 1e-4 and ident["feedthrough_from_file"] is False


def _refused(tmp: Path, case: Path, capsys, *fragments: str) -> str:
    out = tmp / "out"
    rc = cli.main(["design", str(case), "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    for f in fragments:
        assert f in lines[0], lines[0]
    assert not out.exists()
    assert not [p for p in tmp.iterdir() if p.name.startswith(".out")]
    return lines[0]


def _nan(w, v, dt):
    w = w.copy()
    w[7, 1] = np.nan
    return w, v, dt


@pytest.mark.parametrize(
    "spoil, fragments",
    [
        (_nan, ("data.npz", "NaN", "sample 7")),
        (lambda w, v, dt: (w, v[:-5], dt), ("data.npz", "600 samples", "595")),
        (lambda w, v, dt: (w, v, 0.0), ("data.npz", "dt")),
        (lambda w, v, dt: (w, v, -0.1), ("data.npz", "dt")),
        (lambda w, v, dt: (w[:10], v[:10], dt), ("data.npz", "too short")),
        (lambda w, v, dt: (np.full_like(w, np.inf), v, dt), ("data.npz", "NaN or inf")),
    ],
    ids=["nan", "lengths", "dt-zero", "dt-negative", "too-short", "inf"],
)
def test_bad_data_refused(tmp_path, capsys, net, record, spoil, fragments):
    case = _write_case(tmp_path, net, *spoil(*record))
    _refused(tmp_path, case, capsys, *fragments)


def test_missing_arrays_and_files_refused(tmp_path, capsys, net, record):
    case = _write_case(tmp_path, net, *record)
    d = dict(np.load(tmp_path / "data.npz"))
    del d["w"]
    np.savez(tmp_path / "data.npz", **d)
    _refused(tmp_path, case, capsys, "data.npz", "missing", "'w'")
    np.savez(tmp_path / "data.npz", w=record[0][:, :2], v=record[1], dt=np.array(0.1))
    _refused(tmp_path, case, capsys, "data.npz", "w has 2", "dim w = 3")
    (tmp_path / "data.npz").unlink()
    _refused(tmp_path, case, capsys, "[model] file", "not found")
    (tmp_path / "data.npz").write_bytes(b"not a zip")
    _refused(tmp_path, case, capsys, "data.npz", "not a readable .npz")


@pytest.mark.parametrize(
    "model, fragments",
    [
        ("order = 8\nfoo = 1", ("unknown key [model] foo", "'identified'")),
        ('method = "pem"', ("[model] method = 'pem'", "'era', 'n4sid'")),
        ('method = "n4sid"\nrcond = 1e-3', ("[model] rcond", "not used by method = 'n4sid'")),
        ("order = 0", ("[model] order = 0", "automatic")),
        ("order = 2.5", ("[model] order", "non-negative integer")),
        ("order = 500", ("[model] order", "500")),
        ('dc_constraint = "ground"', ("[model] dc_constraint = 'ground'", "'momentum'")),
        ('hold = "spline"', ("[model] hold = 'spline'", "'zoh', 'foh'")),
        ("rcond = -1", ("[model] rcond", "positive")),
    ],
    ids=["unknown-key", "method", "rcond-n4sid", "order-zero", "order-float", "order-too-high", "dc", "hold", "rcond"],
)
def test_bad_keys_refused(tmp_path, capsys, net, record, model, fragments):
    case = _write_case(tmp_path, net, *record, model=model)
    _refused(tmp_path, case, capsys, "case.toml", *fragments)
    with pytest.raises(ConfigError):
        load_case(case)


def test_missing_file_key_and_wrong_type(tmp_path, capsys, net, record):
    case = _write_case(tmp_path, net, *record)
    case.write_text(CASE.format(model="").replace('file = "data.npz"\n', ""))
    _refused(tmp_path, case, capsys, "[model] file is missing")
    shutil.copy(tmp_path / "subsystem.npz", tmp_path / "data.mat")  # any existing .mat
    case.write_text(CASE.format(model="").replace("data.npz", "data.mat"))
    with pytest.raises(ConfigError, match=r"\.npz"):
        load_case(case)


def test_data_error_is_a_retrofit_error(tmp_path, net, record):
    case = _write_case(tmp_path, net, *_nan(*record))
    with pytest.raises(DataError, match="data.npz"):
        load_case(case)


def _unstable_record(net):
    """The first of a few deterministic short records (10 s, 40 dB) whose order-8 ERA model is unstable."""
    for seed in (1, 2, 3, 4, 5, 6):
        ex = generate_data(net, duration=10.0, dt=0.1, snr_db=40.0, seed=seed)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ident = identify_environment(ex.w, ex.v, ex.dt, order=8, feedthrough=net.environment.D)
        if not ident.stable:
            return ex
    raise AssertionError("no unstable identified model among the candidate records")


def test_unstable_identified_model_reported_and_retrofit_stable(tmp_path, net):
    ex = _unstable_record(net)
    case = _write_case(tmp_path, net, ex.w, ex.v, ex.dt)
    out = tmp_path / "out"
    assert cli.main(["design", str(case), "--out", str(out), "--no-figures"]) == 0
    rep = _strict_json((out / "report.json").read_text())
    m = rep["model"]
    assert m["stable"] is False and m["identification"]["stable"] is False
    assert m["identification"]["max_real"] > 0
    assert m["modeling_error_hinf"] is None and m["modeling_error_finite"] is False
    assert any("unstable" in w for w in m["identification"]["warnings"])
    assert any("unstable" in w for w in rep["warnings"])
    ev = rep["evaluation"]
    assert ev["retrofit"]["stable"] is True  # Theorem 3.3: the model's quality never costs stability
    assert ev["retrofit"]["max_real"] < 0 and ev["retrofit"]["bounds_hold"] is True
    md = (out / "report.md").read_text()
    assert "**unstable** (allowed: Theorem 3.3)" in md
    assert "## Warnings" in md and "identified model is unstable" in md


def test_example_case_loads():
    data = np.load(EXAMPLE / "data.npz")
    assert {"w", "v", "dt", "feedthrough"} <= set(data.files)
    assert (EXAMPLE / "data.npz").stat().st_size < 1_000_000
    case = load_case(EXAMPLE / "case.toml")
    assert case.model_kind == "identified" and case.model.order == 8
    assert case.model.info["identification"]["stable"] is True
