"""``GRID`` (with ``--dyr``) of every ``retrofit grid`` verb: a case read by ANDES becomes an ``AndesCase``.

These run without ANDES: the case is only named, never loaded.
"""

import pickle
from pathlib import Path

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.files.run_inputs import grid_inputs
from retrofit_control.model.power.andes_case import AndesCase, is_andes_case
from retrofit_control.workflows.grid.andes import grid_source
from retrofit_control.workflows.grid.export import nominal_system


@pytest.mark.parametrize("name", ["kundur.xlsx", "case.JSON", "wecc.raw"])
def test_andes_files_become_cases(name, tmp_path):
    dyr = tmp_path / "case.dyr" if name.endswith(".raw") else None
    src = grid_source(tmp_path / name, dyr)
    assert isinstance(src, AndesCase) and is_andes_case(src)
    assert src.path == tmp_path / name and src.dyr == dyr
    assert src.name == Path(name).stem
    assert pickle.loads(pickle.dumps(src)) == src  # tasks carry it to workers and into the cache key
    assert grid_inputs(tmp_path / name, dyr) == [tmp_path / name, *([dyr] if dyr else [])]
    assert grid_inputs(src) == [tmp_path / name, *([dyr] if dyr else [])]


def test_guilda_grids_are_unchanged():
    assert grid_source("ieee68") == "ieee68"
    assert grid_inputs("ieee68") == []


def test_dyr_with_a_guilda_grid_is_refused():
    with pytest.raises(ConfigError, match=r"--dyr x\.dyr.*drop --dyr"):
        grid_source("ieee68", "x.dyr")


def test_a_dyr_given_later_completes_the_case(tmp_path):
    case = AndesCase(tmp_path / "a.raw")
    assert grid_source(case, tmp_path / "a.dyr").dyr == tmp_path / "a.dyr"


def test_guilda_engine_refuses_an_andes_case_by_name(tmp_path):
    with pytest.raises(ConfigError, match="a case read by ANDES"):
        nominal_system(AndesCase(tmp_path / "k.xlsx"))


def test_export_of_an_andes_case_refuses_an_unknown_anti_windup_before_reading(tmp_path):
    from retrofit_control.workflows.grid.andes import export_andes_case

    with pytest.raises(ConfigError, match=r"--anti-windup 'clamp' is unknown; use one of model_recovery, none"):
        export_andes_case(tmp_path / "never_read.xlsx", 1, tmp_path / "out", limit=0.1, anti_windup="clamp")
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_exported_case_carries_its_checks(tmp_path):
    andes = pytest.importorskip("andes", reason="ANDES (the optional extra) is not installed")
    from retrofit_control.workflows.grid.andes import export_andes_case

    ex = export_andes_case(andes.get_case("kundur/kundur_full.xlsx"), 1, tmp_path / "out")
    assert ex.checks["closure"] <= 1e-9 and ex.checks["input_u"] <= 1e-6 and "load" in ex.checks["seconds"]


def test_andes_case_of_names_the_files(tmp_path):
    from retrofit_control.model.power.andes_reduction import andes_case_of

    case = AndesCase(tmp_path / "a.raw", tmp_path / "a.dyr")
    assert andes_case_of(case) is case
    assert andes_case_of(tmp_path / "k.xlsx") == AndesCase(tmp_path / "k.xlsx")
