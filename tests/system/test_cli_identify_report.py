"""``retrofit identify``'s validation files: MODEL_validation.json and .png beside the model, --truth,
--holdout, --no-report, and the refusals of outputs that are inputs or out-of-range options."""

from __future__ import annotations

import json

import numpy as np
import pytest

from identification_cases import random_env, sampled_response
from retrofit_control import cli
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.files.identification import load_model

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def data_and_truth(tmp_path):
    env = random_env(21)
    rng = np.random.default_rng(22)
    w = rng.standard_normal((1000, 3))
    v = sampled_response(env, w, 0.1, "foh")
    v = v + 0.01 * v.std(axis=0) * rng.standard_normal(v.shape)
    data, truth = tmp_path / "data.npz", tmp_path / "env.npz"
    np.savez(data, w=w, v=v, dt=0.1)
    np.savez(truth, A=env.A, B=env.B, C=env.C, D=env.D)
    return str(data), str(truth)


def test_writes_model_json_and_figure(tmp_path, capsys, data_and_truth):
    data, truth = data_and_truth
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "4", "--truth", truth, "--out", str(out)]) == 0
    captured = capsys.readouterr()
    js, png = tmp_path / "model_validation.json", tmp_path / "model_validation.png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.npz", "env.npz", "model.npz", js.name, png.name]
    doc = json.loads(js.read_text(encoding="utf-8"))
    assert doc["prediction"] is None and doc["advice"] == [] and doc["inputs"] == {"data": data, "truth": truth}
    assert doc["holdout"]["fraction"] == 0.3 and doc["order"] == 4
    assert doc["error"]["hinf"] == pytest.approx(modeling_error_hinf(load_model(truth), load_model(out)), rel=1e-9)
    assert png.read_bytes().startswith(PNG_MAGIC)
    assert "held-out fit" in captured.out and "‖Ḡ − Ḡ_apx‖∞" in captured.out


def test_no_report_writes_only_the_model(tmp_path, data_and_truth):
    data, _ = data_and_truth
    out = tmp_path / "m.mat"
    assert cli.main(["identify", data, "--order", "3", "--no-report", "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.npz", "env.npz", "m.mat"]


def test_out_equal_to_the_data_file_is_refused(tmp_path, capsys, data_and_truth):
    data, truth = data_and_truth
    before = open(data, "rb").read()
    assert cli.main(["identify", data, "--order", "3", "--out", data]) == 2
    assert "an input of this run" in capsys.readouterr().err
    assert cli.main(["identify", data, "--order", "3", "--truth", truth, "--out", truth]) == 2
    assert open(data, "rb").read() == before
    assert not (tmp_path / "data_validation.json").exists()


def test_validation_file_on_an_input_or_a_folder_is_refused(tmp_path, capsys, data_and_truth):
    data, _ = data_and_truth
    (tmp_path / "m_validation.png").mkdir()
    assert cli.main(["identify", data, "--order", "3", "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("retrofit: error:") and "m_validation.png" in err and err.count("\n") == 1
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize("value", ["1.5", "-0.1", "nan"])
def test_holdout_out_of_range_is_refused_before_any_work(tmp_path, capsys, value):
    # the data file does not even exist: the option is checked first
    assert cli.main(["identify", str(tmp_path / "missing.npz"), "--holdout", value, "--out",
                     str(tmp_path / "m.npz")]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "--holdout" in err and "not found" not in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_truth_of_other_dimensions_is_refused_and_nothing_is_written(tmp_path, capsys, data_and_truth):
    data, _ = data_and_truth
    other = random_env(3, m=2)
    bad = tmp_path / "bad.npz"
    np.savez(bad, A=other.A, B=other.B, C=other.C, D=other.D)
    assert cli.main(["identify", data, "--order", "3", "--truth", str(bad), "--out", str(tmp_path / "m.npz")]) == 2
    assert "truth" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()
    assert cli.main(["identify", data, "--truth", str(bad), "--no-report", "--out", str(tmp_path / "m.npz")]) == 2
