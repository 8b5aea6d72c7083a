"""Start-up of ``retrofit design``: importing the design path (the command line with every verb registered,
the case file reader, the design workflow and its report writer) loads none of the heavy libraries the
design does not need before it runs: python-control (and with it matplotlib and scipy.signal), slycot
(loaded on the first SLICOT call, :mod:`retrofit_control.linalg.slicot`), networkx (grid studies) and
scipy.optimize (with scipy.sparse and scipy.special: 0.18 s of a design's start-up when the H∞ γ iteration took
Brent's method from it).

Each check runs in a fresh interpreter (a subprocess), so that what other tests imported does not count.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

#: What ``retrofit design`` imports before it reads the case file.
DESIGN_PATH = (
    "retrofit_control.cli",
    "retrofit_control.cli.design",
    "retrofit_control.files.case",
    "retrofit_control.files.multi_case",
    "retrofit_control.files.run_inputs",
    "retrofit_control.files.atomic",
    "retrofit_control.workflows.design",
    "retrofit_control.reporting.design_report",
)
#: Heavy libraries the design path must not import (loaded only inside the functions that use them).
HEAVY = ("control", "slycot", "scipy.signal", "networkx", "matplotlib", "scipy.optimize")


def loaded_after(modules: tuple[str, ...], statements: str = "") -> list[str]:
    """The :data:`HEAVY` libraries in ``sys.modules`` of a fresh interpreter after importing ``modules``.

    Parameters
    ----------
    modules : tuple of str
        Dotted module names, imported in order.
    statements : str
        Python code run after the imports (e.g. building the parser of every verb).

    Returns
    -------
    list of str
        The heavy libraries that were imported, in :data:`HEAVY`'s order.
    """
    code = "\n".join(
        ["import importlib, json, sys"]
        + [f"importlib.import_module({m!r})" for m in modules]
        + [statements, f"print(json.dumps([h for h in {list(HEAVY)!r} if h in sys.modules]))"]
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_the_design_path_imports_no_heavy_library():
    parser = "from retrofit_control.cli import build_parser\nbuild_parser().parse_args(['design', 'c.toml', '--out', 'o'])"
    assert loaded_after(DESIGN_PATH, parser) == []


@pytest.mark.parametrize(
    ("statements", "expected"),
    [
        ("import retrofit_control.linalg.slicot as s\ns._slycot()", ["slycot"]),
        ("import control", ["control", "slycot", "scipy.signal", "matplotlib", "scipy.optimize"]),
        ("import scipy.optimize", ["scipy.optimize"]),
    ],
)
def test_the_check_sees_a_heavy_import(statements, expected):
    """The check can fail: the first SLICOT call loads slycot, importing python-control loads it with
    scipy.signal, matplotlib and scipy.optimize (and slycot)."""
    assert loaded_after(("retrofit_control.linalg.slicot",), statements) == expected


ROOT = Path(__file__).resolve().parents[2]

#: A real design in a fresh interpreter (the console script's code path), then what it imported; then
#: python-control imported and the design's controllers used as StateSpace objects, against the same controllers
#: made after the import (their pickles: rebuilt from the constructor arguments, so made eagerly).
DESIGN = """
import json, pickle, sys
{pre}from retrofit_control.cli import main
assert main(["design", {case!r}, "--out", {out!r}, "--no-figures"]) == 0
report = {{"loaded": [h for h in {heavy!r} if h in sys.modules]}}
if {api!r}:
    from retrofit_control.files.case import load_case
    from retrofit_control.workflows.design import design_case

    d = design_case(load_case({case!r}))
    report["loaded_after_api"] = [h for h in {heavy!r} if h in sys.modules]
    Ks = [d.controller, d.simple, d.module_controller]
    report["lazy"] = [type(K).__mro__[1].__name__ == "ControllerSystem" for K in Ks]
    import control, numpy as np

    eager = [pickle.loads(pickle.dumps(K)) for K in Ks]
    G = control.ss(-np.eye(2), np.ones((2, Ks[0].noutputs)), np.ones((Ks[0].ninputs, 2)), 0)
    loops = [(control.feedback(K, G, sign=1), control.feedback(E, G, sign=1)) for K, E in zip(Ks[:2], eager[:2])]
    report["same"] = [
        isinstance(K, control.StateSpace) and repr(K) == repr(E) and np.array_equal(K.A, E.A)
        and K.nstates == E.nstates and all(np.array_equal(getattr(a, m), getattr(b, m)) for m in "ABCD")
        and np.allclose(control.evalfr(K, 0.5j), control.evalfr(E, 0.5j), rtol=1e-12, atol=1e-12)
        for K, E, (a, b) in zip(Ks[:2], eager[:2], loops)]
print(json.dumps(report))
"""


def run_design(case: Path, out: Path, pre: str = "", api: bool = False) -> dict:
    """:data:`DESIGN` in a fresh interpreter: its JSON line.

    Parameters
    ----------
    case : pathlib.Path
        The case file.
    out : pathlib.Path
        The output folder.
    pre : str
        Statements run first (e.g. ``import control``: the eager path).
    api : bool
        Also design the case through the API and use its controllers with python-control (one subsystem only).

    Returns
    -------
    dict
    """
    code = DESIGN.format(pre=pre, case=str(case), out=str(out), heavy=list(HEAVY), api=api)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_a_design_imports_no_heavy_library_but_slycot(tmp_path):
    """``retrofit design examples/oscillator/case.toml --no-figures`` runs without python-control, scipy.signal,
    networkx, matplotlib and scipy.optimize (slycot: the SLICOT calls); the check can fail (it sees python-control imported
    first, below)."""
    assert run_design(ROOT / "examples" / "oscillator" / "case.toml", tmp_path / "out")["loaded"] == ["slycot"]


@pytest.mark.slow
def test_the_controllers_of_a_lazy_design_are_statespace_objects(tmp_path):
    """The design's controllers, made lazily, are the StateSpace objects the eager path makes once python-control
    is imported: isinstance, repr, A, nstates, a feedback loop with a plant, evalfr."""
    r = run_design(ROOT / "examples" / "oscillator" / "case.toml", tmp_path / "out", api=True)
    assert r["loaded"] == ["slycot"] and r["loaded_after_api"] == ["slycot"]
    assert r["lazy"] == [True, True, True]
    assert r["same"] == [True, True]


def _numbers_equal(a, b, path: str = "") -> list[str]:
    """Where two JSON documents differ: numbers beyond a relative 1e-9 (abs 1e-12), anything else not equal;
    keys naming seconds or timing are left out (they differ from run to run)."""
    if isinstance(a, dict) and isinstance(b, dict):
        keys = {k for k in a.keys() | b.keys() if "seconds" not in k and "timing" not in k}
        return [d for k in sorted(keys) for d in (_numbers_equal(a.get(k), b.get(k), f"{path}/{k}") if k in a and k in b
                                                   else [f"{path}/{k}: only in one"])]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [d for i, (p, q) in enumerate(zip(a, b)) for d in _numbers_equal(p, q, f"{path}[{i}]")]
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool) and not isinstance(b, bool):
        ok = a == b or (math.isnan(a) and math.isnan(b)) or abs(a - b) <= 1e-12 + 1e-9 * max(abs(a), abs(b))
        return [] if ok else [f"{path}: {a!r} != {b!r}"]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


@pytest.mark.slow
@pytest.mark.parametrize("case", ["oscillator/case.toml", "chain/case.toml", "operators/case.toml"])
def test_a_lazy_design_writes_what_the_eager_one_writes(case, tmp_path):
    """The same case designed without python-control (lazy controllers) and with it imported first (eager):
    the same report.json (to 1e-9, seconds left out) and the same controller files (every array equal)."""
    lazy, eager = tmp_path / "lazy", tmp_path / "eager"
    r = run_design(ROOT / "examples" / case, lazy)
    assert "control" not in r["loaded"]
    assert "control" in run_design(ROOT / "examples" / case, eager, pre="import control\n")["loaded"]
    a, b = (json.loads((d / "report.json").read_text(encoding="utf-8")) for d in (lazy, eager))
    assert _numbers_equal(a, b) == []
    npz = sorted(p.name for p in lazy.glob("*.npz"))
    assert npz and npz == sorted(p.name for p in eager.glob("*.npz"))
    for name in npz:
        x, y = np.load(lazy / name), np.load(eager / name)
        assert sorted(x.files) == sorted(y.files)
        for k in x.files:
            np.testing.assert_array_equal(x[k], y[k], err_msg=f"{name}:{k}")


def test_the_check_of_numbers_can_fail():
    diff = _numbers_equal({"a": [1.0, 2.0], "seconds": 1}, {"a": [1.0, 2.0 + 1e-8], "seconds": 2})
    assert diff == ["/a[1]: 2.0 != 2.00000001"]
    assert _numbers_equal({"a": 1, "b": "x"}, {"a": 1, "b": "y", "c": 0}) == ["/b: 'x' != 'y'", "/c: only in one"]


def test_installable_keeps_the_grid_defaults():
    """workflows.installable keeps the order study's defaults as numbers (so that importing it imports no grid
    study): they are the grid studies' own."""
    import inspect

    from retrofit_control.workflows import installable
    from retrofit_control.workflows.grid.contingencies import DEFAULT_LOAD_STEP
    from retrofit_control.workflows.grid.export import GRID_ALPHA, GRID_MODEL, GRID_ORDER

    assert inspect.signature(installable.order_study).parameters["load_step"].default == DEFAULT_LOAD_STEP
    grid = inspect.signature(installable.grid_order_study).parameters
    assert (grid["model"].default, grid["order"].default, grid["alpha"].default) == (GRID_MODEL, GRID_ORDER, GRID_ALPHA)
