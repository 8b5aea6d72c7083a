"""Frequency weights given as state-space systems (synthesis/weights.py: StateSpaceWeight).

References built independently: the regularized generalized plant of G⁺ written out again from G⁺'s matrices, the
weights as python-control systems in series, the lower LFT by ``control.lft`` and the H∞ norm by a dense sweep
refined at its peak with ``scipy.optimize.minimize_scalar``.
"""

import control as ct
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import design_loop, design_model
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.synthesis.weights import FrequencyWeight, StateSpaceWeight, Weights


@pytest.fixture(scope="module")
def setup(net):
    G = net.subsystem
    return G, balanced_truncation(net.environment, 8).model


def _bandpass(w0: float, gain: float, zeta: float = 0.5) -> StateSpaceWeight:
    """1 + gain·2ζω₀s/(s² + 2ζω₀s + ω₀²): 1 away from ω₀, 1 + gain at ω₀ (second order: no FrequencyWeight)."""
    return StateSpaceWeight(np.array([[0.0, 1.0], [-w0**2, -2 * zeta * w0]]), np.array([[0.0], [1.0]]),
                            np.array([[0.0, gain * 2 * zeta * w0]]), np.array([[1.0]]))


def _static(D):
    D = np.atleast_2d(D)
    return ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)


def _weight_ss(f: StateSpaceWeight, n: int):
    """The weight on n channels as python-control builds it: n copies appended, or the full realization."""
    one = ct.ss(f.A, f.B, f.C, f.D) if f.A.size else _static(f.D)
    return one if f.channels == n else ct.append(*[one] * n)


def _sigma(sys, w: float) -> float:
    return float(np.linalg.svd(sys(1j * w), compute_uv=False)[0])


def _hinf_by_sweep(cl) -> float:
    w = np.logspace(-3, 4, 1000)
    s = np.array([_sigma(cl, x) for x in w])
    i = int(np.argmax(s))
    lo, hi = w[max(i - 1, 0)], w[min(i + 1, w.size - 1)]
    res = minimize_scalar(lambda x: -_sigma(cl, x), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * hi})
    return float(max(s.max(), -res.fun, _sigma(cl, 0.0)))


def _independent_gamma(G, M, khat, alpha, weights: Weights, reg: float = 1e-3) -> float:
    plus = design_model(G, M)
    n, d = plus.n, plus.dims
    ny = d.y + d.w
    a = np.broadcast_to(np.asarray(alpha, float), (d.u,)) * np.asarray(weights.u or np.ones(d.u))
    zw = np.asarray(weights.z or np.ones(d.z))
    B = np.hstack([plus.W, np.zeros((n, ny)), plus.B])
    C = np.vstack([plus.S, reg * np.eye(n), np.zeros((d.u, n)), plus.C, plus.Gamma])
    D = np.zeros((C.shape[0], B.shape[1]))
    D[d.z + n:d.z + n + d.u, d.d + ny:] = np.eye(d.u)
    D[d.z + n + d.u:, d.d:d.d + ny] = reg * np.eye(ny)
    P = ct.ss(plus.A, B, C, D)
    Wz = _static(np.diag(zw)) if weights.z_filter is None else _weight_ss(weights.z_filter, d.z) * _static(np.diag(zw))
    Wu = _static(np.diag(a)) if weights.u_filter is None else _weight_ss(weights.u_filter, d.u) * _static(np.diag(a))
    W = ct.append(Wz, _static(np.eye(n)), Wu, _static(np.eye(ny)))
    K = khat.lti
    cl = (W * P).lft(ct.ss(K.A, K.B, K.C, K.D), nu=d.u, ny=ny)  # u = +K y
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    return _hinf_by_sweep(cl)


def _u_weight() -> StateSpaceWeight:
    """A full 3 × 3 u weight: a coupled roll-off (two states), D nonsingular."""
    A = np.array([[-20.0, 5.0], [0.0, -50.0]])
    B = np.array([[1.0, 0.5, 0.0], [0.0, 1.0, 1.0]])
    C = np.array([[30.0, 0.0], [0.0, 20.0], [10.0, 10.0]])
    D = np.diag([1.0, 2.0, 1.5]) + 0.1
    return StateSpaceWeight(A, B, C, D)


@pytest.mark.parametrize("weights, alpha", [
    (Weights(z_filter=_bandpass(1.0, 3.0)), 0.2),
    (Weights(z=(1, 2, 1, 1, 3, 1), u_filter=_u_weight()), [0.05, 0.1, 0.2]),
])
def test_weighted_gamma_is_the_recomputed_closed_loop_norm(setup, weights, alpha):
    G, M = setup
    khat = design_hinf(G, M, alpha=alpha, weights=weights)
    ref = _independent_gamma(G, M, khat, alpha, weights)
    assert abs(ref / khat.gamma - 1) < 1e-6
    assert khat.info["stabilization"].verdict.status == "stable"
    retrofit_controller(G, khat, M)  # the retrofit structure is untouched: K̂ still maps (ŷ, ŵ) → u


def _design_loop_response(G, M, khat, w):
    loop = design_loop(design_model(G, M), khat.lti).select(outputs=list(range(G.dims.z)))
    return np.array([loop.freqresp(x) for x in w])


def test_first_order_filter_as_state_space_gives_the_same_design(setup):
    """FrequencyWeight(corner, dc, hf) and the same filter in another realization (state scaled by the corner)."""
    G, M = setup
    f = FrequencyWeight(corner=2.0, dc_gain=1.0, hf_gain=10.0)
    c = f.corner
    ss = StateSpaceWeight([[-c]], [[1.0]], [[c * (f.dc_gain - f.hf_gain)]], [[f.hf_gain]])
    w = np.logspace(-2, 3, 60)
    assert np.allclose(ss.gain(w), f.gain(w), rtol=1e-12)
    a = design_hinf(G, M, alpha=0.05, weights=Weights(z_filter=f))
    b = design_hinf(G, M, alpha=0.05, weights=Weights(z_filter=ss))
    assert b.gamma == pytest.approx(a.gamma, rel=1e-5)
    ra, rb = _design_loop_response(G, M, a, w), _design_loop_response(G, M, b, w)
    assert np.abs(ra - rb).max() <= 1e-3 * np.abs(ra).max()


def _peak(G, M, khat, w):
    s = np.array([np.linalg.svd(r, compute_uv=False)[0] for r in _design_loop_response(G, M, khat, w)])
    return float(w[np.argmax(s)]), s


def test_a_weight_asking_less_around_the_peak_moves_the_peak_away(setup):
    """At α = 0.05 σ_max(T̂_zd) peaks at 4.2 rad/s, a resonance no K̂ damps (σ_max there 0.963 in every design);
    a band-pass z weight 10× around it (second order) is met there and frees the rest of the band: the peak moves
    below 1.4 rad/s (measured 0.44) and σ_max at 4.2 rad/s does not rise."""
    G, M = setup
    w = np.logspace(-2, 2, 400)
    w_plain, s_plain = _peak(G, M, design_hinf(G, M, alpha=0.05), w)
    assert 3.0 < w_plain < 6.0
    khat = design_hinf(G, M, alpha=0.05, weights=Weights(z_filter=_bandpass(w_plain, 9.0)))
    w_new, s_new = _peak(G, M, khat, w)
    assert w_new < w_plain / 3
    i = int(np.argmin(np.abs(w - w_plain)))
    assert s_new[i] <= s_plain[i] * (1 + 1e-3)


def test_per_channel_weight_is_repeated_and_a_full_one_kept():
    f = _bandpass(1.0, 2.0)
    F = f.realization(3)
    assert F.A.shape == (6, 6) and F.D.shape == (3, 3)
    H = F.C @ np.linalg.solve(1j * np.eye(6) - F.A, F.B) + F.D
    h = f.C @ np.linalg.solve(1j * np.eye(2) - f.A, f.B) + f.D
    assert np.allclose(H, h[0, 0] * np.eye(3))
    u = _u_weight()
    assert np.array_equal(u.realization(3).A, u.A) and np.array_equal(u.realization(3).D, u.D)


def test_refusals_name_the_weight_and_the_fix(setup):
    G, M = setup
    with pytest.raises(ParameterError, match=r"wz\.npz.*not stable.*left half-plane"):
        StateSpaceWeight([[0.5]], [[1.0]], [[1.0]], [[1.0]], source="wz.npz")
    with pytest.raises(ShapeError, match=r"wz\.npz.*D is 1 × 2.*square"):
        StateSpaceWeight([[-1.0]], [[1.0, 1.0]], [[1.0]], [[1.0, 0.0]], source="wz.npz")
    with pytest.raises(ShapeError, match=r"expected A \(n × n\), B \(n × 1\)"):
        StateSpaceWeight([[-1.0]], [[1.0], [2.0]], [[1.0]], [[1.0]])
    two = StateSpaceWeight(-np.eye(2), np.eye(2), np.eye(2), np.eye(2), source="wz.npz")
    with pytest.raises(ShapeError, match=r"z_filter.*wz\.npz.*2 channels.*group of 6.*1 × 1.*6 × 6"):
        design_hinf(G, M, weights=Weights(z_filter=two))
    singular = StateSpaceWeight([[-1.0]], [[1.0]], [[1.0]], [[0.0]], source="wu.npz")
    with pytest.raises(ParameterError, match=r"wu\.npz.*singular feedthrough"):
        design_hinf(G, M, weights=Weights(u_filter=singular))
    with pytest.raises(ParameterError, match="FrequencyWeight or a StateSpaceWeight"):
        Weights(z_filter=np.eye(2))
