"""N−1 for a set of owners (workflows.grid.operators.n1 and .held): the held operating point of several generators, the
closure of the owners' outage network, Theorem 3.3 on the held outages, the standard variant in each owner's frame."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.multi import evaluate_combination
from retrofit_control.model.multi import MultiNetwork, network_lti
from retrofit_control.model.power.dynamics import operating_point
from retrofit_control.model.power.linearize import linearize
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.workflows.grid.contingencies import islanded
from retrofit_control.workflows.grid.export import generator_index, nominal_system
from retrofit_control.workflows.grid.operators.held import (
    held_operating_point,
    own_frames,
    owners_network,
    standard_operating_point,
)
from retrofit_control.workflows.grid.operators.n1 import check_outages, judge_n1, n1_tasks, standard_network
from retrofit_control.workflows.operators import design_operators

BUSES = (13, 16)


@pytest.fixture(scope="module")
def nominal():
    return nominal_system("ieee68")


@pytest.fixture(scope="module")
def connected(nominal):
    """Branch indices whose outage keeps the grid connected."""
    grid = nominal.grid
    return [i for i in range(grid.n_branches) if not islanded(grid.without_branches([i]))]


@pytest.fixture(scope="module")
def tasks(nominal):
    gens = [generator_index(nominal.grid, b) for b in BUSES]
    net = split_at_generators(nominal, gens).network
    designs = design_operators(net, "bt8", alpha=0.05)
    return n1_tasks(nominal, gens, [d.retrofit for d in designs], outages=["13-17", "30-61", "22-21", "54-53"])


def _held_or_skip(grid, gens, nominal):
    from retrofit_control.errors import NumericalError

    try:
        return held_operating_point(grid, gens, nominal)
    except NumericalError:
        return None


def test_one_owner_is_the_single_generator_held_variant(nominal, connected):
    # an independent computation: the held power flow of model.power with one held bus
    k = generator_index(nominal.grid, 15)
    checked = 0
    for i in connected[::9]:
        grid = nominal.grid.without_branches([i])
        point = _held_or_skip(grid, [k], nominal)
        if point is None:
            continue
        ref = operating_point(grid, hold_generator=k, reference=nominal)
        assert np.max(np.abs(point.system.flow.V - ref.flow.V)) < 1e-9
        assert point.compensation_buses == [ref.flow.compensation]
        assert abs(point.compensation[0] - ref.flow.compensation_power) < 1e-8
        A, A_ref = linearize(point.system).A, linearize(ref).A
        assert np.max(np.abs(A - A_ref)) <= 1e-9 * np.max(np.abs(A_ref))
        checked += 1
    assert checked >= 3


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_every_owner_keeps_its_operating_point_and_its_g(nominal, connected, data):
    grid0 = nominal.grid
    avr = [k for k in range(grid0.n_generators) if grid0.generators.has_avr[k]]
    gens = data.draw(st.lists(st.sampled_from(avr), min_size=2, max_size=4, unique=True), label="owners")
    i = data.draw(st.sampled_from(connected), label="outage")
    grid = grid0.without_branches([i])
    point = _held_or_skip(grid, gens, nominal)
    if point is None:
        return
    ps = point.system
    buses = [int(grid.generators.bus[k]) for k in gens]
    assert np.max(np.abs(ps.flow.V[buses] - nominal.flow.V[buses])) < 1e-9
    assert np.max(np.abs(ps.flow.S[buses] - nominal.flow.S[buses])) < 1e-9
    assert abs(np.sum(point.compensation.real)) < 1e-9  # the compensators exchange active power, net zero
    assert not set(point.compensation_buses) & set(buses)
    nominal_owners = split_at_generators(nominal, gens)
    scale = nominal_owners.splits[0].state_scale
    net = owners_network(ps, gens, scale, nominal_owners.network.names)
    for G, G0 in zip(net.subsystems, nominal_owners.network.subsystems):
        for key in ("A", "B", "L", "W", "Gamma", "S", "C"):
            assert np.max(np.abs(getattr(G, key) - getattr(G0, key)), initial=0.0) < 1e-9


@pytest.mark.parametrize("outage", ["30-61", "54-53"])
def test_the_owners_outage_network_closes_to_the_outage_grid(nominal, outage):
    gens = [generator_index(nominal.grid, b) for b in (13, 14, 15, 16)]
    (label,) = check_outages(nominal.grid, [outage])
    i = [nominal.grid.branch_label(j) for j in range(nominal.grid.n_branches)].index(label)
    point = held_operating_point(nominal.grid.without_branches([i]), gens, nominal)
    nominal_owners = split_at_generators(nominal, gens)
    scale = nominal_owners.splits[0].state_scale
    held = owners_network(point.system, gens, scale, nominal_owners.network.names)
    # every nominal G_i closed with the outage's rest R' against the outage grid's own linearization
    net = MultiNetwork(nominal_owners.network.subsystems, held.rest, names=held.names)
    A_grid = linearize(point.system).A
    owners = split_at_generators(point.system, gens)
    p = owners.permutation()
    s = scale[p]
    A_ref = A_grid[np.ix_(p, p)] * s[None, :] / s[:, None]
    assert np.max(np.abs(network_lti(net).A - A_ref)) <= 1e-9 * np.max(np.abs(A_ref))


def test_an_islanding_outage_is_set_aside(tasks):
    row = judge_n1(next(t for t in tasks if t.name == "outage 13-17"))  # generator 13's transformer
    assert not row.admissible and row.reason.startswith("islands bus(es) 13")
    assert row.held is None and row.standard is None


@pytest.mark.parametrize("name", ["nominal", "outage 30-61", "outage 22-21"])
def test_held_loops_are_stable_and_each_owner_keeps_its_own_map(tasks, name):
    # Theorem 3.3 owner after owner: admissible held case → the loop with every retrofit controller is stable; and
    # T_{z_i d_i} with every controller is T_{z_i d_i} with K_i alone (claim C), computed independently here
    task = next(t for t in tasks if t.name == name)
    row = judge_n1(task)
    assert row.admissible and row.held.preexisting == "stable"
    assert row.held.verdict == "stable" and row.held.g_change < 1e-9
    point = held_operating_point(task.grid, task.generators, task.nominal)
    rest = owners_network(point.system, task.generators, task.scale, task.names).rest
    net = MultiNetwork(task.subsystems, rest, names=task.names)
    for i, K in enumerate(task.controllers):
        alone = evaluate_combination(net, {i: K})
        assert alone.status == "stable"
        assert row.held.own[i] == pytest.approx(alone.norms[i, i], rel=1e-6)
        assert row.held.own[i] < row.held.own_no_control[i]


def test_standard_variant_in_each_owners_frame(tasks):
    nominal = judge_n1(tasks[0])
    assert nominal.standard.g_change < 1e-9 and nominal.standard.verdict == nominal.held.verdict == "stable"
    assert nominal.standard.own == pytest.approx(nominal.held.own, rel=1e-6)
    task = next(t for t in tasks if t.name == "outage 30-61")
    ps = standard_operating_point(task.grid, task.generators, task.nominal)
    common, _ = standard_network(task, frame="common")
    own = own_frames(common, ps, task.generators, task.nominal)
    # the frames change what each controller measures, not the grid: the network without control is the same
    A0, A1 = network_lti(common).A, network_lti(own).A
    assert np.max(np.abs(A0 - A1)) <= 1e-12 * np.max(np.abs(A0))
    assert standard_network(task)[0].subsystems[0].L == pytest.approx(own.subsystems[0].L)
    for G, G0 in zip(own.subsystems, task.subsystems):  # G_i re-linearized: it moved, but only a little
        assert 0 < np.max(np.abs(G.L - G0.L)) < 0.1 * np.max(np.abs(G0.L))


def test_tasks_hash_the_same_after_a_round_trip(tasks):
    # the task cache keys a task by its content: a task rebuilt from controllers read back from the cache (or sent
    # back by a worker) must find its entry again
    import pickle

    from retrofit_control.files.task_cache import task_key
    from retrofit_control.workflows.grid.operators.judge import judge_operators

    task = tasks[1]
    assert task_key(judge_operators, pickle.loads(pickle.dumps(task))) == task_key(judge_operators, task)


def test_unknown_outage_is_refused(nominal):
    from retrofit_control.errors import ConfigError

    assert check_outages(nominal.grid, ["36-17", 0]) == ["17-36", nominal.grid.branch_label(0)]
    for bad in ("17-99", 10_000, "x"):
        with pytest.raises(ConfigError, match="outages"):
            check_outages(nominal.grid, [bad])


@pytest.mark.slow
def test_exit_status_follows_the_held_verdicts(tmp_path, monkeypatch):
    # one real run (two owners, the nominal case and the load step), then the same results with one admissible held
    # verdict replaced: proven unstable → 1, undecided → 4; the standard variant (a check) never changes the status
    import copy

    from retrofit_control.cli import main
    from retrofit_control.workflows.grid import operators

    real = operators.grid_operators
    base = real("ieee68", BUSES, outages=())
    assert base["n1_summary"]["held"]["stable"] == base["n1_summary"]["admissible"] >= 1
    statuses = {}
    for held, standard in (("stable", "unstable"), ("unstable", "stable"), ("undecided", "stable")):
        res = copy.deepcopy(base)
        res["n1"][0]["held"]["verdict"] = held
        res["n1"][0]["standard"]["verdict"] = standard
        monkeypatch.setattr(operators, "grid_operators", lambda *a, _res=res, **k: _res)
        argv = ["grid", "operators", "ieee68", "--generators", "13,16", "--out", str(tmp_path / held)]
        statuses[held] = main(argv)
    assert statuses == {"stable": 0, "unstable": 1, "undecided": 4}
    assert "N−1 for the set" in (tmp_path / "stable" / "report.md").read_text()
