"""``retrofit grid export`` writes ``[grid]`` (source, generator, y) after the tables it wrote before, which stay as
they were; the case reader reads it back; a grid given as an object (no file to name) gets no ``[grid]``."""

from __future__ import annotations

import shutil
import tomllib

from retrofit_control.files.case import load_case
from retrofit_control.model.power.grid import builtin_grid_folder
from retrofit_control.workflows.grid.export import export_case, nominal_system


def test_export_of_a_builtin_grid_writes_grid_last_and_the_reader_takes_it(tmp_path):
    ex = export_case("ieee68", 13, tmp_path / "c", y=("delta", "omega", "E"), limit=0.1)
    text = (tmp_path / "c" / "case.toml").read_text()
    doc = tomllib.loads(text)
    assert list(doc) == ["subsystem", "environment", "model", "module_controller", "interface", "actuator", "grid"]
    assert doc["grid"] == {"source": "ieee68", "generator": 13, "y": ["delta", "omega", "E"]}
    before = text[: text.index("\n[grid]")]  # the file without [grid]: what export wrote before, key for key
    assert tomllib.loads(before) == {key: value for key, value in doc.items() if key != "grid"}
    spec = load_case(tmp_path / "c" / "case.toml").grid
    assert (spec.source, spec.generator, spec.y, spec.kind) == ("ieee68", 13, ex.split.y_states, "guilda")


def test_a_csv_folder_is_written_as_its_absolute_path_and_an_object_as_no_grid(tmp_path, monkeypatch):
    shutil.copytree(builtin_grid_folder("ieee68"), tmp_path / "g68")
    monkeypatch.chdir(tmp_path)
    export_case("g68", 15, tmp_path / "c")  # a relative folder
    doc = tomllib.loads((tmp_path / "c" / "case.toml").read_text())
    assert doc["grid"]["source"] == str((tmp_path / "g68").resolve()) and doc["grid"]["generator"] == 15
    export_case(nominal_system("ieee68"), 15, tmp_path / "o")
    assert "grid" not in tomllib.loads((tmp_path / "o" / "case.toml").read_text())
