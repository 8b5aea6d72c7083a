"""The ANDES export writes ``[grid]`` (the case file's absolute path, the bus); ``retrofit design`` on it says in
one line of the report that the fault traces come from ``retrofit grid events`` or ``--fault``, and with ``--fault``
runs ANDES's own simulation with the controllers behind the limit (shortened to 2 s here)."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from retrofit_control.cli import main
from retrofit_control.workflows.design_grid import ANDES_NOTE


@pytest.mark.slow
def test_andes_export_writes_grid_and_design_names_grid_events(tmp_path):
    andes = pytest.importorskip("andes")
    source = andes.get_case("kundur/kundur_full.xlsx")
    case = tmp_path / "case"
    assert main(["grid", "export", source, "--generator", "1", "--out", str(case)]) == 0
    doc = tomllib.loads((case / "case.toml").read_text())
    assert doc["grid"] == {"source": str(Path(source).resolve()), "generator": 1}
    assert main(["design", str(case / "case.toml"), "--out", str(tmp_path / "d"), "--no-figures"]) == 0
    rep = json.loads((tmp_path / "d" / "report.json").read_text())
    assert rep["fault"]["simulated"] is False and rep["fault"]["note"] == ANDES_NOTE
    assert not (tmp_path / "d" / "fault.npz").exists()
    md = (tmp_path / "d" / "report.md").read_text()
    assert f"generator 1: {ANDES_NOTE}." in md


@pytest.mark.slow
def test_andes_design_with_fault_runs_the_cosimulation_behind_the_limit(tmp_path, monkeypatch):
    andes = pytest.importorskip("andes")
    monkeypatch.setattr("retrofit_control.workflows.design_grid.ANDES_FAULT_T_END", 2.0)
    case = tmp_path / "case"
    assert main(["grid", "export", andes.get_case("kundur/kundur_full.xlsx"), "--generator", "1", "--limit", "0.05",
                 "--out", str(case)]) == 0  # fmt: skip
    assert main(["design", str(case / "case.toml"), "--out", str(tmp_path / "d"), "--no-figures", "--fault"]) == 0
    f = json.loads((tmp_path / "d" / "report.json").read_text())["fault"]
    assert f["simulated"] and f["limit"] == 0.05 and f["t_end"] == 2.0 and f["engine"].startswith("ANDES")
    tr = dict(np.load(tmp_path / "d" / "fault.npz"))
    assert tr["t"][-1] == pytest.approx(2.0) and set(f["runs"]) == {"none", "retrofit", "simple"}
    for name in ("retrofit", "simple"):
        assert np.max(np.abs(tr[f"u_applied_{name}"])) <= 0.05 * (1 + 1e-12)
        np.testing.assert_array_equal(tr[f"u_applied_{name}"], np.clip(tr[f"u_raw_{name}"], -0.05, 0.05))
        assert f["runs"][name]["peak_omega_k"] == pytest.approx(np.max(np.abs(tr[f"omega_{name}"])), rel=1e-12)
    assert np.all(tr["u_applied_none"] == 0)
