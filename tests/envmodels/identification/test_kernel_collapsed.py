"""A collapsed kernel is "not identified", not "zero" (envmodels/identification/kernel.py, ``kept_prior``).

One synthetic 2 × 2 FIR system: v[0] ← w[0] and v[1] ← w[1] strong, v[0] ← w[1] truly absent, v[1] ← w[0]
weak (DC gain ≈ 0.96 against ≈ 5 and ≈ 3.3 of the strong paths).  From a long clean record the absent path's
kernel collapses and the kept prior's posterior stays at zero (the data determine it); from a short noisy
record the weak path's kernel collapses (hidden by the noise) and the kept prior's posterior covers its true
DC gain, which the collapsed posterior excludes with certainty.  References: the simulated truth, and the
posterior recomputed by dense linear algebra (Φ formed, Gaussian conditioning) with the kept prior.
"""

import numpy as np
import pytest

from retrofit_control.envmodels.identification.kernel import kernel_impulse_response
from retrofit_control.envmodels.identification.kernel_likelihood import kernel_matrix
from retrofit_control.errors import IdentificationError

WEAK = 0.1


def _simulate(n: int, noise: float, seed: int):
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((n, 2))
    v, x = np.zeros((n, 2)), np.zeros(3)
    for k in range(1, n):
        x = np.array([0.8 * x[0] + w[k - 1, 0], 0.7 * x[1] + w[k - 1, 1], 0.9 * x[2] + w[k - 1, 0]])
        v[k] = [x[0], x[1] + WEAK * x[2]]
    return w, v + noise * rng.standard_normal((n, 2))


def _true_markov(lags: int) -> np.ndarray:
    k = np.arange(lags)
    h = np.zeros((lags, 2, 2))
    h[:, 0, 0], h[:, 1, 1], h[:, 1, 0] = 0.8**k, 0.7**k, WEAK * 0.9**k
    return h


@pytest.fixture(scope="module")
def clean():
    w, v = _simulate(2000, 0.1, 0)
    return w, v, kernel_impulse_response(w, v, 1.0, n_lags=30, feedthrough=np.zeros((2, 2)))


@pytest.fixture(scope="module")
def noisy():
    w, v = _simulate(300, 2.0, 2)
    return w, v, kernel_impulse_response(w, v, 1.0, n_lags=30, feedthrough=np.zeros((2, 2)))


def test_truly_absent_path_stays_zero(clean):
    _, _, est = clean
    assert est.collapsed[0, 1]
    rec = next(k for k in est.kept_prior["kernels"] if (k["output"], k["input"]) == (0, 1))
    assert rec["reference"] == [0, 0]  # the identified kernel of the same output
    # the data reject the reference's scale for an absent path: it is lowered to the profile likelihood's 95 % bound
    assert rec["scale_bound"] < 1e-2
    kept = est.with_collapsed_prior()
    dc = kept.sample_markov(400, 1)[:, 1:, 0, 1].sum(axis=1)
    lo, hi = np.quantile(dc, [0.05, 0.95])
    strong = float(est.markov[1:, 0, 0].sum())
    assert lo <= 0.0 <= hi and hi - lo < 0.02 * strong  # zero, and known to be near zero
    # an output without a collapsed kernel keeps its posterior exactly
    for o in range(2):
        if not est.collapsed[o].any():
            np.testing.assert_array_equal(kept.markov[:, o], est.markov[:, o])
            np.testing.assert_array_equal(kept.covariance_factors[o], est.covariance_factors[o])


def test_path_hidden_by_noise_is_drawn_from_its_kept_prior(noisy):
    _, _, est = noisy
    assert est.collapsed[1, 0]
    truth = float(_true_markov(31)[1:, 1, 0].sum())
    zero = est.sample_markov(400, 1)[:, 1:, 1, 0].sum(axis=1)
    assert np.max(np.abs(zero)) < 0.05 * truth  # the collapsed posterior: near zero with near certainty
    rec = next(k for k in est.kept_prior["kernels"] if (k["output"], k["input"]) == (1, 0))
    assert rec["posterior_to_prior"] > 0.02  # the data leave much of the prior
    assert rec["scale_bound"] > 0.0
    dc = est.with_collapsed_prior().sample_markov(400, 1)[:, 1:, 1, 0].sum(axis=1)
    lo, hi = np.quantile(dc, [0.05, 0.95])
    assert lo <= truth <= hi


def test_kept_posterior_is_gaussian_conditioning_with_the_kept_prior(noisy):
    """Dense reference (Φ formed): the kept posterior N(θ̂, S) of output 1 is the conditioning of a Gaussian
    prior N(0, P) on y = Φθ + e, e ~ N(0, σ²I): S⁻¹θ̂ = Φᵀy/σ² for one σ², and P = (S⁻¹ − ΦᵀΦ/σ²)⁻¹ is
    block-diagonal with, at the collapsed input 0, the TC kernel of the reference kernel (1, 1) at the same
    scale in unit-rms units times the profile-likelihood bound, and at input 1 that fitted kernel itself (both
    times the one ratio of the re-profiled to the fitted noise variance)."""
    w, v, est = noisy
    o, n = 1, est.n_lags
    rec = next(k for k in est.kept_prior["kernels"] if (k["output"], k["input"]) == (1, 0))
    assert rec["reference"] == [1, 1]
    N = w.shape[0]
    Phi = np.hstack([np.column_stack([w[n - i : N - i, a] for i in range(1, n + 1)]) for a in range(2)])
    y = v[n:, o]
    kept = est.with_collapsed_prior()
    S = kept.covariance(o)
    theta = np.concatenate([kept.markov[1:, o, a] for a in range(2)])
    Si = np.linalg.inv(S)
    r, b = Si @ theta, Phi.T @ y
    s2 = float(b @ b) / float(r @ b)  # r = b/σ²
    np.testing.assert_allclose(r * s2, b, rtol=1e-6, atol=1e-6 * np.abs(b).max())
    P = np.linalg.inv(Si - Phi.T @ Phi / s2)
    hyp, sw = est.hyperparameters, np.sqrt(np.mean(w**2, axis=0))
    K1 = kernel_matrix("tc", n, hyp["c"][1, 1], hyp["lambda"][1, 1])
    # the reference's scale times the profile likelihood's bound (1 where the data do not reject the reference)
    K0 = kernel_matrix("tc", n, hyp["c"][1, 1] * (sw[1] / sw[0]) ** 2 * rec["scale_bound"], hyp["lambda"][1, 1])
    ratio = float(np.trace(P[n:, n:])) / float(np.trace(K1))
    assert 0.2 < ratio < 5.0  # σ² re-profiled: near the fitted one
    tol = 1e-4 * ratio * float(np.max(K1))
    np.testing.assert_allclose(P[n:, n:], ratio * K1, atol=tol)
    np.testing.assert_allclose(P[:n, :n], ratio * K0, atol=tol)
    np.testing.assert_allclose(P[:n, n:], 0.0, atol=tol)


def test_no_reference_refuses(noisy):
    _, _, est = noisy
    kp = dict(est.kept_prior)
    kp["kernels"] = [dict(k, reference=None) for k in kp["kernels"]]
    from dataclasses import replace

    with pytest.raises(IdentificationError, match="no prior to keep"):
        replace(est, kept_prior=kp).with_collapsed_prior()


def test_rescaled_keeps_the_kept_posterior(noisy):
    _, _, est = noisy
    r = est.rescaled(2.0, 3.0)
    np.testing.assert_allclose(r.with_collapsed_prior().markov, est.with_collapsed_prior().markov * 1.5)
    np.testing.assert_allclose(r.kept_prior["covariance_factors"][1], est.kept_prior["covariance_factors"][1] * 1.5)
