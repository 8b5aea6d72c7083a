"""Hostile input, round 3 (issue 23): classes 2, 3, 5, 6, 7 and 8 of the issue, through the CLI and the API.

2 no output resolves to one of the run's inputs; 3 one reader of controller files (``feedback_sign`` in the
several-operator check too); 5 every option refused before the work; 6 one exit-code mapping (streams that
cannot be written, NUL characters, negative seeds, ``grid contingencies``); 7 operator names that become file
names; 8 messages.  The earlier rounds are in test_hostile_input.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from case_files import small_case
from retrofit_control import cli

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
GOOD_MODEL = 'kind = "balanced_truncation"\norder = 2'
GOOD_METHOD = 'method = "hinf"\nalpha = 0.2'


def run(argv, capsys) -> tuple[int, str, str]:
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_line_refusal(rc: int, err: str, *words: str, code: int = 2) -> str:
    lines = err.strip().splitlines()
    assert rc == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("retrofit: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def retrofit(*argv, env=None, cwd=None, **kw) -> subprocess.CompletedProcess:
    """The ``retrofit`` command in a subprocess (for streams, encodings and exit codes of the interpreter)."""
    return subprocess.run([sys.executable, "-m", "retrofit_control.cli", *map(str, argv)], capture_output=True,
                          text=True, env={**os.environ, **(env or {})}, cwd=cwd, timeout=600, **kw)


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> tuple[Path, Path]:
    """The small case and its designed controller folder."""
    folder = tmp_path_factory.mktemp("case")
    case = small_case(folder, GOOD_MODEL, GOOD_METHOD)
    assert cli.main(["design", str(case), "--out", str(folder / "out"), "--no-figures"]) == 0
    return case, folder / "out"


@pytest.fixture(scope="module")
def operators(tmp_path_factory) -> tuple[Path, Path]:
    """The three-operator example case (west, east, north) and its designed controllers."""
    folder = tmp_path_factory.mktemp("operators") / "case"
    shutil.copytree(EXAMPLES / "operators", folder)
    out = folder.parent / "design"
    assert cli.main(["design", str(folder / "case.toml"), "--out", str(out), "--no-figures"]) == 0
    return folder / "case.toml", out


def _with_sign(src: Path, dst: Path, sign, *, negate: bool = False) -> Path:
    with np.load(src) as f:
        arrays = dict(f)
    if negate:
        arrays["C"], arrays["D"] = -arrays["C"], -arrays["D"]
    if sign is None:
        arrays.pop("feedback_sign", None)
    else:
        arrays["feedback_sign"] = np.array(sign)
    np.savez(dst, **arrays)
    return dst


# ------------------------------------------------------------------ 3. one reader of controller files
def test_several_operator_check_reads_feedback_sign(operators, tmp_path, capsys):
    case, out = operators
    names = ("west", "east", "north")
    good = [out / f"controller_{n}.npz" for n in names]
    flipped = [_with_sign(out / f"controller_{n}.npz", tmp_path / f"neg_{n}.npz", -1) for n in names]
    negated = [_with_sign(out / f"controller_{n}.npz", tmp_path / f"man_{n}.npz", None, negate=True) for n in names]

    def check(files):
        argv = ["check", case, "--environments", "2"]
        for f in files:
            argv += ["--controller", f]
        return run(argv, capsys)

    rc, outp, _ = check(good)
    assert rc == 0 and "PASS" in outp
    rc_flip, out_flip, _ = check(flipped)  # a -1 file is negated on reading ...
    rc_neg, out_neg, _ = check(negated)  # ... so it is judged as the controller with C, D negated
    assert rc_flip == rc_neg == 1 and "FAIL" in out_flip
    assert out_flip.splitlines()[1:-1] == out_neg.splitlines()[1:-1]  # the same table (file names aside)
    bad = _with_sign(out / "controller_west.npz", tmp_path / "two_west.npz", 2)
    rc, _, err = check([bad, *good[1:]])
    one_line_refusal(rc, err, "two_west.npz", "operator west", "feedback_sign must be +1")
