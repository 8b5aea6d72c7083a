"""From identification data to the environment model predicted to help, and the validation of that prediction.

:func:`identification_choice`: records (w, v, dt), the known feedthrough D₀ (optional), instruments
(optional) and the subsystem G →

1. the posterior of the environment: the kernel-regularized impulse-response estimate of v − D₀w
   (:func:`~retrofit_control.envmodels.identification.kernel.kernel_impulse_response`, TC kernel,
   hyperparameters and noise variance by marginal likelihood [Chen2012]_) and its Gaussian posterior;
2. a *structured* ensemble from it (:class:`~.KernelEnsemble`, :func:`~.kernel_ensemble`): the posterior mean is
   realized by ERA at the largest basis order whose realization is stable and, with the DC constraint the
   data support, gives an admissible pre-existing network G ∘ Ḡ (Definition 2.1); the poles (A, B) of that
   realization are the basis, and every posterior draw of the impulse response is projected on it (C by least
   squares on the draw's Markov parameters, D = D₀; a linear map of a Gaussian, so the draws are the
   posterior of the basis coefficients).  The draws therefore keep the network's lightly damped modes where
   the data put them instead of moving them at random across the stability boundary, which an ERA
   realization of every draw does;
3. admissibility: draws whose pre-existing loop is not proven stable are excluded and *counted*
   (the ensemble is the posterior conditioned on admissibility; the true environment is admissible by
   assumption); when fewer than ``min_admissible`` of the draws are admissible
   (:data:`MIN_ADMISSIBLE`, a majority) no controller is chosen;
   A collapsed kernel (no detectable response through the noise, the estimate's ``collapsed`` flag) is *not
   identified*, not zero: by default (``collapsed="prior"``, :data:`COLLAPSED_RULES`) the draws come from the
   posterior recomputed with that kernel's prior kept
   (:meth:`~retrofit_control.envmodels.identification.kernel.KernelEstimate.with_collapsed_prior`), so a path
   the data determine stays near zero and a path the noise hides keeps its prior's spread; without a prior to
   keep the prediction is refused;
4. the candidate models: :func:`~retrofit_control.envmodels.identification.identify_environment` by the
   methods "era", "n4sid" and "iv" ("iv" only with instruments) at each order, the kernel posterior mean's
   ERA realization at each order ("kernel", what ``method="kernel"`` identifies, without a second
   estimate), and the fall-backs "static" (D₀) and "none";
5. :func:`~retrofit_control.analysis.prediction.choose_model` → a JSON-ready dict.

What the ensemble captures: with the truth Ḡ, the retrofit loop's ‖T_zd‖∞ depends on Ḡ only through the
cascade's second block ž (Theorem 3.2): the model error Δ = Ḡ − Ḡ_apx.  The ensemble's spread is that of the
posterior of Δ on the bases (poles of the posterior mean), so it leaves out the pole uncertainty and the part
of the truth outside the bases.  The model-error term (``stand_in=True``): the FIR posterior draws themselves,
not projected (:meth:`~.KernelEnsemble.stand_in`), predict every candidate too, by the loop's linear
fractional transformation on a frequency grid, and the intervals are the envelope of both
(:class:`~retrofit_control.analysis.ensemble_table.PerformancePrediction`).  Neither captures the
errors-in-variables bias of regressing v on a noisy w (small at 40 dB, not at 20 dB) or a slow mode beyond
the FIR window that the bases do not have.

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
from dataclasses import replace

import numpy as np

from retrofit_control import defaults
from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.analysis.prediction import LEVEL, MIN_ADMISSIBLE, TOLERANCE, choose_model
from retrofit_control.envmodels.identification import as_experiments, generate_data, identify_environment
from retrofit_control.envmodels.identification.continuous import discrete_to_continuous
from retrofit_control.envmodels.identification.data import known_feedthrough
from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
from retrofit_control.envmodels.identification.kernel import KernelEstimate, default_horizon
from retrofit_control.envmodels.identification.steady_state import impose_dc_constraint
from retrofit_control.errors import (
    IdentificationError,
    NoBasisError,
    ParameterError,
    ResourceLimitError,
    RetrofitError,
)
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.convert import as_subsystem
from retrofit_control.model.systems import Environment
from retrofit_control.workflows.posterior_ensemble import BASIS_ORDERS as BASIS_ORDERS
from retrofit_control.workflows.posterior_ensemble import DC_CONSTRAINTS as DC_CONSTRAINTS
from retrofit_control.workflows.posterior_ensemble import DC_Z as DC_Z
from retrofit_control.workflows.posterior_ensemble import FALLBACK_BASIS_ORDERS as FALLBACK_BASIS_ORDERS
from retrofit_control.workflows.posterior_ensemble import Basis as Basis
from retrofit_control.workflows.posterior_ensemble import KernelEnsemble as KernelEnsemble
from retrofit_control.workflows.posterior_ensemble import era_markov, kernel_ensemble, no_control_prediction

#: Orders of the identified candidate models.
ORDERS = (4, 8, 12)
#: Posterior draws, and the largest basis order of the ensemble (:data:`~.BASIS_ORDERS` up to it are tried).
N_DRAWS, DRAW_ORDER = 100, 24
#: Default FIR length of the kernel estimate in seconds (None: the kernel estimator's default, 30 s).
FIR_SECONDS = None
#: The identification methods of the candidates (the kernel's come from the estimate already made).
CANDIDATE_METHODS = ("era", "n4sid", "iv")
#: What a collapsed kernel (no detectable response,
#: :attr:`~retrofit_control.envmodels.identification.kernel.KernelEstimate.collapsed`) means for the draws:
#: ``"prior"`` not identified — its path is drawn from the data-updated prior of an identified kernel
#: (:meth:`~retrofit_control.envmodels.identification.kernel.KernelEstimate.with_collapsed_prior`; without one,
#: the prediction is refused); ``"refuse"`` no prediction for the record (the choice is ``"none"``); ``"zero"``
#: the path is zero with certainty (the rule before: every draw drops it).
COLLAPSED_RULES = ("prior", "refuse", "zero")
#: Values of ``stand_in``: the kernel posterior's draws (``True``, ``"kernel"``), the least-squares FIR's, or none.
STAND_INS = (True, "kernel", "least-squares", False)
#: The default DC constraint and stand-in of the choice: momentum where the posterior of the DC gain supports it,
#: else the pre-existing network's null mode where that is supported (``"auto-null"``), and the model-error term
#: drawn from the least-squares FIR (calibrated where the kernel posterior is overconfident).  Measured in
#: docs/guide/identification.md: never worse than no control in all 77 rows of the identification table.
DC_CONSTRAINT, STAND_IN = "auto-null", "least-squares"


def _candidates(w, v, dt, D0, instruments, orders, est: KernelEstimate, dcc) -> tuple[list, list]:
    cands, notes = [], []
    methods = [m for m in CANDIDATE_METHODS if m != "iv" or instruments is not None]
    for method in methods:
        for n in orders:
            kw = {"instruments": instruments} if method == "iv" else {}
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    ident = identify_environment(w, v, dt, order=int(n), method=method, feedthrough=D0,
                                                 dc_constraint=dcc, **kw)  # fmt: skip
                cands.append((f"{method} {n}", ident.model))
                notes += [f"{method} {n}: {c.message}" for c in caught]
            except (RetrofitError, ValueError, np.linalg.LinAlgError) as exc:  # n4sid can fail with a ValueError
                notes.append(f"{method} {n}: not identified ({type(exc).__name__}: {exc})")
    q, m = est.shape
    for n in orders:  # what identify_environment(method="kernel", order=n) realizes, from the same estimate
        try:
            rows = default_horizon(est.n_lags, int(n), min(q, m))
            Ad, Bd, C = era_markov(est.markov, int(n), min(rows, (est.n_lags - 1) // 2))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                A, B, C, _, _ = discrete_to_continuous(Ad, Bd, C, np.zeros((q, m)), est.dt, hold="foh")
            E = Environment(A, B, C, est.markov[0].copy(), name=f"identified (kernel, order {A.shape[0]})")
            cands.append((f"kernel {n}", impose_dc_constraint(E, dcc) if dcc else E))
        except (RetrofitError, ValueError, np.linalg.LinAlgError) as exc:
            notes.append(f"kernel {n}: not realized ({type(exc).__name__}: {exc})")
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
    dc_constraint: str | None = DC_CONSTRAINT,
    level: float = LEVEL,
    tolerance: float = TOLERANCE,
    seed: int = 0,
    fir_seconds: float | None = FIR_SECONDS,
    min_admissible: float = MIN_ADMISSIBLE,
    kernel: str = "tc",
    estimate: KernelEstimate | None = None,
    stand_in: bool | str = STAND_IN,
    collapsed: str = "prior",
    fallback_orders=FALLBACK_BASIS_ORDERS,
) -> dict:
    """Identification data + subsystem G → the kernel posterior ensemble, the candidate models and the choice.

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
        Size of the posterior ensemble (before the admissibility filter).
    draw_order : int
        Largest basis order of the ensemble (:func:`~.kernel_ensemble`).
    dc_constraint : {"auto-null", "auto", "momentum", "null", None}
        Momentum conservation of the DC gain on every draw and candidate: ``"auto"`` when the posterior of
        the DC gain supports it; ``"null"``, ``"auto-null"`` (the default, :data:`DC_CONSTRAINT`): the
        pre-existing network's null mode instead, or where momentum is rejected (:func:`~.kernel_ensemble`).
    level, tolerance : float
        Of :func:`~retrofit_control.analysis.prediction.choose_model`.
    seed : int
        Seed of the posterior draws.
    fir_seconds : float, optional
        FIR length of the kernel estimate in seconds (default 30 s).
    min_admissible : float
        Smallest admissible fraction of the draws for a controller to be chosen
        (:data:`~retrofit_control.analysis.prediction.MIN_ADMISSIBLE`).
    kernel : {"tc", "dc", "ss"}
        Prior of the kernel estimate.
    estimate : KernelEstimate, optional
        A kernel estimate already made from these records (with this D₀).
    stand_in : {"least-squares", "kernel", True, False}
        The model-error term: ``n_draws`` draws of an FIR of the same lags, not projected on the bases, predict
        every candidate too, and the intervals are the envelope of both
        (:class:`~retrofit_control.analysis.ensemble_table.PerformancePrediction`).  ``"least-squares"`` (the
        default, :data:`STAND_IN`): the least-squares FIR and its sampling distribution
        (:func:`~retrofit_control.envmodels.identification.fir.least_squares_impulse_response`; no prior, so no
        prior's bias), the kernel posterior's where the record has too few equations for it or its parameters
        do not fit in memory (said in ``notes``); ``"kernel"`` or ``True``: the kernel FIR's posterior draws
        (:meth:`~.KernelEnsemble.stand_in`, drawn from seed + 1); ``False``: the ensemble on bases alone (the
        rule before this term).
    collapsed : {"prior", "refuse", "zero"}
        A collapsed kernel in the estimate (:data:`COLLAPSED_RULES`): ``"prior"`` draws its path from a kept
        prior (the posterior of both the ensemble and the stand-in; the bases, the DC test and the candidates
        stay those of the estimate), refusing the prediction when no prior can be kept; ``"refuse"`` chooses
        ``"none"`` whenever a kernel collapsed; ``"zero"`` the path is zero in every draw.  A refusal keeps
        every candidate's prediction in the output, with ``qualifies`` false and the reason in ``reason``.
    fallback_orders : sequence of int
        Basis orders tried only when none of :data:`BASIS_ORDERS` is accepted (:func:`~.kernel_ensemble`; said in
        ``notes``); ``()``: none, the rule before 2026-12-25.

    Returns
    -------
    dict
        ``choice`` (:meth:`ModelChoice.as_json`), ``posterior`` (kernel, hyperparameters, basis order and
        the orders tried, the DC test, draws and admissible fraction), ``notes`` (identification warnings and
        failures), ``settings``, ``seconds``; and, not JSON, ``_choice`` (the :class:`ModelChoice`),
        ``_ensemble`` (the draws) and ``_candidates`` (label → model).

    Raises
    ------
    ParameterError
        Bad ``n_draws``, ``draw_order``, ``fir_seconds``, ``dc_constraint``, ``collapsed``, or records whose
        dimensions are not the subsystem's dim w, dim v.
    NoBasisError
        An :class:`~retrofit_control.errors.IdentificationError`: no basis order gives a stable, admissible
        posterior mean (:func:`~.kernel_ensemble`): no candidate is predicted, install no controller.  Its
        ``no_control`` is the pre-existing network's ‖T_zd‖∞ predicted by the least-squares stand-in alone
        (:func:`~.no_control_prediction`, whatever the ``stand_in``; ``None`` with ``stand_in=False`` or
        without a least-squares FIR).
    """
    t0 = time.perf_counter()
    G = as_subsystem(subsystem)
    if isinstance(n_draws, bool) or not isinstance(n_draws, int | np.integer) or n_draws < 1:
        raise ParameterError(f"n_draws must be a positive integer (e.g. 100), got {n_draws!r}")
    if isinstance(draw_order, bool) or not isinstance(draw_order, int | np.integer) or draw_order < 1:
        raise ParameterError(f"draw_order must be a positive integer (e.g. 16), got {draw_order!r}")
    if fir_seconds is not None and not (isinstance(fir_seconds, int | float) and np.isfinite(fir_seconds)
                                        and fir_seconds > 0):  # fmt: skip
        raise ParameterError(f"fir_seconds must be a positive number of seconds (e.g. 30), got {fir_seconds!r}")
    if not (isinstance(stand_in, bool) or stand_in in ("kernel", "least-squares")):  # 1 and 0 are not options
        raise ParameterError(f"stand_in must be one of {', '.join(map(repr, STAND_INS))}, got {stand_in!r}")
    if collapsed not in COLLAPSED_RULES:
        raise ParameterError(f"collapsed must be one of {', '.join(map(repr, COLLAPSED_RULES))}, got {collapsed!r}")
    exps, dtf = as_experiments(w, v, dt)
    q, m = exps[0][1].shape[1], exps[0][0].shape[1]
    if (G.dims.w, G.dims.v) != (m, q):
        raise ParameterError(f"the records have dim w = {m}, dim v = {q} but the subsystem has dim w = {G.dims.w}, "
                             f"dim v = {G.dims.v}; give the subsystem these records were measured at")  # fmt: skip
    n_lags = None if fir_seconds is None else int(max(4, round(fir_seconds / dtf)))
    D0 = known_feedthrough(exps, feedthrough)
    try:
        ens = kernel_ensemble(w, v, dt, feedthrough=D0, subsystem=G, kernel=kernel, n_lags=n_lags,
                              max_order=int(draw_order), dc_constraint=dc_constraint, seed=seed, estimate=estimate,
                              fallback_orders=fallback_orders)  # fmt: skip
    except IdentificationError as exc:  # no candidate can be judged; no control still can be predicted
        lags = n_lags if n_lags is not None else (estimate.n_lags if estimate is not None else None)
        nc = no_control_prediction(w, v, dt, G, feedthrough=D0, n_lags=lags, n_draws=int(n_draws), level=level,
                                   seed=seed) if stand_in else None  # fmt: skip
        raise NoBasisError(str(exc), no_control=nc) from exc
    drawn, refusal, record = _collapsed_rule(ens, collapsed)
    ensemble = drawn.environments(n_draws, np.random.default_rng(seed))
    cands, notes = _candidates(w, v, dt, D0, instruments, orders, ens.estimate, ens.dc_constraint)
    notes += list(ens.estimate.flags)
    if any(t.get("fallback") and t["accepted"] for t in ens.tried):
        notes.append(f"no basis of the orders {', '.join(str(t['order']) for t in ens.tried if not t.get('fallback'))} "
                     f"accepted: the ensemble is on the fall-back orders {', '.join(str(b.order) for b in ens.bases)}, "
                     "poorer than the candidates (their structural error is the stand-in's)")  # fmt: skip
    si = None
    if stand_in:
        src = drawn
        if stand_in == "least-squares":
            try:
                src = replace(drawn, estimate=least_squares_impulse_response(w, v, dt, n_lags=ens.estimate.n_lags,
                                                                              feedthrough=D0))  # fmt: skip
            except (IdentificationError, ResourceLimitError) as exc:  # too few equations, or too many parameters
                notes.append(f"stand-in from the kernel posterior: no least-squares FIR ({exc})")
        si = src.stand_in(n_draws, np.random.default_rng(seed + 1))
    choice = choose_model(G, cands, ensemble, alpha=alpha, method=method, tolerance=tolerance, level=level,
                          feedthrough=D0, min_admissible=min_admissible, stand_in=si)  # fmt: skip
    if refusal is not None:
        choice = _refused(choice, refusal)
    est = ens.estimate
    hyper = {k: (np.asarray(a).tolist() if not isinstance(a, str) else a) for k, a in est.hyperparameters.items()}
    n_adm = int(choice.ensemble["n_admissible"])
    return {
        "choice": choice.as_json(),
        "posterior": {"kind": f"kernel ({est.kernel}) impulse-response posterior projected on the posterior mean's "
                              "modes", "n_draws": int(n_draws), "n_admissible": n_adm,
                      "admissible_fraction": n_adm / int(n_draws), "basis_orders": [b.order for b in ens.bases],
                      "basis_states": [int(b.A.shape[0]) for b in ens.bases], "basis_tried": ens.tried,
                      "lags": int(est.n_lags),
                      "hyper": hyper, "dc_constraint": None if ens.dc_constraint is None else str(ens.dc_constraint),
                      "dc_test": ens.dc_test,
                      "flags": list(est.flags), "collapsed": record,
                      "stand_in": None if si is None else {"description": si.description, "n_draws": si.n_draws,
                                                           "frequencies": int(si.omegas.size)}},  # fmt: skip
        "notes": notes,
        "settings": {"orders": [int(n) for n in orders], "alpha": alpha if np.isscalar(alpha) else list(alpha),
                     "method": method, "level": level, "tolerance": tolerance, "seed": seed,
                     "min_admissible": float(min_admissible), "dc_constraint": dc_constraint, "collapsed": collapsed,
                     "stand_in": stand_in, "fallback_orders": [int(r) for r in fallback_orders],
                     "feedthrough_known": feedthrough is not None, "instruments": instruments is not None},
        "seconds": time.perf_counter() - t0,
        "_choice": choice,
        "_ensemble": ensemble,
        "_candidates": dict(cands),
    }  # fmt: skip


def _collapsed_rule(ens: KernelEnsemble, rule: str):
    """(the ensemble to draw from, the refusal reason or None, the JSON record) of :data:`COLLAPSED_RULES`."""
    est = ens.estimate
    kernels = [] if est.kept_prior is None else [dict(k) for k in est.kept_prior["kernels"]]
    names = ", ".join(f"v[{k['output']}] ← w[{k['input']}]" for k in kernels)
    record = {"rule": rule, "kernels": kernels}
    if not kernels or rule == "zero":
        return ens, None, record
    if rule == "refuse":
        return ens, (f"the kernels {names} collapsed (no detectable response through the noise): those paths are not "
                     "identified, so the prediction is refused (collapsed='refuse'); no controller"), record  # fmt: skip
    try:
        kept = est.with_collapsed_prior()
    except IdentificationError as exc:
        return ens, f"{exc}; no controller", record
    return replace(ens, estimate=kept), None, record


def _refused(choice, reason: str):
    """The choice with every candidate disqualified and ``"none"`` chosen for ``reason`` (keys unchanged)."""
    rows = [{**r, "qualifies": False} for r in choice.rows]
    none_label = next(r["label"] for r in rows if r["candidate"] == "none")
    return replace(choice, chosen=none_label, reason=reason, rows=rows)


def _truth_row(G, E, choice, row: dict) -> dict:
    """The true ‖T_zd‖∞ and ratio of one candidate, next to its predicted interval."""
    K = choice.controllers.get(row["label"])
    nc = evaluate_loop(G, E, None).hinf
    true = nc if K is None else evaluate_loop(G, E, K).hinf
    pred = choice.predictions.get(row["label"])
    lo, hi = pred.interval if pred is not None else (np.nan, np.nan)
    rlo, rhi = pred.ratio_interval if pred is not None else (np.nan, np.nan)
    elo, ehi = pred.ensemble_interval if pred is not None else (np.nan, np.nan)
    si = pred.stand_in_interval if pred is not None else None
    slo, shi = si if si is not None else (np.nan, np.nan)
    return {"label": row["label"], "true_hinf": float(true), "true_ratio": float(true / nc),
            "low": float(lo), "high": float(hi), "ratio_low": float(rlo), "ratio_high": float(rhi),
            "covered": bool(lo <= true <= hi), "ratio_covered": bool(rlo <= true / nc <= rhi),
            "ensemble_low": float(elo), "ensemble_high": float(ehi), "ensemble_covered": bool(elo <= true <= ehi),
            "stand_in_low": float(slo), "stand_in_high": float(shi),
            "stand_in_covered": bool(slo <= true <= shi)}  # fmt: skip


def validation_case(network, duration: float, dt: float, snr_db: float, seed: int, *, alpha=defaults.ALPHA,
                    dc_constraint=DC_CONSTRAINT, snr_reference: str = "windowed", **kw) -> dict:  # fmt: skip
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
    dc_constraint : {"auto-null", "auto", "momentum", "null", None}
        See :func:`identification_choice`.
    snr_reference : {"windowed", "detrended"}
        What the SNR is relative to (:func:`~retrofit_control.envmodels.identification.generate_data`); the
        default is a fixed sensor's noise, as in the identification table.
    **kw
        Further keywords of :func:`identification_choice`.

    Returns
    -------
    dict
    """
    from retrofit_control.envmodels.reduction import balanced_truncation
    from retrofit_control.synthesis.retrofit import retrofit_controller

    G, E = network.subsystem, network.environment
    t0 = time.perf_counter()
    ex = generate_data(network, duration, dt, excite=("u", "d"), snr_db=snr_db, seed=seed, snr_reference=snr_reference)
    nc = float(evaluate_loop(G, E, None).hinf)
    bt = {}
    for n in kw.get("orders", ORDERS):
        Ebt = balanced_truncation(E, int(n)).model
        K = retrofit_controller(G, _design_for(G, Ebt, kw.get("method", "hinf"), alpha), Ebt)
        bt[str(int(n))] = float(evaluate_loop(G, E, K).hinf) / nc
    head = {"duration": float(duration), "dt": float(dt), "snr_db": snr_db, "seed": int(seed), "no_control": nc,
            "bt_ratio": bt}  # fmt: skip
    try:
        out = identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation, alpha=alpha,
                                    dc_constraint=dc_constraint, seed=seed, **kw)  # fmt: skip
    except IdentificationError as exc:  # no admissible basis: no candidate predicted, no controller
        p = getattr(exc, "no_control", None)  # the pre-existing network by the stand-in alone, where it can be
        lo, hi = p.stand_in_interval if p is not None else (np.nan, np.nan)
        none = {"label": "none", "true_hinf": nc, "true_ratio": 1.0, "low": lo, "high": hi,
                "ratio_low": np.nan, "ratio_high": np.nan, "covered": bool(lo <= nc <= hi), "ratio_covered": False,
                "stand_in_low": lo, "stand_in_high": hi, "stand_in_covered": bool(lo <= nc <= hi)}  # fmt: skip
        return {**head, "chosen": "none", "chosen_truth": none, "candidates": [none], "choice": None,
                "posterior": None, "failure": str(exc), "seconds": time.perf_counter() - t0}  # fmt: skip
    choice = out.pop("_choice")
    out.pop("_ensemble")
    out.pop("_candidates")
    rows = [_truth_row(G, E, choice, r) for r in choice.rows if r["design_error"] is None]
    chosen = next(r for r in rows if r["label"] == choice.chosen)
    return {**head, "chosen": choice.chosen, "chosen_truth": chosen, "candidates": rows, "choice": out["choice"],
            "posterior": out["posterior"], "seconds": time.perf_counter() - t0}  # fmt: skip


def _design_for(G, model, method: str, alpha):
    from retrofit_control.synthesis.h2 import design_h2
    from retrofit_control.synthesis.hinf import design_hinf

    a = float(alpha if np.isscalar(alpha) else list(alpha)[0])
    return design_hinf(G, model, alpha=a) if method == "hinf" else design_h2(G, model, alpha=a)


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
    over_bt = []
    for c in cases:
        bt = c.get("bt_ratio") or {}
        if not bt:
            continue
        order = c["chosen"].split(" ")[1] if c["chosen"].count(" ") >= 1 else None
        ref = bt.get(order, next(iter(bt.values())))
        over_bt.append(c["chosen_truth"]["true_ratio"] / ref)
    def share(items, key):
        vals = [r[key] for r in items if key in r]
        return float(np.mean(vals)) if vals else None

    def widths(items, lo, hi):  # high/low of each interval (1 = a point); the median and the largest
        w = [r[hi] / r[lo] for r in items if r.get(lo, 0) and np.isfinite(r.get(lo, np.nan))
             and np.isfinite(r.get(hi, np.nan)) and r[lo] > 0]  # fmt: skip
        return {"median": float(np.median(w)), "max": float(np.max(w))} if w else None

    picked = [r for r in chosen if r["label"] != "none"]
    return {
        "coverage_all_candidates_ensemble": share(rows, "ensemble_covered"),
        "coverage_all_candidates_stand_in": share(rows, "stand_in_covered"),
        "coverage_chosen_ensemble": share(picked, "ensemble_covered"),
        "width_all_candidates": widths(rows, "low", "high"),
        "width_all_candidates_ensemble": widths(rows, "ensemble_low", "ensemble_high"),
        "width_chosen": widths(picked, "low", "high"),
        "n_fallbacks": sum(1 for c in cases if c["chosen"] == "none"),
        "chosen_over_bt": over_bt,
        "worst_chosen_over_bt": float(max(over_bt)) if over_bt else None,
        "n_cases": len(cases),
        "coverage_all_candidates": float(np.mean([r["covered"] for r in rows])) if rows else None,
        "ratio_coverage_all_candidates": float(np.mean([r["ratio_covered"] for r in rows])) if rows else None,
        "coverage_chosen": float(np.mean([r["covered"] for r in chosen if r["label"] != "none"] or [np.nan])),
        "worst_chosen_ratio": float(max(r["true_ratio"] for r in chosen)) if chosen else None,
        "never_worse": bool(all(r["true_ratio"] <= 1 + tolerance for r in chosen)),
        "chosen": [c["chosen"] for c in cases],
    }


def validate_choice(paper_kcs=(1.0, 4.0, 10.0), paper_lengths=(100.0, 300.0, 1000.0), seeds=(1, 2),
                    grid_generators=(9, 13, 15), grid_settings=((200.0, 40.0), (1800.0, 20.0)), *,
                    paper_alpha=defaults.ALPHA, grid_alpha=0.05, dc_constraint_paper=DC_CONSTRAINT,
                    dc_constraint_grid=DC_CONSTRAINT, progress=None, **kw) -> dict:  # fmt: skip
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
    dc_constraint_paper, dc_constraint_grid : {"auto-null", "auto", "momentum", "null", None}
        The DC constraint on the paper network's and the grid's draws and candidates (:func:`~.kernel_ensemble`).
    progress : callable, optional
        Called with each finished case (e.g. to save partial results).
    **kw
        Further keywords of :func:`identification_choice` (e.g. ``n_draws``).

    Returns
    -------
    dict
        ``paper`` and ``grid`` case lists and ``summary`` (:func:`summarize_validation`).
    """
    from retrofit_control.model.oscillators import paper_network
    from retrofit_control.workflows.grid.export import grid_split

    t0 = time.perf_counter()
    paper, grid = [], []
    for kc in paper_kcs:
        net = paper_network(kc)
        for T in paper_lengths:
            for s in seeds:
                c = validation_case(net, T, 0.1, 40.0, s, alpha=paper_alpha, dc_constraint=dc_constraint_paper, **kw)
                c.update(network="paper", kc=float(kc))
                paper.append(c)
                if progress is not None:
                    progress(c)
    for g in grid_generators:
        split = grid_split("ieee68", g)
        for T, snr in grid_settings:
            c = validation_case(split, T, 0.05, snr, 0, alpha=grid_alpha, dc_constraint=dc_constraint_grid, **kw)
            c.update(network="ieee68", generator=int(g))
            grid.append(c)
            if progress is not None:
                progress(c)
    return {"paper": paper, "grid": grid, "summary": summarize_validation(paper + grid),
            "summary_paper": summarize_validation(paper), "summary_grid": summarize_validation(grid),
            "seconds": time.perf_counter() - t0}  # fmt: skip


__all__ = [
    "COLLAPSED_RULES",
    "DC_CONSTRAINT",
    "DRAW_ORDER",
    "FIR_SECONDS",
    "N_DRAWS",
    "ORDERS",
    "STAND_IN",
    "STAND_INS",
    "identification_choice",
    "summarize_validation",
    "validate_choice",
    "validation_case",
]
