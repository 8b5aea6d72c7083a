"""Grid data and the Newton–Raphson power flow: against PYPOWER's (an independent, well-kept implementation),
the N−1 "hold" variant, and the refusals of bad grid files."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from retrofit_control.errors import DataError, InputFileError, NumericalError
from retrofit_control.model.power.grid import builtin_grid_folder, load_grid
from retrofit_control.model.power.network import admittance_matrix, power_flow


def _pypower_case(grid):
    """The grid as a PYPOWER case (baseMVA 100; charging per end → total B; tap 0 = line)."""
    base = 100.0
    code = {"PQ": 1, "PV": 2, "slack": 3}
    bus = np.zeros((grid.n_buses, 13))
    bus[:, 0] = np.arange(1, grid.n_buses + 1)
    bus[:, 1] = [code[t] for t in grid.bus_type]
    bus[:, 2], bus[:, 3] = grid.p_load * base, grid.q_load * base
    bus[:, 4], bus[:, 5] = grid.g_shunt * base, grid.b_shunt * base
    bus[:, 6] = 1
    bus[:, 7] = np.where(np.array(grid.bus_type) == "PQ", 1.0, grid.v_abs)
    bus[:, 8] = np.degrees(grid.v_angle)
    bus[:, 9], bus[:, 10], bus[:, 11], bus[:, 12] = 345, 1, 2.0, 0.0
    gb = [i for i, t in enumerate(grid.bus_type) if t in ("PV", "slack")]
    gen = np.zeros((len(gb), 21))
    for r, i in enumerate(gb):
        gen[r, :10] = [i + 1, grid.p_gen[i] * base, 0, 9999, -9999, grid.v_abs[i], base, 1, 9999, -9999]
    br = np.zeros((grid.n_branches, 13))
    br[:, 0], br[:, 1] = grid.branch_from + 1, grid.branch_to + 1
    br[:, 2], br[:, 3], br[:, 4] = grid.branch_r, grid.branch_x, 2 * grid.branch_b
    br[:, 8], br[:, 9], br[:, 10] = grid.branch_tap, np.degrees(grid.branch_phase), 1
    br[:, 11], br[:, 12] = -360, 360
    return {"version": "2", "baseMVA": base, "bus": bus, "gen": gen, "branch": br}


def test_power_flow_matches_pypower():
    pypower = pytest.importorskip("pypower.api", reason="PYPOWER is in the test extra")
    grid = load_grid("ieee68")
    ours = power_flow(grid)
    res, ok = pypower.runpf(_pypower_case(grid), pypower.ppoption(VERBOSE=0, OUT_ALL=0, PF_TOL=1e-12))
    assert ok == 1
    V_pp = res["bus"][:, 7] * np.exp(1j * np.radians(res["bus"][:, 8]))
    assert np.max(np.abs(ours.V - V_pp)) < 1e-9
    # PYPOWER's Y-bus is built by its own code: the same matrix
    from pypower.ext2int import ext2int
    from pypower.makeYbus import makeYbus

    internal = ext2int(_pypower_case(grid))
    Ybus, _, _ = makeYbus(internal["baseMVA"], internal["bus"], internal["branch"])
    assert np.max(np.abs(Ybus.toarray() - admittance_matrix(grid))) < 1e-9


def test_power_flow_solution_balances_every_bus():
    grid = load_grid("ieee68")
    pf = power_flow(grid)
    S = pf.V * np.conj(pf.Y @ pf.V)
    spec = grid.p_gen - grid.p_load + 1j * (grid.q_gen - grid.q_load)
    types = np.array(grid.bus_type)
    assert pf.iterations <= 8 and pf.mismatch < 1e-11
    assert np.max(np.abs((S - spec).real[types != "slack"])) < 1e-10
    assert np.max(np.abs((S - spec).imag[types == "PQ"])) < 1e-10
    assert np.allclose(np.abs(pf.V)[types != "PQ"], grid.v_abs[types != "PQ"], atol=1e-14)


@pytest.mark.parametrize("k", [0, 8, 15])  # bus 1, bus 9 and the slack generator (bus 16)
def test_hold_variant_reproduces_the_nominal_solution_and_keeps_the_held_bus(k):
    grid = load_grid("ieee68")
    nominal = power_flow(grid)
    b = int(grid.generators.bus[k])
    flat = np.exp(1j * np.angle(nominal.V[b])) * np.ones(grid.n_buses)
    held = power_flow(grid, hold=b, hold_voltage=nominal.V[b], hold_power=nominal.S[b], V0=flat)
    assert np.max(np.abs(held.V - nominal.V)) < 1e-9 and abs(held.compensation_power) < 1e-9
    # after an outage the held bus keeps its phasor and injection exactly; a compensator next to it supplies Q
    out = grid.without_branches([grid.n_branches - 1])
    pf = power_flow(out, hold=b, hold_voltage=nominal.V[b], hold_power=nominal.S[b], V0=nominal.V)
    assert abs(pf.V[b] - nominal.V[b]) < 1e-15 and abs(pf.S[b] - nominal.S[b]) < 1e-10
    assert pf.slack != b and pf.compensation != b and abs(pf.compensation_power.real) < 1e-10


def test_power_flow_refuses_an_impossible_grid():
    grid = load_grid("ieee68")
    heavy = grid.with_load_scaled(grid.bus_index(17), 40.0)
    with pytest.raises(NumericalError, match="did not converge"):
        power_flow(heavy)


def test_grid_files_are_shipped_in_the_package():
    folder = builtin_grid_folder("ieee68")
    for f in ("bus.csv", "branch.csv", "generator_1axis.csv", "avr_sadamoto2019.csv", "pss.csv", "LICENSE"):
        assert (folder / f).is_file()
    assert "MIT License" in (folder / "LICENSE").read_text()
    assert not list(folder.glob("*.mat"))


def _copy(tmp_path):
    dst = tmp_path / "grid"
    shutil.copytree(builtin_grid_folder("ieee68"), dst)
    return dst


def test_load_grid_refuses_bad_files(tmp_path):
    with pytest.raises(InputFileError, match="not a built-in grid"):
        load_grid(tmp_path / "nowhere")
    d = _copy(tmp_path)
    assert load_grid(d).n_buses == 68
    (d / "branch.csv").write_text((d / "branch.csv").read_text().replace("bus_from", "from"))
    with pytest.raises(DataError, match="missing column"):
        load_grid(d)
    d = _copy(tmp_path / "b")
    text = (d / "generator_1axis.csv").read_text().splitlines()
    text[1] = text[1].replace("0.031", "-0.031", 1)
    (d / "generator_1axis.csv").write_text("\n".join(text))
    with pytest.raises(DataError, match="Xd_p must be positive"):
        load_grid(d)
    d = _copy(tmp_path / "c")
    (d / "branch.csv").write_text((d / "branch.csv").read_text() + "\n1,99,0,0.01,0,0,0\n")
    with pytest.raises(DataError, match="bus 99"):
        load_grid(d)


def test_grid_without_pss_or_avr_files_still_loads(tmp_path):
    d = _copy(tmp_path)
    (d / "pss.csv").unlink()
    g = load_grid(d)
    assert not g.generators.has_pss.any() and g.generators.has_avr.all()
    from retrofit_control.model.power.dynamics import operating_point
    from retrofit_control.model.power.linearize import linearize, split_at_generator

    ps = operating_point(g)
    lin = linearize(ps)
    assert lin.A.shape == (64, 64)
    assert split_at_generator(ps, 2).subsystem.n == 4
