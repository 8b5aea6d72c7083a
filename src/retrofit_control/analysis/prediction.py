"""Does the model help?  The retrofit loop's ‖T_zd‖∞ predicted over an ensemble of environments, and the
choice of the environment model that is predicted never to make things worse than no control.

Retrofit control keeps the network stable whatever Ḡ_apx (Theorem 3.3), but its performance depends on
the modeling error Δ = Ḡ − Ḡ_apx (Theorem 3.2, eq. Tul2), and Ḡ is unknown.  Here Ḡ is represented by an
*ensemble* of environments Ḡ₁, …, Ḡ_N standing in for it (draws from a posterior of the environment, e.g.
of a kernel-regularized impulse-response estimate [Pillonetto2014]_).  For each draw:

* the pre-existing network G ∘ Ḡᵢ (no controller, eq. timepre) is judged; a draw whose pre-existing loop is
  not *proven* stable (verdict "unstable" or "undecided", :mod:`retrofit_control.linalg.verdicts`) is not an
  admissible environment (Definition 3.2): it is counted and excluded;
* ‖T_zd‖∞ of the pre-existing network with Ḡᵢ ("no control") and of the retrofit loop with Ḡᵢ are computed
  by :func:`~retrofit_control.analysis.evaluation.evaluate_loop` (the retrofit loop on its cascade,
  eq. sstzd: the pre-existing block's modal form and verdict are shared with the no-control loop of the same
  draw), and their ratio retrofit / no control.

:func:`predict_performance` reports the median and the empirical central interval at a credible level of
both, per model or controller.  :func:`choose_model` designs K̂ for each candidate model (and each α of a
short grid), predicts each, and chooses by the rule documented there: the candidate with the smallest
predicted upper bound of the ratio, provided that bound is at most 1 + tolerance; otherwise no controller.

References
----------
.. [Pillonetto2014] G. Pillonetto, F. Dinuzzo, T. Chen, G. De Nicolao, L. Ljung, "Kernel methods in system
   identification, machine learning and function estimation: a survey", Automatica 50(3), 2014.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control import defaults
from retrofit_control.analysis.ensemble_table import (
    PerformancePrediction,
    column_prediction,
    draw_table,
    finite_or_none,
    verdict_counts,
)
from retrofit_control.analysis.stand_in import StandIn, stand_in_table
from retrofit_control.errors import ParameterError, RetrofitError, SystemTypeError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.reduction import gamma_hat
from retrofit_control.synthesis.retrofit import RetrofitController, retrofit_controller

#: Default credible level of the predicted intervals.
LEVEL = 0.9
#: Default tolerance of the choice: a candidate qualifies when its predicted upper bound of the ratio
#: retrofit / no control is at most 1 + TOLERANCE.
TOLERANCE = 0.01
#: Smallest fraction of admissible draws for a controller to be chosen.  The ensemble stands in for the true
#: environment, which is admissible (Definition 2.1), so the draws are conditioned on admissibility; the
#: conditioned ensemble is a credible stand-in only while the data, not the condition, carry it.  When most
#: of the posterior mass makes the pre-existing network unstable the posterior and the physics disagree (the
#: model structure or the record is inadequate) and the surviving draws are a truncated tail with no
#: calibration: then no controller.  A majority is the threshold: the admissibility filter may not decide more
#: of the ensemble than the data do.
MIN_ADMISSIBLE = 0.5
#: The design methods of :func:`choose_model`.
DESIGN_METHODS = ("hinf", "h2")
#: Labels of the two fall-backs every choice considers.
STATIC, NONE = "static", "none"
#: The rule of :func:`choose_model`, as reported in :attr:`ModelChoice.rule`.
RULE = (
    "every candidate model (and the static model D0, 'static') gets K̂; when fewer than min_admissible of the "
    "draws are admissible (pre-existing network proven stable), no controller ('none'); otherwise a candidate "
    "qualifies when its design succeeded and its predicted upper bound (high, at the credible level; with a "
    "nonparametric stand-in, the larger of the ensemble's and the stand-in's) of "
    "the ratio retrofit/no-control ‖T_zd‖∞ is at most 1 + tolerance; the qualifying candidate with the smallest "
    "upper bound is chosen (ties: smaller median ratio, then the order given); when none qualifies, 'none' "
    "(no controller installed: the pre-existing network, ratio 1 in every draw)"
)


def _check_level(level) -> float:
    if isinstance(level, bool) or not isinstance(level, int | float | np.floating) or not 0 < float(level) < 1:
        raise ParameterError(f"level must be a number strictly between 0 and 1 (e.g. 0.9), got {level!r}")
    return float(level)


def _as_ensemble(ensemble, G: Subsystem) -> list[Environment]:
    if isinstance(ensemble, Environment) or not isinstance(ensemble, Sequence) or isinstance(ensemble, str):
        raise SystemTypeError(
            f"ensemble must be a sequence of continuous-time Environments (draws standing in for the true "
            f"environment), got {type(ensemble).__name__}; wrap a single environment as [environment]"
        )
    if len(ensemble) == 0:
        raise ParameterError("ensemble is empty; give at least one environment draw")
    return [as_environment(E, subsystem=G) for E in ensemble]


def _design(G: Subsystem, model: Environment, method: str, alpha: float):
    if method == "hinf":
        return design_hinf(G, model, alpha=alpha)
    return design_h2(G, model, alpha=alpha)


def _check_method(method) -> str:
    if method not in DESIGN_METHODS:
        raise ParameterError(f"method must be one of {', '.join(DESIGN_METHODS)} (the design of K̂), got {method!r}")
    return method


def predict_performance(
    subsystem: Subsystem,
    controller_or_model,
    ensemble: Sequence[Environment],
    *,
    level: float = LEVEL,
    method: str = "hinf",
    alpha: float = defaults.ALPHA,
    label: str | None = None,
    stand_in: StandIn | None = None,
) -> PerformancePrediction:
    """Predicted ‖T_zd‖∞ of a retrofit loop (and its ratio to no control) over an ensemble of environments.

    For each draw Ḡᵢ of ``ensemble`` the pre-existing network G ∘ Ḡᵢ is judged (eq. timepre; three-valued,
    :func:`~retrofit_control.analysis.evaluation.evaluate_loop` with no controller); draws whose pre-existing
    loop is not proven stable are not admissible environments (Definition 3.2) and are excluded and counted.
    For the admissible ones, ‖T_zd‖∞ of the retrofit loop with Ḡᵢ (on its cascade, Theorem 3.3, eq. sstzd)
    and of the network without control; the prediction is their empirical median and central interval at
    ``level``, and those of the per-draw ratio.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G (known to the operator).
    controller_or_model : RetrofitController, Environment, LTI, control.StateSpace or None
        The retrofit controller to predict, or Ḡ_apx to design it with (K̂ by ``method`` at ``alpha``, then
        :func:`~retrofit_control.synthesis.retrofit.retrofit_controller`), or ``None`` for no control.
    ensemble : sequence of Environment
        Continuous-time environments standing in for the unknown true Ḡ (posterior draws).
    level : float
        Credible level of the intervals, in (0, 1): the (1 − level)/2 and (1 + level)/2 empirical quantiles
        (linear interpolation of the order statistics, numpy's default).
    method : {"hinf", "h2"}
        Design of K̂ when a model is given.
    alpha : float
        Control weight α of eq. (Jalp) when a model is given.
    label : str, optional
        Label of the prediction (default from the controller or model).
    stand_in : StandIn, optional
        A nonparametric stand-in for the environment (frequency-response draws, e.g.
        :meth:`~retrofit_control.workflows.posterior_ensemble.KernelEnsemble.stand_in`): the model-error term;
        the intervals are then the envelope of the ensemble's and the stand-in's (:class:`PerformancePrediction`).

    Returns
    -------
    PerformancePrediction

    Raises
    ------
    ParameterError
        ``level`` outside (0, 1), an empty ensemble, or an unknown ``method``.
    SystemTypeError
        ``ensemble`` is not a sequence of environments, or a system of the wrong type.
    """
    G = as_subsystem(subsystem)
    level = _check_level(level)
    draws = _as_ensemble(ensemble, G)
    if controller_or_model is None:
        K, default = None, NONE
    elif isinstance(controller_or_model, RetrofitController):
        K, default = controller_or_model, "retrofit controller"
    else:
        model = as_environment(controller_or_model, subsystem=G)
        K = retrofit_controller(G, _design(G, model, _check_method(method), alpha), model)
        default = model.name
    table = draw_table(G, [K], draws)
    pre_status, pre_reason, nc, vals, loop_status = table
    si = None
    if stand_in is not None:
        si_nc, si_vals, pt_nc, pt_vals = stand_in_table(G, [K], _check_stand_in(stand_in, G))
        si = (si_nc, si_vals[:, 0], pt_nc, None if pt_vals is None else pt_vals[:, 0])
    return column_prediction(label or default, level, pre_status, pre_reason, nc, vals[:, 0], loop_status[:, 0],
                             stand_in=si)  # fmt: skip


def _check_stand_in(stand_in, G: Subsystem) -> StandIn:
    if not isinstance(stand_in, StandIn):
        raise SystemTypeError(f"stand_in must be a StandIn (frequency-response draws of the environment) or None, "
                              f"got {type(stand_in).__name__}")  # fmt: skip
    R = np.asarray(stand_in.responses)
    om = np.asarray(stand_in.omegas)
    d = G.dims
    if R.ndim != 4 or R.shape[0] < 1 or R.shape[1:] != (om.size, d.v, d.w):
        raise ParameterError(f"stand_in.responses must have shape (draws, {om.size} frequencies, dim v = {d.v}, "
                             f"dim w = {d.w}), got {R.shape}; build it on the subsystem's signals")  # fmt: skip
    if stand_in.point is not None:
        P = np.asarray(stand_in.point)
        if P.ndim != 4 or not 1 <= P.shape[0] <= R.shape[0] or R.shape[0] % P.shape[0] or P.shape[1:] != R.shape[1:]:
            raise ParameterError(f"stand_in.point must have shape (C, {om.size} frequencies, {d.v}, {d.w}) with C "
                                 f"dividing the {R.shape[0]} draws (C equal blocks, block c drawn around point c), "
                                 f"got {P.shape}; or give point=None")  # fmt: skip
    return stand_in


@dataclass(frozen=True)
class ModelChoice:
    """The candidates' predictions and the model chosen (:func:`choose_model`).

    Attributes
    ----------
    chosen : str
        Label of the chosen candidate (``"none"``: install no controller).
    reason : str
        Why, with the numbers.
    rows : list of dict
        One per candidate (:meth:`as_json` ``"candidates"``).
    predictions : dict
        Label → :class:`~.PerformancePrediction` (candidates whose design failed have none).
    controllers : dict
        Label → the :class:`~retrofit_control.synthesis.retrofit.RetrofitController` designed (``None`` for
        ``"none"``).
    level, tolerance : float
        Credible level and tolerance of the rule.
    method : str
        Design method of K̂.
    ensemble : dict
        ``n_draws``, ``n_admissible``, ``preexisting`` verdict counts and the no-control prediction.
    """

    chosen: str
    reason: str
    rows: list
    predictions: dict
    controllers: dict
    level: float
    tolerance: float
    method: str
    ensemble: dict

    @property
    def controller(self) -> RetrofitController | None:
        """The controller to install (``None`` when ``"none"`` is chosen)."""
        return self.controllers.get(self.chosen)

    @property
    def rule(self) -> str:
        """The choice rule, in words."""
        return RULE

    def as_json(self) -> dict:
        """``{"chosen", "reason", "rule", "method", "level", "tolerance", "ensemble", "candidates"}``, JSON-safe.

        Each of ``candidates``: ``label``, ``model`` (the model's name), ``model_order``, ``alpha``,
        ``khat_order``, ``gamma_hat`` (γ̂⁺), ``hinf`` and ``ratio`` (each ``{"median", "low", "high"}``),
        ``loop`` (verdict counts over the admissible draws), ``qualifies``, ``design_error``; non-finite
        numbers are ``None``.
        """
        return {"chosen": self.chosen, "reason": self.reason, "rule": RULE, "method": self.method,
                "level": float(self.level), "tolerance": float(self.tolerance), "ensemble": dict(self.ensemble),
                "candidates": [dict(r) for r in self.rows]}  # fmt: skip


def _as_candidates(candidates) -> list[tuple[str, Environment | None]]:
    items = list(candidates.items()) if isinstance(candidates, Mapping) else list(candidates)
    out = []
    for item in items:
        if not (isinstance(item, tuple) and len(item) == 2 and isinstance(item[0], str)):
            raise SystemTypeError(
                "candidates must be a mapping label → Environment or a sequence of (label, Environment) pairs, "
                f"got an item {item!r:.80}"
            )
        out.append(item)
    labels = [lab for lab, _ in out]
    dup = sorted({lab for lab in labels if labels.count(lab) > 1})
    if dup:
        raise ParameterError(f"candidate labels must be unique; {', '.join(map(repr, dup))} given more than once")
    return out


def _alphas(alpha) -> list[float]:
    a = [alpha] if np.isscalar(alpha) else list(alpha)
    if not a:
        raise ParameterError("alpha must be a positive number or a non-empty sequence of them (a grid)")
    return [float(x) for x in a]


def _static_model(feedthrough, draws: list[Environment]) -> Environment:
    if feedthrough is None:
        D = np.mean([E.D for E in draws], axis=0)
    else:
        D = np.asarray(feedthrough, dtype=float)
        if D.shape != draws[0].D.shape or not np.all(np.isfinite(D)):
            raise ParameterError(
                f"feedthrough must be a finite (dim v × dim w) = {draws[0].D.shape} matrix (the known D0), got "
                f"shape {D.shape}"
            )
    return Environment.static(D, name="static model (D0)")


@blas_pinned
def choose_model(
    subsystem: Subsystem,
    candidates,
    ensemble: Sequence[Environment],
    *,
    alpha: float | Sequence[float] = defaults.ALPHA,
    method: str = "hinf",
    tolerance: float = TOLERANCE,
    level: float = LEVEL,
    feedthrough: np.ndarray | None = None,
    min_admissible: float = MIN_ADMISSIBLE,
    stand_in: StandIn | None = None,
) -> ModelChoice:
    """Design K̂ for each candidate Ḡ_apx, predict each over the ensemble, choose the one predicted to help.

    The two fall-backs are always candidates: ``"static"`` (the known feedthrough D₀ only, the paper's
    n̄_apx = 0) and ``"none"`` (no controller).  The rule (:data:`RULE`): a candidate qualifies when its design
    succeeded, the ensemble has an admissible draw, and its predicted upper bound of the ratio
    retrofit / no-control ‖T_zd‖∞ at ``level`` is at most ``1 + tolerance``, provided at least a fraction
    ``min_admissible`` of the draws is admissible (:data:`MIN_ADMISSIBLE`, why); the qualifying candidate with the
    smallest upper bound is chosen (ties: the smaller median ratio, then the order given, ``"static"`` last);
    if none qualifies, ``"none"``.  Hence, to the extent the ensemble covers the true environment, the choice
    is never worse than no control by more than the tolerance (``"static"`` is chosen when it is the one
    predicted to help), and with ``"none"`` the network is exactly the pre-existing one.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    candidates : mapping or sequence of (str, Environment)
        Labelled candidate models Ḡ_apx (e.g. ``{"era 8": model, ...}``); a candidate ``None`` means no
        controller.  ``"static"`` and ``"none"`` are added when absent.
    ensemble : sequence of Environment
        Continuous-time environments standing in for the true Ḡ (:func:`predict_performance`).
    alpha : float or sequence of float
        Control weight α of eq. (Jalp), or a short grid of them (every candidate is designed at each; labels
        then end in ``" α=<value>"``).
    method : {"hinf", "h2"}
        Design of K̂ (:func:`~retrofit_control.synthesis.hinf.design_hinf`,
        :func:`~retrofit_control.synthesis.h2.design_h2`).
    tolerance : float
        Relative slack of "never worse than no control" (0.01: 1 %).
    level : float
        Credible level of the predicted intervals.
    feedthrough : array, optional
        D₀ of the ``"static"`` candidate (default: the mean feedthrough of the draws, which is D₀ when the
        draws share the known feedthrough).
    min_admissible : float
        In [0, 1]: with a smaller admissible fraction of the ensemble, ``"none"`` (:data:`MIN_ADMISSIBLE`).
    stand_in : StandIn, optional
        The model-error term (:func:`predict_performance`): every candidate's intervals, and so the rule's
        upper bound of the ratio, are the envelope of the ensemble's and the stand-in's.

    Returns
    -------
    ModelChoice

    Raises
    ------
    ParameterError
        Bad ``level``, ``tolerance``, ``method`` or ``feedthrough``, duplicate labels, an empty ensemble.
    SystemTypeError
        ``candidates`` or ``ensemble`` of the wrong type.
    """
    G = as_subsystem(subsystem)
    level = _check_level(level)
    method = _check_method(method)
    if isinstance(tolerance, bool) or not isinstance(tolerance, int | float | np.floating) or not (
        np.isfinite(tolerance) and tolerance >= 0
    ):
        raise ParameterError(f"tolerance must be a finite number ≥ 0 (e.g. 0.01 for 1 %), got {tolerance!r}")
    if isinstance(min_admissible, bool) or not isinstance(min_admissible, int | float | np.floating) or not (
        0.0 <= float(min_admissible) <= 1.0
    ):
        raise ParameterError(f"min_admissible must be a fraction in [0, 1] (e.g. 0.5), got {min_admissible!r}")
    draws = _as_ensemble(ensemble, G)
    cands = _as_candidates(candidates)
    labels = [lab for lab, _ in cands]
    if STATIC not in labels:
        cands.append((STATIC, _static_model(feedthrough, draws)))
    if NONE not in labels:
        cands.append((NONE, None))
    alphas = _alphas(alpha)
    rows, controllers, order = [], [], []
    for lab, mdl in cands:
        model = None if mdl is None else as_environment(mdl, subsystem=G)
        for a in alphas if model is not None else [None]:
            name = lab if a is None or len(alphas) == 1 else f"{lab} α={a:g}"
            row = {"label": name, "candidate": lab, "model": None if model is None else model.name,
                   "model_order": None if model is None else int(model.n_states), "alpha": a, "khat_order": None,
                   "gamma_hat": None, "design_error": None, "warnings": []}  # fmt: skip
            K = None
            if model is not None:
                try:
                    with warnings.catch_warnings(record=True) as caught:
                        warnings.simplefilter("always")
                        khat = _design(G, model, method, a)
                        K = retrofit_controller(G, khat, model)
                    row["warnings"] = sorted({str(w.message) for w in caught})
                    row.update(khat_order=int(khat.lti.n_states), gamma_hat=finite_or_none(gamma_hat(G, khat, model)))
                except RetrofitError as exc:
                    row["design_error"] = f"{type(exc).__name__}: {exc}"
            else:
                row.update(khat_order=0, gamma_hat=None)
            rows.append(row)
            if model is None or K is not None:
                order.append(len(rows) - 1)
                controllers.append(K)
    pre_status, pre_reason, nc, vals, loop_status = draw_table(G, controllers, draws)
    si_nc = si_vals = pt_nc = pt_vals = None
    if stand_in is not None:
        si_nc, si_vals, pt_nc, pt_vals = stand_in_table(G, controllers, _check_stand_in(stand_in, G))
    predictions, by_label = {}, {}
    for j, r in enumerate(order):
        row = rows[r]
        p = column_prediction(row["label"], level, pre_status, pre_reason, nc, vals[:, j], loop_status[:, j],
                              stand_in=None if si_vals is None else
                              (si_nc, si_vals[:, j], pt_nc, None if pt_vals is None else pt_vals[:, j]))  # fmt: skip
        predictions[row["label"]] = p
        by_label[row["label"]] = controllers[j]
        js = p.as_json()
        row.update(hinf=js["hinf"], ratio=js["ratio"], loop=js["loop"])
        if "stand_in" in js:
            row.update(ensemble=js["ensemble"], stand_in=js["stand_in"])
    n_adm = int(sum(s == "stable" for s in pre_status))
    for row in rows:
        row.setdefault("hinf", None)
        row.setdefault("ratio", None)
        row.setdefault("loop", None)
        high = (row["ratio"] or {}).get("high")
        row["qualifies"] = bool(row["candidate"] != NONE and row["design_error"] is None and n_adm > 0
                                and n_adm >= float(min_admissible) * len(draws)
                                and high is not None and high <= 1.0 + tolerance)  # fmt: skip
    chosen, reason = _decide(rows, predictions, n_adm, len(draws), tolerance, level, float(min_admissible))
    none_p = predictions[next(r["label"] for r in rows if r["candidate"] == NONE)]
    ens = {"n_draws": len(draws), "n_admissible": n_adm, "admissible_fraction": n_adm / len(draws),
           "min_admissible": float(min_admissible), "preexisting": verdict_counts(pre_status),
           "no_control": none_p.as_json()["hinf"],
           "excluded": [{"draw": i, "verdict": s, "reason": why} for i, s, why in none_p.excluded]}  # fmt: skip
    if stand_in is not None:
        ens["stand_in"] = {"description": stand_in.description, "n_draws": stand_in.n_draws,
                           "frequencies": int(np.size(stand_in.omegas))}  # fmt: skip
    return ModelChoice(chosen=chosen, reason=reason, rows=rows, predictions=predictions, controllers=by_label,
                       level=level, tolerance=float(tolerance), method=method, ensemble=ens)  # fmt: skip


def _decide(rows: list, predictions: dict, n_adm: int, n: int, tolerance: float, level: float,
            min_admissible: float = 0.0) -> tuple[str, str]:  # fmt: skip
    none_label = next(r["label"] for r in rows if r["candidate"] == NONE)
    if n_adm == 0:
        return none_label, (f"no admissible draw: none of the {n} draws has a proven-stable pre-existing loop, so "
                            "nothing is predicted; no controller")  # fmt: skip
    if n_adm < min_admissible * n:
        return none_label, (f"only {n_adm} of {n} draws ({100 * n_adm / n:.0f} %) are admissible, fewer than "
                            f"{100 * min_admissible:g} %: the ensemble does not stand in for the true environment; "
                            "no controller")  # fmt: skip
    qual = [(k, r) for k, r in enumerate(rows) if r["qualifies"]]
    pct = f"{100 * level:g} %"
    if not qual:
        best = [r for r in rows if r["ratio"] is not None and r["candidate"] != NONE]
        if best:
            b = min(best, key=lambda r: (r["ratio"]["high"] is None, r["ratio"]["high"] or 0.0))
            hi = b["ratio"]["high"]
            what = f"{hi:.4g}" if hi is not None else "inf"
            return none_label, (f"no candidate is predicted to help: the smallest upper bound ({pct}) of the ratio "
                                f"retrofit/no-control is {what} ({b['label']}), above 1 + {tolerance:g}; no controller")
        return none_label, "no candidate could be designed; no controller"
    # static last among equals: order given, with the fall-back after every other candidate
    k, r = min(qual, key=lambda kr: (kr[1]["ratio"]["high"], kr[1]["ratio"]["median"], kr[1]["candidate"] == STATIC, kr[0]))
    p = predictions[r["label"]]
    return r["label"], (
        f"smallest predicted upper bound ({pct}) of the ratio retrofit/no-control among the candidates within "
        f"1 + {tolerance:g}: {r['ratio']['high']:.4g} (median {r['ratio']['median']:.4g}, ‖T_zd‖∞ median "
        f"{p.median:.4g}) over {n_adm} admissible of {n} draws"
    )


__all__ = [
    "DESIGN_METHODS",
    "LEVEL",
    "MIN_ADMISSIBLE",
    "NONE",
    "RULE",
    "STATIC",
    "TOLERANCE",
    "ModelChoice",
    "StandIn",
    "choose_model",
    "predict_performance",
]
