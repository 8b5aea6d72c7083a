"""GUILDA's own linearization of the IEEE 68-bus system (``get_sys_IEEE68bus.mat``), the reference of the tests.

The file is not shipped in the package.  It is looked up in ``$RETROFIT_IEEE68_REFERENCE`` (a folder or
the file itself) and otherwise in ``shared/data/ieee68/`` beside the repository checkout
(``<repo>/../shared/data/ieee68``), where the project's CI lays it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

#: Environment variable naming the folder (or the file) of the reference linearization.
REFERENCE_ENV = "RETROFIT_IEEE68_REFERENCE"
REFERENCE_FILE = "get_sys_IEEE68bus.mat"


def reference_file() -> Path | None:
    """The path of ``get_sys_IEEE68bus.mat``, or ``None`` when it cannot be found (see module docstring)."""
    env = os.environ.get(REFERENCE_ENV)
    candidates = []
    if env:
        p = Path(env)
        candidates.append(p if p.suffix == ".mat" else p / REFERENCE_FILE)
    repo = Path(__file__).resolve().parents[4]  # src/retrofit_control/model/power/ → the checkout
    candidates.append(repo.parent / "shared" / "data" / "ieee68" / REFERENCE_FILE)
    for c in candidates:
        if c.is_file():
            return c
    return None


def reference_why_missing() -> str:
    """A sentence saying where the reference was looked for (for a test's skip reason)."""
    env = os.environ.get(REFERENCE_ENV)
    repo = Path(__file__).resolve().parents[4]
    where = f"${REFERENCE_ENV} = {env!r} and " if env else f"${REFERENCE_ENV} (unset) and "
    return f"{REFERENCE_FILE} not found: looked in {where}{repo.parent / 'shared' / 'data' / 'ieee68'}"


def load_reference() -> dict[str, np.ndarray] | None:
    """``A_past`` (112 × 112), ``B_past``, ``C_past``, ``D_past`` of the reference file, or ``None``."""
    path = reference_file()
    if path is None:
        return None
    import scipy.io

    m = scipy.io.loadmat(path)
    return {k: np.asarray(m[k], dtype=float) for k in ("A_past", "B_past", "C_past", "D_past")}


__all__ = ["REFERENCE_ENV", "REFERENCE_FILE", "load_reference", "reference_file", "reference_why_missing"]
