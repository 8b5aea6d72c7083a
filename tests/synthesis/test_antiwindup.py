"""Saturated retrofit controllers: the cascade under a limit, model-recovery anti-windup and its certificate.

The claims tested (module docstring of ``synthesis.antiwindup``):
* without saturation the controller *is* the linear retrofit controller K (Theorem 3.3);
* the saturated upstream (ξ, x_a, x_K) does not depend on the environment (eq. coord, sstzd), limit or hold;
* a "global" certificate (model recovery, A⁺ Hurwitz) means every simulated loop, from large disturbances and
  under holds, converges for every admissible environment;
* a "regional" ellipsoid is a set on which the linear loop never saturates;
* model recovery is refused where G⁺ is not Hurwitz.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from retrofit_control.analysis.saturation import simulate_saturated
from retrofit_control.errors import ParameterError, ShapeError, SystemTypeError
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis.antiwindup import RideThrough, as_lti_with_deadzone, saturated_controller
from retrofit_control.synthesis.module_controller import design_loop, design_model


@pytest.fixture(scope="module")
def paper():
    net = rc.paper_network(kc=4.0)
    G = net.subsystem
    M = net.static_model()
    K = rc.retrofit_controller(G, rc.design_hinf(G, M, alpha=0.2), M)
    envs = [net.environment] + [r.environment for r in random_environments(G, 5, seed=3, reference=net.environment)]
    return G, M, K, envs


def _fr(A, B, C, D, w):
    return C @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B) + D


@pytest.mark.parametrize("aw", ["model_recovery", "none"])
def test_unsaturated_form_is_the_linear_retrofit_controller(paper, aw):
    G, M, K, _ = paper
    S = saturated_controller(G, K, limit=np.inf, anti_windup=aw)
    lin = as_lti_with_deadzone(S)
    nm = S.n_inputs
    for w in (1e-2, 0.3, 1.0, 7.0, 50.0):
        a = _fr(lin.A, lin.B[:, :nm], lin.C, lin.D[:, :nm], w)  # u − u_c = 0
        b = _fr(K.lti.A, K.lti.B, K.lti.C, K.lti.D, w)
        assert np.allclose(a, b, rtol=1e-9, atol=1e-12 * np.abs(b).max())
    assert S.certificate.kind == "global"


def test_saturated_upstream_does_not_depend_on_the_environment(paper):
    G, M, K, envs = paper
    t = np.linspace(0.0, 20.0, 201)
    hold = lambda tt: 1.0 <= tt < 1.5  # noqa: E731
    for aw in ("model_recovery", "none"):
        S = saturated_controller(G, K, limit=0.05, anti_windup=aw)
        ups = [simulate_saturated(G, E, S, t, impulse=0, hold=hold) for E in envs]
        assert ups[0].time_saturated > 1.0  # the limit is really active
        ref = ups[0].upstream
        for r in ups[1:]:
            assert np.max(np.abs(r.upstream - ref)) <= 1e-6 * np.max(np.abs(ref))
            assert np.max(np.abs(r.x - ups[0].x)) > 1e-3  # while the plant's own state differs


@pytest.mark.slow
def test_global_certificate_converges_for_every_environment_large_disturbances(paper):
    G, M, K, envs = paper
    S = saturated_controller(G, K, limit=0.02, anti_windup="model_recovery",
                             ride_through=RideThrough(voltage=0.8, hold=0.3))  # fmt: skip
    assert S.certificate.kind == "global" and S.certificate.verdict == "stable"
    t = np.linspace(0.0, 300.0, 601)
    for i, E in enumerate(envs):
        for ch, scale in ((0, 20.0), (2, 50.0)):
            r = simulate_saturated(G, E, S, t, x0=scale * G.W[:, ch], hold=lambda tt: tt < 2.0, max_step=0.01)
            assert r.time_saturated > 2.0
            peak = np.max(np.abs(r.upstream))
            assert np.max(np.abs(r.upstream[-1])) < 1e-4 * peak
            assert np.max(np.abs(r.u_raw[-1])) < 1e-4 * max(np.max(np.abs(r.u_raw)), 1e-300)
            if i == 0:  # the paper's environment is well damped: the downstream (pre-existing network) has settled too
                assert np.max(np.abs(r.z[-1])) < 1e-4 * np.max(np.abs(r.z))


def test_model_recovery_refused_when_gplus_is_not_hurwitz():
    net = rc.paper_network(kc=4.0)
    G = net.subsystem
    M = rc.balanced_truncation(net.environment, 2).model
    K = rc.retrofit_controller(G, rc.design_hinf(G, M, alpha=0.2), M)
    assert not rc.linalg.verdicts.judge(design_model(G, M).A).stable
    with pytest.raises(ParameterError, match="Hurwitz G⁺.*grounded"):
        saturated_controller(G, K, limit=0.05)
    S = saturated_controller(G, K, limit=np.inf)  # no limit, no hold: model recovery is inert, nothing to refuse
    assert S.sizes["anti_windup"] == 0 and S.certificate.kind == "global"
    S = saturated_controller(G, K, limit=0.05, anti_windup="none")
    assert S.certificate.kind == "regional" and S.certificate.verdict == "undecided"
    S = saturated_controller(G, K, limit=0.05, anti_windup="none", ride_through=RideThrough(0.8, 0.3))
    assert S.certificate.kind == "none" and "hold" in S.certificate.reason


def test_regional_certificate_region_never_saturates(paper):
    G, M, K, _ = paper
    limit = np.array([0.05, 0.1, 0.02])
    S = saturated_controller(G, K, limit=limit, anti_windup="none")
    cert = S.certificate
    assert cert.kind == "regional"
    P, c = cert.region["P"], cert.region["level"]
    plus = design_model(G, M)
    kh = K.module_controller.lti
    loop = design_loop(plus, kh)
    Cu = np.hstack([kh.D @ np.vstack([plus.C, plus.Gamma]), kh.C])
    rng = np.random.default_rng(0)
    from scipy.linalg import expm

    Phi = expm(loop.A * 0.05)
    for _ in range(20):
        z = rng.standard_normal(P.shape[0])
        z *= np.sqrt(c / (z @ P @ z))  # on the boundary of the region
        for _ in range(400):
            assert np.all(np.abs(Cu @ z) <= limit * (1 + 1e-9))
            z = Phi @ z
        assert z @ P @ z < c


@pytest.mark.slow
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), limit=st.floats(0.005, 0.5), kc=st.sampled_from([1.0, 4.0, 10.0]))
def test_property_upstream_environment_free_and_global_convergence(seed, limit, kc):
    """Random admissible environments (Definition 2.1): the upstream is the same, and the loop converges."""
    net = rc.paper_network(kc=kc)
    G = net.subsystem
    M = net.static_model()
    K = rc.retrofit_controller(G, rc.design_hinf(G, M, alpha=0.2), M)
    S = saturated_controller(G, K, limit=limit)
    envs = [r.environment for r in random_environments(G, 2, seed=seed, reference=net.environment)]
    t = np.linspace(0.0, 200.0, 201)
    rs = [simulate_saturated(G, E, S, t, impulse=int(seed % 3), max_step=0.01) for E in envs]
    ref = rs[0].upstream
    assert np.max(np.abs(rs[1].upstream - ref)) <= 1e-5 * np.max(np.abs(ref))
    for r in rs:
        assert np.max(np.abs(r.upstream[-1])) < 1e-3 * np.max(np.abs(r.upstream))


def test_zoh_agrees_with_an_adaptive_integrator(paper):
    G, M, K, envs = paper
    S = saturated_controller(G, K, limit=0.02)
    t = np.linspace(0.0, 10.0, 101)
    hold = lambda tt: tt < 2.0  # noqa: E731
    a = simulate_saturated(G, envs[0], S, t, x0=20 * G.W[:, 0], hold=hold)
    b = simulate_saturated(G, envs[0], S, t, x0=20 * G.W[:, 0], hold=hold, method="RK45", rtol=1e-8, atol=1e-11)
    assert np.max(np.abs(a.z - b.z)) < 1e-3 * np.max(np.abs(b.z))  # the dead-zone at each 5 ms step's midpoint


def test_bad_arguments_are_refused(paper):
    G, M, K, _ = paper
    with pytest.raises(ShapeError, match="3 channels"):
        saturated_controller(G, K, limit=[0.1, 0.2])
    with pytest.raises(ParameterError, match="> 0"):
        saturated_controller(G, K, limit=-1.0)
    with pytest.raises(SystemTypeError):
        saturated_controller(G, K, limit=True)
    with pytest.raises(ParameterError, match="unknown"):
        saturated_controller(G, K, limit=0.1, anti_windup="clamp")
    with pytest.raises(SystemTypeError, match="RetrofitController"):
        saturated_controller(G, K.lti, limit=0.1)
    with pytest.raises(ParameterError, match="voltage"):
        RideThrough(voltage=0.0, hold=0.3)


def test_simulate_takes_a_saturated_controller_and_its_cascade_parts_add_up(paper):
    G, M, K, envs = paper
    S = saturated_controller(G, K, limit=0.05)
    t = np.linspace(0.0, 20.0, 201)
    r = rc.simulate(G, envs[0], S, t, impulse=0)
    assert np.allclose(r.zhat + r.zcheck, r.z, atol=1e-12)
    assert np.max(np.abs(r.u)) <= 0.05 * (1 + 1e-12)
    big = rc.simulate(G, envs[0], saturated_controller(G, K, limit=1e9), t, impulse=0)
    lin = rc.simulate(G, envs[0], K, t, impulse=0)  # nothing saturates: the linear loop (exact ZOH) to rounding
    assert np.max(np.abs(big.z - lin.z)) < 1e-8 * np.max(np.abs(lin.z))
