"""``[grid]`` in case files: accepted (a built-in grid, a CSV folder by absolute or relative path, an ANDES case)
and refused with the key and the fix named (unknown key, bad source, a bus without a generator, bad y or dyr).

The generator check is a property: a bus number is accepted exactly when the grid has a machine there.
"""

from __future__ import annotations

import shutil
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.errors import ConfigError
from retrofit_control.files.case import load_case
from retrofit_control.files.grid_table import GridSpec, grid_spec
from retrofit_control.model.power.grid import builtin_grid_folder, load_grid
from retrofit_control.workflows.grid.export import grid_lines

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oscillator"
GRID = load_grid("ieee68")
BUSES = {GRID.generator_bus_number(k) for k in range(GRID.n_generators)}
SUB = load_case(EXAMPLE / "case.toml").subsystem  # 6 measurements y


def _spec(tmp_path: Path, table: str):
    """grid_spec on a table as a case file in ``tmp_path`` would hold it (the reader's own function, no matrices)."""
    return grid_spec(tomllib.loads("[grid]\n" + table + "\n")["grid"], tmp_path / "case.toml", SUB)


def _case(folder: Path, grid: str) -> Path:
    for f in ("subsystem.npz", "environment.npz"):
        if not (folder / f).exists():
            shutil.copy(EXAMPLE / f, folder / f)
    text = (EXAMPLE / "case.toml").read_text()
    p = folder / "case.toml"
    p.write_text(text + "\n" + grid)
    return p


def test_grid_table_of_a_builtin_grid_is_read(tmp_path):
    case = load_case(_case(tmp_path, '[grid]\nsource = "ieee68"\ngenerator = 13\n'))
    assert isinstance(case.grid, GridSpec) and (case.grid.source, case.grid.generator) == ("ieee68", 13)
    assert case.grid.kind == "guilda" and case.grid.y is None and case.grid.dyr is None


def test_a_case_without_grid_has_none(tmp_path):
    assert load_case(_case(tmp_path, "")).grid is None


def test_csv_folder_by_absolute_and_relative_path(tmp_path):
    folder = tmp_path / "grids" / "my68"
    shutil.copytree(builtin_grid_folder("ieee68"), folder)
    sub = tmp_path / "case"
    sub.mkdir()
    for given_path in (str(folder), "../grids/my68"):
        case = load_case(_case(sub, f'[grid]\nsource = "{given_path}"\ngenerator = 15\n'))
        assert Path(case.grid.source) == folder.resolve() and case.grid.generator == 15


def test_export_lines_round_trip_through_the_reader(tmp_path):
    """grid_lines (what grid export writes) gives back the same table through the reader."""
    y = ["delta", "omega", "E", "Vfd", "pss1", "pss2"]  # the example's G has 6 measurements y
    text = "\n".join(grid_lines("ieee68", 16, y=y))
    table = tomllib.loads(text)["grid"]
    spec = grid_spec(table, tmp_path / "case.toml", SUB)
    assert (spec.source, spec.generator, spec.y, spec.kind) == ("ieee68", 16, tuple(y), "guilda")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(bus=st.integers(min_value=-3, max_value=80))
def test_generator_accepted_exactly_at_a_machine_bus(tmp_path, bus):
    table = f'source = "ieee68"\ngenerator = {bus}'
    if bus in BUSES:
        assert _spec(tmp_path, table).generator == bus
    else:
        with pytest.raises(ConfigError, match=r"\[grid\] generator = .*generator buses 1, 2, 3"):
            _spec(tmp_path, table)


@pytest.mark.parametrize(
    ("table", "match"),
    [
        ('source = "ieee68"\ngenerator = 13\nbus = 13', r"unknown key \[grid\] bus"),
        ("generator = 13", r"\[grid\] source is missing; name a built-in grid"),
        ('source = 68\ngenerator = 13', r"\[grid\] source = 68 is not a string"),
        ('source = "ieee68"', r"\[grid\] generator is missing; give the bus number"),
        ('source = "ieee68"\ngenerator = true', r"\[grid\] generator = True"),
        ('source = "ieee68"\ngenerator = "13"', r"\[grid\] generator = '13'"),
        ('source = "ieee68"\ngenerator = 13\ny = ["delta", "speed"]', r"\[grid\] y = .*distinct names of delta"),
        ('source = "ieee68"\ngenerator = 13\ny = ["delta"]', r"\[grid\] y = .*give the 6 machine states"),
        ('source = "ieee68"\ngenerator = 13\ndyr = "x.dyr"', r"\[grid\] dyr: only a PSS/E case read by ANDES"),
    ],
)
def test_bad_grid_tables_are_refused_naming_the_key(tmp_path, table, match):
    with pytest.raises(ConfigError, match=match):
        _spec(tmp_path, table)


def test_the_case_reader_refuses_a_bad_grid_table(tmp_path):
    with pytest.raises(ConfigError, match=r"case.toml: \[grid\] generator = 99: ieee68 has no generator at that bus"):
        load_case(_case(tmp_path, '[grid]\nsource = "ieee68"\ngenerator = 99\n'))


def test_a_csv_folder_that_does_not_load_is_refused_naming_source(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=r"\[grid\] source = 'empty': .*bus.csv: file not found.*or delete \[grid\]"):
        _spec(tmp_path, 'source = "empty"\ngenerator = 1')


def test_andes_case_is_read_without_andes(tmp_path):
    """An ANDES source only has to exist (the reader does not load it: that needs ANDES and seconds)."""
    (tmp_path / "grid.raw").write_text("")
    (tmp_path / "grid.dyr").write_text("")
    g = _spec(tmp_path, 'source = "grid.raw"\ndyr = "grid.dyr"\ngenerator = "idx:GENROU_1"')
    assert g.kind == "andes" and Path(g.source) == (tmp_path / "grid.raw").resolve()
    assert Path(g.dyr) == (tmp_path / "grid.dyr").resolve() and g.generator == "idx:GENROU_1"
    for bad, match in (('generator = "GENROU_1"', r"\[grid\] generator = 'GENROU_1'"),
                       ('generator = 1\ny = ["omega"]', r"\[grid\] y is for a GUILDA grid")):  # fmt: skip
        with pytest.raises(ConfigError, match=match):
            _spec(tmp_path, 'source = "grid.raw"\n' + bad)


def test_a_grid_that_is_not_here_leaves_the_case_loadable(tmp_path):
    """A case copied without its grid (another machine, a moved folder) still loads for check and the linear
    design; the spec says why the grid cannot be read, and design reports the fault traces as not simulated."""
    from retrofit_control.workflows.design_grid import not_simulated

    case = load_case(_case(tmp_path, '[grid]\nsource = "/no/such/grid68"\ngenerator = 13\n'))
    assert case.grid.missing.startswith("[grid] source = '/no/such/grid68': no such folder")
    fault = not_simulated(case).report
    assert fault["simulated"] is False and "no such folder" in fault["note"]
    assert _spec(tmp_path, 'source = "missing.raw"\ngenerator = 1').missing.startswith(
        "[grid] source = 'missing.raw': no such file")
    (tmp_path / "grid.raw").write_text("")
    spec = _spec(tmp_path, 'source = "grid.raw"\ngenerator = 1\ndyr = "none.dyr"')
    assert "dyr = 'none.dyr': no such file" in spec.missing
    assert _spec(tmp_path, 'source = "ieee68"\ngenerator = 13').missing == ""
    with pytest.raises(ConfigError, match=r"\[grid\] generator = 0"):  # a missing grid does not excuse a bad key
        _spec(tmp_path, 'source = "/no/such/grid68"\ngenerator = 0')


def test_ride_through_needs_v0_only_where_abs_v_is_not_measured(tmp_path):
    """``[actuator]`` ride-through: a case read by ANDES (its co-simulation measures abs(V)) loads without
    ``[interface] v0``; the same table with a GUILDA ``[grid]`` is refused, naming the missing v0."""
    (tmp_path / "grid.raw").write_text("")
    act = "[actuator]\nlimit = 0.1\nanti_windup = \"none\"\nride_through_voltage = 0.8\nride_through_hold = 0.3\n"
    case = load_case(_case(tmp_path, act + '[grid]\nsource = "grid.raw"\ngenerator = 1\n'))
    assert case.grid.kind == "andes" and case.actuator.ride_through.voltage == 0.8
    assert case.actuator.ride_through.hold == 0.3
    with pytest.raises(ConfigError, match=r"ride_through_voltage needs \[interface\] v0"):
        load_case(_case(tmp_path, act + '[grid]\nsource = "ieee68"\ngenerator = 13\n'))
