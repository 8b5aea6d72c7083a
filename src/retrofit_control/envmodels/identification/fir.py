"""The least-squares FIR estimate of Ḡ_apx : w → v and its sampling distribution, without a prior.

The kernel estimate (:mod:`~retrofit_control.envmodels.identification.kernel`) regularizes the impulse response
with a prior whose hyperparameters are fitted to the record (empirical Bayes).  Its posterior is only as honest
as that prior: on IEEE 68-bus splits (generators 3, 6 and 14, 200 s, 40 dB) entries of the true response lie up
to 13–75 posterior standard deviations from the kernel posterior mean below 3 rad/s (20–107 from 1800 s; 3–7 at
generator 13, 200 s), while the same record's ordinary least-squares FIR of the same lags has them within 3.1 of
its standard deviations (7.0 from 1800 s): ``python benchmarks/fir_calibration.py``.  This module gives that
least-squares estimate in the form of a :class:`~retrofit_control.envmodels.identification.kernel.KernelEstimate`
(the same Markov-parameter layout and covariance factors), so that it can stand in for the truth where the kernel
posterior would be overconfident (:func:`~retrofit_control.workflows.identification_choice.identification_choice`,
``stand_in="least-squares"``).

The estimate (Ljung, *System Identification*, 2nd ed., 1999, §7.3 and §9.3): θ̂ = (ΦᵀΦ)⁻¹Φᵀy per output
channel, with the noise variance σ̂² = ‖y − Φθ̂‖² / (rows − P) and covariance σ̂²(ΦᵀΦ)⁻¹ (unbiased for a
white equation error; P parameters).  It needs more rows than parameters: rows = N − n_lags per experiment.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from retrofit_control.envmodels.identification.data import as_experiments, without_feedthrough
from retrofit_control.envmodels.identification.kernel import KernelEstimate, fir_lags
from retrofit_control.envmodels.identification.kernel_likelihood import lagged_regression
from retrofit_control.errors import IdentificationError
from retrofit_control.linalg.resources import FLOAT, require_memory

#: ``KernelEstimate.kernel`` of a least-squares estimate (no prior).
LEAST_SQUARES = "least-squares"
#: Fewest equations per parameter accepted (rows ≥ this × P): fewer leave σ̂² and the covariance unreliable.
MIN_ROWS_PER_PARAMETER = 1.5


def least_squares_impulse_response(w, v, dt: float, *, n_lags: int | None = None,
                                   feedthrough: np.ndarray | None = None) -> KernelEstimate:
    """Ordinary least-squares FIR of v − D₀w on the lags 1 … n of w, with its sampling covariance.

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records (N, dim w), (N, dim v), or lists of them (several experiments).
    dt : float
        Sample time.
    n_lags : int, optional
        The longest lag n (default :func:`~retrofit_control.envmodels.identification.kernel.default_lags`,
        about 30 s, as the kernel estimate's).
    feedthrough : array, optional
        A known D₀ (dim v × dim w), ``markov[0]``; without it lag 0 is estimated too.

    Returns
    -------
    KernelEstimate
        ``kernel = "least-squares"``; ``markov`` the estimate, ``covariance_factors[o]`` a matrix F with
        F Fᵀ = σ̂²ₒ (ΦᵀΦ)⁻¹ (input-major), ``noise_variance`` σ̂², no hyperparameters (none collapse or
        saturate), ``log_marginal_likelihood`` NaN.

    Raises
    ------
    DataError
        A feedthrough of the wrong shape, ``n_lags`` not shorter than the longest record, or bad records
        (:func:`~.data.as_experiments`).
    IdentificationError
        Fewer than :data:`MIN_ROWS_PER_PARAMETER` equations per parameter (shorten ``n_lags`` or record
        longer), or the lagged regressors are rank-deficient (an input not excited).

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> w = rng.standard_normal((600, 1))
    >>> v = np.zeros_like(w)
    >>> for k in range(1, 600):
    ...     v[k] = 0.5 * v[k - 1] + w[k - 1]
    >>> est = least_squares_impulse_response(w, v + 0.01 * rng.standard_normal(v.shape), 1.0, n_lags=20,
    ...                                      feedthrough=np.zeros((1, 1)))
    >>> np.round(est.markov[1:4, 0, 0], 2)
    array([1.  , 0.5 , 0.25])
    """
    exps, dt = as_experiments(w, v, dt)
    q, m = exps[0][1].shape[1], exps[0][0].shape[1]
    exps, D0 = without_feedthrough(exps, feedthrough)
    n = fir_lags(exps, dt, n_lags)
    first = 1 if D0 is not None else 0
    p = n - first + 1
    P = m * p
    require_memory((q + 3) * P * P * FLOAT, f"the least-squares FIR with {n} lags of {m} inputs", "shorten n_lags")
    gram, phity, yty, rows = lagged_regression(exps, n, first)
    if rows < MIN_ROWS_PER_PARAMETER * P:
        raise IdentificationError(
            f"the least-squares FIR has {P} parameters ({m} inputs × {p} lags) but the records give {rows} equations "
            f"(fewer than {MIN_ROWS_PER_PARAMETER:g} per parameter); shorten n_lags or record longer"
        )
    try:
        L = sla.cholesky(gram, lower=True)
    except np.linalg.LinAlgError as exc:
        raise IdentificationError(
            "the lagged regressors of w are rank-deficient (an input channel not excited); excite every w channel"
        ) from exc
    theta = sla.cho_solve((L, True), phity)  # (P, q)
    s2 = np.maximum(yty - np.sum(phity * theta, axis=0), 0.0) / (rows - P)
    Linv_t = sla.solve_triangular(L, np.eye(P), lower=True).T  # L⁻ᵀ: (ΦᵀΦ)⁻¹ = L⁻ᵀ L⁻¹
    factors = tuple(np.sqrt(s2[o]) * Linv_t for o in range(q))
    markov = np.zeros((n + 1, q, m))
    markov[first:] = theta.reshape(m, p, q).transpose(1, 2, 0)
    if D0 is not None:
        markov[0] = D0
    false = np.zeros((q, m), dtype=bool)
    return KernelEstimate(
        kernel=LEAST_SQUARES, dt=float(dt), n_lags=n, markov=markov, feedthrough_known=D0 is not None,
        covariance_factors=factors, first_lag=first,
        hyperparameters={"kernel": LEAST_SQUARES, "noise_variance": s2.copy(), "n_lags": n}, noise_variance=s2,
        log_marginal_likelihood=np.full(q, np.nan), collapsed=false, saturated=false.copy(), flags=(), rows=int(rows),
        kept_prior=None,
    )


__all__ = ["LEAST_SQUARES", "MIN_ROWS_PER_PARAMETER", "least_squares_impulse_response"]
