"""``retrofit identify DATA --subsystem G.npz``: the prediction-based choice written beside the model
(cli/identify.py; the choice of workflows/identification_choice.py), and its refusals (exit 2)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from identification_cases import Net
from retrofit_control import cli
from retrofit_control.files.identification import load_model
from strategies import make_case


@pytest.fixture(scope="module")
def net():
    rng = np.random.default_rng(11)
    while True:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
        if c is not None:
            return Net(c.G, c.env)


def _subsystem_file(path, G):
    np.savez(path, A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory, net):
    from retrofit_control.envmodels.identification import generate_data

    folder = tmp_path_factory.mktemp("inputs")
    ex = generate_data(net, 200.0, 0.1, snr_db=40.0, seed=1)
    data = folder / "data.npz"
    np.savez(data, w=ex.w, v=ex.v, dt=ex.dt, feedthrough=net.environment.D)
    return str(data), _subsystem_file(folder / "G.npz", net.subsystem)


@pytest.fixture(scope="module")
def noise_files(tmp_path_factory, net):
    """Records of one w and one v (white noise: the refusals happen before any identification)."""
    folder = tmp_path_factory.mktemp("noise")
    rng = np.random.default_rng(4)
    data = folder / "data.npz"
    np.savez(data, w=rng.standard_normal((500, 1)), v=rng.standard_normal((500, 1)), dt=0.1)
    return str(data), _subsystem_file(folder / "G.npz", net.subsystem)


def test_subsystem_of_other_sizes_is_refused_before_anything_runs(tmp_path, capsys, noise_files):
    data, _ = noise_files
    rng = np.random.default_rng(3)
    while True:  # a subsystem with two w and v signals: the data have one of each
        c = make_case(rng, n=3, nw=2, nv=2, ne=2, env_kind="dynamic", model_kind="stable")
        if c is not None:
            break
    other = _subsystem_file(tmp_path / "G2.npz", c.G)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--subsystem", other, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--subsystem" in err and "dim w = 2" in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not (tmp_path / "model_validation.json").exists()


@pytest.mark.parametrize("extra", [["--draws", "5"], ["--alpha", "0.1"], ["--stand-in", "least-squares"]])
def test_prediction_options_need_the_subsystem(tmp_path, capsys, noise_files, extra):
    data, _ = noise_files
    assert cli.main(["identify", data, "--order", "2", *extra, "--out", str(tmp_path / "m.npz")]) == 2
    assert "--subsystem" in capsys.readouterr().err and not (tmp_path / "m.npz").exists()


def test_subsystem_with_no_report_is_refused(tmp_path, capsys, noise_files):
    data, G = noise_files
    assert cli.main(["identify", data, "--order", "2", "--subsystem", G, "--no-report",
                     "--out", str(tmp_path / "m.npz")]) == 2  # fmt: skip
    assert "--no-report" in capsys.readouterr().err


@pytest.mark.slow
def test_without_subsystem_the_prediction_is_null(tmp_path, files):
    data, _ = files
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--out", str(out)]) == 0
    doc = json.loads((tmp_path / "model_validation.json").read_text(encoding="utf-8"))
    assert doc["prediction"] is None and "subsystem" not in doc["inputs"]
    assert "choice_label" not in np.load(out).files


@pytest.mark.slow
def test_with_subsystem_the_choice_is_written_and_the_chosen_model_saved(tmp_path, capsys, files, net):
    data, G = files
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--subsystem", G, "--draws", "6", "--out", str(out)]) == 0
    doc = json.loads((tmp_path / "model_validation.json").read_text(encoding="utf-8"))
    pred = doc["prediction"]
    assert {"chosen", "reason", "rule", "method", "level", "tolerance", "ensemble", "candidates"} <= set(pred)
    assert doc["inputs"]["subsystem"] == G
    saved = np.load(out)
    assert str(saved["choice_label"]) == pred["chosen"] == pred["written"]["label"]
    model = load_model(out)
    row = next((r for r in pred["candidates"] if r["label"] == pred["chosen"]), None)
    if pred["chosen"] in ("static", "none"):
        assert model.n_states == 0 and np.array_equal(model.D, net.environment.D)
    else:
        assert row is not None and row["qualifies"] and model.n_states == row["model_order"]
    if pred["chosen"] == "none":
        assert "advises no controller" in capsys.readouterr().err


@pytest.mark.slow
def test_the_least_squares_stand_in_reaches_the_prediction(tmp_path, files):
    data, G = files
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--subsystem", G, "--draws", "6", "--stand-in",
                     "least-squares", "--out", str(out)]) == 0  # fmt: skip
    text = (tmp_path / "model_validation.json").read_text(encoding="utf-8")
    assert "least-squares FIR (sampling distribution)" in text


def test_without_a_basis_the_prediction_says_none_and_predicts_no_control(tmp_path, capsys, files, monkeypatch):
    """No basis order accepted: ``chosen`` "none", the static model written, and ``no_control``: the pre-existing
    network's ‖T_zd‖∞ by the least-squares stand-in alone (its draws and interval)."""
    from retrofit_control.errors import IdentificationError
    from retrofit_control.workflows import identification_choice as ic

    def no_basis(*a, **k):
        raise IdentificationError("no basis order gives a stable and admissible posterior mean (test)")

    monkeypatch.setattr(ic, "kernel_ensemble", no_basis)
    data, G = files
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--subsystem", G, "--draws", "6", "--out", str(out)]) == 0
    pred = json.loads((tmp_path / "model_validation.json").read_text(encoding="utf-8"))["prediction"]
    assert pred["chosen"] == "none" and "no basis order" in pred["reason"]
    nc = pred["no_control"]
    assert nc["n_draws"] == 6 and nc["level"] == 0.9 and 0 < nc["hinf"]["low"] <= nc["hinf"]["high"]
    assert str(np.load(out)["choice_label"]) == "none"
    assert "advises no controller" in capsys.readouterr().err
