"""``retrofit check`` on a case with [[operator]] tables runs on the study runner: --cache reads the chunks of
rests back and --jobs gives the serial rows (both were refused before)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retrofit_control import cli
from retrofit_control.model.multi_oscillators import operators_network

CASE = """
[rest]
file = "rest.npz"

[[operator]]
name = "west"
subsystem = "west.npz"
[operator.model]
kind = "none"

[[operator]]
name = "east"
subsystem = "east.npz"
[operator.model]
kind = "none"
"""


@pytest.mark.slow
def test_cache_and_jobs_on_a_multi_operator_check(tmp_path, capsys):
    net = operators_network(4.0, 2, rows=3, cols=3)
    for name, G in zip(net.names, net.subsystems):
        np.savez(tmp_path / f"{name}.npz", A=G.A, B=G.B, L=G.L, W=G.W, Gamma=G.Gamma, S=G.S, C=G.C)
    np.savez(tmp_path / "rest.npz", A=net.rest.A, B=net.rest.B, C=net.rest.C, D=net.rest.D)
    (tmp_path / "case.toml").write_text(CASE, encoding="utf-8")
    assert cli.main(["design", str(tmp_path / "case.toml"), "--out", str(tmp_path / "out")]) == 0
    ks = [str(tmp_path / "out" / f"controller_{n}.npz") for n in ("west", "east")]
    base = ["check", str(tmp_path / "case.toml"), "--controllers", *ks, "--environments", "6", "--subsets"]
    outs = []
    for extra in (["--cache", str(tmp_path / "cache")], ["--cache", str(tmp_path / "cache")], ["--jobs", "2"]):
        capsys.readouterr()
        js = tmp_path / f"c{len(outs)}.json"
        assert cli.main([*base, *extra, "--json", str(js)]) == 0
        outs.append((capsys.readouterr().out, json.loads(js.read_text())))
    assert "0 chunks of environments read back, 2 computed" in outs[0][0]
    assert "2 chunks of environments read back, 0 computed" in outs[1][0]
    assert outs[0][1]["rows"] == outs[1][1]["rows"] == outs[2][1]["rows"]
    assert outs[0][1]["environments"] == 7 * 3  # the given rest and 6 random ones, three controller sets each
