"""H∞ module-controller designs (synthesis/hinf.py; eq. Jalp): each γ equals the independently computed
closed-loop norm.

The regularized generalized plant and its closed loop with K̂ are built from the raw matrices of G and
Ḡ_apx (``strategies.regularized_loop``), not with ``generalized_plant``/``lft_closed_loop``.
"""

import control
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    DEFAULT_GAP,
    Regularization,
    stabilizes,
)
from strategies import make_case, paper_models, plus_matrices, regularized_loop, sweep_peak


def _check_gamma(G, model, K, alpha=0.2):
    reg = K.regularization
    cl = regularized_loop(G, model, K.lti, alpha, reg)
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    peak = sweep_peak(cl, wmin=1e-3, wmax=1e3, num=1500)
    ctrl = control.norm(cl.to_statespace(), p="inf", tol=1e-10)
    assert peak <= K.gamma * (1 + 1e-8)
    assert K.gamma == pytest.approx(peak, rel=1e-6)
    assert K.gamma == pytest.approx(ctrl, rel=1e-6)
    assert K.gamma_lower < K.gamma_optimal <= K.gamma
    # the γ iteration stops within the gap of the optimum; K̂ is then synthesized γ_margin above it
    assert (K.gamma_optimal - K.gamma_lower) / K.gamma_optimal <= DEFAULT_GAP * (1 + 1e-9)
    assert K.gamma <= (1 + K.info["gamma_margin"]) * K.gamma_optimal * (1 + 1e-5)
    return cl


@pytest.mark.parametrize("which", ["none", "static", "bt4"])
def test_hinf_gamma_is_the_closed_loop_norm(net, which):
    G = net.subsystem
    model = paper_models(net)[which]
    K = design_hinf(G, model, alpha=0.2)
    assert K.method == "hinf" and K.regularization == Regularization()
    assert K.lti.n_inputs == G.dims.y + G.dims.w and K.lti.n_outputs == G.dims.u
    _check_gamma(G, model, K)
    assert stabilizes(G, K, model)
    # J_α (eq. Jalp, no regularization): the norm of d → (z, αu) of the same loop, ≤ γ
    cl = regularized_loop(G, model, K.lti, 0.2, Regularization(1e-300, 1e-300))
    nz, nd = G.dims.z, G.dims.d
    npl = cl.A.shape[0] - K.n_states
    sel = LTI(cl.A, cl.B[:, :nd], np.vstack([cl.C[:nz], cl.C[nz + npl :]]), np.zeros((nz + G.dims.u, nd)))
    assert K.j_alpha == pytest.approx(sweep_peak(sel, wmin=1e-3, wmax=1e3, num=1500), rel=1e-6)
    assert K.j_alpha <= K.gamma * (1 + 1e-9)


def test_hinf_result_does_not_depend_on_gamma_start(net):
    """The bracketing/bisection of γ reaches the same optimum from far below, far above and near it."""
    G = net.subsystem
    ref = design_hinf(G, None, alpha=0.2)
    for start in (1e-3, 0.5, ref.gamma * 1.0005, 50.0, 1e4):
        K = design_hinf(G, None, alpha=0.2, gamma_start=start)
        _check_gamma(G, None, K)
        assert K.gamma == pytest.approx(ref.gamma, rel=2 * DEFAULT_GAP)


def test_hinf_with_other_regularization_and_gap(net):
    G = net.subsystem
    reg = Regularization(eps_n=1e-2, eps_x=1e-2)
    K = design_hinf(G, net.static_model(), alpha=0.5, regularization=reg, gap=1e-2)
    assert K.regularization == reg and K.alpha == 0.5
    cl = regularized_loop(G, net.static_model(), K.lti, 0.5, reg)
    assert K.gamma == pytest.approx(sweep_peak(cl, num=1500), rel=1e-6)
    assert (K.gamma_optimal - K.gamma_lower) / K.gamma_optimal <= 1e-2


def test_hinf_on_random_unstable_problems():
    """Small random problems with an unstable G⁺ (unstable G and unstable Ḡ_apx)."""
    rng = np.random.default_rng(11)
    done = 0
    while done < 4:
        c = make_case(rng, n=3, nu=1, nv=1, nw=1, nd=1, nz=1, ny=1, na=1, env_kind="stabilizer",
                      model_kind="unstable")
        if c is None:
            continue
        Ap, _, _ = plus_matrices(c.G, c.model)
        assert np.max(np.linalg.eigvals(Ap).real) > 0
        K = design_hinf(c.G, c.model, alpha=1.0)
        _check_gamma(c.G, c.model, K, alpha=1.0)
        done += 1


def test_hinf_gamma_is_certified_even_when_the_steering_estimate_is_low(net, monkeypatch):
    """The γ iteration is steered by modal_peak_estimate (a lower bound); the controller returned is
    certified afterwards.  With an estimate made 2 % too low, γ's that the controller actually misses can be
    accepted during the iteration, yet the returned γ is still the closed-loop norm and ≤ the γ it was
    synthesized for (the certification skips the controllers that miss theirs)."""
    from retrofit_control.linalg import modal

    real = modal.modal_peak_estimate
    monkeypatch.setattr(modal, "modal_peak_estimate", lambda *a, **k: (0.98 * real(*a, **k)[0], 0.0))
    G = net.subsystem
    model = paper_models(net)["bt4"]
    K = design_hinf(G, model, alpha=0.2)
    cl = _check_gamma(G, model, K)
    assert K.gamma == pytest.approx(hinf_norm(cl, method="ab13dd"), rel=1e-8)
    monkeypatch.undo()
    assert K.gamma == pytest.approx(design_hinf(G, model, alpha=0.2).gamma, rel=2 * DEFAULT_GAP)


def test_hinf_synthesis_failure_of_every_certification_is_a_synthesis_error(net, monkeypatch):
    """If no accepted controller passes the certified norm check, design_hinf raises SynthesisError."""
    from retrofit_control.errors import SynthesisError
    from retrofit_control.synthesis import hinf as mc

    monkeypatch.setattr(mc, "stable_peak_gain", lambda *a, **k: (True, np.inf))
    with pytest.raises(SynthesisError, match="certified"):
        design_hinf(net.subsystem, None, alpha=0.2)


def test_power_fit_root_recovers_an_exact_power_law():
    """_power_fit_root: with a(γ) = γ − k (γ − γ*)^q through three points, γ* is recovered (q = 1, 1.5, 2)."""
    from retrofit_control.synthesis.hinf import _power_fit_root

    for q in (1.0, 1.5, 2.0):
        g_star, k = 0.93, 0.4
        pts = [(g, g - k * (g - g_star) ** q) for g in (0.95, 0.97, 1.0)]
        assert _power_fit_root(pts, 0.5) == pytest.approx(g_star, rel=1e-9)
    assert _power_fit_root([(1.0, 0.99), (1.1, 1.05), (1.2, 1.1)], 1.0) is None  # no room below γ₁


@settings(max_examples=60, deadline=None)
@given(
    g_star=st.floats(0.05, 50.0),
    q=st.floats(0.7, 3.0),
    k=st.floats(0.05, 0.9),
    offsets=st.lists(st.floats(1e-4, 1.0), min_size=3, max_size=3, unique=True),
)
@example(g_star=1.0, q=1.0, k=0.5, offsets=[1.0, 0.5, 0.99999])  # two γ 1e-5 apart: the mismatch is rounding there
def test_power_fit_root_agrees_with_brents_method(g_star, q, k, offsets):
    """The grid refinement that replaced scipy.optimize.brentq (start-up) finds the root of the same bracket: on
    random power laws a(γ) = γ − k (γ − γ*)^q it returns brentq's root of the slope mismatch to 1e-11 γ₁, or, where
    two γ nearly coincide and the mismatch's sign flips by rounding across the root (hypothesis found γ 1e-5
    apart: roots 2.2e-11 apart, both with a mismatch of 1e-11), a point where the mismatch is within its rounding
    (64 ε max|log f| / the smallest log-spacing of the γ from the root)."""
    from scipy.optimize import brentq

    from retrofit_control.synthesis.hinf import _power_fit_root

    gs = sorted(g_star * (1.0 + o) for o in offsets)
    pts = [(g, g - k * g_star * ((g - g_star) / g_star) ** q) for g in gs]
    lo = 0.5 * g_star
    root = _power_fit_root(pts, lo)
    G = np.array(gs)
    y = np.log(np.array([g - a for g, a in pts]))

    def mismatch(g):
        x = np.log(G - g)
        return (y[1] - y[0]) / (x[1] - x[0]) - (y[2] - y[1]) / (x[2] - x[1])

    cand = G[0] - np.geomspace(1e-9 * G[0], G[0] - lo, 300)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.array([mismatch(c) for c in cand])
    ok = np.isfinite(r)
    flips = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(r[:-1]) != np.sign(r[1:])))
    if not flips.size:
        assert root is None
        return
    i = int(flips[0])
    expected = brentq(mismatch, cand[i + 1], cand[i], xtol=1e-13 * G[0])
    noise = 64 * np.finfo(float).eps * np.max(np.abs(y)) / np.min(np.abs(np.diff(np.log(G - expected))))
    assert root is not None and (abs(root - expected) <= 1e-11 * G[0] or abs(mismatch(root)) <= noise)
    assert root == pytest.approx(g_star, rel=1e-6) or abs(mismatch(root)) < 1e-6


def test_a_small_overshoot_of_gamma_does_not_raise_gamma_lower(net, monkeypatch):
    """Near the optimum SB10FD's nearly all-pass loops overshoot γ by ~1e-6 through rounding (review). With
    every estimate inflated by 2e-6 the iteration still converges within the gap, γ is the certified norm
    of the returned loop, and gamma_lower stays below it."""
    from retrofit_control.linalg import modal

    real = modal.modal_peak_estimate
    monkeypatch.setattr(modal, "modal_peak_estimate", lambda *a, **k: (real(*a, **k)[0] * (1 + 2e-6), 0.0))
    G = net.subsystem
    model = paper_models(net)["static"]
    K = design_hinf(G, model, alpha=0.2)
    _check_gamma(G, model, K)


def test_hinf_without_certificates_is_the_same_controller(net):
    """certificates=False: the same K̂ and γ, no proof or diagnostics in info; both are made on demand, equal to
    the eager ones."""
    from retrofit_control.synthesis.stabilization import stabilization_verdict

    G = net.subsystem
    full = design_hinf(G, None, alpha=0.2)
    lean = design_hinf(G, None, alpha=0.2, performance=False, certificates=False)
    for a, b in zip((full.lti.A, full.lti.B, full.lti.C, full.lti.D), (lean.lti.A, lean.lti.B, lean.lti.C, lean.lti.D)):
        assert np.array_equal(a, b)
    assert lean.gamma == full.gamma and lean.gamma_lower == full.gamma_lower
    assert not {"stabilization", "loop_conditioning", "controller_conditioning"} & set(lean.info)
    assert stabilization_verdict(G, lean).status == stabilization_verdict(G, full).status == "stable"
    assert lean.conditioning["a_k_norm1"] == full.conditioning["a_k_norm1"]
