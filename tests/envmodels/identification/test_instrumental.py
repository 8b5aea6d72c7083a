"""The instrumental-variable path (envmodels/identification/instrumental.py, ``method="iv"``)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from retrofit_control.envmodels.identification import era, generate_data, identify_environment
from retrofit_control.envmodels.identification import instrumental as ivm
from retrofit_control.envmodels.reduction import modeling_error_hinf, static_model
from retrofit_control.errors import DataError, RetrofitError


def _stable(rng, n, margin=0.6):
    """A random discrete-time state matrix with spectral radius ``margin``."""
    A = rng.standard_normal((n, n))
    return margin * A / np.max(np.abs(np.linalg.eigvals(A)))


def _markov(A, B, C, n_markov):
    """[0, CB, CAB, …] of a strictly proper discrete system, layout (q, m, n_markov)."""
    h = np.zeros((C.shape[0], B.shape[1], n_markov))
    M = B.copy()
    for k in range(1, n_markov):
        h[:, :, k] = C @ M
        M = A @ M
    return h


def _loop_data(seed, N, *, feedback=0.0, snr_w=1.0, noise_v=0.05, disturbance=0.0):
    """Discrete records of v = Ḡ w (2 states, 2 × 2, strictly proper) with w driven by r (and fed back v).

    w_clean = F(z)[r + feedback·(v_clean + e_v)] (the controller reads the noisy v), v_clean = Ḡ(z)(w_clean
    + n) with n a disturbance at Ḡ's input; recorded w = w_clean + e_w (errors in variables, e_w of
    standard deviation ``snr_w``·std(w_clean)), v = v_clean + e_v.  Returns (w, v, r, Markov parameters of Ḡ).
    """
    rng = np.random.default_rng(seed)
    Ag, Bg, Cg = _stable(rng, 2), rng.standard_normal((2, 2)), np.eye(2) + 0.3 * rng.standard_normal((2, 2))
    Af, Bf, Cf = _stable(rng, 2, 0.5), rng.standard_normal((2, 2)), rng.standard_normal((2, 2))
    r = rng.standard_normal((N, 2))
    ev = noise_v * rng.standard_normal((N, 2))
    nd = disturbance * rng.standard_normal((N, 2))
    # one linear system, state (x_g, x_f), inputs (r, e_v, n): x⁺ = A x + B (r, e_v, n)
    A = np.block([[Ag, Bg @ Cf], [feedback * Bf @ Cg, Af]])
    while np.max(np.abs(np.linalg.eigvals(A))) > 0.9:  # a stabilizing controller: lower the gain until stable
        feedback *= 0.5
        A = np.block([[Ag, Bg @ Cf], [feedback * Bf @ Cg, Af]])
    B = np.block([[np.zeros((2, 4)), Bg], [Bf, feedback * Bf, np.zeros((2, 2))]])
    U = np.hstack([r, ev, nd]) @ B.T
    X = np.empty((N, 4))
    x = np.zeros(4)
    for k in range(N):
        X[k] = x
        x = A @ x + U[k]
    v0, w0 = X[:, :2] @ Cg.T, X[:, 2:] @ Cf.T
    ew = snr_w * w0.std(axis=0) * rng.standard_normal((N, 2))
    return w0 + ew, v0 + ev, r, _markov(Ag, Bg, Cg, 12)


def _errors(w, v, r, h):
    exps, recs = [(w, v)], [r]
    h_iv = ivm.iv_markov(exps, recs, 1, 12, rcond=1e-12)
    h_ls = era.arx_markov(exps, 1, 12, rcond=1e-12)
    scale = np.linalg.norm(h)
    return np.linalg.norm(h_iv - h) / scale, np.linalg.norm(h_ls - h) / scale


def _trend(seed, **kw):
    """(IV, LS) relative Markov errors: mean over 8 records of 2 000 samples, and on all 16 000 samples."""
    w, v, r, h = _loop_data(seed, 16000, **kw)
    short = np.mean([_errors(w[i : i + 2000], v[i : i + 2000], r[i : i + 2000], h) for i in range(0, 16000, 2000)],
                    axis=0)
    return short, np.array(_errors(w, v, r, h))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_iv_consistent_where_least_squares_is_biased(seed):
    """Errors in variables (w at 0 dB): the IV error falls with the record, the least-squares error does not."""
    (iv_short, ls_short), (iv_long, ls_long) = _trend(seed)
    assert iv_long < 0.75 * iv_short  # an 8 times longer record: about 2.8 times smaller (1/√N) in theory
    assert ls_long > 0.9 * ls_short  # the bias stays
    assert ls_long > 3 * iv_long


@pytest.mark.parametrize("seed", [3, 4])
def test_iv_consistent_in_closed_loop(seed):
    """A controller feeding back the noisy v and a disturbance at Ḡ's input: IV consistent, least squares biased."""
    (iv_short, ls_short), (iv_long, ls_long) = _trend(seed, feedback=0.5, snr_w=0.3, noise_v=0.1, disturbance=0.3)
    assert iv_long < 0.75 * iv_short
    assert ls_long > 0.9 * ls_short  # the bias stays
    assert ls_long > 3 * iv_long


def _regression_by_hand(w, v, r, p, L):
    """Z, Φ, Y of the documented layout, row by row (independent of the module's block code)."""
    s0 = max(p, L - 1)
    Z, F, Y = [], [], []
    for k in range(s0, w.shape[0]):
        Z.append(np.concatenate([r[k - j] for j in range(L)]))
        row = [w[k]]
        for i in range(1, p + 1):
            row += [w[k - i], v[k - i]]
        F.append(np.concatenate(row))
        Y.append(v[k])
    return np.array(Z), np.array(F), np.array(Y)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), p=st.integers(1, 3), extra_lags=st.integers(0, 3), m=st.integers(1, 2),
       q=st.integers(1, 2), k_extra=st.integers(0, 1), chunked=st.booleans())
def test_iv_normal_equations(seed, p, extra_lags, m, q, k_extra, chunked):
    """θ̂ solves Φᵀ Z (ZᵀZ)⁻¹ Zᵀ Φ θ = Φᵀ Z (ZᵀZ)⁻¹ Zᵀ Y, computed with NumPy on the whole matrices."""
    rng = np.random.default_rng(seed)
    k = m + k_extra
    N = 300
    r = rng.standard_normal((N, k))
    w = np.cumsum(r[:, :m], axis=0) * 0.1 + rng.standard_normal((N, m))
    v = rng.standard_normal((N, q)) + w[:, :1] @ rng.standard_normal((1, q))
    L = ivm.default_instrument_lags(m, q, k, p) + extra_lags
    Z, F, Y = _regression_by_hand(w, v, r, p, L)
    P = Z @ np.linalg.solve(Z.T @ Z, Z.T)
    theta_np = np.linalg.solve(F.T @ P @ F, F.T @ P @ Y)
    saved = ivm.CHUNK_ENTRIES
    try:
        if chunked:  # several row blocks of the QR accumulation
            ivm.CHUNK_ENTRIES = 40 * (Z.shape[1] + F.shape[1] + q)
        theta, _ = ivm.iv_arx_coefficients([(w, v)], [r], p, L, rcond=1e-14)
    finally:
        ivm.CHUNK_ENTRIES = saved
    np.testing.assert_allclose(theta, theta_np, rtol=1e-7, atol=1e-9 * np.max(np.abs(theta_np)))
    Zm, Fm, Ym = ivm.iv_regression([(w, v)], [r], p, L)
    np.testing.assert_array_equal(Zm, Z)
    np.testing.assert_array_equal(Fm, F)
    np.testing.assert_array_equal(Ym, Y)


def test_errors_for_missing_and_insufficient_instruments():
    net = rc.paper_network(kc=4.0, rows=3, cols=3)  # dim w = 3, dim u = dim d = 3, a 6-state environment
    ex = generate_data(net, 30.0, 0.1, snr_db=40.0, seed=1)
    with pytest.raises(DataError, match="needs instruments"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="iv")
    with pytest.raises(RetrofitError, match="method 'iv' only"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="era", instruments=ex.excitation)
    with pytest.raises(DataError, match=r"dim r = 1 instrument channel\(s\) for dim w = 3"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="iv", instruments=ex.excitation[:, :1])
    with pytest.raises(DataError, match="samples but w has"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="iv", instruments=ex.excitation[:-1])
    const = ex.excitation.copy()
    const[:, 2] = 1.0
    with pytest.raises(DataError, match=r"instrument channel\(s\) \[2\] are constant"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="iv", instruments=const)
    bad = ex.excitation.copy()
    bad[5, 0] = np.nan
    with pytest.raises(DataError, match="NaN"):
        identify_environment(ex.w, ex.v, ex.dt, order=4, method="iv", instruments=bad)
    with pytest.raises(DataError, match="1 instrument record"):
        identify_environment([ex.w, ex.w], [ex.v, ex.v], ex.dt, order=4, method="iv", instruments=[ex.excitation])


def test_unrelated_instruments_are_refused():
    """Noise recorded beside the experiment is no instrument: the first-stage test refuses it."""
    net = rc.paper_network(kc=4.0)
    ex = generate_data(net, 300.0, 0.1, snr_db=40.0, seed=1)
    bogus = np.random.default_rng(7).standard_normal(ex.excitation.shape)
    with pytest.raises(DataError, match="do not excite"):
        identify_environment(ex.w, ex.v, ex.dt, order=8, method="iv", instruments=bogus, feedthrough=net.environment.D)


def _paper_iv(net, ex):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify_environment(ex.w, ex.v, ex.dt, order=8, method="iv", instruments=ex.excitation,
                                    feedthrough=net.environment.D)


@pytest.mark.slow
def test_end_to_end_paper_network():
    """identify_environment(method="iv") on the paper network: a stable model, better than the static model."""
    net = rc.paper_network(kc=4.0)
    ex = generate_data(net, 300.0, 0.1, snr_db=40.0, seed=1)
    ident = _paper_iv(net, ex)
    assert ident.method == "iv" and ident.order <= 8 and ident.stable
    static = static_model(net.environment).model
    assert modeling_error_hinf(net.environment, ident.model) < modeling_error_hinf(net.environment, static)


def test_data_file_arrays_u_and_d(tmp_path):
    """A data file with arrays u and d gives the model of identify_environment(instruments=[u, d])."""
    from retrofit_control.files.identification import identify_from_file

    net = rc.paper_network(kc=4.0)
    ex = generate_data(net, 150.0, 0.1, snr_db=40.0, seed=1)
    np.testing.assert_array_equal(np.hstack([ex.u, ex.d]), ex.excitation)
    ident = _paper_iv(net, ex)
    path = tmp_path / "data.npz"
    np.savez(path, w=ex.w, v=ex.v, dt=ex.dt, feedthrough=net.environment.D, u=ex.u, d=ex.d)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from_file = identify_from_file(path, 8, "iv")
    np.testing.assert_allclose(from_file.model.A, ident.model.A)
    np.savez(path, w=ex.w, v=ex.v, dt=ex.dt)
    with pytest.raises(DataError, match="arrays u"):
        identify_from_file(path, 8, "iv")
