"""Contingencies of a case read by ANDES (model.power.andes_contingency.load_andes_contingency): a branch out of service
against ANDES's own state matrix of the case set up with that branch already out, the closure identity of each
outage's split, an islanding outage and a power flow without solution refused with their reasons, the load step."""

from __future__ import annotations

import logging

import numpy as np
import pytest

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip
import kvxopt  # noqa: E402  (installed with ANDES)

from retrofit_control.errors import ConfigError, DataError, InadmissibleEnvironmentError  # noqa: E402
from retrofit_control.model.power import andes_case as ac  # noqa: E402
from retrofit_control.model.power import andes_contingency as acn  # noqa: E402

TOL = 1e-9
KUNDUR = "kundur/kundur_full.xlsx"


@pytest.fixture(scope="module")
def base():
    return ac.load_andes_grid(andes.get_case(KUNDUR))


@pytest.fixture(scope="module")
def outage():
    return acn.load_andes_contingency(andes.get_case(KUNDUR), outage="Line_2")


def _independent_state_matrix(line_position: int) -> tuple[np.ndarray, list]:
    """ANDES's own state matrix (EIG) of Kundur with one branch's status 0 in the input data, before setup."""
    log = logging.getLogger("andes")
    level, _ = log.level, log.setLevel(logging.ERROR)
    try:
        ss = andes.load(andes.get_case(KUNDUR), setup=False, no_output=True, default_config=True)
        ss.Line.u.v[line_position] = 0  # the input record, as a case file with u = 0 would give it
        ss.setup()
        ss.PFlow.run()
        assert ss.PFlow.converged
        ss.TDS.init()
        ac._remove_diag_eps(ss)  # the same derivative of g as load_andes_grid takes (no 1e-8 regularization)
        As = np.array(ss.EIG.calc_As())
        return As.reshape(len(ss.EIG.x_name), -1), list(ss.EIG.x_name)
    finally:
        log.setLevel(level)


def test_lines_in_service_and_largest_load(base):
    lines = acn.andes_lines(base)
    line = base.system.Line
    assert len(lines) == int(np.sum(line.u.v)) == line.n
    assert all((i, b1, b2) == (line.idx.v[k], line.bus1.v[k], line.bus2.v[k]) for k, (i, b1, b2) in enumerate(lines))
    idx, bus, p0 = acn.largest_andes_load(base)
    assert p0 == max(base.system.PQ.p0.v) and bus == base.system.PQ.bus.v[base.system.PQ.idx2uid(idx)]


@pytest.mark.slow
def test_outage_jacobians_against_andes_with_the_branch_out_before_setup(base, outage):
    """The status set after setup (load_andes_contingency) gives ANDES's own state matrix of the case whose input
    data has the branch out; and it is not the base case's."""
    As, names = _independent_state_matrix(2)
    pos = [names.index(n) for n in outage.x_names]
    ref = As[np.ix_(pos, pos)]
    assert np.linalg.norm(outage.A - ref) / np.linalg.norm(ref) < TOL
    assert np.linalg.norm(base.A - ref) / np.linalg.norm(ref) > 1e3 * TOL  # the outage changed A


def test_closure_identity_of_the_outage_split_at_every_machine(outage):
    for m in outage.machines:
        split = ac.split_andes_generator(outage, f"idx:{m.idx}")
        assert ac.closure_error(split) < TOL
        assert ac.closure_error(split, ac.andes_state_matrix(outage)) < TOL


def test_operating_point_of_the_slack_machine_moves_with_the_outage(base, outage):
    m = ac.resolve_generator(base.machines, 1)
    p0, p1 = acn.machine_operating_point(base, m), acn.machine_operating_point(outage, m)
    assert p0["load_angle"] == pytest.approx(p0["delta"] - p0["theta"])
    # generator 1 is Kundur's slack: its voltage is held, its power takes the outage's change of losses
    assert abs(p1["V"] - p0["V"]) < 1e-8 and abs(p1["P"] - p0["P"]) > 1e-3
    # P, Q of the machine are its bus's injection: the power flow's own balance at that bus
    ss = outage.system
    b = ss.Bus.idx2uid(m.bus)
    V = ss.Bus.v.v * np.exp(1j * ss.Bus.a.v)
    Y = np.array(kvxopt.matrix(ss.build_ybus()))  # the network without the branch
    S = V[b] * np.conj(Y[b] @ V)  # no load at bus 1: the machine's injection (to the power flow's tolerance)
    assert S.real == pytest.approx(p1["P"], abs=1e-4) and S.imag == pytest.approx(p1["Q"], abs=1e-4)


@pytest.mark.slow
def test_islanding_outage_and_no_power_flow_refused_with_their_reasons():
    with pytest.raises(InadmissibleEnvironmentError, match=r"Line_11: the outage islands bus\(es\) 1") as exc:
        acn.load_andes_contingency(andes.get_case(KUNDUR), outage="Line_11")
    assert exc.value.reason == "islands bus(es) 1"
    with pytest.raises(DataError, match="power flow does not converge") as exc:
        acn.load_andes_contingency(andes.get_case(KUNDUR), load_step=2.0)
    assert exc.value.reason == "no power flow solution"
    # the sweeps' one entry point answers the same contingencies with their reasons instead of raising
    case = ac.AndesCase(andes.get_case(KUNDUR))
    assert acn.contingency_grid(case, "outage", ("Line_11", 1, 5)) == (None, "islands bus(es) 1")
    assert acn.contingency_grid(case, "load step", load_step=2.0) == (None, "no power flow solution")
    grid, reason = acn.contingency_grid(case, "outage", ("Line_0", 5, 6))
    assert reason == "" and grid.n_states > 0


@pytest.mark.slow
def test_load_step_scales_the_largest_load_before_the_power_flow(base):
    step = acn.load_andes_contingency(andes.get_case(KUNDUR), load_step=0.1)
    idx, _, p0 = acn.largest_andes_load(base)
    pq = step.system.PQ
    k = pq.idx2uid(idx)
    assert pq.p0.v[k] == pytest.approx(1.1 * p0, rel=1e-12)
    # the slack machine takes the extra load (and the change of losses)
    m = ac.resolve_generator(base.machines, 1)
    dP = acn.machine_operating_point(step, m)["P"] - acn.machine_operating_point(base, m)["P"]
    assert 0.1 * p0 < dP < 0.15 * p0


def test_contingency_arguments_refused():
    with pytest.raises(ConfigError, match="either outage"):
        acn.load_andes_contingency(andes.get_case(KUNDUR))
    with pytest.raises(ConfigError, match="above -1"):
        acn.load_andes_contingency(andes.get_case(KUNDUR), load_step=-1.0)
