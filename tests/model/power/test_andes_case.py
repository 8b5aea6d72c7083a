"""Grids read by ANDES: the split at a machine against the whole grid's state matrix, B against a nonlinear
finite difference, the refusals (an unstable grid with exit 2, an ambiguous generator), export → design."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from retrofit_control.errors import ConfigError, DataError
from retrofit_control.model.power.andes_case import Machine, is_andes_case, resolve_generator

TOL = 1e-9


def _machines():
    def m(idx, model, bus):
        return Machine(idx=idx, model=model, bus=bus, devices=((model, idx),), exciter=None, governor=None)

    return [m("G1", "GENROU", 1), m("G2a", "GENROU", 2), m("G2b", "GENCLS", 2)]


def test_generator_by_bus_idx_and_ambiguous_bus_refused_with_the_idx():
    ms = _machines()
    assert resolve_generator(ms, 1).idx == "G1"
    assert resolve_generator(ms, "G2b").idx == "G2b"
    assert resolve_generator(ms, "idx:G2a").idx == "G2a"
    with pytest.raises(ConfigError, match=r"bus 2 holds 2 machines, idx G2a \(GENROU\), idx G2b \(GENCLS\)"):
        resolve_generator(ms, 2)
    with pytest.raises(ConfigError, match="no machine at bus 7"):
        resolve_generator(ms, 7)
    assert is_andes_case("x/case.raw") and is_andes_case("case.XLSX") and not is_andes_case("ieee68")


@pytest.mark.slow
def test_the_package_never_imports_andes_by_itself():
    """Importing the module (and the package's CLI) leaves ANDES unloaded: only a case read by ANDES loads it."""
    code = ("import sys, retrofit_control.model.power.andes_case, retrofit_control.workflows.grid.andes; "
            "print('andes' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip
from retrofit_control.model.interconnect import loop_matrices  # noqa: E402
from retrofit_control.model.power import andes_case as ac  # noqa: E402


@pytest.fixture(scope="module")
def kundur():
    return ac.load_andes_grid(andes.get_case("kundur/kundur_full.xlsx"))


@pytest.fixture(scope="module")
def ieee14():
    return ac.load_andes_grid(andes.get_case("ieee14/ieee14.raw"), andes.get_case("ieee14/ieee14.dyr"))


def _physical_loop(split):
    t = split.scaling
    return loop_matrices(split.subsystem, split.environment) * t[:, None] / t[None, :]


def test_kundur_closure_identity_at_every_machine_against_andes_state_matrix(kundur):
    As = ac.andes_state_matrix(kundur)  # ANDES's own EIG.calc_As, on the states kept here
    assert np.linalg.norm(kundur.A - As) <= TOL * np.linalg.norm(As)
    for m in kundur.machines:
        sp = ac.split_andes_generator(kundur, m)
        p = sp.permutation()
        assert sorted(p.tolist()) == list(range(kundur.n_states))
        assert np.linalg.norm(_physical_loop(sp) - As[np.ix_(p, p)]) <= TOL * np.linalg.norm(As)
        assert ac.closure_error(sp, As) <= TOL
        assert sp.subsystem.labels["v"] == (f"Δθ Bus {m.bus} [rad]", f"ΔV Bus {m.bus} [pu]")
        assert sp.subsystem.labels["z"] == (f"Δω GENROU {m.idx} [pu]",)


def test_ieee14_closure_identity_and_index_reduction(ieee14):
    """IEEE 14's IEEEST has zero filter time constants: its lags are gains (index reduction), the grid stable."""
    assert ("F1_x IEEEST 1", "F1_y IEEEST 1") in ieee14.reduced and not ieee14.regularized
    lam = np.linalg.eigvals(ieee14.A)
    assert lam.real.max() < 1e-9  # ANDES's regularization would leave a mode at exactly 0 (a frozen PSS filter)
    for m in ieee14.machines:
        sp = ac.split_andes_generator(ieee14, m, balance=False)
        p = sp.permutation()
        A = ieee14.A[np.ix_(p, p)]
        assert np.linalg.norm(loop_matrices(sp.subsystem, sp.environment) - A) <= TOL * np.linalg.norm(A)


def test_b_and_w_against_a_nonlinear_finite_difference(kundur, ieee14):
    for grid, m in ((kundur, kundur.machines[1]), (ieee14, ieee14.machines[2])):
        sp = ac.split_andes_generator(grid, m)
        assert np.linalg.norm(sp.subsystem.B) > 1.0  # the reference reaches the field
        assert ac.input_check(sp, "u") <= TOL
        assert ac.input_check(sp, "d") <= TOL
        # and it can fail: the column of another machine's exciter is not this one's
        other = ac.split_andes_generator(grid, grid.machines[0])
        object.__setattr__(other, "inputs", sp.inputs)
        assert ac.input_check(other, "u") > 0.5


def _unstable_kundur(tmp_path):
    doc = json.loads(open(andes.get_case("kundur/kundur_full.json")).read())
    for g in doc["GENROU"]:
        g["D"] = -60.0  # negative damping: the electromechanical modes grow
    path = tmp_path / "kundur_negative_damping.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.slow
def test_unstable_grid_refused_with_exit_2_naming_its_modes(tmp_path, capsys):
    from retrofit_control.cli import main

    rc = main(["grid", "export", str(_unstable_kundur(tmp_path)), "--generator", "1", "--out", str(tmp_path / "c")])
    err = capsys.readouterr().err
    assert rc == 2
    assert "pre-existing grid is not stable" in err and "Hz" in err and "GENROU" in err
    assert not (tmp_path / "c").exists()


@pytest.mark.slow
def test_ambiguous_generator_refused_through_the_command_line(tmp_path, capsys):
    from retrofit_control.cli import main

    doc = json.loads(open(andes.get_case("kundur/kundur_full.json")).read())
    twin = dict(doc["GENROU"][0], idx=11, name="GENROU_11", gammap=0.5, gammaq=0.5)
    doc["GENROU"][0].update(gammap=0.5, gammaq=0.5)
    doc["GENROU"].append(twin)
    path = tmp_path / "kundur_twin.json"
    path.write_text(json.dumps(doc))
    assert main(["grid", "export", str(path), "--generator", "1", "--out", str(tmp_path / "c")]) == 2
    assert "bus 1 holds 2 machines, idx 1 (GENROU), idx 11 (GENROU)" in capsys.readouterr().err
    # the idx picks one; the twin has no exciter, so it has no u
    assert main(["grid", "export", str(path), "--generator", "idx:11", "--out", str(tmp_path / "c")]) == 2
    assert "has no exciter" in capsys.readouterr().err


@pytest.mark.slow
def test_export_then_design_round_trip_on_kundur(tmp_path):
    from retrofit_control.cli import main

    case = tmp_path / "case"
    assert main(["grid", "export", andes.get_case("kundur/kundur_full.xlsx"), "--generator", "2", "--out", str(case)]) == 0
    with np.load(case / "subsystem.npz") as f:
        assert list(f["labels_w"]) == ["ΔP into Bus 2 at fixed V (w) [pu]", "ΔQ into Bus 2 at fixed V (w) [pu]"]
        assert str(f["generator"]) == "GENROU 2"
    assert main(["design", str(case / "case.toml"), "--out", str(tmp_path / "design"), "--no-figures"]) == 0
    report = json.loads((tmp_path / "design" / "report.json").read_text())
    ev = report["evaluation"]
    assert ev["retrofit"]["stable"] and ev["retrofit"]["bounds_hold"]
    assert ev["retrofit"]["hinf"] < ev["no_control_hinf"]


def test_d_is_a_setpoint_that_reaches_the_equations(ieee14):
    """IEEE 14's IEEEG1 governors read paux0, not pref0: d must move the machine (W ≠ 0), and its column must be
    the nonlinear finite difference of ANDES's equations."""
    for m in ieee14.machines:
        if m.exciter is None:
            continue
        split = ac.split_andes_generator(ieee14, m)
        assert np.abs(split.subsystem.W).max() > 0, m.idx
        if split.inputs["d"][0] == "IEEEG1":
            assert split.inputs["d"][2] == "paux0"
            assert ac.input_check(split, "d") <= 1e-6


def test_a_point_where_the_dynamics_do_not_initialize_is_refused_with_its_reason(monkeypatch):
    """When ANDES's own initialization test fails (a limit clamps: the point is no equilibrium), linearizing there
    would be wrong: the case (or a contingency, which is then set aside with the reason) is refused."""
    from andes.routines.tds import TDS

    monkeypatch.setattr(TDS, "test_init", lambda self: False)
    with pytest.raises(DataError, match="cannot initialize the dynamics at this operating point") as info:
        ac.load_andes_grid(andes.get_case("kundur/kundur_full.xlsx"))
    assert info.value.reason.startswith("dynamics do not initialize")
