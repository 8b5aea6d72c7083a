"""``retrofit design`` on a case with ``[grid]``: the grid study's fault with no control, K and the simple controller.

Fast: a ``[grid]`` that does not name the case's split is refused, a design without the simulation says how to get
it, a case without ``[grid]`` gets no ``fault`` key, an ANDES case gets its one-line note.  Slow (a 68-bus export and
three 20 s nonlinear runs): the written ``fault.npz`` equals a direct call of the simulation on the scenario named in
``report.json`` with an independently designed controller, the applied u respects the ``[actuator]`` limit, and the
report's numbers are those of the traces.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from retrofit_control.cli import main
from retrofit_control.errors import ConfigError
from retrofit_control.files.case import load_case
from retrofit_control.reporting.design_report import write_design
from retrofit_control.workflows.design import design_case
from retrofit_control.workflows.design_grid import ANDES_NOTE, NOT_SIMULATED

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oscillator"


def _example_case(folder: Path, grid: str) -> Path:
    for f in ("subsystem.npz", "environment.npz"):
        shutil.copy(EXAMPLE / f, folder / f)
    p = folder / "case.toml"
    p.write_text((EXAMPLE / "case.toml").read_text() + "\n" + grid)
    return p


def test_a_grid_that_is_not_the_case_split_is_refused(tmp_path):
    case = load_case(_example_case(tmp_path, '[grid]\nsource = "ieee68"\ngenerator = 13\ny = ["delta", "omega", "E", '
                                              '"Vfd", "pss1", "pss2"]\n'))  # fmt: skip
    with pytest.raises(ConfigError, match=r"case.toml: \[grid\] \(source = 'ieee68', generator = 13\): the subsystem's "
                                          r"sizes .* or delete \[grid\]"):  # fmt: skip
        design_case(case, fault=True)


def test_without_the_simulation_the_report_says_how_to_get_it(tmp_path):
    case = load_case(_example_case(tmp_path, '[grid]\nsource = "ieee68"\ngenerator = 13\n'))
    result = design_case(case)  # fault=False: the oscillator's G is not checked against the grid
    out = write_design(result, tmp_path / "d", figures=False)
    rep = json.loads((out / "report.json").read_text())
    assert rep["fault"] == {"grid": "ieee68", "generator_bus": 13, "simulated": False, "note": NOT_SIMULATED}
    assert not (out / "fault.npz").exists()
    assert f"`[grid]` ieee68, generator 13: {NOT_SIMULATED}." in (out / "report.md").read_text()


def test_a_case_without_grid_has_no_fault_key(tmp_path):
    result = design_case(load_case(_example_case(tmp_path, "")), fault=True)
    assert result.fault is None and "fault" not in result.report()


def test_an_andes_case_without_the_simulation_gets_the_note_of_grid_events(tmp_path):
    (tmp_path / "kundur.xlsx").write_text("")
    case = load_case(_example_case(tmp_path, '[grid]\nsource = "kundur.xlsx"\ngenerator = 1\n'))
    result = design_case(case)  # without fault=True nothing is loaded or simulated
    out = write_design(result, tmp_path / "d", figures=False)
    rep = json.loads((out / "report.json").read_text())
    assert rep["fault"]["simulated"] is False and rep["fault"]["note"] == ANDES_NOTE
    assert "retrofit grid events" in (out / "report.md").read_text()


@pytest.mark.slow
def test_design_on_a_68_bus_case_writes_the_fault_traces_of_a_direct_simulation(tmp_path):
    from retrofit_control.analysis.grid_simulation import FaultScenario, simulate_fault
    from retrofit_control.workflows.grid.events.config import ATOL, MAX_EVALUATIONS, RTOL
    from retrofit_control.workflows.grid.export import nominal_system

    case_dir, out = tmp_path / "case", tmp_path / "design"
    assert main(["grid", "export", "ieee68", "--generator", "13", "--model", "grounded", "--limit", "0.1",
                 "--ride-through", "0.8,0.3", "--out", str(case_dir)]) == 0  # fmt: skip
    assert main(["design", str(case_dir / "case.toml"), "--out", str(out)]) == 0
    assert (out / "fault.png").stat().st_size > 0 and (out / "fault.pdf").exists()
    rep = json.loads((out / "report.json").read_text())["fault"]
    assert rep["simulated"] and rep["limit"] == 0.1 and rep["anti_windup"] == "model_recovery"
    assert rep["ride_through"] == {"voltage": 0.8, "hold": 0.3} and rep["interface"] == "polar"
    tr = dict(np.load(out / "fault.npz"))

    # the same scenario and controllers, computed here: the scenario from the names in report.json, K from a
    # design of its own (no fault), the simulation called directly
    ps = nominal_system("ieee68")
    grid = ps.grid
    bus = list(grid.bus_numbers).index(rep["fault_bus"])
    trip = next(i for i in range(grid.n_branches) if grid.branch_label(i) == rep["tripped"])
    sc = FaultScenario(bus=bus, trip=trip, t_fault=rep["t_fault"], t_clear=rep["t_clear"], t_end=rep["t_end"])
    k = [grid.generator_bus_number(j) for j in range(grid.n_generators)].index(13)
    result = design_case(load_case(case_dir / "case.toml"))
    kw = {"rtol": RTOL, "atol": ATOL, "max_evaluations": MAX_EVALUATIONS}
    direct = {
        "none": simulate_fault(ps, sc, **kw),
        "retrofit": simulate_fault(ps, sc, controller=result.saturated, generator=k, interface="polar", **kw),
        "simple": simulate_fault(ps, sc, controller=result.simple.lti, generator=k, u_limit=0.1, interface="polar",
                                 **kw),  # fmt: skip
    }
    for name, r in direct.items():
        np.testing.assert_allclose(tr["t"], r.t, rtol=0, atol=1e-12)
        for key, ref in (("omega", r.omega[:, k]), ("u_raw", r.u_raw), ("u_applied", r.u), ("efd", r.efd[:, k]),
                         ("vabs", r.vabs[:, k])):  # fmt: skip
            np.testing.assert_allclose(tr[f"{key}_{name}"], ref, rtol=1e-7, atol=1e-10 * max(1.0, np.max(np.abs(ref))))

    # the limit: never exceeded; the simple controller's u is its clipped command; the retrofit u is its clipped
    # command or 0 during the ride-through hold
    for name in ("retrofit", "simple"):
        assert np.max(np.abs(tr[f"u_applied_{name}"])) <= 0.1 * (1 + 1e-12)
    np.testing.assert_array_equal(tr["u_applied_simple"], np.clip(tr["u_raw_simple"], -0.1, 0.1))
    held = direct["retrofit"].held
    assert held.any()  # abs(V13) falls below 0.8 p.u. during the fault
    np.testing.assert_array_equal(tr["u_applied_retrofit"][held], 0.0)
    np.testing.assert_array_equal(tr["u_applied_retrofit"][~held], np.clip(tr["u_raw_retrofit"][~held], -0.1, 0.1))

    # report.json's numbers are the traces': peak, ∫Δω², largest u, the limit hit, no harm by every machine's peak
    dt = float(tr["t"][1] - tr["t"][0])
    base = np.max(np.abs(tr["omega_all_none"]), axis=0)
    for name in ("none", "retrofit", "simple"):
        m = rep["runs"][name]
        assert m["peak_omega_k"] == pytest.approx(np.max(np.abs(tr[f"omega_{name}"])), rel=1e-12)
        assert m["energy_omega_k"] == pytest.approx(np.sum(tr[f"omega_{name}"] ** 2) * dt, rel=1e-12)
        if name == "none":
            continue
        assert m["max_u_raw"] == pytest.approx(np.max(np.abs(tr[f"u_raw_{name}"])), rel=1e-12)
        assert m["limit_hit"] == bool(np.any(np.abs(tr[f"u_applied_{name}"]) >= 0.1 * (1 - 1e-12)))  # clipped, not held
        ratio = np.max(np.abs(tr[f"omega_all_{name}"]), axis=0) / base
        assert m["worst_peak_ratio"] == pytest.approx(np.max(ratio), rel=1e-12)
        assert m["no_harm"] == bool(np.max(ratio) <= 1.01 and m["offset_ok"] and m["drift_ok"])
    assert rep["no_harm"] == rep["runs"]["retrofit"]["no_harm"]
    md = (out / "report.md").read_text()
    assert "## Fault at the grid" in md and "![fault](fault.png)" in md


def test_the_command_line_simulates_unless_no_figures_or_no_fault(tmp_path, capsys):
    """--no-figures skips the simulation (the report says so), --fault asks for it (here refused: the example's G
    is not the grid's split, exit 2 naming [grid])."""
    p = _example_case(tmp_path, '[grid]\nsource = "ieee68"\ngenerator = 13\n')
    assert main(["design", str(p), "--out", str(tmp_path / "a"), "--no-figures"]) == 0
    assert f"fault: {NOT_SIMULATED}" in capsys.readouterr().out
    assert main(["design", str(p), "--out", str(tmp_path / "b"), "--no-figures", "--fault"]) == 2
    assert "[grid] (source = 'ieee68', generator = 13): the subsystem's sizes" in capsys.readouterr().err


@pytest.mark.slow
def test_design_on_an_andes_case_runs_the_saturated_controller_in_andes(tmp_path):
    """A case read by ANDES with ``[actuator]`` (model-recovery anti-windup, ride-through; no [interface] v0, which
    ANDES's polar v does not need): ``retrofit design --fault`` runs K as the saturated controller in ANDES's
    simulation — the retrofit trace equals a co-simulation of the design's own saturated form (Tustin,
    :func:`~retrofit_control.model.power.saturated_form.tustin_form`) run here, u is held at 0 while abs(V) < 0.8 and
    is the clipped command otherwise, and the limit is never exceeded."""
    andes = pytest.importorskip("andes", reason="ANDES (the optional extra) is not installed")
    from retrofit_control.model.power.andes_cosim import AndesFault, andes_stepper, cosimulate_form, measurement_map
    from retrofit_control.model.power.andes_reduction import AndesCase
    from retrofit_control.model.power.saturated_form import tustin_form
    from retrofit_control.workflows.design_grid import ANDES_FAULT_T_END
    from retrofit_control.workflows.grid.andes import andes_split
    from retrofit_control.workflows.grid.events.andes import SAMPLE_TIME

    source = andes.get_case("kundur/kundur_full.xlsx")
    case_dir, out = tmp_path / "case", tmp_path / "design"
    assert main(["grid", "export", source, "--generator", "1", "--model", "grounded", "--limit", "0.1",
                 "--ride-through", "0.8,0.3", "--out", str(case_dir)]) == 0  # fmt: skip
    assert main(["design", str(case_dir / "case.toml"), "--out", str(out), "--fault", "--no-figures"]) == 0
    rep = json.loads((out / "report.json").read_text())["fault"]
    assert rep["simulated"] and rep["limit"] == 0.1 and rep["anti_windup"] == "model_recovery"
    assert rep["ride_through"] == {"voltage": 0.8, "hold": 0.3}
    tr = dict(np.load(out / "fault.npz"))
    u, raw, vabs = tr["u_applied_retrofit"], tr["u_raw_retrofit"], tr["vabs_retrofit"]
    assert np.max(np.abs(u)) <= 0.1 * (1 + 1e-12) and np.max(np.abs(raw)) > 0.1  # saturates
    assert np.any(vabs < 0.8)
    np.testing.assert_array_equal(u[vabs < 0.8], 0.0)
    free = u != 0.0
    np.testing.assert_allclose(u[free], np.clip(raw[free], -0.1, 0.1), rtol=0, atol=1e-15)

    # the same fault, K's saturated form built here from a design of its own
    S = design_case(load_case(case_dir / "case.toml")).saturated
    form = tustin_form(S.F, S.G_m, S.G_delta, S.H, S.J, SAMPLE_TIME, limit=0.1, voltage=0.8, hold=0.3)
    src = AndesCase(source)
    split, _ = andes_split(src, 1)
    stepper = andes_stepper(src, faults=[AndesFault(rep["fault_bus"], rep["t_fault"], rep["t_clear"])],
                            tstep=SAMPLE_TIME)  # fmt: skip
    r = cosimulate_form(stepper, measurement_map(split), form, h=SAMPLE_TIME, t_end=ANDES_FAULT_T_END)
    assert not r.failed
    np.testing.assert_allclose(tr["u_applied_retrofit"], r.u, rtol=0, atol=1e-12)
    k = measurement_map(split).controlled
    np.testing.assert_allclose(tr["omega_retrofit"], r.omega[:, k], rtol=1e-9, atol=1e-12)
