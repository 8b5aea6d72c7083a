"""The ANDES export writes ``[grid]`` (the case file's absolute path, the bus) and ``retrofit design`` on it says in
one line of the report that the fault traces of an ANDES case come from ``retrofit grid events``."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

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
