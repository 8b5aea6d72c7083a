"""Case files with [[operator]] tables (issue 15): loading, refusals, and single-subsystem cases unchanged."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from retrofit_control.errors import ConfigError, InadmissibleEnvironmentError, InputFileError, ShapeError
from retrofit_control.files.case import load_case
from retrofit_control.files.multi_case import is_multi_case, load_multi_case
from retrofit_control.model.multi_oscillators import operators_network

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"

TWO = """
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
kind = "balanced_truncation"
order = 3
[operator.module_controller]
method = "h2"
alpha = 0.5
"""


@pytest.fixture()
def folder(tmp_path):
    net = operators_network(4.0, 2, rows=3, cols=3)
    for name, G in zip(net.names, net.subsystems):
        np.savez(tmp_path / f"{name}.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    R = net.rest
    np.savez(tmp_path / "rest.npz", A=R.A, B=R.B, C=R.C, D=R.D)
    return tmp_path, net


def write(folder: Path, text: str) -> Path:
    p = folder / "case.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_load_two_operators(folder):
    tmp, net = folder
    case = load_multi_case(write(tmp, TWO))
    assert case.names == ("west", "east") and is_multi_case(case.path)
    west, east = case.operators
    np.testing.assert_allclose(west.model.model.D, net.environment_of(0).D)  # static: its own links' stiffness
    assert east.model.order == 3 and east.module_controller.method == "h2" and east.module_controller.alpha == 0.5
    assert west.module_controller.method == "hinf" and west.module_controller.alpha == 0.2
    np.testing.assert_allclose(case.network.rest.D, net.rest.D)


def test_single_subsystem_cases_are_unchanged():
    case_file = EXAMPLES / "oscillator" / "case.toml"
    assert not is_multi_case(case_file)
    case = load_case(case_file)
    assert case.subsystem.n == 12 and case.model.order == 2
    assert is_multi_case(EXAMPLES / "operators" / "case.toml")


def test_example_loads():
    case = load_multi_case(EXAMPLES / "operators" / "case.toml")
    assert case.names == ("west", "east", "north")
    assert [op.model_kind for op in case.operators] == ["balanced_truncation", "static", "none"]


@pytest.mark.parametrize(
    ("edit", "error", "words"),
    [
        (lambda t: t.replace('name = "east"', 'name = "west"'), ConfigError, ["name = 'west'", "not used by another"]),
        (lambda t: t[: t.index("[[operator]]\nname = \"east\"")], ConfigError, ["at least two"]),
        (lambda t: t.replace('subsystem = "east.npz"', 'subsystem = "east.npz"\ncolour = 1'), ConfigError, ["colour"]),
        (lambda t: t.replace("[rest]", "[environment]"), ConfigError, ["'environment'", "[rest]"]),
        (lambda t: t.replace('kind = "static"', 'kind = "magic"'), ConfigError, ["west", "magic"]),
        (lambda t: t.replace("[rest]\nfile = \"rest.npz\"\n", ""), ConfigError, ["west", "[rest]"]),
        (lambda t: t.replace("order = 3", "order = 99"), ConfigError, ["order", "99"]),
        (lambda t: t.replace("alpha = 0.5", "alpha = -1"), ConfigError, ["east", "alpha"]),
        (lambda t: t.replace('subsystem = "east.npz"', 'subsystem = "missing.npz"'), InputFileError, ["missing.npz"]),
    ],
)
def test_refusals(folder, edit, error, words):
    tmp, _ = folder
    with pytest.raises(error) as info:
        load_multi_case(write(tmp, edit(TWO)))
    for w in words:
        assert w in str(info.value)


def test_rest_of_wrong_size(folder):
    tmp, _ = folder
    np.savez(tmp / "rest.npz", A=np.zeros((0, 0)), B=np.zeros((0, 5)), C=np.zeros((6, 0)), D=np.zeros((6, 5)))
    with pytest.raises(ShapeError, match=r"\[rest\].*D must have shape \(6, 6\)"):
        load_multi_case(write(tmp, TWO))


def test_rest_that_destabilizes(folder):
    tmp, net = folder
    R = net.rest
    np.savez(tmp / "rest.npz", A=R.A, B=R.B, C=R.C, D=-R.D + 3.0)
    with pytest.raises(InadmissibleEnvironmentError, match="without control is unstable"):
        load_multi_case(write(tmp, TWO))


def test_without_rest_models_need_no_environment(folder):
    tmp, _ = folder
    text = TWO.replace("[rest]\nfile = \"rest.npz\"\n", "").replace('kind = "static"', 'kind = "none"').replace(
        'kind = "balanced_truncation"\norder = 3', 'kind = "none"')
    case = load_multi_case(write(tmp, text))
    assert case.network is None and case.rest is None


def test_copied_example_is_self_contained(tmp_path):
    shutil.copytree(EXAMPLES / "operators", tmp_path / "ops")
    assert load_multi_case(tmp_path / "ops" / "case.toml").rest.n_states == 84
