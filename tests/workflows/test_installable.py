"""Case-file keys of an installable module controller (files/installable.py, workflows/installable.py; issue 21)."""

import shutil
from pathlib import Path

import pytest

from retrofit_control.errors import ConfigError, UnstabilizableError
from retrofit_control.files.case import load_case
from retrofit_control.workflows.design import design_case

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oscillator"
HEAD = """[subsystem]
file = "subsystem.npz"
[environment]
file = "environment.npz"
[model]
kind = "balanced_truncation"
order = 8
[module_controller]
"""


def _case(tmp_path, body: str):
    for f in ("subsystem.npz", "environment.npz"):
        shutil.copy(EXAMPLE / f, tmp_path / f)
    (tmp_path / "case.toml").write_text(HEAD + body)
    return load_case(tmp_path / "case.toml")


def test_reduce_auto_bandwidth_and_weights_in_the_report(tmp_path):
    case = _case(tmp_path, 'alpha = [0.2, 0.2, 0.3]\nz_weights = [1, 1, 1, 1, 1, 2]\n'
                           'u_filter = { corner = 50.0, hf_gain = 5.0 }\nreduce = "auto"\nbandwidth = 100.0\n')
    res = design_case(case)
    mc = res.report()["module_controller"]
    assert mc["alpha"] == [0.2, 0.2, 0.3]
    assert mc["weights"]["u_filter"] == {"corner": 50.0, "dc_gain": 1.0, "hf_gain": 5.0}
    red, band = mc["reduction"], mc["bandwidth"]
    assert red["stabilizes"] == "stable" and red["order"] == mc["states"] < red["full_order"]
    assert red["gamma_hat"] <= (1 + red["tol"]) * red["gamma_hat_full"]
    assert band["omega_max"] == 100.0 and band["fastest_pole"] <= 100.0 < band["fastest_pole_full"]
    assert mc["fastest_pole"] <= 100.0
    assert res.evaluation.retrofit.stable


def test_an_order_that_does_not_stabilize_names_the_key(tmp_path):
    case = _case(tmp_path, 'alpha = 0.2\norder = 2\nreduce_method = "balanced"\n')
    with pytest.raises(UnstabilizableError, match=r"\[module_controller\] order = 2.*does not stabilize"):
        design_case(case)


@pytest.mark.parametrize("body, match", [
    ('order = 3\nreduce = "auto"\n', "exclude each other"),
    ('reduce = "yes"\n', "reduce = 'yes' is unknown"),
    ('order = -1\n', "order must be"),
    ('reduce_tol = 0.1\n', "need order"),
    ('bandwidth = 0\n', "bandwidth must be"),
    ('alpha = [0.1, 0.2]\n', "one per u channel"),
    ('z_filter = { gain = 2 }\n', "z_filter must be a table"),
    ('method = "file"\nfile = "k.npz"\nz_weights = [1]\n', "unknown"),
])
def test_bad_keys_are_refused(tmp_path, body, match):
    with pytest.raises(ConfigError, match=match):
        _case(tmp_path, body)
