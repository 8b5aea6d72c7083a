"""Per-channel and frequency weights of the module-controller design (synthesis/weights.py, issue 21)."""

import control as ct
import numpy as np
import pytest

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ShapeError
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import design_loop, design_model
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.synthesis.weights import FrequencyWeight, Weights


@pytest.fixture(scope="module")
def setup(net):
    G = net.subsystem
    return G, balanced_truncation(net.environment, 8).model


def _static(D):
    D = np.atleast_2d(D)
    return ct.ss(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D)


def _first_order(w: FrequencyWeight, n: int):
    s = ct.tf("s")
    return ct.append(*[ct.ss((w.hf_gain * s + w.dc_gain * w.corner) / (s + w.corner))] * n)


def _independent_gamma(G, M, khat, alpha, weights, reg) -> float:
    """‖F_l(W·P, K̂)‖∞ from python-control: the regularized plant of G⁺ written out again, the weights as transfer
    functions in series, the lower LFT by ct.lft (u = +K̂ y), the norm by a dense sweep refined at its peak."""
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
    Wz = _static(np.diag(zw)) if weights.z_filter is None else _first_order(weights.z_filter, d.z) * _static(np.diag(zw))
    Wu = _static(np.diag(a)) if weights.u_filter is None else _first_order(weights.u_filter, d.u) * _static(np.diag(a))
    W = ct.append(Wz, _static(np.eye(n)), Wu, _static(np.eye(ny)))
    K = khat.lti
    cl = (W * P).lft(ct.ss(K.A, K.B, K.C, K.D), nu=d.u, ny=ny)  # Skogestad A.7: u = +K y
    assert np.max(np.linalg.eigvals(cl.A).real) < 0
    w = np.logspace(-3, 4, 3000)
    H = cl.frequency_response(w).frdata  # (p, m, k)
    s = np.array([np.linalg.svd(H[:, :, i], compute_uv=False)[0] for i in range(w.size)])
    i = int(np.argmax(s))
    fine = np.linspace(w[max(i - 1, 0)], w[min(i + 1, w.size - 1)], 2001)
    Hf = cl.frequency_response(fine).frdata
    return float(max(s.max(), max(np.linalg.svd(Hf[:, :, k], compute_uv=False)[0] for k in range(fine.size))))


@pytest.mark.parametrize("weights, alpha", [
    (Weights(z=(1, 2, 1, 1, 3, 1), u=(1.0, 0.5, 2.0)), 0.2),
    (Weights(z_filter=FrequencyWeight(corner=2.0, dc_gain=1.0, hf_gain=10.0)), [0.05, 0.1, 0.2]),
    (Weights(u_filter=FrequencyWeight(corner=5.0, dc_gain=1.0, hf_gain=20.0)), 0.2),
])
def test_weighted_gamma_is_the_recomputed_closed_loop_norm(setup, weights, alpha):
    G, M = setup
    khat = design_hinf(G, M, alpha=alpha, weights=weights)
    ref = _independent_gamma(G, M, khat, alpha, weights, 1e-3)
    assert ref <= khat.gamma * (1 + 1e-6) and ref >= khat.gamma * (1 - 1e-4)
    assert khat.info["stabilization"].verdict.status == "stable"
    retrofit_controller(G, khat, M)  # K̂ still stabilizes G⁺: the retrofit structure is untouched


def _peak_frequency(G, M, khat) -> float:
    loop = design_loop(design_model(G, M), khat.lti).select(outputs=list(range(G.dims.z)))
    w = np.logspace(-2, 2, 400)
    return float(w[np.argmax([np.linalg.svd(loop.freqresp(x), compute_uv=False)[0] for x in w])])


def test_a_weight_on_a_band_moves_the_peak_away_from_it(setup):
    """At α = 0.05 the peak of σ_max(T̂_zd) is at 4.2 rad/s; z weighted 10× above 2 rad/s moves it below 1 rad/s."""
    G, M = setup
    plain = design_hinf(G, M, alpha=0.05)
    high = design_hinf(G, M, alpha=0.05, weights=Weights(z_filter=FrequencyWeight(corner=2.0, hf_gain=10.0)))
    assert _peak_frequency(G, M, plain) > 2.0
    assert _peak_frequency(G, M, high) < 1.0


def test_alpha_per_channel_and_sizes(setup):
    G, M = setup
    a = design_hinf(G, M, alpha=0.2)
    b = design_hinf(G, M, alpha=[0.2, 0.2, 0.2])
    assert b.gamma == pytest.approx(a.gamma, rel=1e-9)
    with pytest.raises(ShapeError, match="one per u channel"):
        design_hinf(G, M, alpha=[0.1, 0.2])
    with pytest.raises(ShapeError, match="z_weights must have 6"):
        design_hinf(G, M, weights=Weights(z=(1.0, 2.0)))
