"""The sampled-data loop (analysis.sampled), the discrete controller (synthesis.sampled) and the Schur verdict."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import retrofit_control as rc
from retrofit_control.analysis.sampled import sampled_loop, sampled_verdict, stable_sample_time
from retrofit_control.errors import DiscreteTimeError, ParameterError, ShapeError, SystemTypeError
from retrofit_control.synthesis.sampled import METHODS, SampledController, discretize_controller


@pytest.fixture(scope="module")
def design():
    net = rc.paper_network(kc=4.0)
    G, E = net.subsystem, net.environment
    M = rc.balanced_truncation(E, 2).model
    K = rc.retrofit_controller(G, rc.design_hinf(G, M, alpha=0.05), M)
    return G, E, K


def _plant_by_hand(G, E):
    """G closed with Ḡ as a python-control system u → (y, w, v), written out from eq. (timesys), (envsys)."""
    A = np.block([[G.A + G.L @ E.D @ G.Gamma, G.L @ E.C], [E.B @ G.Gamma, E.A]])
    B = np.vstack([G.B, np.zeros((E.n_states, G.dims.u))])
    C = np.block([[G.C, np.zeros((G.dims.y, E.n_states))], [G.Gamma, np.zeros((G.dims.w, E.n_states))],
                  [E.D @ G.Gamma, E.C]])
    return ct.ss(A, B, C, 0)


def _same_spectrum(a: np.ndarray, b: np.ndarray, tol: float) -> float:
    """Largest distance from an eigenvalue of one set to the nearest of the other (both ways)."""
    d1 = max(np.min(np.abs(b - x)) for x in a)
    d2 = max(np.min(np.abs(a - x)) for x in b)
    return max(d1, d2)


@pytest.mark.parametrize("method", ["zoh", "tustin"])
def test_sampled_loop_matches_python_control(design, method):
    """Φ_cl equals python-control's c2d of the open loop (ZOH) closed by hand with c2d of K."""
    G, E, K = design
    Ts = 0.02
    Kd = discretize_controller(K, Ts, method)
    Pd = ct.c2d(_plant_by_hand(G, E), Ts, "zoh")
    Kc = ct.c2d(ct.ss(K.lti.A, K.lti.B, K.lti.C, K.lti.D), Ts, method)
    # x⁺ = Pd.A x + Pd.B u, m = Pd.C x; u = Kc.C xk + Kc.D m; xk⁺ = Kc.A xk + Kc.B m
    A = np.block([[Pd.A + Pd.B @ Kc.D @ Pd.C, Pd.B @ Kc.C], [Kc.B @ Pd.C, Kc.A]])
    mine = np.linalg.eigvals(sampled_loop(G, E, Kd).transition)
    theirs = np.linalg.eigvals(A)
    assert mine.size == theirs.size
    assert _same_spectrum(mine, theirs, 1e-8) < 1e-8
    # and python-control's own feedback of the two discrete systems
    fb = ct.feedback(Pd, Kc, sign=1)
    assert _same_spectrum(mine, np.linalg.eigvals(fb.A), 1e-8) < 1e-8


def test_small_sample_time_tends_to_the_continuous_verdict(design):
    """ln ρ / Ts → the continuous loop's largest real part (the null mode set aside in both)."""
    G, E, K = design
    cont = rc.evaluate_loop(G, E, K).max_real
    errs = []
    for Ts in (1e-2, 1e-3, 1e-4):
        for method in ("zoh", "tustin"):
            v = sampled_verdict(G, E, discretize_controller(K, Ts, method))
            assert v.status == "stable" and len(v.verdict.null_modes) == 1
            errs.append(abs(v.growth_rate - cont))
    assert errs[-1] < 1e-5 * abs(cont) + 1e-9
    assert errs[-1] <= errs[0]


def test_beyond_the_largest_stable_sample_time_is_unstable(design):
    G, E, K = design
    st = stable_sample_time(G, E, K, "zoh", start=0.02, decades=1.5, bisections=6)
    assert st.bounded and st.sample_time is not None and st.limit_status == "unstable"
    assert sampled_verdict(G, E, discretize_controller(K, st.sample_time, "zoh")).status == "stable"
    assert sampled_verdict(G, E, discretize_controller(K, st.limit, "zoh")).status == "unstable"
    assert sampled_verdict(G, E, discretize_controller(K, 4 * st.limit, "zoh")).status == "unstable"


def test_evaluate_loop_takes_a_discrete_controller(design):
    G, E, K = design
    Kd = discretize_controller(K, 0.01)
    v = rc.evaluate_loop(G, E, Kd)
    s = sampled_verdict(G, E, Kd)
    assert v.status == s.status == "stable" and np.isclose(v.max_real, s.growth_rate) and np.isnan(v.hinf)
    # a plain discrete-time control.StateSpace works too
    v2 = rc.evaluate_loop(G, E, Kd.to_statespace())
    assert v2.status == "stable" and np.isclose(v2.max_real, v.max_real)


def test_discrete_environment_and_model_refused_clearly(design):
    G, E, K = design
    Ed = ct.c2d(E.to_statespace(), 0.1)
    for call in (lambda: rc.evaluate_loop(G, Ed, K), lambda: rc.design_hinf(G, Ed)):
        with pytest.raises(SystemTypeError, match="continuous") as exc:
            call()
        assert isinstance(exc.value, DiscreteTimeError) and isinstance(exc.value, ShapeError)
    with pytest.raises(SystemTypeError, match="sampled-data"):
        rc.closed_loop(G, E, discretize_controller(K, 0.01))
    with pytest.raises(SystemTypeError, match="discretize"):
        sampled_verdict(G, E, K)
    with pytest.raises(SystemTypeError, match="already discrete"):
        discretize_controller(discretize_controller(K, 0.01), 0.01)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), "0.1", True])
def test_bad_sample_time_refused(design, bad):
    with pytest.raises(ParameterError, match="sample_time"):
        discretize_controller(design[2], bad)


def test_methods_and_prewarp(design):
    K = design[2]
    with pytest.raises(ParameterError, match="method"):
        discretize_controller(K, 0.01, "matched")
    with pytest.raises(ParameterError, match="prewarp"):
        discretize_controller(K, 0.01, "prewarp")
    for m in METHODS:
        Kd = discretize_controller(K, 0.01, m, prewarp=10.0 if m == "prewarp" else None)
        assert isinstance(Kd, SampledController) and Kd.dt == 0.01 and Kd.method == m
        assert isinstance(Kd, ct.StateSpace) and ct.isdtime(Kd, strict=True)
        assert Kd.input_labels == K.input_labels and Kd.output_labels == K.output_labels
    # Tustin keeps the DC gain of K (z = 1 ↔ s = 0) away from its poles
    Kt = discretize_controller(ct.ss(-2.0, 1.0, 3.0, 0.5), 0.1)
    assert np.isclose(ct.dcgain(Kt), 0.5 + 1.5)


@pytest.mark.slow
def test_certified_path_with_the_ball_exponential_agrees(design):
    """The certified path (Arb's exponential of the exact data, enclosures) reaches the fast path's verdict."""
    from retrofit_control.analysis.sampled import sampled_null_modes
    from retrofit_control.linalg.schur import certified_schur_verdict
    from retrofit_control.model.interconnect import preexisting_verdict

    G, E, K = design
    for Ts, want in ((0.02, "stable"), (0.2, "unstable")):
        loop = sampled_loop(G, E, discretize_controller(K, Ts, "zoh"))
        _, head = preexisting_verdict(loop.parts["G"], loop.parts["E"])
        modes = sampled_null_modes(loop.increment, loop.Cz, head)
        assert len(modes) == 1
        c = certified_schur_verdict(loop.increment, null_mode=modes, exact=loop.exact)
        assert c.certified and c.status == want == sampled_verdict(G, E, discretize_controller(K, Ts, "zoh")).status


def test_discrete_subsystem_refused_clearly():
    with pytest.raises(SystemTypeError, match="continuous"):
        rc.Subsystem.from_statespace(ct.ss(-1.0, [[1.0, 1.0, 1.0]], [[1.0], [1.0], [1.0]], 0, 0.1),
                                     inputs={"v": [0], "d": [1], "u": [2]}, outputs={"w": [0], "z": [1], "y": [2]})


@pytest.mark.slow
def test_design_warns_near_the_edge(design):
    from retrofit_control.workflows.design import sampled_design

    G, E, K = design
    edge = stable_sample_time(G, E, K, "tustin").sample_time
    Kd, rep, warns = sampled_design(G, E, K, 0.8 * edge, "tustin")
    assert rep["verdict"]["verdict"] == "stable" and any("near the largest sample time" in w for w in warns)
    assert rep["largest_stable"]["tustin"]["largest_stable"] == pytest.approx(edge)
    _, rep, warns = sampled_design(G, E, K, 1.5 * rep["largest_stable"]["tustin"]["first_not_stable"], "tustin")
    assert rep["verdict"]["verdict"] != "stable" or any("near" in w for w in warns)
    with pytest.raises(ParameterError, match="sample method"):
        sampled_design(G, E, K, 0.01, "prewarp")
