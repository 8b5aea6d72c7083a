"""Bad input to ``retrofit design`` / ``retrofit check``: one line on stderr naming the file/key/matrix,
exit code 2, no traceback, no output files (issue 4, "Bad input")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.io

from case_files import environment_arrays, small_network, subsystem_arrays
from retrofit_control import cli
from retrofit_control.errors import ConfigError, InputFileError
from retrofit_control.files.case import load_case
from retrofit_control.files.model_kinds import MODEL_KINDS

GOOD_TOML = """\
[subsystem]
file = "subsystem.npz"

[environment]
file = "environment.npz"

[model]
kind = "balanced_truncation"
order = 2

[module_controller]
method = "hinf"
alpha = 0.2
"""


def write_case(tmp: Path, text: str = GOOD_TOML, *, sub: dict | None = None, env: dict | None = None) -> Path:
    net = small_network()
    np.savez(tmp / "subsystem.npz", **(sub if sub is not None else subsystem_arrays(net.subsystem)))
    np.savez(tmp / "environment.npz", **(env if env is not None else environment_arrays(net.environment)))
    case = tmp / "case.toml"
    case.write_text(text)
    return case


def run_cli(argv, capsys) -> tuple[int, str, str]:
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_refused(tmp: Path, case: Path, capsys, *fragments: str, extra: tuple = ()) -> str:
    """``retrofit design`` refuses: exit 2, one stderr line containing every fragment, nothing written."""
    out = tmp / "out"
    rc, _, err = run_cli(["design", case, "--out", out, *extra], capsys)
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], lines[0]
    assert not out.exists()
    assert not [p for p in tmp.iterdir() if p.name.startswith(".out")]  # no staging folder left behind
    return lines[0]


def test_good_small_case_loads(tmp_path):
    case = load_case(write_case(tmp_path))
    assert case.model.order == 2 and case.module_controller.alpha == 0.2
    assert case.module_controller.eps_n == 1e-3 and case.module_controller.gap == 1e-3


def test_missing_case_file(tmp_path, capsys):
    assert_refused(tmp_path, tmp_path / "nope.toml", capsys, "nope.toml", "not found")


def test_missing_matrix_file(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace('"subsystem.npz"', '"gone.npz"'))
    assert_refused(tmp_path, case, capsys, "[subsystem] file", "gone.npz", "not found")


def test_unsupported_matrix_file_type(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace('"subsystem.npz"', '"subsystem.csv"'))
    assert_refused(tmp_path, case, capsys, "[subsystem] file", ".npz or MATLAB .mat")


def test_toml_syntax_error(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace("alpha = 0.2", "alpha = = 0.2"))
    assert_refused(tmp_path, case, capsys, "case.toml", "TOML syntax error", "line")


CONSOLE = "import sys; from retrofit_control.cli import main; sys.exit(main())"


def test_toml_syntax_error_subprocess(tmp_path):
    """End to end through the console script: really one line, no traceback."""
    case = write_case(tmp_path, "[subsystem\nfile = 1\n")
    out = tmp_path / "out"
    p = subprocess.run(
        [sys.executable, "-c", CONSOLE, "design", str(case), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "TOML syntax error" in p.stderr
    assert "Traceback" not in p.stderr and not out.exists()


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        ("order = 2", "ordr = 2", ("[model] ordr", "unknown key")),
        ("alpha = 0.2", "alpha = 0.2\nmu = 1", ("[module_controller] mu", "unknown key")),
        ('method = "hinf"', 'method = "h2"\ngap = 0.01', ("[module_controller] gap", "method = 'h2'")),
        ("[subsystem]", "[plant]\nx = 1\n[subsystem]", ("'plant'", "unknown table")),
        ('file = "subsystem.npz"', 'file = "subsystem.npz"\nname = "G"', ("[subsystem] name", "unknown key")),
    ],
)
def test_unknown_keys_and_tables(tmp_path, capsys, old, new, fragments):
    assert_refused(tmp_path, write_case(tmp_path, GOOD_TOML.replace(old, new)), capsys, *fragments)


def test_wrong_shape(tmp_path, capsys):
    sub = subsystem_arrays(small_network().subsystem)
    sub["B"] = np.ones((3, 1))
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "matrix B", "shape (3, 1)")


def test_environment_ports_do_not_fit(tmp_path, capsys):
    env = environment_arrays(small_network().environment)
    env["D"] = np.zeros((2, 1))
    env["C"] = np.zeros((2, env["A"].shape[0]))
    assert_refused(tmp_path, write_case(tmp_path, env=env), capsys, "environment.npz", "matrix D", "(1, 1)")


def test_missing_array(tmp_path, capsys):
    sub = subsystem_arrays(small_network().subsystem)
    sub["Gama"] = sub.pop("Gamma")
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "missing array", "Gamma")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_or_inf(tmp_path, capsys, bad):
    sub = subsystem_arrays(small_network().subsystem)
    sub["A"] = sub["A"].copy()
    sub["A"][1, 0] = bad
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "matrix A", "NaN or inf", "(1, 0)")


def test_nan_in_mat_file(tmp_path, capsys):
    env = environment_arrays(small_network().environment)
    env["C"] = env["C"].copy()
    env["C"][0, 0] = np.nan
    write_case(tmp_path)
    scipy.io.savemat(tmp_path / "env.mat", env)
    case = tmp_path / "case.toml"
    case.write_text(GOOD_TOML.replace('"environment.npz"', '"env.mat"'))
    assert_refused(tmp_path, case, capsys, "env.mat", "matrix C", "NaN or inf")


def test_complex_matrix(tmp_path, capsys):
    sub = subsystem_arrays(small_network().subsystem)
    sub["S"] = sub["S"] + 1j
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "matrix S", "complex")


def test_three_dimensional_matrix(tmp_path, capsys):
    sub = subsystem_arrays(small_network().subsystem)
    sub["C"] = np.zeros((2, 2, 2))
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "matrix C", "3 dimensions")


def test_non_numeric_matrix(tmp_path, capsys):
    sub = subsystem_arrays(small_network().subsystem)
    sub["W"] = np.array([["a"], ["b"], ["c"], ["d"]])
    assert_refused(tmp_path, write_case(tmp_path, sub=sub), capsys, "subsystem.npz", "matrix W", "not numeric")


@pytest.mark.parametrize("alpha", ["0", "-1", "0.0", '"big"', "nan", "inf", "true"])
def test_bad_alpha(tmp_path, capsys, alpha):
    case = write_case(tmp_path, GOOD_TOML.replace("alpha = 0.2", f"alpha = {alpha}"))
    assert_refused(tmp_path, case, capsys, "[module_controller] alpha", "positive finite number")


@pytest.mark.parametrize(("key", "value"), [("eps_n", "0"), ("eps_x", "-1e-3"), ("gap", "2.0")])
def test_bad_regularization_or_gap(tmp_path, capsys, key, value):
    case = write_case(tmp_path, GOOD_TOML.replace("alpha = 0.2", f"alpha = 0.2\n{key} = {value}"))
    assert_refused(tmp_path, case, capsys, f"[module_controller] {key}")


def test_unknown_model_kind(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace('"balanced_truncation"', '"pade"'))
    line = assert_refused(tmp_path, case, capsys, "[model] kind", "'pade'", "unknown")
    for kind in MODEL_KINDS:
        assert repr(kind) in line


def test_unknown_method(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace('"hinf"', '"lqr"'))
    assert_refused(tmp_path, case, capsys, "[module_controller] method", "'lqr'", "'hinf'")


def test_order_above_environment(tmp_path, capsys):
    case = write_case(tmp_path, GOOD_TOML.replace("order = 2", "order = 5"))
    assert_refused(tmp_path, case, capsys, "[model] order", "5", "4 states")


@pytest.mark.parametrize("order", ["-1", "1.5", '"two"'])
def test_order_not_an_integer(tmp_path, capsys, order):
    case = write_case(tmp_path, GOOD_TOML.replace("order = 2", f"order = {order}"))
    assert_refused(tmp_path, case, capsys, "[model] order", "non-negative integer")


def test_model_needs_environment(tmp_path, capsys):
    text = GOOD_TOML.replace('[environment]\nfile = "environment.npz"\n', "")
    assert_refused(tmp_path, write_case(tmp_path, text), capsys, "[model] kind", "[environment]")


def test_environment_destabilizes_preexisting_network(tmp_path, capsys):
    env = environment_arrays(small_network().environment)
    env["D"] = np.array([[+50.0]])  # pushes node 2 away: positive feedback on θ₂
    line = assert_refused(tmp_path, write_case(tmp_path, env=env), capsys, "[environment] file", "unstable")
    assert "Definition 2.1" in line


def unstabilizable_subsystem() -> dict:
    """An unstable mode (λ = 1) that u cannot reach."""
    return {
        "A": np.array([[1.0, 0.0], [0.0, -1.0]]),
        "B": np.array([[0.0], [1.0]]),
        "L": np.array([[0.0], [1.0]]),
        "W": np.array([[1.0], [1.0]]),
        "Gamma": np.array([[0.0, 1.0]]),
        "S": np.eye(2),
        "C": np.eye(2),
    }


def test_unstabilizable_design_model(tmp_path, capsys):
    text = '[subsystem]\nfile = "subsystem.npz"\n[model]\nkind = "none"\n[module_controller]\nmethod = "hinf"\n'
    case = write_case(tmp_path, text, sub=unstabilizable_subsystem())
    assert_refused(tmp_path, case, capsys, "[module_controller] method", "cannot reach", "G⁺")


def test_unstabilizable_design_model_h2(tmp_path, capsys):
    text = '[subsystem]\nfile = "subsystem.npz"\n[model]\nkind = "none"\n[module_controller]\nmethod = "h2"\n'
    case = write_case(tmp_path, text, sub=unstabilizable_subsystem())
    assert_refused(tmp_path, case, capsys, "[module_controller] method = 'h2'", "not stabilizable")


FILE_METHOD = GOOD_TOML.replace('method = "hinf"\nalpha = 0.2', 'method = "file"\nfile = "khat.npz"')


def test_module_controller_file_wrong_sizes(tmp_path, capsys):
    case = write_case(tmp_path, FILE_METHOD)
    # K̂ must map (ŷ, ŵ) of size 2 + 1 = 3 to u of size 1; give it 2 inputs
    np.savez(tmp_path / "khat.npz", A=-np.eye(1), B=np.ones((1, 2)), C=np.ones((1, 1)), D=np.zeros((1, 2)))
    assert_refused(tmp_path, case, capsys, "[module_controller] file", "khat.npz", "2 + 1 = 3")


def test_module_controller_file_inconsistent_matrices(tmp_path, capsys):
    case = write_case(tmp_path, FILE_METHOD)
    np.savez(tmp_path / "khat.npz", A=-np.eye(2), B=np.ones((1, 3)), C=np.ones((1, 2)), D=np.zeros((1, 3)))
    assert_refused(tmp_path, case, capsys, "khat.npz", "matrix B")


def test_module_controller_file_not_stabilizing(tmp_path, capsys):
    case = write_case(tmp_path, FILE_METHOD)
    np.savez(tmp_path / "khat.npz", A=np.ones((1, 1)), B=np.ones((1, 3)), C=np.ones((1, 1)), D=np.zeros((1, 3)))
    assert_refused(tmp_path, case, capsys, "khat.npz", "does not stabilize")


def test_module_controller_file_missing_key(tmp_path, capsys):
    case = write_case(tmp_path, FILE_METHOD.replace('file = "khat.npz"', ""))
    assert_refused(tmp_path, case, capsys, "[module_controller] file", "missing")


def test_out_is_an_existing_file(tmp_path, capsys):
    case = write_case(tmp_path)
    (tmp_path / "out").write_text("not a folder")
    rc, _, err = run_cli(["design", case, "--out", tmp_path / "out"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1 and "--out" in err and "not a folder" in err
    assert (tmp_path / "out").read_text() == "not a folder"


def test_check_negative_environments(tmp_path, capsys):
    case = write_case(tmp_path)
    rc, _, err = run_cli(["check", case, "--controller", tmp_path / "k.npz", "--environments", "-1"], capsys)
    assert rc == 2 and "--environments" in err and len(err.strip().splitlines()) == 1


def test_check_controller_of_wrong_size(tmp_path, capsys):
    case = write_case(tmp_path)
    np.savez(tmp_path / "k.npz", A=-np.eye(1), B=np.ones((1, 3)), C=np.ones((1, 1)), D=np.zeros((1, 3)))
    rc, _, err = run_cli(["check", case, "--controller", tmp_path / "k.npz", "--environments", "2"], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert "k.npz" in err and "matrix D" in err and "(y, w, v)" in err


def test_check_missing_controller(tmp_path, capsys):
    case = write_case(tmp_path)
    rc, _, err = run_cli(["check", case, "--controller", tmp_path / "none.npz"], capsys)
    assert rc == 2 and "none.npz" in err and "not found" in err and len(err.strip().splitlines()) == 1


def test_errors_are_typed(tmp_path):
    with pytest.raises(InputFileError):
        load_case(tmp_path / "missing.toml")
    with pytest.raises(ConfigError):
        load_case(write_case(tmp_path, GOOD_TOML.replace("order = 2", "order = 9")))
