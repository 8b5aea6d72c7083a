"""Start-up of ``retrofit design``: importing the design path (the command line with every verb registered,
the case file reader, the design workflow and its report writer) loads none of the heavy libraries the
design does not need before it runs: python-control (and with it matplotlib and scipy.signal), slycot
(loaded on the first SLICOT call, :mod:`retrofit_control.linalg.slicot`) and networkx (grid studies).

Each check runs in a fresh interpreter (a subprocess), so that what other tests imported does not count.
"""

from __future__ import annotations

import json
import subprocess
import sys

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
HEAVY = ("control", "slycot", "scipy.signal", "networkx", "matplotlib")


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
        ("import control", ["control", "slycot", "scipy.signal", "matplotlib"]),
    ],
)
def test_the_check_sees_a_heavy_import(statements, expected):
    """The check can fail: the first SLICOT call loads slycot, importing python-control loads it with
    scipy.signal and matplotlib (and slycot)."""
    assert loaded_after(("retrofit_control.linalg.slicot",), statements) == expected
