"""The ``"kernel"`` path: kernel-regularized impulse-response (FIR) estimation by empirical Bayes.

The impulse response h_1, h_2, … of Ḡ_apx : w → v (and h_0 = D when the feedthrough is not known) is
estimated as a long FIR model, v_k = Σ_{i=i₀..n} h_i w_{k−i} + e_k, whose coefficients get a Gaussian prior
θ ~ N(0, P(η)) that encodes exponential stability and smoothness (Pillonetto & De Nicolao 2010, Automatica
46(1); Chen, Ohlsson & Ljung 2012, Automatica 48(8), "On the estimation of transfer functions,
regularizations and Gaussian processes — Revisited").  The posterior mean is the regularized least squares
estimate θ̂ = (ΦᵀΦ + σ²P⁻¹)⁻¹Φᵀy; the hyperparameters η and the noise variance σ² maximize the marginal
likelihood p(y; η, σ²) = N(y; 0, ΦPΦᵀ + σ²I) (empirical Bayes).

Kernels (:data:`~retrofit_control.envmodels.identification.kernel_likelihood.KERNELS`; lags i, j ≥ 1, one kernel
with its own hyperparameters per input channel, block-diagonal over the inputs, estimated separately for every
output channel):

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
inverse.  The optimizer is L-BFGS-B on log c, log(−log λ) (and artanh ρ) from the best points of a grid.  The kernels
and the marginal likelihood are in :mod:`retrofit_control.envmodels.identification.kernel_likelihood`; this module
holds the estimate (:class:`KernelEstimate`), its realization and the defaults of the FIR length.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from retrofit_control.envmodels.identification.continuous import HOLDS, discrete_to_continuous
from retrofit_control.envmodels.identification.data import Experiments, as_experiments, without_feedthrough
from retrofit_control.envmodels.identification.era import markov_realization
from retrofit_control.envmodels.identification.kernel_likelihood import KERNELS as KERNELS
from retrofit_control.envmodels.identification.kernel_likelihood import (
    _bounds,
    _evaluate,
    _kept_posterior,
    _optimize,
    _Problem,
    _tc_cumsum,
    lagged_regression,
)
from retrofit_control.envmodels.identification.kernel_likelihood import kernel_matrix as kernel_matrix
from retrofit_control.errors import DataError, IdentificationError, ParameterError, RetrofitError
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.resources import FLOAT, require_memory
from retrofit_control.model.systems import Environment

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
    kept_prior : dict or None
        A collapsed kernel is *not identified*, not zero: the posterior of every output with a collapsed kernel
        recomputed with that kernel's prior replaced by the reference prior of an identified kernel (the one
        with the largest prior output variance at the same output, else of the same input at another output;
        its scale lowered, where the data reject it, to the largest the profile likelihood does not reject at
        95 %; the other hyperparameters fixed, σ² profiled again).  ``"markov"`` and ``"covariance_factors"`` as
        above, ``"kernels"``: per collapsed kernel ``output``, ``input``, ``reference`` ((output, input) of the
        prior kept, or ``None`` when no kernel is identified at that output or input) and
        ``posterior_to_prior`` (trace of the kernel's posterior covariance over that of its kept prior:
        near 0 the data determine the path — a truly absent path stays near zero —, near 1 they do not) and
        ``scale_bound`` (the factor applied to the reference's scale: 1 where the data do not reject it).
        ``None`` when no kernel collapsed.  :meth:`with_collapsed_prior` is the estimate with it.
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
    kept_prior: dict | None = None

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
        if feedthrough is not None and not self.feedthrough_known:
            raise RetrofitError("a known feedthrough needs a strictly proper estimate (lag 0 not estimated)")

        def scaled(mk):
            mk = mk * g
            if feedthrough is not None:
                mk[0] = np.asarray(feedthrough, dtype=float).reshape(mk.shape[1:])
            return mk

        kept = None
        if self.kept_prior is not None:
            kept = {**self.kept_prior, "markov": scaled(self.kept_prior["markov"]),
                    "covariance_factors": tuple(F * g for F in self.kept_prior["covariance_factors"])}
        return replace(self, markov=scaled(self.markov), covariance_factors=tuple(F * g for F in self.covariance_factors),
                       hyperparameters=hyp, noise_variance=hyp["noise_variance"].copy(),
                       log_marginal_likelihood=self.log_marginal_likelihood - self.rows * np.log(float(s_v)),
                       kept_prior=kept)  # fmt: skip

    def with_collapsed_prior(self) -> KernelEstimate:
        """The estimate whose posterior treats a collapsed kernel as not identified (:attr:`kept_prior`).

        The posterior mean and covariance of the outputs with a collapsed kernel are those computed with the
        kernel's prior kept (a reference prior of an identified kernel, see :attr:`kept_prior`), so
        :meth:`sample_markov` draws that path from its data-updated prior instead of returning zero for it with
        certainty.  The other outputs, the flags and the hyperparameters are unchanged.  Without a collapsed
        kernel: the estimate itself.

        Raises
        ------
        IdentificationError
            A collapsed kernel has no reference (no kernel is identified at its output or input): there is
            no prior to keep; refuse the prediction.
        """
        if self.kept_prior is None:
            return self
        missing = [k for k in self.kept_prior["kernels"] if k["reference"] is None]
        if missing:
            raise IdentificationError(
                "the kernels " + ", ".join(f"v[{k['output']}] ← w[{k['input']}]" for k in missing) + " collapsed and "
                "no kernel is identified at their output or input, so they have no prior to keep: the posterior "
                "says nothing about these paths; record longer or with more excitation"
            )
        return replace(self, markov=self.kept_prior["markov"].copy(),
                       covariance_factors=tuple(self.kept_prior["covariance_factors"]), kept_prior=None)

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


def fir_lags(exps: Experiments, dt: float, n_lags: int | None) -> int:
    """The longest lag of an FIR estimate: ``n_lags`` checked (1 … :data:`MAX_LAGS`, shorter than the longest record;
    a :class:`DataError` otherwise), or :func:`default_lags`.

    Parameters
    ----------
    exps : list of (w, y)
        The experiments.
    dt : float
        Sample time.
    n_lags : int or None
        The lag asked for.
    """
    longest = max(a.shape[0] for a, _ in exps)
    if n_lags is None:
        return default_lags(dt, longest)
    n = int(number_in_range(n_lags, "n_lags", (1, MAX_LAGS), integer=True))
    if n >= longest:
        raise DataError(
            f"n_lags {n} is not shorter than the longest record ({longest} samples); lower n_lags (--lags) or record "
            "longer"
        )
    return n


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
        The prior (see :data:`~retrofit_control.envmodels.identification.kernel_likelihood.KERNELS`).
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
    n = fir_lags(exps, dt, n_lags)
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
    probs, xs, hypers, prior_var = [], [], [], np.zeros((q, m))
    for o in range(q):
        prob = _Problem(kernel, m, n, first, gram, phity[:, o].copy(), float(yty[o]), rows)
        if kernel == "tc":
            prob.a0 = _tc_cumsum(_tc_cumsum(gram, prob, 0), prob, 1)
            prob.b0 = _tc_cumsum(prob.phity, prob, 0)
        x, _, converged = _optimize(prob, n_starts, maxiter)
        post = _evaluate(prob, x, "posterior")
        probs.append(prob)
        xs.append(x)
        hypers.append(post["hyper"])
        prior_var[o] = post["sigma2"] * post["prior_snr"]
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
    kept = _kept_posterior(probs, xs, hypers, sig2 / sy**2, prior_var, collapsed, markov, factors, sy, unit) \
        if collapsed.any() else None  # fmt: skip
    hyp["noise_variance"] = sig2.copy()
    hyp["kernel"] = kernel
    hyp["n_lags"] = n
    return KernelEstimate(
        kernel=kernel, dt=float(dt), n_lags=n, markov=markov, feedthrough_known=bool(strictly_proper),
        covariance_factors=tuple(factors), first_lag=first, hyperparameters=hyp, noise_variance=sig2,
        log_marginal_likelihood=lml, collapsed=collapsed, saturated=saturated, flags=tuple(flags), rows=rows,
        kept_prior=kept,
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
    exps, D0 = without_feedthrough(exps, feedthrough)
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
    "KernelEstimate",
    "default_horizon",
    "default_lags",
    "fir_lags",
    "kernel_impulse_response",
    "kernel_markov",
    "kernel_memory",
    "kernel_realization",
]
