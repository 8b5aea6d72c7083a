"""The nonlinear grid simulation: it rests at the equilibrium, agrees with the linearization for small
deviations (with and without a retrofit controller on one machine), and runs the fault scenario."""

from __future__ import annotations

import functools

import numpy as np
import pytest
import scipy.linalg as sla

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.grid_simulation import FaultScenario, simulate_fault, simulate_segments
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ShapeError
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.grid.export import GRID_ALPHA, grid_split, nominal_system


@functools.lru_cache(maxsize=1)
def _setup():
    ps = nominal_system("ieee68")
    split = grid_split(ps, 9)
    G, E = split.subsystem, split.environment
    M = balanced_truncation(E, 8).model
    K = retrofit_controller(G, design_hinf(G, M, alpha=GRID_ALPHA), M)
    return ps, split, K


def test_the_equilibrium_stays_put():
    ps, split, K = _setup()
    r = simulate_segments(ps, [(0.0, 2.0, ps.Y_net.copy())], controller=K.lti, generator=split.generator)
    assert np.max(np.abs(r.omega)) < 1e-10 and np.max(np.abs(r.u)) < 1e-8


@pytest.mark.parametrize("with_controller", [False, True])
def test_small_deviations_follow_the_linearization(with_controller):
    ps, split, K = _setup()
    G, E = split.subsystem, split.environment
    rng = np.random.default_rng(0)
    dx = np.zeros(ps.x0.size)
    dx[ps.layout.omega] = 1e-6 * rng.standard_normal(16)  # a small speed kick on every machine
    ctrl = K.lti if with_controller else None
    t_end = 3.0
    r = simulate_segments(ps, [(0.0, t_end, ps.Y_net)], controller=ctrl, generator=split.generator,
                          x_start=ps.x0 + dx, dt=0.05, rtol=1e-9, atol=1e-14)  # fmt: skip
    # the linear loop G–Ḡ–K from the same deviation (realization coordinates: physical / scaling)
    loop = closed_loop(G, E, ctrl)
    z0 = np.zeros(loop.n_states)
    z0[: ps.x0.size] = dx[split.permutation()] / split.scaling
    lin = np.array([loop.C[0] @ sla.expm(loop.A * t) @ z0 for t in r.t])  # z = Δω_k
    nonlin = r.omega[:, split.generator]
    assert np.max(np.abs(nonlin - lin)) <= 1e-3 * np.max(np.abs(lin))


def test_fault_scenario_runs_and_refuses_bad_times():
    ps, split, K = _setup()
    grid = ps.grid
    trip = [i for i in range(grid.n_branches) if grid.branch_label(i) == "29-26"][0]
    sc = FaultScenario(bus=grid.bus_index(29), trip=trip, t_end=4.0)
    r = simulate_fault(ps, sc, controller=K.lti, generator=split.generator)
    assert r.t[0] == 0 and abs(r.t[-1] - 4.0) < 1e-9 and r.omega.shape == (r.t.size, 16)
    during = (r.t > sc.t_fault) & (r.t < sc.t_clear)
    assert np.min(r.vabs[during, split.generator]) < 0.5 * np.min(r.vabs[r.t < sc.t_fault, split.generator])
    assert np.all(r.u[r.t < sc.t_fault] == 0) and np.max(np.abs(r.u)) > 0
    with pytest.raises(ShapeError, match="t_fault"):
        simulate_fault(ps, FaultScenario(bus=0, trip=0, t_fault=2.0, t_clear=1.0))
