"""``retrofit grid modes``: the small-signal tables against an independent eigendecomposition, the cascade
(Theorem 3.2: the retrofit loop keeps the grid's modes), the files and the refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retrofit_control.cli import main
from retrofit_control.model.interconnect import loop_matrices
from retrofit_control.workflows.grid.export import grid_split
from retrofit_control.workflows.grid.modes import grid_modes


@pytest.fixture(scope="module")
def results():
    return grid_modes("ieee68", 13, n_modes=6, band_hz=(0.1, 1.0))


def test_no_control_table_is_the_grid_spectrum(results):
    split = grid_split("ieee68", 13)
    lam = np.linalg.eigvals(loop_matrices(split.subsystem, split.environment))
    osc = lam[(lam.imag > 2 * np.pi * 0.1) & (lam.imag < 2 * np.pi * 1.0)]
    zeta = np.sort(-osc.real / np.abs(osc))[:6]
    got = [r["damping"] for r in results["loops"]["no control"]]
    assert np.allclose(got, zeta, rtol=1e-8)


def test_retrofit_loop_keeps_every_mode_of_the_grid_and_the_simple_one_does_not(results):
    kept = results["preexisting_kept"]
    assert kept["retrofit"] < 1e-8 and kept["simple"] > 1e-3
    for rows in results["loops"].values():
        for r in rows:
            assert sum(r["share"].values()) == pytest.approx(1.0, abs=1e-9)
            assert 0.1 <= r["frequency_hz"] <= 1.0


def test_cli_writes_the_report_and_refuses_bad_options(tmp_path, capsys):
    out = tmp_path / "modes"
    assert main(["grid", "modes", "ieee68", "--generator", "13", "--modes", "3", "--out", str(out), "--no-figures"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["report.md", "results.json"]
    data = json.loads((out / "results.json").read_text())
    assert len(data["loops"]["no control"]) == 3 and "retrofit" in data["loops"]
    assert "Cascade (Theorem 3.2)" in (out / "report.md").read_text()
    capsys.readouterr()
    for argv in (["--band", "1", "0.5"], ["--modes", "0"], ["--generator", "99"]):
        base = ["grid", "modes", "ieee68", "--generator", "13", "--out", str(tmp_path / "x")]
        if argv[0] == "--generator":
            base[4] = argv[1]
            argv = []
        assert main(base + argv) == 2
        assert not (tmp_path / "x").exists()
    ctrl = tmp_path / "K.npz"
    ctrl.write_bytes(b"")
    assert main(["grid", "modes", "ieee68", "--generator", "13", "--controller", str(ctrl), "--out", str(ctrl)]) == 2


def test_an_andes_idx_needs_a_case_read_by_andes():
    from retrofit_control.errors import ConfigError
    from retrofit_control.workflows.grid.modes import ModesConfig

    with pytest.raises(ConfigError, match="needs a case read by ANDES"):
        ModesConfig("ieee68", "idx:GENROU_2")
    assert ModesConfig("case.xlsx", "idx:GENROU_2").generator == "idx:GENROU_2"
