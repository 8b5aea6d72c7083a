"""The least-squares FIR estimate and its sampling distribution (envmodels/identification/fir.py).

References: numpy's lstsq on the explicitly formed lagged regression (the estimate, the residual variance and
(ΦᵀΦ)⁻¹), and the true coefficients of simulated FIR systems (the calibration of the covariance).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.identification.fir import LEAST_SQUARES, least_squares_impulse_response
from retrofit_control.errors import DataError, IdentificationError


def _regression(w, y, n, first):
    """Φ (rows k = n … N−1, columns input-major: input a, lags first … n) formed explicitly."""
    N, m = w.shape
    cols = [w[n - lag : N - lag, a] for a in range(m) for lag in range(first, n + 1)]
    return np.column_stack(cols), y[n:]


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), m=st.integers(1, 3), q=st.integers(1, 2), n=st.integers(2, 12),
       known=st.booleans())
def test_the_estimate_and_its_covariance_are_those_of_lstsq(seed, m, q, n, known):
    rng = np.random.default_rng(seed)
    N = 60 * m * n
    w = rng.standard_normal((N, m))
    v = rng.standard_normal((N, q))
    D0 = rng.standard_normal((q, m)) if known else None
    est = least_squares_impulse_response(w, v, 0.1, n_lags=n, feedthrough=D0)
    first = 1 if known else 0
    y = v - w @ D0.T if known else v
    Phi, Y = _regression(w, y, n, first)
    theta, res, *_ = np.linalg.lstsq(Phi, Y, rcond=None)
    p = n - first + 1
    got = est.markov[first:].transpose(2, 0, 1).reshape(m * p, q)  # back to input-major rows
    np.testing.assert_allclose(got, theta, rtol=1e-8, atol=1e-10)
    s2 = np.sum((Y - Phi @ theta) ** 2, axis=0) / (Phi.shape[0] - m * p)
    np.testing.assert_allclose(est.noise_variance, s2, rtol=1e-8)
    inv = np.linalg.inv(Phi.T @ Phi)
    for o, F in enumerate(est.covariance_factors):
        np.testing.assert_allclose(F @ F.T, s2[o] * inv, rtol=1e-7, atol=1e-12 * s2[o])
    assert est.kernel == LEAST_SQUARES and est.feedthrough_known == known and est.rows == N - n
    if known:
        np.testing.assert_array_equal(est.markov[0], D0)
    assert not est.collapsed.any() and not est.saturated.any() and est.flags == ()


def test_the_covariance_is_calibrated():
    """Over 40 records of a known FIR system (white input, white noise), z = (θ̂ − θ)/sd has the moments of a
    standard normal: mean of z² within 0.1 of 1 over all coefficients, and 95 % of |z| below 2.1; and the
    draws of ``sample_markov`` have that covariance."""
    rng = np.random.default_rng(3)
    m, n, N = 2, 10, 1500
    h = rng.standard_normal((n, 1, m)) * 0.7 ** np.arange(1, n + 1)[:, None, None]
    zs = []
    for _ in range(40):
        w = rng.standard_normal((N, m))
        v = np.zeros((N, 1))
        for lag in range(1, n + 1):
            v[lag:] += w[:-lag] @ h[lag - 1].T
        v += 0.3 * rng.standard_normal(v.shape)
        est = least_squares_impulse_response(w, v, 0.05, n_lags=n, feedthrough=np.zeros((1, m)))
        sd = np.sqrt(np.sum(est.covariance_factors[0] ** 2, axis=1)).reshape(m, n).T  # (lag, input)
        zs.append((est.markov[1:, 0, :] - h[:, 0, :]) / sd)
    z = np.concatenate([x.ravel() for x in zs])
    assert abs(np.mean(z**2) - 1.0) < 0.1
    assert np.quantile(np.abs(z), 0.95) < 2.1
    draws = est.sample_markov(4000, 0)[:, 1:, 0, :]
    emp = np.std(draws, axis=0)
    np.testing.assert_allclose(emp, sd, rtol=0.06)


def test_bad_inputs_are_refused():
    rng = np.random.default_rng(0)
    w = rng.standard_normal((200, 2))
    v = rng.standard_normal((200, 1))
    with pytest.raises(IdentificationError, match="equations"):
        least_squares_impulse_response(w, v, 0.1, n_lags=80)
    with pytest.raises(DataError, match="not shorter than the longest record"):
        least_squares_impulse_response(w, v, 0.1, n_lags=200)
    with pytest.raises(DataError, match="feedthrough"):
        least_squares_impulse_response(w, v, 0.1, n_lags=5, feedthrough=np.zeros((2, 2)))
    twin = np.column_stack([w[:, 0], w[:, 0]])
    with pytest.raises(IdentificationError, match="rank-deficient"):
        least_squares_impulse_response(twin, v, 0.1, n_lags=5)
