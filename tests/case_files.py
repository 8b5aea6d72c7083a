"""Small case folders for the tests of case files, design and the CLI (shared by tests/system and the unit
tests of files/, workflows/ and reporting/): a four-oscillator chain and its matrices as arrays."""

from __future__ import annotations

from pathlib import Path

import networkx as nx
import numpy as np
import scipy.io

from retrofit_control import cli
from retrofit_control.model.oscillators import oscillator_network

#: [model] and [module_controller] lines of a case that designs.
GOOD_MODEL = 'kind = "balanced_truncation"\norder = 2'
GOOD_METHOD = 'method = "hinf"\nalpha = 0.2'


def run_cli(argv, capsys) -> tuple[int, str, str]:
    """``retrofit argv`` in this process: exit status, stdout, stderr."""
    rc = cli.main([str(a) for a in argv])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def one_line_refusal(rc: int, err: str, *words: str, code: int = 2) -> str:
    """Assert a refusal: exit ``code``, one ``retrofit: ...`` line on stderr containing every word; return it."""
    lines = err.strip().splitlines()
    assert rc == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("retrofit: "), lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def small_case(tmp: Path, model: str, method: str, env: bool = True) -> Path:
    """Write case.toml (with the given [model] and [module_controller] lines), subsystem.npz and, if env,
    environment.mat for :func:`small_network` into tmp; return the case file."""
    net = small_network()
    np.savez(tmp / "subsystem.npz", **subsystem_arrays(net.subsystem))
    scipy.io.savemat(tmp / "environment.mat", environment_arrays(net.environment))
    text = '[subsystem]\nfile = "subsystem.npz"\n'
    if env:
        text += '[environment]\nfile = "environment.mat"\n'
    text += f"[model]\n{model}\n[module_controller]\n{method}\n"
    (tmp / "case.toml").write_text(text)
    return tmp / "case.toml"


def small_network():
    """Four oscillators in a chain: G = nodes 1, 2 (4 states), Ḡ = nodes 3, 4 (4 states)."""
    g = nx.path_graph([1, 2, 3, 4])
    return oscillator_network(g, [1, 2], u_nodes=[1], d_nodes=[1], y_nodes=[1], boundary_nodes=[2])


def subsystem_arrays(G) -> dict:
    return {k: getattr(G, k) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}


def environment_arrays(E) -> dict:
    return {k: getattr(E, k) for k in ("A", "B", "C", "D")}
