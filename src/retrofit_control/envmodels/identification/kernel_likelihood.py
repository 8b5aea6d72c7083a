"""The marginal likelihood of a kernel-regularized FIR model and its maximization (empirical Bayes).

The prior of the FIR coefficients of one output channel is θ ~ N(0, P(η)), block-diagonal over the input
channels, one kernel of :data:`KERNELS` per input (:func:`kernel_matrix`; Pillonetto & De Nicolao 2010,
Automatica 46(1); Chen, Ohlsson & Ljung 2012, Automatica 48(8)); the hyperparameters η and the noise
variance σ² maximize p(y; η, σ²) = N(y; 0, ΦPΦᵀ + σ²I).  Following Chen & Ljung 2013 ("Implementation of
algorithms for tuning parameters in regularized least squares problems in system identification",
Automatica 49(7)), the likelihood needs only ΦᵀΦ, Φᵀy and yᵀy (:func:`lagged_regression`, from the lag
structure in O(N·n) without forming Φ) and one Cholesky factorization of M = I + LᵀΦᵀΦL per evaluation, with
σ² profiled out; for the TC kernel L = U·diag(s(η)) with a fixed triangular U, so that UᵀΦᵀΦU is formed once.
The optimizer is L-BFGS-B on log c, log(−log λ) (and artanh ρ) from the best points of a grid.

:func:`~retrofit_control.envmodels.identification.kernel.kernel_markov` drives it per output channel; the
names here are importable from :mod:`retrofit_control.envmodels.identification.kernel` too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize

from retrofit_control.envmodels.identification.data import Experiments
from retrofit_control.errors import NumericalError, ParameterError

#: The kernels: tuned/correlated, diagonal/correlated, stable spline.
KERNELS = ("tc", "dc", "ss")
#: Bounds of log c (data normalized to unit rms), of log(−log λ) and of artanh ρ.
LOG_C_BOUNDS = (-40.0, 40.0)
TAU_BOUNDS = (np.log(1e-7), np.log(7.0))
ARTANH_RHO_BOUNDS = (-3.8, 3.8)
#: Decays λ^n_lags of the starting grid, and log c of its points.
GRID_DECAYS = (0.3, 1e-2, 1e-4, 1e-8)
GRID_LOG_C = (-6.0, 0.0, 6.0)
#: Relative diagonal jitter of the correlation matrix of the stable-spline kernel when its Cholesky
#: factorization fails (numerically singular: λ near 1 or many lags); raised 100-fold until it succeeds.
SS_JITTER = 1e-12


# ------------------------------------------------------------------------------------------- kernels
def kernel_matrix(kernel: str, n_lags: int, c: float, lam: float, rho: float | None = None) -> np.ndarray:
    """The prior covariance of h_1 … h_n of one input channel (lags 1 … n), as a dense matrix.

    Parameters
    ----------
    kernel : {"tc", "dc", "ss"}
        TC c·λ^max(i,j), DC c·ρ^abs(i−j)·λ^((i+j)/2), SS c·(λ^(i+j+max(i,j))/2 − λ^(3 max(i,j))/6)
        (Chen, Ohlsson & Ljung 2012, eqs. 15–17; Pillonetto & De Nicolao 2010).
    n_lags : int
        Number of lags n.
    c : float
        Scale, ≥ 0.
    lam : float
        Decay λ in (0, 1).
    rho : float, optional
        Correlation of the DC kernel, in (−1, 1).

    Returns
    -------
    numpy.ndarray
        Shape (n_lags, n_lags).
    """
    if kernel not in KERNELS:
        raise ParameterError(f"unknown kernel {kernel!r}; use one of {', '.join(KERNELS)}")
    i = np.arange(1, int(n_lags) + 1, dtype=float)
    mx = np.maximum.outer(i, i)
    if kernel == "tc":
        return c * lam**mx
    if kernel == "dc":
        if rho is None:
            raise ParameterError("the DC kernel needs rho (a correlation in (−1, 1))")
        return c * rho ** np.abs(np.subtract.outer(i, i)) * lam ** (np.add.outer(i, i) / 2.0)
    return c * (lam ** (np.add.outer(i, i) + mx) / 2.0 - lam ** (3.0 * mx) / 6.0)


def _kernel_factor(kernel: str, n: int, log_lam: float, rho: float) -> np.ndarray:
    """L with K = L Lᵀ for c = 1 (DC: explicit; SS: Cholesky of the jittered correlation matrix)."""
    i = np.arange(1, n + 1, dtype=float)
    if kernel == "dc":  # K = D^½ R D^½, R = ρ^abs(i−j) = L_R L_Rᵀ (AR(1)), D = diag(λ^i)
        k = np.subtract.outer(i, i)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            LR = np.where(k >= 0, np.sign(rho) ** np.abs(k) * np.exp(np.abs(k) * np.log(max(abs(rho), 1e-300))), 0.0)
        t = np.full(n, np.sqrt(max(1.0 - rho * rho, 0.0)))
        t[0] = 1.0
        return np.exp(0.5 * log_lam * i)[:, None] * LR * t[None, :]
    lam = np.exp(log_lam)
    K = kernel_matrix("ss", n, 1.0, lam)
    d = np.sqrt(np.diag(K))
    R = K / np.outer(d, d)
    jitter = 0.0
    while True:
        try:
            return d[:, None] * np.linalg.cholesky(R + jitter * np.eye(n) if jitter else R)
        except np.linalg.LinAlgError:
            jitter = SS_JITTER if jitter == 0.0 else 100.0 * jitter
            if jitter > 1e-2:  # pragma: no cover - the correlation matrix has a unit diagonal
                raise


# ------------------------------------------------------------------------------------ the regression
def _toeplitz_gram(xa: np.ndarray, xb: np.ndarray, first: int, n: int) -> np.ndarray:
    """Σ_{t=n}^{N−1} xa[t−i] xb[t−j] for lags i, j = first … n, without forming the lagged regressors."""
    N = xa.shape[0]
    p = n - first + 1
    G = np.empty((p, p))
    # row 0 and column 0 by correlations: c[s] = Σ_k x[s + k] y[k]
    G[0, :] = np.correlate(xb[: N - first], xa[n - first : N - first], "valid")[::-1]
    G[:, 0] = np.correlate(xa[: N - first], xb[n - first : N - first], "valid")[::-1]
    if p > 1:
        lag = first + np.arange(p - 1)
        delta = np.outer(xa[n - 1 - lag], xb[n - 1 - lag]) - np.outer(xa[N - 1 - lag], xb[N - 1 - lag])
        for i in range(p - 1):  # G[i+1, j+1] = G[i, j] + (the sample entering) − (the sample leaving)
            G[i + 1, 1:] = G[i, :-1] + delta[i]
    return G


def lagged_regression(exps: Experiments, n_lags: int, first_lag: int = 1):
    """ΦᵀΦ, Φᵀy, yᵀy and the number of rows of the FIR regression y_k = Σ_{i=first..n} h_i w_{k−i}.

    Rows k = n … N−1 of every experiment (full lag windows), summed over the experiments.  The columns of
    Φ are input-major: input a, lags first … n.  Cost O(N·n) per input pair (the Gram matrix has a
    sliding-window structure), so Φ itself (N × n·dim w) is never formed.

    Parameters
    ----------
    exps : list of (w, y)
        Experiments (w: (N, dim w), y: (N, dim y)).
    n_lags : int
        The longest lag n.
    first_lag : {0, 1}
        0: lag 0 (feedthrough) included; 1: strictly proper.

    Returns
    -------
    (gram, phity, yty, rows) : numpy.ndarray (P, P), numpy.ndarray (P, dim y), numpy.ndarray (dim y,), int
        With P = dim w · (n − first + 1).
    """
    n, first = int(n_lags), int(first_lag)
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    p = n - first + 1
    gram, phity, yty, rows = np.zeros((m * p, m * p)), np.zeros((m * p, q)), np.zeros(q), 0
    for w, y in exps:
        N = w.shape[0]
        if N <= n:
            continue
        rows += N - n
        yy = y[n:]
        yty += np.sum(yy * yy, axis=0)
        for a in range(m):
            for o in range(q):
                phity[a * p : (a + 1) * p, o] += np.correlate(w[: N - first, a], yy[:, o], "valid")[::-1]
            for b in range(a, m):
                blk = _toeplitz_gram(w[:, a], w[:, b], first, n)
                gram[a * p : (a + 1) * p, b * p : (b + 1) * p] += blk
                if b != a:
                    gram[b * p : (b + 1) * p, a * p : (a + 1) * p] += blk.T
    return gram, phity, yty, rows


# ------------------------------------------------------------------------------------ marginal likelihood
@dataclass
class _Problem:
    """One output channel's regularized regression (normalized data) and its kernel structure."""

    kernel: str
    m: int
    n: int  # longest lag
    first: int  # 0 or 1
    gram: np.ndarray
    phity: np.ndarray  # (P,)
    yty: float
    rows: int
    a0: np.ndarray | None = None  # TC: UᵀGU
    b0: np.ndarray | None = None  # TC: UᵀΦᵀy

    @property
    def p(self) -> int:
        return self.n - self.first + 1

    def n_hyper(self) -> int:  # per input: log c, tau (, artanh rho), and log c0 with lag 0
        return {"tc": 2, "dc": 3, "ss": 2}[self.kernel] + (1 if self.first == 0 else 0)

    def kslice(self, a: int) -> slice:  # the kernel lags 1..n of input a within the parameter vector
        return slice(a * self.p + 1 - self.first, (a + 1) * self.p)


def _tc_cumsum(X: np.ndarray, prob: _Problem, axis: int) -> np.ndarray:
    """Uᵀ X along ``axis`` (forward cumulative sums within each input's kernel lags)."""
    Y = np.array(X, dtype=float, copy=True)
    for a in range(prob.m):
        sl = prob.kslice(a)
        if axis == 0:
            Y[sl] = np.cumsum(Y[sl], axis=0)
        else:
            Y[:, sl] = np.cumsum(Y[:, sl], axis=1)
    return Y


def _tc_apply_u(X: np.ndarray, prob: _Problem) -> np.ndarray:
    """U X (reverse cumulative sums along axis 0 within each input's kernel lags)."""
    Y = np.array(X, dtype=float, copy=True)
    for a in range(prob.m):
        sl = prob.kslice(a)
        Y[sl] = np.cumsum(Y[sl][::-1], axis=0)[::-1]
    return Y


def _tc_log_d(n: int, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """log of the random-walk increments' variances d_k (TC with c = 1) and their derivative in τ."""
    log_lam = -np.exp(tau)
    k = np.arange(1, n + 1, dtype=float)
    log1m = np.log(-np.expm1(log_lam))
    logd = k * log_lam + log1m
    logd[-1] = n * log_lam
    lam_ratio = np.exp(log_lam - log1m)  # λ/(1−λ)
    dlogd = (k - lam_ratio) * log_lam
    dlogd[-1] = n * log_lam
    return logd, dlogd


def _unpack(prob: _Problem, x: np.ndarray) -> list[dict]:
    """Per-input hyperparameters (normalized units) from the optimizer's vector."""
    k = prob.n_hyper()
    out = []
    for a in range(prob.m):
        z = x[a * k : (a + 1) * k]
        h = {"log_c": float(z[0]), "tau": float(z[1])}
        j = 2
        if prob.kernel == "dc":
            h["artanh_rho"] = float(z[2])
            j = 3
        if prob.first == 0:
            h["log_c0"] = float(z[j])
        out.append(h)
    return out


def _factor_columns(prob: _Problem, hyper: list[dict]):
    """TC: log s; DC/SS: the dense per-input factors L_a (with √c) and √c0."""
    if prob.kernel == "tc":
        logs = np.empty(prob.m * prob.p)
        dlogs = np.empty(prob.m * prob.p)
        for a, h in enumerate(hyper):
            logd, dlogd = _tc_log_d(prob.n, h["tau"])
            sl = prob.kslice(a)
            logs[sl] = 0.5 * (h["log_c"] + logd)
            dlogs[sl] = 0.5 * dlogd
            if prob.first == 0:
                logs[a * prob.p] = 0.5 * h["log_c0"]
                dlogs[a * prob.p] = 0.0
        return logs, dlogs
    facs = []
    for h in hyper:
        rho = np.tanh(h.get("artanh_rho", 0.0))
        L = np.exp(0.5 * h["log_c"]) * _kernel_factor(prob.kernel, prob.n, -np.exp(h["tau"]), rho)
        facs.append((L, np.exp(0.5 * h["log_c0"]) if prob.first == 0 else None))
    return facs


def _block_factor(prob: _Problem, facs) -> np.ndarray:
    """The dense block-diagonal L̃ of the DC/SS kernels."""
    P = prob.m * prob.p
    L = np.zeros((P, P))
    for a, (La, s0) in enumerate(facs):
        sl = prob.kslice(a)
        L[sl, sl] = La
        if prob.first == 0:
            L[a * prob.p, a * prob.p] = s0
    return L


def _lower_inverse(C: np.ndarray) -> np.ndarray:
    """C⁻¹ of a lower-triangular Cholesky factor (LAPACK trtri)."""
    inv, info = sla.lapack.dtrtri(C, lower=1)  # the strict upper triangle stays that of C: zero
    if info != 0:  # pragma: no cover - a Cholesky factor of I + (psd) has a diagonal ≥ 1
        raise NumericalError("the Cholesky factor of the kernel regression is singular")
    return inv


def _evaluate(prob: _Problem, x: np.ndarray, want: str = "value"):
    """Negative log marginal likelihood (σ² profiled), its gradient (TC), or the posterior pieces."""
    hyper = _unpack(prob, x)
    if prob.kernel == "tc":
        logs, dlogs = _factor_columns(prob, hyper)
        s = np.exp(logs)
        M = np.multiply(prob.a0, s[:, None])
        M *= s[None, :]
        b = s * prob.b0
        L = None
    else:
        L = _block_factor(prob, _factor_columns(prob, hyper))
        M = L.T @ prob.gram @ L
        b = L.T @ prob.phity
    M[np.diag_indices_from(M)] += 1.0
    mdiag = np.diag(M).copy()
    # M is symmetric: its transpose is the Fortran-ordered array LAPACK factors in place (no copy)
    finite = np.all(np.isfinite(b)) and np.all(np.isfinite(mdiag))
    C, info = sla.lapack.dpotrf(M.T, lower=1, clean=1, overwrite_a=1) if finite else (None, 1)
    if info != 0:
        return (np.inf, np.zeros_like(x)) if want == "grad" else np.inf
    alpha = sla.cho_solve((C, True), b, check_finite=False)
    N = prob.rows
    quad = max(prob.yty - float(b @ alpha), 1e-300 * max(prob.yty, 1e-300))
    logdet = 2.0 * float(np.sum(np.log(np.diag(C))))
    nll = 0.5 * (N * np.log(2.0 * np.pi * quad / N) + N + logdet)
    if want == "value":
        return nll
    if want == "grad":
        Cinv = _lower_inverse(C)
        minv_diag = np.sum(Cinv * Cinv, axis=0)
        g_logs = (1.0 - minv_diag) - N * alpha * alpha / quad  # ∂/∂log s_k
        k = prob.n_hyper()
        g = np.zeros_like(x)
        for a in range(prob.m):
            sl = prob.kslice(a)
            g[a * k] = 0.5 * np.sum(g_logs[sl])
            g[a * k + 1] = np.sum(g_logs[sl] * dlogs[sl])
            if prob.first == 0:
                g[a * k + 2] = 0.5 * g_logs[a * prob.p]
        return nll, g
    sigma2 = quad / N
    if prob.kernel == "tc":
        theta = _tc_apply_u(s * alpha, prob)
        F = _tc_apply_u(s[:, None] * _lower_inverse(C).T, prob)  # L̃ C⁻ᵀ
    else:
        theta = L @ alpha
        F = L @ _lower_inverse(C).T
    prior_snr = np.array([float(np.sum(mdiag[a * prob.p : (a + 1) * prob.p] - 1.0)) / N for a in range(prob.m)])
    return {"nll": nll, "theta": theta, "factor": np.sqrt(sigma2) * F, "sigma2": sigma2, "hyper": hyper,
            "prior_snr": prior_snr}


def _bounds(prob: _Problem) -> list[tuple[float, float]]:
    one = [LOG_C_BOUNDS, TAU_BOUNDS]
    if prob.kernel == "dc":
        one.append(ARTANH_RHO_BOUNDS)
    if prob.first == 0:
        one.append(LOG_C_BOUNDS)
    return one * prob.m


def _start_points(prob: _Problem) -> list[np.ndarray]:
    """Grid over a common decay (λ^n in :data:`GRID_DECAYS`) and scale (:data:`GRID_LOG_C`)."""
    pts = []
    for decay in GRID_DECAYS:
        tau = float(np.clip(np.log(-np.log(decay) / prob.n), *TAU_BOUNDS))
        for logc in GRID_LOG_C:
            one = [logc, tau]
            if prob.kernel == "dc":
                one.append(float(np.arctanh(np.exp(-0.5 * np.exp(tau)))))  # ρ = √λ: the TC kernel
            if prob.first == 0:
                one.append(logc)
            pts.append(np.array(one * prob.m))
    return pts


def _optimize(prob: _Problem, n_starts: int, maxiter: int) -> tuple[np.ndarray, float, bool]:
    """Hyperparameters minimizing the negative log marginal likelihood (grid, then L-BFGS-B)."""
    pts = _start_points(prob)
    vals = np.array([_evaluate(prob, x) for x in pts])
    order = np.argsort(vals)
    bounds = _bounds(prob)
    best_x, best_f, converged = pts[int(order[0])], float(vals[order[0]]), False
    if prob.kernel == "tc":
        def fun(x):
            return _evaluate(prob, x, "grad")
        jac = True
    else:
        def fun(x):
            return _evaluate(prob, x)
        jac = None
    for idx in order[: max(1, n_starts)]:
        if not np.isfinite(vals[idx]):
            continue
        res = minimize(fun, pts[int(idx)], jac=jac, method="L-BFGS-B", bounds=bounds,
                       options={"maxiter": maxiter, "eps": 1e-6, "ftol": 1e-9, "gtol": 1e-3})
        if np.isfinite(res.fun) and res.fun <= best_f:  # L-BFGS-B does not go above its start
            best_x, best_f, converged = np.asarray(res.x), float(res.fun), bool(res.success)
    return best_x, best_f, converged


def _kept_prior_hyper(hypers: list, sigma2: np.ndarray, prior_var: np.ndarray, collapsed: np.ndarray):
    """The reference hyperparameters of every collapsed kernel (normalized units), or None where there is none.

    ``hypers[o][a]`` are the fitted hyperparameters of kernel (o, a) (:func:`_unpack`: log c relative to σ²_o),
    ``sigma2[o]`` the noise variance, ``prior_var[o, a]`` the prior output variance σ²_o · prior SNR.  The
    reference of a collapsed (o, a) is the identified kernel with the largest prior output variance at the same
    output o, else of the same input a at another output; its absolute scale σ² c is kept (the records are
    scaled to unit rms, so the scales of different channels compare).  Returns ``{(o, a): (hyper, (o', a'))}``.
    """
    q, m = collapsed.shape
    out = {}
    for o in range(q):
        for a in range(m):
            if not collapsed[o, a]:
                continue
            pool = [(o, b) for b in range(m) if not collapsed[o, b]] or \
                [(p, a) for p in range(q) if not collapsed[p, a]]  # fmt: skip
            if not pool:
                out[(o, a)] = None
                continue
            ro, ra = max(pool, key=lambda ij: prior_var[ij])
            h = dict(hypers[ro][ra])
            shift = float(np.log(sigma2[ro] / sigma2[o]))  # the same absolute scale σ²c at output o
            h["log_c"] = float(np.clip(h["log_c"] + shift, *LOG_C_BOUNDS))
            if "log_c0" in h:
                h["log_c0"] = float(np.clip(h["log_c0"] + shift, *LOG_C_BOUNDS))
            out[(o, a)] = (h, (ro, ra))
    return out


def _pack(prob: _Problem, hyper: list[dict]) -> np.ndarray:
    """The optimizer's vector of per-input hyperparameters (the inverse of :func:`_unpack`)."""
    x = []
    for h in hyper:
        x += [h["log_c"], h["tau"]]
        if prob.kernel == "dc":
            x.append(h["artanh_rho"])
        if prob.first == 0:
            x.append(h["log_c0"])
    return np.asarray(x, dtype=float)


#: How far the negative log marginal likelihood may rise when a kept prior's scale is bounded: χ²₁(0.95) / 2, the
#: likelihood-ratio bound of one parameter at 95 % (Wilks' theorem; conservative for a parameter whose best value
#: is on the boundary c = 0, where the statistic is a half-and-half mixture of 0 and χ²₁).
PROFILE_NLL_RISE = 0.5 * 3.841458820694124


def _shifted(hyper: list, a: int, delta: float) -> list:
    """``hyper`` with kernel ``a``'s prior scaled by ``exp(delta)`` (log c and, with lag 0, log c0)."""
    out = [dict(h) for h in hyper]
    for key in ("log_c", "log_c0"):
        if key in out[a]:
            out[a][key] = float(np.clip(out[a][key] + delta, *LOG_C_BOUNDS))
    return out


def _profile_scale(prob: _Problem, hyper: list, a: int, nll_fit: float, steps: int = 24) -> float:
    """The largest ``delta ≤ 0`` whose prior ``exp(delta)`` times the reference scale the data do not reject: the
    profile negative log marginal likelihood within :data:`PROFILE_NLL_RISE` of its best (the fitted ``nll_fit``,
    or the kernel switched off at the search's floor if lower); bisection in log c, 0 when the reference scale itself
    is not rejected."""
    def nll(delta: float) -> float:
        return float(_evaluate(prob, _pack(prob, _shifted(hyper, a, delta))))

    lo, hi = LOG_C_BOUNDS[0] - hyper[a]["log_c"], 0.0  # c at the search's floor: the best along this direction
    best = min(nll_fit, nll(lo))
    if nll(0.0) - best <= PROFILE_NLL_RISE:
        return 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if nll(mid) - best <= PROFILE_NLL_RISE:
            lo = mid
        else:
            hi = mid
    return float(lo)


def _kept_posterior(probs, xs, hypers, sigma2, prior_var, collapsed, markov, factors, sy, unit) -> dict:
    """:attr:`~.kernel.KernelEstimate.kept_prior`: each output with a collapsed kernel refitted with its reference
    prior, its scale bounded by the profile likelihood (:func:`_profile_scale`)."""
    q, m = collapsed.shape
    refs = _kept_prior_hyper(hypers, sigma2, prior_var, collapsed)
    markov, factors, kernels = markov.copy(), list(factors), []
    for o in range(q):
        mine = {a: refs[(o, a)] for a in range(m) if collapsed[o, a]}
        if not mine or any(r is None for r in mine.values()):
            kernels += [{"output": o, "input": a, "reference": None, "posterior_to_prior": None} for a in mine]
            continue
        prob = probs[o]
        hyper = [dict(mine[a][0]) if a in mine else dict(h) for a, h in enumerate(hypers[o])]
        nll_fit = float(_evaluate(prob, xs[o]))
        bounded = {}
        for a in mine:  # the reference's absolute scale, lowered to the largest one the data do not reject
            delta = _profile_scale(prob, hyper, a, nll_fit)
            hyper = _shifted(hyper, a, delta)
            bounded[a] = delta
            mine[a] = (hyper[a], mine[a][1])
        post = _evaluate(prob, _pack(prob, hyper), "posterior")
        if not isinstance(post, dict):  # pragma: no cover - I + LᵀGL is positive definite
            kernels += [{"output": o, "input": a, "reference": None, "posterior_to_prior": None} for a in mine]
            continue
        gain = sy[o] / unit
        p = prob.p
        markov[prob.first :, o, :] = (post["theta"] * gain).reshape(m, p).T
        factors[o] = post["factor"] * gain[:, None]
        for a, (h, ref) in mine.items():
            sl = slice(a * p, (a + 1) * p)
            lam = np.exp(-np.exp(h["tau"]))
            prior_tr = post["sigma2"] * np.exp(h["log_c"]) * float(np.sum(lam ** np.arange(1, prob.n + 1)))
            if prob.kernel != "tc":
                rho = np.tanh(h.get("artanh_rho", 0.0))
                prior_tr = post["sigma2"] * float(np.trace(kernel_matrix(prob.kernel, prob.n, np.exp(h["log_c"]),
                                                                          lam, rho)))  # fmt: skip
            if prob.first == 0:
                prior_tr += post["sigma2"] * np.exp(h["log_c0"])
            post_tr = float(np.sum(post["factor"][sl] ** 2))
            kernels.append({"output": o, "input": a, "reference": [int(ref[0]), int(ref[1])],
                            "posterior_to_prior": float(post_tr / prior_tr) if prior_tr > 0 else None,
                            "scale_bound": float(np.exp(bounded[a]))})
    return {"markov": markov, "covariance_factors": tuple(factors), "kernels": kernels}


__all__ = ["KERNELS", "kernel_matrix", "lagged_regression"]
