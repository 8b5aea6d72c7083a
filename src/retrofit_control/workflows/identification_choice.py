"""From identification data to the environment model predicted to help, and the validation of that prediction.

:func:`identification_choice`: records (w, v, dt), the known feedthrough D₀ (optional), instruments
(optional) and the subsystem G →

1. a posterior ensemble of environments: a Bayesian FIR estimate of the dynamic part v − D₀w with the
   TC ("tuned/correlated") kernel prior, hyperparameters by maximum marginal likelihood [Chen2012]_
   (:class:`FirPosterior`); each draw of the impulse response is realized by ERA at ``draw_order`` and
   converted to continuous time like an identified model;
2. the candidate models: :func:`~retrofit_control.envmodels.identification.identify_environment` by every
   method of :data:`~retrofit_control.envmodels.identification.METHODS` ("iv" only with instruments) at each
   order, the posterior mean's realization at each order ("fir"), and the fall-backs "static" (D₀) and
   "none";
3. :func:`~retrofit_control.analysis.prediction.choose_model` → a JSON-ready dict.

:func:`validate_choice` runs the same on simulated data where the truth is known (the paper network and
IEEE 68-bus splits) and reports, per case, the predicted interval of the chosen candidate against its
true ‖T_zd‖∞ and ratio, the coverage, and the worst true ratio of the choice.

References
----------
.. [Chen2012] T. Chen, H. Ohlsson, L. Ljung, "On the estimation of transfer functions, regularizations and
   Gaussian processes — Revisited", Automatica 48(8), 2012.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from retrofit_control import defaults
from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.analysis.prediction import LEVEL, TOLERANCE, choose_model
from retrofit_control.envmodels.identification import METHODS, as_experiments, generate_data, identify_environment
from retrofit_control.envmodels.identification.continuous import discrete_to_continuous
from retrofit_control.envmodels.identification.steady_state import impose_dc_constraint
from retrofit_control.errors import DataError, IdentificationError, ParameterError, RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.convert import as_subsystem
from retrofit_control.model.systems import Environment

#: Orders of the identified candidate models.
ORDERS = (4, 8, 12)
#: Posterior draws, their realization order and the FIR length in seconds.
N_DRAWS, DRAW_ORDER, FIR_SECONDS = 100, 16, 20.0
#: Largest FIR length in samples (the regression has dim w × lags parameters per v channel).
MAX_LAGS = 300
#: The TC kernel's decay grid: time constants (s) of β = exp(−dt/τ), and the scale grid.
TAU_GRID = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)
LAMBDA_GRID = tuple(10.0 ** np.arange(-6, 3.01, 0.5))


def _lagged_products(exps, lags: int, D0: np.ndarray):
    """ΦᵀΦ, Φᵀy, yᵀy and the number of rows of the FIR regression y_t = Σ_k g_k w_{t−k}, y = v − D₀w."""
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    n_par = m * lags
    R, b, yy, rows = np.zeros((n_par, n_par)), np.zeros((n_par, q)), np.zeros(q), 0
    for w, v in exps:
        y = v - w @ D0.T
        N = w.shape[0]
        for start in range(lags, N, 4096):
            stop = min(N, start + 4096)
            Phi = np.hstack([w[start - k : stop - k] for k in range(1, lags + 1)])
            R += Phi.T @ Phi
            b += Phi.T @ y[start:stop]
            yy += np.sum(y[start:stop] ** 2, axis=0)
            rows += stop - start
    if rows <= n_par:
        raise DataError(f"too few samples ({rows}) for an FIR of {lags} lags × {m} inputs; give a longer record "
                        "or a shorter fir_seconds")  # fmt: skip
    return R, b, yy, rows


@dataclass(frozen=True)
class FirPosterior:
    """Gaussian posterior of the impulse response of v − D₀w (one FIR per v channel, TC kernel prior).

    Attributes
    ----------
    mean : numpy.ndarray
        Posterior mean, shape (dim v, dim w, lags): g_k for k = 1 … lags.
    factors : list of numpy.ndarray
        Per v channel, a square root of the posterior covariance of its dim w × lags parameters.
    dt : float
        Sample time.
    feedthrough : numpy.ndarray
        D₀.
    hyper : list of dict
        Per v channel: λ, τ and σ² of the prior and noise.
    hold : str
        Intersample behaviour assumed by the continuous-time conversion.
    """

    mean: np.ndarray
    factors: list
    dt: float
    feedthrough: np.ndarray
    hyper: list
    hold: str = "foh"

    def environment(self, h: np.ndarray, order: int, name: str) -> Environment:
        """The continuous-time environment of an impulse response ``h`` (dim v, dim w, lags): ERA at ``order``,
        the discrete-to-continuous conversion of identified models, D = D₀.

        Parameters
        ----------
        h : numpy.ndarray
            Markov parameters g₁ … g_L.
        order : int
            Realization order.
        name : str
            Name of the environment.
        """
        import control

        q, m, L = h.shape
        H = np.concatenate([np.zeros((q, m, 1)), h], axis=2)  # [D = 0, g₁, g₂, …]: the dynamic part
        rows = (L - 1) // 2
        sysd, _ = control.eigensys_realization(H, int(order), m=rows, n=rows)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            A, B, C, _, _ = discrete_to_continuous(np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C),
                                                   np.zeros((q, m)), self.dt, hold=self.hold)  # fmt: skip
        return Environment(A, B, C, self.feedthrough.copy(), name=name)

    def environments(self, n: int, order: int, rng: np.random.Generator) -> list[Environment]:
        """``n`` continuous-time environments from posterior draws of the impulse response.

        Parameters
        ----------
        n : int
            Number of draws.
        order : int
            Realization order of each draw.
        rng : numpy.random.Generator
            Source of the draws.
        """
        q, m, L = self.mean.shape
        out = []
        for i in range(int(n)):
            h = self.mean.copy()
            for j in range(q):
                g = self.factors[j] @ rng.standard_normal(m * L)
                h[j] += g.reshape(L, m).T
            out.append(self.environment(h, order, f"posterior draw {i}"))
        return out


def fir_posterior(w, v, dt: float, *, feedthrough=None, fir_seconds: float = FIR_SECONDS,
                  hold: str = "foh") -> FirPosterior:  # fmt: skip
    """The TC-kernel Bayesian FIR posterior of v − D₀w (hyperparameters by maximum marginal likelihood).

    Per v channel j: y_j = Φ g_j + e, e ~ N(0, σ²I), prior g_j ~ N(0, λ P) with P[(k, i), (l, i')] =
    δ_ii' β^max(k, l), β = exp(−dt/τ) [Chen2012]_.  σ² from the least-squares FIR residual; (λ, τ) maximize
    the marginal likelihood on :data:`LAMBDA_GRID` × :data:`TAU_GRID`, computed in parameter space.  This
    posterior treats w as known exactly: with noisy w (errors-in-variables) it ignores the resulting bias.

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records (N, dim w), (N, dim v), or lists for several experiments.
    dt : float
        Sample time (s).
    feedthrough : array, optional
        The known D₀ (default zero).
    fir_seconds : float
        FIR length in seconds (at most :data:`MAX_LAGS` samples).
    hold : {"foh", "zoh"}
        For the continuous-time conversion of the draws.

    Returns
    -------
    FirPosterior
    """
    exps, dt = as_experiments(w, v, dt)
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    D0 = np.zeros((q, m)) if feedthrough is None else np.asarray(feedthrough, dtype=float).reshape(q, m)
    if not (np.isfinite(fir_seconds) and fir_seconds > 0):
        raise ParameterError(f"fir_seconds must be a positive number of seconds, got {fir_seconds!r}")
    lags = int(min(MAX_LAGS, max(4, round(fir_seconds / dt))))
    R, b, yy, rows = _lagged_products(exps, lags, D0)
    scale = np.sqrt(np.maximum(np.diag(R), 1e-300))
    Rs = R / np.outer(scale, scale)
    g_ls = np.linalg.lstsq(Rs, b / scale[:, None], rcond=1e-10)[0]
    sigma2 = np.maximum((yy - np.sum(g_ls * (b / scale[:, None]), axis=0)) / (rows - m * lags), 1e-300)
    k = np.repeat(np.arange(1, lags + 1), m)  # lag of each parameter (layout: lag-major, input-minor)
    same = np.equal.outer(np.tile(np.arange(m), lags), np.tile(np.arange(m), lags))
    mean = np.zeros((q, m, lags))
    factors, hyper = [], []
    for j in range(q):
        best = None
        for tau in TAU_GRID:
            beta = np.exp(-dt / tau)
            P = np.where(same, beta ** np.maximum.outer(k, k), 0.0)
            U = np.linalg.cholesky(P + 1e-12 * np.max(P) * np.eye(P.shape[0]))
            URU, Ub = U.T @ R @ U, U.T @ b[:, j]
            for lam in LAMBDA_GRID:
                M = URU / sigma2[j] + np.eye(URU.shape[0]) / lam
                try:
                    Lm = np.linalg.cholesky(M)
                except np.linalg.LinAlgError:
                    continue
                z = np.linalg.solve(Lm, Ub / sigma2[j])
                # −2 log p(y) = N log σ² + log det(I + λ UᵀRU/σ²) + (yᵀy/σ² − ‖z‖²) (+ const)
                nll = rows * np.log(sigma2[j]) + 2 * np.sum(np.log(np.diag(Lm))) + URU.shape[0] * np.log(lam)
                nll += yy[j] / sigma2[j] - z @ z
                if best is None or nll < best[0]:
                    best = (nll, tau, lam, U, Lm, z)
        if best is None:
            raise IdentificationError("the FIR posterior could not be computed (no kernel hyperparameter gave a "
                                      "positive definite posterior); check the records for constant channels")
        _, tau, lam, U, Lm, z = best
        # posterior: mean U M⁻¹ Uᵀb/σ², covariance U M⁻¹ Uᵀ = (U L⁻ᵀ)(U L⁻ᵀ)ᵀ
        F = U @ np.linalg.inv(Lm).T
        mean[j] = (F @ z).reshape(lags, m).T
        factors.append(F)
        hyper.append({"lambda": float(lam), "tau": float(tau), "sigma2": float(sigma2[j])})
    return FirPosterior(mean=mean, factors=factors, dt=float(dt), feedthrough=D0, hyper=hyper, hold=hold)


def _candidates(w, v, dt, D0, instruments, orders, post: FirPosterior) -> tuple[list, list]:
    cands, notes = [], []
    methods = [m for m in METHODS if m != "iv" or instruments is not None]
    for method in methods:
        for n in orders:
            kw = {"instruments": instruments} if method == "iv" else {}
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    ident = identify_environment(w, v, dt, order=int(n), method=method, feedthrough=D0, **kw)
                cands.append((f"{method} {n}", ident.model))
                notes += [f"{method} {n}: {c.message}" for c in caught]
            except (RetrofitError, ValueError, np.linalg.LinAlgError) as exc:  # n4sid can fail with a ValueError
                notes.append(f"{method} {n}: not identified ({type(exc).__name__}: {exc})")
    for n in orders:
        cands.append((f"fir {n}", post.environment(post.mean, int(n), f"FIR posterior mean, ERA order {n}")))
    return cands, notes


@blas_pinned
def identification_choice(
    w,
    v,
    dt: float,
    subsystem,
    *,
    feedthrough=None,
    instruments=None,
    orders=ORDERS,
    alpha=defaults.ALPHA,
    method: str = "hinf",
    n_draws: int = N_DRAWS,
    draw_order: int = DRAW_ORDER,
    dc_constraint: str | None = None,
    level: float = LEVEL,
    tolerance: float = TOLERANCE,
    seed: int = 0,
    fir_seconds: float = FIR_SECONDS,
) -> dict:
    """Identification data + subsystem G → the posterior ensemble, the candidate models and the choice.

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records of the interconnection signals (Assumption 2.2), (N, dim w) and (N, dim v).
    dt : float
        Sample time (s).
    subsystem : Subsystem
        G.
    feedthrough : array, optional
        The known feedthrough D₀ (the stiffness of the operator's own links); also the ``"static"`` model.
    instruments : array_like, optional
        The recorded excitation (u, d), for the ``"iv"`` method when it exists.
    orders : sequence of int
        Orders of the candidate models.
    alpha : float or sequence of float
        Control weight α, or a short grid.
    method : {"hinf", "h2"}
        Design of K̂.
    n_draws : int
        Size of the posterior ensemble.
    draw_order : int
        Realization order of each draw.
    dc_constraint : "momentum" or None
        Impose it on every draw and candidate (a momentum-conserving network: keeps its null mode).
    level, tolerance : float
        Of :func:`~retrofit_control.analysis.prediction.choose_model`.
    seed : int
        Seed of the posterior draws.
    fir_seconds : float
        FIR length of the posterior (s).

    Returns
    -------
    dict
        ``choice`` (:meth:`ModelChoice.as_json`), ``posterior`` (hyperparameters, draws, order), ``notes``
        (identification warnings and failures), ``settings``, ``seconds``; and, not JSON, ``_choice`` (the
        :class:`ModelChoice`) and ``_ensemble`` (the draws).
    """
    t0 = time.perf_counter()
    G = as_subsystem(subsystem)
    if isinstance(n_draws, bool) or not isinstance(n_draws, int | np.integer) or n_draws < 1:
        raise ParameterError(f"n_draws must be a positive integer (e.g. 100), got {n_draws!r}")
    post = fir_posterior(w, v, dt, feedthrough=feedthrough, fir_seconds=fir_seconds)
    ensemble = post.environments(n_draws, draw_order, np.random.default_rng(seed))
    cands, notes = _candidates(w, v, dt, feedthrough, instruments, orders, post)
    if dc_constraint is not None:
        ensemble = [impose_dc_constraint(E, dc_constraint) for E in ensemble]
        cands = [(lab, impose_dc_constraint(M, dc_constraint)) for lab, M in cands]
    choice = choose_model(G, cands, ensemble, alpha=alpha, method=method, tolerance=tolerance, level=level,
                          feedthrough=feedthrough if feedthrough is not None else post.feedthrough)  # fmt: skip
    return {
        "choice": choice.as_json(),
        "posterior": {"kind": "FIR, TC kernel, maximum marginal likelihood", "n_draws": int(n_draws),
                      "draw_order": int(draw_order), "lags": int(post.mean.shape[2]), "hyper": post.hyper,
                      "dc_constraint": dc_constraint},  # fmt: skip
        "notes": notes,
        "settings": {"orders": [int(n) for n in orders], "alpha": alpha if np.isscalar(alpha) else list(alpha),
                     "method": method, "level": level, "tolerance": tolerance, "seed": seed,
                     "feedthrough_known": feedthrough is not None, "instruments": instruments is not None},
        "seconds": time.perf_counter() - t0,
        "_choice": choice,
        "_ensemble": ensemble,
    }  # fmt: skip


def _truth_row(G, E, choice, row: dict) -> dict:
    """The true ‖T_zd‖∞ and ratio of one candidate, next to its predicted interval."""
    K = choice.controllers.get(row["label"])
    nc = evaluate_loop(G, E, None).hinf
    true = nc if K is None else evaluate_loop(G, E, K).hinf
    pred = choice.predictions.get(row["label"])
    lo, hi = pred.interval if pred is not None else (np.nan, np.nan)
    rlo, rhi = pred.ratio_interval if pred is not None else (np.nan, np.nan)
    return {"label": row["label"], "true_hinf": float(true), "true_ratio": float(true / nc),
            "low": float(lo), "high": float(hi), "ratio_low": float(rlo), "ratio_high": float(rhi),
            "covered": bool(lo <= true <= hi), "ratio_covered": bool(rlo <= true / nc <= rhi)}  # fmt: skip


def validation_case(network, duration: float, dt: float, snr_db: float, seed: int, *, alpha=defaults.ALPHA,
                    dc_constraint=None, **kw) -> dict:  # fmt: skip
    """One simulated case: data from the pre-existing ``network`` (:func:`generate_data`, excited through u and
    d), the choice, and every candidate's predicted interval against its true value.

    Parameters
    ----------
    network : object with ``subsystem`` and ``environment``
        The paper network or a grid split.
    duration, dt, snr_db : float
        Record length (s), sample time (s), measurement SNR (dB).
    seed : int
        Seed of the data (and of the posterior draws).
    alpha : float or sequence of float
        Control weight α.
    dc_constraint : "momentum" or None
        See :func:`identification_choice`.
    **kw
        Further keywords of :func:`identification_choice`.

    Returns
    -------
    dict
    """
    G, E = network.subsystem, network.environment
    ex = generate_data(network, duration, dt, excite=("u", "d"), snr_db=snr_db, seed=seed)
    out = identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation, alpha=alpha,
                                dc_constraint=dc_constraint, seed=seed, **kw)  # fmt: skip
    choice = out.pop("_choice")
    out.pop("_ensemble")
    rows = [_truth_row(G, E, choice, r) for r in choice.rows if r["design_error"] is None]
    chosen = next(r for r in rows if r["label"] == choice.chosen)
    return {"duration": float(duration), "dt": float(dt), "snr_db": snr_db, "seed": int(seed),
            "chosen": choice.chosen, "chosen_truth": chosen, "candidates": rows, "choice": out["choice"],
            "posterior": out["posterior"], "seconds": out["seconds"]}  # fmt: skip


def summarize_validation(cases: list[dict], tolerance: float = TOLERANCE) -> dict:
    """Coverage of the predicted intervals and the worst true ratio of the choice over validation cases.

    Parameters
    ----------
    cases : list of dict
        From :func:`validation_case`.
    tolerance : float
        The choice's tolerance (a chosen ratio above 1 + tolerance is a failure).

    Returns
    -------
    dict
    """
    rows = [r for c in cases for r in c["candidates"] if r["label"] != "none"]
    chosen = [c["chosen_truth"] for c in cases]
    return {
        "n_cases": len(cases),
        "coverage_all_candidates": float(np.mean([r["covered"] for r in rows])) if rows else None,
        "ratio_coverage_all_candidates": float(np.mean([r["ratio_covered"] for r in rows])) if rows else None,
        "coverage_chosen": float(np.mean([r["covered"] for r in chosen if r["label"] != "none"] or [np.nan])),
        "worst_chosen_ratio": float(max(r["true_ratio"] for r in chosen)) if chosen else None,
        "never_worse": bool(all(r["true_ratio"] <= 1 + tolerance for r in chosen)),
        "chosen": [c["chosen"] for c in cases],
    }


def validate_choice(paper_kcs=(1.0, 4.0, 10.0), paper_lengths=(100.0, 1000.0), seeds=(1, 2),
                    grid_generators=(9, 13, 15), grid_settings=((200.0, 40.0), (1800.0, 20.0)), *,
                    paper_alpha=defaults.ALPHA, grid_alpha=0.05, dc_constraint_paper=None, **kw) -> dict:  # fmt: skip
    """The validation study: the paper network and IEEE 68-bus splits with known truth.

    Parameters
    ----------
    paper_kcs : sequence of float
        Coupling constants of :func:`~retrofit_control.model.oscillators.paper_network` (dt 0.1 s, 40 dB).
    paper_lengths : sequence of float
        Record lengths (s) on the paper network.
    seeds : sequence of int
        Seeds per paper-network case.
    grid_generators : sequence of int
        Buses of the 68-bus generators split at (dt 0.05 s, seed 0).
    grid_settings : sequence of (float, float)
        (record length s, SNR dB) per grid case.
    paper_alpha, grid_alpha : float
        Control weights (the grid's as in ``retrofit grid export``).
    dc_constraint_paper : "momentum" or None
        Imposed on the paper network's draws and candidates.
    **kw
        Further keywords of :func:`identification_choice` (e.g. ``n_draws``).

    Returns
    -------
    dict
        ``paper`` and ``grid`` case lists and ``summary`` (:func:`summarize_validation`).
    """
    from retrofit_control.model.oscillators import paper_network
    from retrofit_control.workflows.grid_export import grid_split

    t0 = time.perf_counter()
    paper, grid = [], []
    for kc in paper_kcs:
        net = paper_network(kc)
        for T in paper_lengths:
            for s in seeds:
                c = validation_case(net, T, 0.1, 40.0, s, alpha=paper_alpha, dc_constraint=dc_constraint_paper, **kw)
                c.update(network="paper", kc=float(kc))
                paper.append(c)
    for g in grid_generators:
        split = grid_split("ieee68", g)
        for T, snr in grid_settings:
            c = validation_case(split, T, 0.05, snr, 0, alpha=grid_alpha, **kw)
            c.update(network="ieee68", generator=int(g))
            grid.append(c)
    return {"paper": paper, "grid": grid, "summary": summarize_validation(paper + grid),
            "summary_paper": summarize_validation(paper), "summary_grid": summarize_validation(grid),
            "seconds": time.perf_counter() - t0}  # fmt: skip


__all__ = [
    "DRAW_ORDER",
    "FIR_SECONDS",
    "N_DRAWS",
    "ORDERS",
    "FirPosterior",
    "fir_posterior",
    "identification_choice",
    "summarize_validation",
    "validate_choice",
    "validation_case",
]
