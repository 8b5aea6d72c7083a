"""Grid runs with the rotation-invariant (polar) interface, actuator limits, ride-through and anti-windup.

* the polar v equals the rectangular one to first order (difference O(ε²)) and is exact under a common
  rotation of all angles, also far beyond ±π/2;
* a saturated retrofit controller in the nonlinear grid never exceeds its limit and applies u = 0 while the
  ride-through hold is active (during the fault and ``hold`` seconds after the voltage recovers);
* without saturation or hold it reproduces the linear controller's run.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
import pytest

from retrofit_control.analysis.grid_simulation import (
    FaultScenario,
    MechanicalPowerScenario,
    interface_measurement,
    simulate_disturbance,
    simulate_fault,
)
from retrofit_control.envmodels.reduction import grounded_reduction
from retrofit_control.errors import ParameterError
from retrofit_control.synthesis.antiwindup import RideThrough, saturated_controller
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.grid.export import GRID_ALPHA, grid_split, nominal_system


def _rect(V, V0):
    return interface_measurement(V, 0.0, V0, 0.0, "rectangular")[0]


def test_polar_interface_is_the_rectangular_one_to_first_order():
    rng = np.random.default_rng(1)
    for _ in range(20):
        V0 = (0.9 + 0.2 * rng.random()) * np.exp(1j * rng.uniform(-np.pi, np.pi))
        d0 = rng.uniform(-np.pi, np.pi)
        xi, eta = complex(*rng.standard_normal(2)), rng.standard_normal()
        diffs = []
        for eps in (1e-3, 1e-4):
            V, d = V0 + eps * xi, d0 + eps * eta
            diffs.append(np.linalg.norm(interface_measurement(V, d, V0, d0)[0] - _rect(V, V0)))
        # second order: the difference falls by 100 when ε falls by 10, and is tiny against ε
        assert diffs[0] < 10 * 1e-6 * (abs(xi) + 1) ** 2
        assert 60 < diffs[0] / max(diffs[1], 1e-300) < 140
        _, J = interface_measurement(V0, d0, V0, d0)
        assert np.allclose(J, np.eye(2), atol=1e-12)


@pytest.mark.parametrize("phi", [0.3, -1.2, 2.9, 3.0, -3.0, 7.5])
def test_polar_interface_is_exact_under_a_common_rotation(phi):
    ps = nominal_system("ieee68")
    k = 14
    b = int(ps.generators.bus[k])
    x = ps.x0.copy()
    x[ps.layout.delta] += phi  # every machine angle, so the network solution rotates with them
    V = ps.network_voltages(x)
    assert np.allclose(V, ps.V0 * np.exp(1j * phi), atol=1e-10)
    dk0 = ps.x0[ps.layout.delta[k]]
    v, _ = interface_measurement(V[b], x[ps.layout.delta[k]], ps.V0[b], dk0)
    expected = 1j * ps.V0[b] * phi  # the linearization's rotation mode, read by w = (φ, 0) and v = jV₀φ
    assert abs(complex(*v) - expected) < 1e-10 * max(1.0, abs(phi))
    rect = complex(*_rect(V[b], ps.V0[b]))
    assert abs(rect - expected) > 0.01 * abs(phi) ** 2  # the rectangular reading is not


@functools.lru_cache(maxsize=1)
def _grounded15():
    ps = nominal_system("ieee68")
    split = grid_split(ps, 15)
    G, E = split.subsystem, split.environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        M = grounded_reduction(E, 8, G).model
    K = retrofit_controller(G, design_hinf(G, M, alpha=GRID_ALPHA), M)
    return ps, split, K


def test_saturated_controller_keeps_its_limit_and_holds_during_the_fault():
    ps, split, K = _grounded15()
    grid, k = ps.grid, split.generator
    rt = RideThrough(voltage=0.8, hold=0.3)
    S = saturated_controller(split.subsystem, K, limit=0.05, anti_windup="model_recovery", ride_through=rt)
    trip = [i for i in range(grid.n_branches) if grid.branch_label(i) == "42-18"][0]
    sc = FaultScenario(bus=grid.bus_index(42), trip=trip, t_end=2.5)
    r = simulate_fault(ps, sc, controller=S, generator=k, rtol=1e-5, atol=1e-7)
    assert np.max(np.abs(r.u)) <= 0.05 + 1e-15 and np.max(np.abs(r.u_raw)) > 0.05  # the limit is really met
    assert np.all(r.u[r.held] == 0)
    during = (r.t > sc.t_fault + 1e-9) & (r.t < sc.t_clear)
    assert np.all(r.held[during]) and not np.any(r.held[r.t < sc.t_fault])
    # the voltage swings below the threshold again after clearing (GUILDA's AVR has no ceiling): the hold lasts
    # until ``hold`` after the last recovery
    last_low = r.t[r.vabs[:, k] < rt.voltage][-1]
    last_held = r.t[r.held][-1]
    assert last_low + rt.hold - 0.03 <= last_held <= last_low + rt.hold + 0.05
    assert not np.any(r.held[r.t > last_held + 1e-9])
    assert r.efd.shape == (r.t.size, 16) and r.time_saturated >= last_held - sc.t_fault
    with pytest.raises(ParameterError, match="u_limit"):
        simulate_fault(ps, sc, controller=S, generator=k, u_limit=0.1)


def test_unsaturated_controller_reproduces_the_linear_run():
    ps, split, K = _grounded15()
    k = split.generator
    sc = MechanicalPowerScenario(generator=k, size=0.01 * ps.Pm[k], t_start=0.5, ramp=1.0, t_end=4.0)
    S = saturated_controller(split.subsystem, K, limit=1.0, anti_windup="model_recovery",
                             ride_through=RideThrough(voltage=0.5, hold=0.3))  # fmt: skip
    a = simulate_disturbance(ps, sc, controller=K.lti, rtol=1e-8, atol=1e-11)
    b = simulate_disturbance(ps, sc, controller=S, rtol=1e-8, atol=1e-11)
    assert np.max(np.abs(b.u_raw)) < 1.0 and not np.any(b.held) and b.time_saturated == 0
    assert np.max(np.abs(a.u)) > 1e-4
    assert np.max(np.abs(a.omega - b.omega)) <= 1e-5 * np.max(np.abs(a.omega))
    assert np.max(np.abs(a.u - b.u)) <= 1e-5 * np.max(np.abs(a.u))
    assert np.allclose(b.delta_pm[:, k][b.t >= 1.5], 0.01 * ps.Pm[k])
