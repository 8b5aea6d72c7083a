"""Controller files state the sign (feedback_sign = +1, u = +K(y, w, v)); a file written for u = −K(y, w, v)
is negated on reading."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io

from retrofit_control import cli
from retrofit_control.errors import ControllerFileWarning, ShapeError
from retrofit_control.files.case import load_case
from retrofit_control.files.matrices import controller_arrays, load_controller, mat_bytes, npz_bytes
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.retrofit import retrofit_controller

CASE = str(Path(__file__).resolve().parents[2] / "examples" / "oscillator" / "case.toml")


@pytest.fixture(scope="module")
def case():
    return load_case(CASE)


@pytest.fixture(scope="module")
def controller(case):
    return retrofit_controller(case.subsystem, design_h2(case.subsystem, case.model.model), case.model.model)


def test_controller_files_state_the_sign(case, controller, tmp_path):
    arrays = controller_arrays(controller)
    assert int(arrays["feedback_sign"]) == 1 and str(arrays["kind"]) == "retrofit"
    for name, data in (("k.npz", npz_bytes(arrays)), ("k.mat", mat_bytes(arrays))):
        (tmp_path / name).write_bytes(data)
        K = load_controller(tmp_path / name, case)
        np.testing.assert_array_equal(K.C, controller.C)
        np.testing.assert_array_equal(K.D, controller.D)
    mat = scipy.io.loadmat(tmp_path / "k.mat")
    assert mat["feedback_sign"].item() == 1
    # a controller written for u = -K(y, w, v) is negated: the same loop
    flipped = {**arrays, "C": -arrays["C"], "D": -arrays["D"], "feedback_sign": np.array(-1)}
    (tmp_path / "neg.npz").write_bytes(npz_bytes(flipped))
    K = load_controller(tmp_path / "neg.npz", case)
    np.testing.assert_array_equal(K.C, controller.C)
    np.testing.assert_array_equal(K.A, controller.A)
    # no feedback_sign (older files): +1, with a warning saying so
    (tmp_path / "old.npz").write_bytes(npz_bytes({k: v for k, v in arrays.items() if k != "feedback_sign"}))
    with pytest.warns(ControllerFileWarning, match="taken as feedback_sign = 1"):
        np.testing.assert_array_equal(load_controller(tmp_path / "old.npz", case).C, controller.C)
    (tmp_path / "bad.npz").write_bytes(npz_bytes({**arrays, "feedback_sign": np.array(2)}))
    with pytest.raises(ShapeError, match=r"feedback_sign must be \+1 .* or -1 .*got \[2\.0\]"):
        load_controller(tmp_path / "bad.npz", case)


def test_design_writes_the_sign(tmp_path, capsys):
    out = tmp_path / "d"
    assert cli.main(["design", CASE, "--out", str(out), "--no-figures"]) == 0
    with np.load(out / "controller.npz") as f:
        assert int(f["feedback_sign"]) == 1
    assert scipy.io.loadmat(out / "controller.mat")["feedback_sign"].item() == 1
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "u = +K(y, w, v)" in md and "sign=1" in md
