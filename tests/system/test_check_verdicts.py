"""``retrofit check`` is three-valued: PASS (0), FAIL (1) for a proven-unstable loop, UNDECIDED (4).

A controller file with an appended state at +1 that nothing drives or reads (and a fast state that makes
‖A‖₁ = 2.1e8) is internally unstable: FAIL, with the eigenvalue named.  The same file without the +1 state
passes.  A file whose extra states have eigenvalues exactly on the imaginary axis (charpoly x⁴ + 3x² + 1) is
proven not asymptotically stable by exact arithmetic (FAIL); with the exact path switched off, ball
arithmetic alone cannot place them: UNDECIDED.
"""

import json

import numpy as np
from scipy.linalg import block_diag

from case_files import small_case
from retrofit_control import cli
from retrofit_control.files.case import load_case
from retrofit_control.linalg import flint as rflint
from retrofit_control.workflows.design import design_case


def _write(path, A, B, C, D):
    np.savez(path, A=A, B=B, C=C, D=D)
    return str(path)


def _with_states(K, block):
    k = block.shape[0]
    return (block_diag(K.A, block), np.vstack([K.B, np.zeros((k, K.B.shape[1]))]),
            np.hstack([K.C, np.zeros((K.C.shape[0], k))]), K.D)


def _setup(tmp_path):
    case_file = small_case(tmp_path, 'kind = "static"', 'method = "hinf"\nalpha = 0.01')
    K = design_case(load_case(case_file)).controller.lti
    return case_file, K


def test_check_refuses_a_controller_with_a_hidden_unstable_state(tmp_path, capsys):
    case_file, K = _setup(tmp_path)
    bad = _write(tmp_path / "bad.npz", *_with_states(K, np.diag([1.0, -2.1e8])))
    good = _write(tmp_path / "good.npz", *_with_states(K, np.diag([-2.1e8])))
    base = ["check", str(case_file), "--environments", "3", "--seed", "1"]
    capsys.readouterr()
    rc = cli.main([*base, "--controller", bad, "--json", str(tmp_path / "bad.json")])
    out = capsys.readouterr().out
    assert rc == 1, out
    assert "FAIL" in out and "unstable" in out and "1+0j" in out
    doc = json.loads((tmp_path / "bad.json").read_text())
    assert doc["verdict"] == "fail" and doc["unstable"] == doc["environments"] == 4
    assert all(r["verdict"] == "unstable" and r["stable"] is False for r in doc["rows"])
    assert all(f["verdict"] == "unstable" and f["reason"] for f in doc["families"].values())
    rc = cli.main([*base, "--controller", good, "--json", str(tmp_path / "good.json")])
    out = capsys.readouterr().out
    assert rc == 0, out
    doc = json.loads((tmp_path / "good.json").read_text())
    assert doc["verdict"] == "pass" and doc["undecided"] == 0 and doc["passed"] is True


def test_check_axis_eigenvalues_fail_exactly_or_are_undecided(tmp_path, capsys, monkeypatch):
    case_file, K = _setup(tmp_path)
    axis = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -3, 0]], dtype=float)
    f = _write(tmp_path / "axis.npz", *_with_states(K, axis))
    base = ["check", str(case_file), "--environments", "1", "--controller", f]
    capsys.readouterr()
    rc = cli.main(base)
    out = capsys.readouterr().out
    assert rc == 1 and "imaginary axis" in out, out
    monkeypatch.setattr(rflint, "EXACT_LIMIT", 0)  # ball arithmetic only
    rc = cli.main([*base, "--json", str(tmp_path / "u.json")])
    out = capsys.readouterr().out
    assert rc == 4, out
    assert "UNDECIDED" in out
    doc = json.loads((tmp_path / "u.json").read_text())
    assert doc["verdict"] == "undecided" and doc["undecided"] == 2 and doc["destabilized"] == 0
    assert all(r["verdict"] == "undecided" and "contains 0" in r["reason"] for r in doc["rows"])
