"""Kernel-regularized impulse-response estimation (envmodels/identification/kernel.py).

Identities against independent dense computations on the full regression matrix Φ (built here by
hand): the posterior mean, the marginal likelihood, the posterior covariance; properties on random
stable systems: recovery improves with the record length, the kernel estimate beats least squares on
short noisy records, posterior draws have the stated covariance.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.identification import generate_data, identify_environment
from retrofit_control.envmodels.identification import kernel as K
from retrofit_control.errors import DataError, IdentificationWarning, ParameterError
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment


def _discrete_system(seed: int, n: int = 3, m: int = 2, q: int = 2, radius: float = 0.8):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A *= radius / np.max(np.abs(np.linalg.eigvals(A)))
    return A, rng.standard_normal((n, m)), rng.standard_normal((q, n))


def _simulate(A, B, C, w):
    x = np.zeros(A.shape[0])
    out = np.empty((w.shape[0], C.shape[0]))
    for k in range(w.shape[0]):
        out[k] = C @ x  # strictly proper
        x = A @ x + B @ w[k]
    return out


def _true_markov(A, B, C, n_lags):
    h, x = [np.zeros((C.shape[0], B.shape[1]))], B
    for _ in range(n_lags):
        h.append(C @ x)
        x = A @ x
    return np.array(h)


def _phi(exps, n, first):
    """The FIR regressor matrix, input-major, rows k = n … N−1 of every experiment (by hand)."""
    rows, ys = [], []
    for w, y in exps:
        for t in range(n, w.shape[0]):
            rows.append(np.concatenate([w[t - np.arange(first, n + 1), a] for a in range(w.shape[1])]))
            ys.append(y[t])
    return np.array(rows), np.array(ys)


def _prior(est, o):
    """The prior covariance P of output o's parameters from the returned hyperparameters (original units)."""
    hyp, n, first = est.hyperparameters, est.n_lags, est.first_lag
    q, m = est.shape
    p = n - first + 1
    P = np.zeros((m * p, m * p))
    for a in range(m):
        sl = slice(a * p + 1 - first, (a + 1) * p)
        P[sl, sl] = K.kernel_matrix(est.kernel, n, hyp["c"][o, a], hyp["lambda"][o, a],
                                    hyp["rho"][o, a] if "rho" in hyp else None)
        if first == 0:
            P[a * p, a * p] = hyp["c0"][o, a]
    return P


def _records(seed, N, noise, m=2, q=2, experiments=1):
    A, B, C = _discrete_system(seed, m=m, q=q)
    rng = np.random.default_rng(seed + 100)
    exps = []
    for _ in range(experiments):
        w = rng.standard_normal((N, m))
        v = _simulate(A, B, C, w)
        exps.append((w, v + noise * rng.standard_normal(v.shape)))
    return (A, B, C), exps


@pytest.mark.parametrize("kernel", K.KERNELS)
@pytest.mark.parametrize("strictly_proper", [True, False])
def test_posterior_mean_and_likelihood_equal_dense_computation(kernel, strictly_proper):
    _, exps = _records(1, 160, 0.05, experiments=2)
    n = 12
    est = K.kernel_markov(exps, 1.0, n, kernel, strictly_proper=strictly_proper)
    first = 1 if strictly_proper else 0
    Phi, Y = _phi(exps, n, first)
    q, m = est.shape
    p = n - first + 1
    for o in range(q):
        P, s2, y = _prior(est, o), est.noise_variance[o], Y[:, o]
        S = Phi @ P @ Phi.T + s2 * np.eye(len(y))
        theta = P @ Phi.T @ np.linalg.solve(S, y)  # = (ΦᵀΦ + σ²P⁻¹)⁻¹Φᵀy without P⁻¹
        ours = est.markov[first:, o, :].T.reshape(-1)
        assert np.allclose(ours, theta, rtol=1e-8, atol=1e-8 * np.abs(theta).max())
        _, logdet = np.linalg.slogdet(S)
        dense = -0.5 * (logdet + y @ np.linalg.solve(S, y) + len(y) * np.log(2 * np.pi))
        assert est.log_marginal_likelihood[o] == pytest.approx(dense, rel=1e-9, abs=1e-7)
        cov = P - P @ Phi.T @ np.linalg.solve(S, Phi @ P)
        assert np.allclose(est.covariance(o), cov, atol=1e-8 * np.abs(cov).max())
        # σ² is the maximizer along its direction (the profiled likelihood)
        for f in (0.97, 1.03):
            S2 = Phi @ P @ Phi.T * f + s2 * f * np.eye(len(y))
            other = -0.5 * (np.linalg.slogdet(S2)[1] + y @ np.linalg.solve(S2, y) + len(y) * np.log(2 * np.pi))
            assert other < dense
    assert est.markov.shape == (n + 1, q, m) and len(est.covariance_factors) == q
    assert p * m == est.covariance_factors[0].shape[0]


def test_lagged_regression_equals_the_regressor_matrix():
    rng = np.random.default_rng(3)
    exps = [(rng.standard_normal((N, 2)), rng.standard_normal((N, 3))) for N in (90, 40)]
    for first in (0, 1):
        gram, phity, yty, rows = K.lagged_regression(exps, 15, first)
        Phi, Y = _phi(exps, 15, first)
        assert rows == Phi.shape[0]
        assert np.allclose(gram, Phi.T @ Phi, atol=1e-10 * np.abs(gram).max())
        assert np.allclose(phity, Phi.T @ Y, atol=1e-10 * np.abs(phity).max())
        assert np.allclose(yty, np.sum(Y * Y, axis=0))


@pytest.mark.parametrize("strictly_proper", [True, False])
def test_tc_gradient_matches_finite_differences(strictly_proper):
    _, exps = _records(2, 200, 0.1)
    first = 1 if strictly_proper else 0
    gram, phity, yty, rows = K.lagged_regression(exps, 20, first)
    prob = K._Problem("tc", 2, 20, first, gram, phity[:, 0].copy(), float(yty[0]), rows)
    prob.a0 = K._tc_cumsum(K._tc_cumsum(gram, prob, 0), prob, 1)
    prob.b0 = K._tc_cumsum(prob.phity, prob, 0)
    x = np.array([0.5, -1.2, 1.0][: prob.n_hyper()] * 2) + np.arange(2 * prob.n_hyper()) * 0.1
    _, g = K._evaluate(prob, x, "grad")
    h = 1e-6
    fd = [(K._evaluate(prob, x + h * e) - K._evaluate(prob, x - h * e)) / (2 * h) for e in np.eye(x.size)]
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-5)


@settings(max_examples=4, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_recovery_improves_with_record_length(seed):
    (A, B, C), exps = _records(seed, 1600, 0.1, m=1, q=1)
    truth = _true_markov(A, B, C, 30)
    errs = []
    for N in (100, 1600):
        est = K.kernel_markov([(w[:N], v[:N]) for w, v in exps], 1.0, 30, "tc")
        errs.append(np.linalg.norm(est.markov - truth))
    assert errs[1] < errs[0]
    assert errs[1] < 0.1 * np.linalg.norm(truth)


def test_kernel_beats_least_squares_on_short_noisy_records():
    ratios = []
    for seed in range(6):
        (A, B, C), exps = _records(seed, 120, 0.5, m=1, q=1)
        truth = _true_markov(A, B, C, 40)
        est = K.kernel_markov(exps, 1.0, 40, "tc")
        Phi, Y = _phi(exps, 40, 1)
        ls = np.linalg.lstsq(Phi, Y[:, 0], rcond=None)[0]
        ratios.append(np.linalg.norm(est.markov[1:, 0, 0] - truth[1:, 0, 0]) / np.linalg.norm(ls - truth[1:, 0, 0]))
    # measured: median ratio 0.39 (0.18–0.71) on these 6 records (120 samples, noise std 0.5, 40 lags);
    # asserted with margin, and the kernel is better on every record
    assert np.median(ratios) < 0.6 and max(ratios) < 1.0


def test_posterior_draws_have_the_stated_covariance():
    _, exps = _records(4, 120, 0.2, m=1, q=2)
    est = K.kernel_markov(exps, 1.0, 8, "tc", strictly_proper=False)
    draws = est.sample_markov(20_000, 5)
    assert draws.shape == (20_000, 9, 2, 1)
    for o in range(2):
        x = draws[:, :, o, 0]
        assert np.allclose(x.mean(axis=0), est.markov[:, o, 0], atol=4 * np.sqrt(np.diag(est.covariance(o)).max() / 20_000))
        emp, cov = np.cov(x.T), est.covariance(o)
        scale = np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        assert np.max(np.abs(emp - cov) / scale) < 0.05  # Monte-Carlo error of a correlation ≈ 1/√20000


def test_known_feedthrough_is_lag_zero_and_draws_keep_it():
    (A, B, C), exps = _records(5, 300, 0.05)
    D0 = np.array([[0.5, -0.2], [0.1, 0.3]])
    w, v = exps[0]
    est = K.kernel_impulse_response(w, v + w @ D0.T, 1.0, n_lags=25, feedthrough=D0)
    assert est.feedthrough_known and np.array_equal(est.markov[0], D0)
    assert np.all(est.sample_markov(3, 0)[:, 0] == D0)
    envs = est.posterior_environments(3, 4, 1, hold="zoh")
    assert len(envs) == 3 and all(isinstance(e, Environment) for e in envs)
    assert all(e.n_states <= 4 and np.array_equal(e.D, D0) for e in envs)


def test_collapsed_and_saturated_kernels_are_flagged():
    rng = np.random.default_rng(7)
    w = rng.standard_normal((600, 2))
    B, C = np.array([[1.0, 0.0]]), np.array([[1.0]])  # no response from w[1]
    v = _simulate(np.array([[0.5]]), B, C, w) + 0.01 * rng.standard_normal((600, 1))
    est = K.kernel_markov([(w, v)], 1.0, 20, "tc")
    assert est.collapsed[0, 1] and not est.collapsed[0, 0] and not est.saturated.any()
    assert any("collapsed" in f for f in est.flags)
    slow = _simulate(np.array([[0.97]]), B, C, w) + 0.01 * rng.standard_normal((600, 1))
    est = K.kernel_markov([(w, slow)], 1.0, 10, "tc")  # 0.97¹⁰ = 0.74: not decayed over 10 lags
    assert est.saturated[0, 0] and any("saturated" in f for f in est.flags)


def test_refusals():
    _, exps = _records(6, 50, 0.1)
    with pytest.raises(ParameterError, match="unknown kernel"):
        K.kernel_markov(exps, 1.0, 10, "gauss")
    with pytest.raises(DataError, match="n_lags"):
        K.kernel_markov(exps, 1.0, 60)
    with pytest.raises(ParameterError, match="n_lags"):
        K.kernel_markov(exps, 1.0, 0)


def test_identify_environment_kernel_on_the_paper_network():
    net = paper_network(kc=4.0)
    ex = generate_data(net, 300.0, 0.1, seed=1, snr_db=40.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)  # the model may be unstable (allowed)
        ident = identify_environment(ex.w, ex.v, 0.1, order=6, method="kernel", n_lags=60,
                                     feedthrough=net.environment.D)
    assert ident.method == "kernel" and 1 <= ident.model.n_states <= 6 and ident.chosen_order == 6
    assert np.array_equal(ident.model.D, net.environment.D)
    assert ident.posterior.n_lags == 60 and ident.hyperparameters["kernel"] == "tc"
    assert ident.posterior.markov.shape == (61, 3, 3)
    assert ident.fit.shape == (3,) and np.all(np.isfinite(ident.fit))
    # the realization is ERA on the posterior mean: the same Hankel singular values
    H = ident.posterior.markov.transpose(1, 2, 0)
    ref = np.linalg.svd(np.block([[H[:, :, 1 + i + j] for j in range(30)] for i in range(30)]), compute_uv=False)
    assert np.allclose(ident.singular_values[:10], ref[:10], rtol=1e-8)


def test_cli_identify_kernel_writes_the_hyperparameters(tmp_path, capsys):
    from retrofit_control import cli

    (A, B, C), exps = _records(8, 400, 0.02)
    w, v = exps[0]
    data = tmp_path / "data.npz"
    np.savez(data, w=w, v=v, dt=1.0)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", str(data), "--method", "kernel", "--lags", "30", "--order", "3", "--no-report",
                     "--out", str(out)]) == 0
    assert "kernel order" in capsys.readouterr().out
    with np.load(out) as f:
        assert str(f["method"]) == "kernel" and f["kernel_lambda"].shape == (2, 2)
        assert f["kernel_noise_variance"].shape == (2,) and int(f["kernel_n_lags"]) == 30
    assert cli.main(["identify", str(data), "--kernel", "dc", "--out", str(out)]) == 2
    assert "--kernel and --lags belong to --method kernel" in capsys.readouterr().err
