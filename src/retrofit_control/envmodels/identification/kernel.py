"""The ``"kernel"`` path: kernel-regularized impulse-response (FIR) estimation by empirical Bayes.

The impulse response h_1, h_2, … of Ḡ_apx : w → v (and h_0 = D when the feedthrough is not known) is
estimated as a long FIR model, v_k = Σ_{i=i₀..n} h_i w_{k−i} + e_k, whose coefficients get a Gaussian prior
θ ~ N(0, P(η)) that encodes exponential stability and smoothness (Pillonetto & De Nicolao 2010, Automatica
46(1); Chen, Ohlsson & Ljung 2012, Automatica 48(8), "On the estimation of transfer functions,
regularizations and Gaussian processes — Revisited").  The posterior mean is the regularized least squares
estimate θ̂ = (ΦᵀΦ + σ²P⁻¹)⁻¹Φᵀy; the hyperparameters η and the noise variance σ² maximize the marginal
likelihood p(y; η, σ²) = N(y; 0, ΦPΦᵀ + σ²I) (empirical Bayes).

Kernels (:data:`KERNELS`; lags i, j ≥ 1, one kernel with its own hyperparameters per input channel,
block-diagonal over the inputs, estimated separately for every output channel):

* ``"tc"`` (tuned/correlated): c·λ^max(i,j);
* ``"dc"`` (diagonal/correlated): c·ρ^abs(i−j)·λ^((i+j)/2);
* ``"ss"`` (stable spline, second order): c·(λ^(i+j+max(i,j))/2 − λ^(3·max(i,j))/6).

Lag 0 (the feedthrough) is kept with its own prior variance c₀ when D is estimated and is absent when
a known D₀ was subtracted (``strictly_proper``).

Computation (Chen & Ljung 2013, "Implementation of algorithms for tuning parameters in regularized least
squares problems in system identification", Automatica 49(7)): with P = σ²LLᵀ, the marginal likelihood
needs only the Gram matrix ΦᵀΦ, Φᵀy and yᵀy — here built from the lag structure of Φ in O(N·n) without
forming Φ, summed over the experiments — and the Cholesky factor of M = I + LᵀΦᵀΦL (n × n, n the number
of FIR parameters): log det(ΦPΦᵀ + σ²I) = N log σ² + log det M, and σ² is profiled out in closed form.
For the TC kernel L = U·diag(s(η)) with a fixed triangular U (the TC prior is a reversed random walk), so
UᵀΦᵀΦU is formed once and every evaluation costs one Cholesky factorization, its gradient one triangular
inverse.  The optimizer is L-BFGS-B on log c, log(−log λ) (and artanh ρ) from the best points of a grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg as sla
from scipy.optimize import minimize

from retrofit_control.envmodels.identification.continuous import HOLDS, discrete_to_continuous
from retrofit_control.envmodels.identification.data import Experiments, as_experiments
from retrofit_control.envmodels.identification.era import markov_realization
from retrofit_control.errors import DataError, IdentificationError, NumericalError, ParameterError, RetrofitError
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.resources import FLOAT, require_memory
from retrofit_control.model.systems import Environment

#: The kernels: tuned/correlated, diagonal/correlated, stable spline.
KERNELS = ("tc", "dc", "ss")
#: Default length of the estimated impulse response, in seconds (n_lags = round(30/dt)).
DEFAULT_LAG_SECONDS = 30.0
#: Largest n_lags accepted.
MAX_LAGS = 20_000
#: An input's kernel counts as switched off (collapsed: c → 0, or λ → 0 leaving almost no prior mass)
#: when the output variance it predicts a priori, c·tr(K ΦₐᵀΦₐ)/N, is below this fraction of the noise
#: variance.
COLLAPSE_RTOL = 1e-3
#: A decay λ^n_lags above this counts as saturated: the prior has not decayed over the lags.
SATURATION_DECAY = 0.1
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


# ------------------------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class KernelEstimate:
    """A kernel-regularized impulse-response estimate and its Gaussian posterior.

    Attributes
    ----------
    kernel : str
        ``"tc"``, ``"dc"`` or ``"ss"``.
    dt : float
        Sample time.
    n_lags : int
        The longest lag n of the FIR model.
    markov : numpy.ndarray
        Posterior mean Markov parameters, shape (n_lags + 1, dim v, dim w): ``markov[0]`` is the
        feedthrough (estimated, or the known D₀, or zero), ``markov[i]`` the impulse response at lag i.
    feedthrough_known : bool
        Lag 0 was not estimated (a known D₀, or zero, is ``markov[0]``).
    covariance_factors : tuple of numpy.ndarray
        Per output channel o a matrix F_o with posterior covariance F_o F_oᵀ of that channel's FIR
        parameters, ordered input-major (input a, lags ``first_lag`` … n_lags).
    first_lag : int
        0 (lag 0 estimated) or 1.
    hyperparameters : dict
        ``"kernel"``; arrays of shape (dim v, dim w): ``"c"`` (scale, in the data's units squared), ``"lambda"``,
        ``"rho"`` (DC), ``"c0"`` (prior variance of lag 0, when estimated); ``"noise_variance"`` (dim v,);
        ``"n_lags"``.
    noise_variance : numpy.ndarray
        σ² per output channel (the marginal-likelihood estimate).
    log_marginal_likelihood : numpy.ndarray
        log p(y; η̂, σ̂²) per output channel.
    collapsed : numpy.ndarray
        Bool (dim v, dim w): that input's kernel was switched off (prior output variance below
        :data:`COLLAPSE_RTOL` of the noise variance): no detectable response from that input.
    saturated : numpy.ndarray
        Bool (dim v, dim w): λ^n_lags above :data:`SATURATION_DECAY` (the prior has not decayed over the
        lags: lengthen ``n_lags``) or a hyperparameter at a bound of the search.
    flags : tuple of str
        One message per collapsed or saturated kernel and per unconverged search.
    rows : int
        Equations of the regression (samples with a full lag window).
    """

    kernel: str
    dt: float
    n_lags: int
    markov: np.ndarray
    feedthrough_known: bool
    covariance_factors: tuple
    first_lag: int
    hyperparameters: dict
    noise_variance: np.ndarray
    log_marginal_likelihood: np.ndarray
    collapsed: np.ndarray
    saturated: np.ndarray
    flags: tuple = field(default_factory=tuple)
    rows: int = 0

    @property
    def shape(self) -> tuple[int, int]:
        """(dim v, dim w)."""
        return int(self.markov.shape[1]), int(self.markov.shape[2])

    def covariance(self, output: int) -> np.ndarray:
        """Posterior covariance of the FIR parameters of one output channel (input-major order).

        Parameters
        ----------
        output : int
            Index of the v channel.
        """
        F = self.covariance_factors[int(output)]
        return F @ F.T

    def rescaled(self, s_w: float, s_v: float, *, feedthrough: np.ndarray | None = None) -> KernelEstimate:
        """The estimate of the records (w·s_w, v·s_v), i.e. of the system (s_v/s_w)·Ḡ.

        Parameters
        ----------
        s_w, s_v : float
            Scales of the inputs and the outputs.
        feedthrough : numpy.ndarray, optional
            A known D₀ to store as ``markov[0]`` (in the new units; the estimate must be strictly proper).
        """
        g = float(s_v) / float(s_w)
        hyp = dict(self.hyperparameters)
        for key in ("c", "c0"):
            if key in hyp:
                hyp[key] = hyp[key] * g * g
        hyp["noise_variance"] = hyp["noise_variance"] * float(s_v) ** 2
        markov = self.markov * g
        if feedthrough is not None:
            if not self.feedthrough_known:
                raise RetrofitError("a known feedthrough needs a strictly proper estimate (lag 0 not estimated)")
            markov[0] = np.asarray(feedthrough, dtype=float).reshape(markov.shape[1:])
        return replace(self, markov=markov, covariance_factors=tuple(F * g for F in self.covariance_factors),
                       hyperparameters=hyp, noise_variance=hyp["noise_variance"].copy(),
                       log_marginal_likelihood=self.log_marginal_likelihood - self.rows * np.log(float(s_v)))

    def sample_markov(self, n: int, rng=None) -> np.ndarray:
        """Draws of the impulse response from the posterior.

        Each output channel is drawn independently (independent noise per channel): θ = θ̂ + F z with z
        standard normal; cost O(P²) per draw and channel (P FIR parameters), e.g. 200 draws of
        2 × 1 200 parameters in a fraction of a second.

        Parameters
        ----------
        n : int
            Number of draws.
        rng : numpy.random.Generator or int, optional
            Random generator or seed.

        Returns
        -------
        numpy.ndarray
            Shape (n, n_lags + 1, dim v, dim w); lag 0 is the fixed ``markov[0]`` when
            ``feedthrough_known``.
        """
        n = int(number_in_range(n, "n", (1, 1_000_000), integer=True))
        gen = np.random.default_rng(rng)
        q, m = self.shape
        p = self.n_lags - self.first_lag + 1
        out = np.broadcast_to(self.markov, (n, *self.markov.shape)).copy()
        for o, F in enumerate(self.covariance_factors):
            dev = (F @ gen.standard_normal((F.shape[1], n))).T  # (n, m·p)
            out[:, self.first_lag :, o, :] += dev.reshape(n, m, p).transpose(0, 2, 1)
        return out

    def posterior_environments(self, n: int, order: int, rng=None, *, hold: str = "foh",
                               horizon: int | None = None, markov: np.ndarray | None = None) -> list[Environment]:
        """Continuous-time environments of a given order realized from posterior draws (ERA per draw).

        Every draw of :meth:`sample_markov` is realized by ERA (:func:`~.era.markov_realization`) at
        ``order`` and converted to continuous time under ``hold``; modes without a continuous-time
        equivalent (negative real discrete eigenvalues) are removed, so an environment can have fewer
        states.  A plausible set of "true" environments for a performance predictor.

        Parameters
        ----------
        n : int
            Number of draws.
        order : int
            State dimension of each realization (e.g. 20–40 for a high-order stand-in of Ḡ).
        rng : numpy.random.Generator or int, optional
            Random generator or seed.
        hold : {"foh", "zoh"}
            Intersample behaviour of w assumed by the conversion.
        horizon : int, optional
            Block rows of the Hankel matrices; default :func:`default_horizon`.
        markov : numpy.ndarray, optional
            Draws already made (shape (n, n_lags + 1, dim v, dim w)); ``n`` and ``rng`` are then ignored.

        Returns
        -------
        list of Environment
        """
        if hold not in HOLDS:
            raise RetrofitError(f"unknown hold {hold!r}; use 'zoh' or 'foh'")
        q, m = self.shape
        h = default_horizon(self.n_lags, order, min(q, m)) if horizon is None else int(horizon)
        draws = self.sample_markov(n, rng) if markov is None else np.asarray(markov, dtype=float)
        envs = []
        for k, H in enumerate(draws):
            (Ad, Bd, Cd, Dd), _, _ = markov_realization(H.transpose(1, 2, 0), order, int(order), 1e-2, h)
            A, B, C, D, _ = discrete_to_continuous(Ad, Bd, Cd, Dd, self.dt, hold=hold)
            if self.feedthrough_known:
                D = self.markov[0].copy()
            envs.append(Environment(A, B, C, D, name=f"posterior draw {k} ({self.kernel}, order {A.shape[0]})"))
        return envs


def default_horizon(n_lags: int, order: int, min_dim: int) -> int:
    """Block rows of the ERA Hankel matrix on the n_lags + 1 kernel Markov parameters: n_lags // 2.

    The whole estimated response enters the Hankel matrix (2·horizon ≤ n_lags).  Measured on the 68-bus
    split at generator 9 (``python benchmarks/kernel_identification.py --horizons``: 200 s, 40 dB, 600 lags,
    order 8, seeds 0 and 1): horizon 300 gave the retrofit ‖T_zd‖∞ 1.45e-3 and 1.32e-3, horizon 200 gave
    2.46e-3 and 1.74e-3, horizon 100 2.12e-3 and 1.62e-3 (no control: 2.05e-3).  Raised to what ``order``
    needs when the lags are few.

    Parameters
    ----------
    n_lags : int
        The longest lag.
    order : int
        The model order to realize.
    min_dim : int
        min(dim v, dim w).
    """
    need = -(-int(order) // max(int(min_dim), 1))
    return int(max(int(n_lags) // 2, need, 1))


# ------------------------------------------------------------------------------------------- driver
def kernel_memory(n_samples: int, dims: tuple[int, int], n_lags: int) -> float:
    """Estimated peak memory in bytes of :func:`kernel_markov`.

    Parameters
    ----------
    n_samples : int
        Samples over all experiments.
    dims : (dim w, dim v)
        Channels.
    n_lags : int
        The longest lag.

    Returns
    -------
    float
    """
    m, q = dims
    P = m * (int(n_lags) + 1)
    return FLOAT * (6.0 * P * P + q * P * P + 4.0 * n_samples * (m + q))


def default_lags(dt: float, n_samples: int) -> int:
    """round(:data:`DEFAULT_LAG_SECONDS`/dt), capped at half the longest experiment.

    Parameters
    ----------
    dt : float
        Sample time.
    n_samples : int
        Samples of the longest experiment.
    """
    return int(max(1, min(round(DEFAULT_LAG_SECONDS / dt), n_samples // 2)))


def kernel_markov(
    exps: Experiments,
    dt: float,
    n_lags: int | None = None,
    kernel: str = "tc",
    *,
    strictly_proper: bool = True,
    feedthrough: np.ndarray | None = None,
    n_starts: int = 1,
    maxiter: int = 200,
) -> KernelEstimate:
    """Kernel-regularized FIR estimate of the Markov parameters from validated experiments.

    See the module docstring for the model and the computation.  The data are scaled to unit rms per
    channel before the regression (the estimate is scaled back).

    Parameters
    ----------
    exps : list of (w, y)
        Experiments as returned by :func:`~.data.as_experiments` (y = v − D₀w when D₀ is known).
    dt : float
        Sample time.
    n_lags : int, optional
        The longest lag; default :func:`default_lags` (about 30 s).
    kernel : {"tc", "dc", "ss"}
        The prior (see :data:`KERNELS`).
    strictly_proper : bool
        True: no lag 0 (D is known and was subtracted, or is zero); False: lag 0 estimated with its own
        prior variance.
    feedthrough : numpy.ndarray, optional
        The known D₀ stored as ``markov[0]`` (``strictly_proper`` only; default zero).
    n_starts : int
        Best grid points the L-BFGS-B search starts from.
    maxiter : int
        Iterations of each search.

    Returns
    -------
    KernelEstimate

    Raises
    ------
    ParameterError
        Unknown kernel, or n_lags out of range.
    DataError
        No experiment is longer than n_lags samples.
    ResourceLimitError
        The regression does not fit in memory (lower n_lags).
    """
    if kernel not in KERNELS:
        raise ParameterError(f"unknown kernel {kernel!r}; use one of {', '.join(KERNELS)}")
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    longest = max(a.shape[0] for a, _ in exps)
    if n_lags is None:
        n = default_lags(dt, longest)
    else:
        n = int(number_in_range(n_lags, "n_lags", (1, MAX_LAGS), integer=True))
        if n >= longest:
            raise DataError(
                f"n_lags {n} is not shorter than the longest record ({longest} samples); lower n_lags "
                "(--lags) or record longer"
            )
    total = sum(a.shape[0] for a, _ in exps)
    require_memory(kernel_memory(total, (m, q), n), f"the kernel FIR estimate with {n} lags of {m} inputs",
                   "lower n_lags (--lags) or resample the records")
    first = 1 if strictly_proper else 0
    # unit-rms scaling per channel: the hyperparameter bounds and grid are then data-independent
    sw = np.sqrt(np.mean(np.vstack([a for a, _ in exps]) ** 2, axis=0))
    sy = np.sqrt(np.mean(np.vstack([b for _, b in exps]) ** 2, axis=0))
    sw[~(sw > 0)] = 1.0
    sy[~(sy > 0)] = 1.0
    scaled = [(a / sw, b / sy) for a, b in exps]
    gram, phity, yty, rows = lagged_regression(scaled, n, first)
    if rows == 0:
        raise DataError(f"every record is at most n_lags = {n} samples long; lower n_lags (--lags) or record longer")
    p = n - first + 1
    markov = np.zeros((n + 1, q, m))
    if feedthrough is not None and strictly_proper:
        markov[0] = np.asarray(feedthrough, dtype=float).reshape(q, m)
    factors, sig2, lml = [], np.zeros(q), np.zeros(q)
    hyp = {"c": np.zeros((q, m)), "lambda": np.zeros((q, m))}
    if kernel == "dc":
        hyp["rho"] = np.zeros((q, m))
    if first == 0:
        hyp["c0"] = np.zeros((q, m))
    collapsed, saturated = np.zeros((q, m), bool), np.zeros((q, m), bool)
    flags: list[str] = []
    unit = np.repeat(sw, p)  # the scale of each FIR parameter's regressor
    for o in range(q):
        prob = _Problem(kernel, m, n, first, gram, phity[:, o].copy(), float(yty[o]), rows)
        if kernel == "tc":
            prob.a0 = _tc_cumsum(_tc_cumsum(gram, prob, 0), prob, 1)
            prob.b0 = _tc_cumsum(prob.phity, prob, 0)
        x, _, converged = _optimize(prob, n_starts, maxiter)
        post = _evaluate(prob, x, "posterior")
        gain = sy[o] / unit
        theta = post["theta"] * gain
        factors.append(post["factor"] * gain[:, None])
        markov[first:, o, :] = theta.reshape(m, p).T
        sig2[o] = post["sigma2"] * sy[o] ** 2
        lml[o] = -(post["nll"] + rows * np.log(sy[o]))  # the density of the unscaled y
        if not converged:
            flags.append(f"v[{o}]: the marginal-likelihood search did not converge in {maxiter} iterations")
        bnds = _bounds(prob)
        k = prob.n_hyper()
        for a, h in enumerate(post["hyper"]):
            scale = post["sigma2"] * (sy[o] / sw[a]) ** 2
            hyp["c"][o, a] = np.exp(h["log_c"]) * scale
            lam = np.exp(-np.exp(h["tau"]))
            hyp["lambda"][o, a] = lam
            if kernel == "dc":
                hyp["rho"][o, a] = np.tanh(h["artanh_rho"])
            if first == 0:
                hyp["c0"][o, a] = np.exp(h["log_c0"]) * scale
            if post["prior_snr"][a] < COLLAPSE_RTOL:
                collapsed[o, a] = True
                flags.append(f"v[{o}] ← w[{a}]: the kernel collapsed (c → 0 or λ → 0): no detectable response from w[{a}]")
            z = x[a * k : (a + 1) * k]
            at_bound = any(min(abs(zi - lo), abs(zi - hi)) < 1e-6 * max(1.0, abs(zi)) for zi, (lo, hi) in
                           zip(z, bnds[a * k : (a + 1) * k], strict=True))
            decay = float(np.exp(n * np.log(lam))) if lam > 0 else 0.0
            if not collapsed[o, a] and (decay > SATURATION_DECAY or at_bound):
                saturated[o, a] = True
                why = (f"λ^n_lags = {decay:.2g} > {SATURATION_DECAY:g}: the prior has not decayed over the lags; "
                       "lengthen n_lags") if decay > SATURATION_DECAY else "a hyperparameter is at a bound of the search"
                flags.append(f"v[{o}] ← w[{a}]: saturated kernel ({why})")
    hyp["noise_variance"] = sig2.copy()
    hyp["kernel"] = kernel
    hyp["n_lags"] = n
    return KernelEstimate(
        kernel=kernel, dt=float(dt), n_lags=n, markov=markov, feedthrough_known=bool(strictly_proper),
        covariance_factors=tuple(factors), first_lag=first, hyperparameters=hyp, noise_variance=sig2,
        log_marginal_likelihood=lml, collapsed=collapsed, saturated=saturated, flags=tuple(flags), rows=rows,
    )


def kernel_impulse_response(w, v, dt: float, *, kernel: str = "tc", n_lags: int | None = None,
                            feedthrough: np.ndarray | None = None, n_starts: int = 1) -> KernelEstimate:
    """Kernel-regularized impulse response of Ḡ_apx : w → v from records (the ``"kernel"`` method's estimate).

    With a known feedthrough D₀ (the paper's static model), v − D₀w is estimated as strictly proper and
    ``markov[0]`` is D₀; without it, lag 0 is estimated with its own prior.  For a realization of a given
    order use :func:`~.identify.identify_environment` with ``method="kernel"``; for plausible true
    environments :meth:`KernelEstimate.posterior_environments`.

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records (N, dim w), (N, dim v), or lists of them (several experiments).
    dt : float
        Sample time.
    kernel : {"tc", "dc", "ss"}
        The prior.
    n_lags : int, optional
        The longest lag (default about 30 s: :func:`default_lags`).
    feedthrough : array, optional
        A known D₀ (dim v × dim w).
    n_starts : int
        Grid points the marginal-likelihood search starts from.

    Returns
    -------
    KernelEstimate

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> w = rng.standard_normal((400, 1))
    >>> v = np.zeros_like(w)
    >>> for k in range(1, 400):
    ...     v[k] = 0.8 * v[k - 1] + w[k - 1]
    >>> est = kernel_impulse_response(w, v + 0.01 * rng.standard_normal(v.shape), 1.0, n_lags=40)
    >>> np.round(est.markov[1:4, 0, 0], 2)
    array([1.  , 0.8 , 0.64])
    """
    exps, dt = as_experiments(w, v, dt)
    D0 = None
    if feedthrough is not None:
        q, m = exps[0][1].shape[1], exps[0][0].shape[1]
        D0 = np.asarray(feedthrough, dtype=float)
        if D0.size != q * m or not np.all(np.isfinite(D0)):
            raise DataError(f"feedthrough must be a finite array of shape ({q}, {m}) (dim v × dim w), got {D0.shape}")
        D0 = D0.reshape(q, m)
        exps = [(a, b - a @ D0.T) for a, b in exps]
    return kernel_markov(exps, dt, n_lags, kernel, strictly_proper=D0 is not None, feedthrough=D0,
                         n_starts=n_starts)


def kernel_realization(est: KernelEstimate, max_order: int, order: int | None, sv_rtol: float,
                       horizon: int | None):
    """The ERA realization (:func:`~.era.markov_realization`) of a kernel estimate's posterior mean.

    Parameters
    ----------
    est : KernelEstimate
        The estimate.
    max_order, order, sv_rtol
        The order: given, or chosen from the Hankel singular values.
    horizon : int, optional
        Block rows of the Hankel matrix; default :func:`default_horizon`.

    Returns
    -------
    ((Ad, Bd, C, Dd), S, r) : the discrete model, the Hankel singular values and the order.

    Raises
    ------
    IdentificationError
        The lags are too few for a Hankel matrix of ``horizon`` block rows.
    """
    q, m = est.shape
    h = default_horizon(est.n_lags, order or max_order, min(q, m)) if horizon is None else int(horizon)
    if 2 * h > est.n_lags:
        raise IdentificationError(
            f"horizon {h} needs at least {2 * h} lags, the kernel estimate has {est.n_lags}; lower horizon "
            "(or the order) or raise n_lags (--lags)"
        )
    return markov_realization(est.markov.transpose(1, 2, 0), max_order, order, sv_rtol, h)


__all__ = [
    "DEFAULT_LAG_SECONDS",
    "KERNELS",
    "KernelEstimate",
    "default_horizon",
    "default_lags",
    "kernel_impulse_response",
    "kernel_markov",
    "kernel_matrix",
    "kernel_memory",
    "kernel_realization",
    "lagged_regression",
]
