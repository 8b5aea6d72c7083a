"""Validation report of an identified environment model: held-out fit, σ_max profiles, order, warnings.

:func:`validation_report` gathers what an operator needs to judge an identified Ḡ_apx (computation only; the
files are written by :func:`retrofit_control.files.identification.save_validation` and the figure by
:func:`retrofit_control.reporting.identification_figures.validation_figure`):

* **Held-out fit.**  The record is split in time: the model is identified again, with the same method, hold,
  order (:attr:`~.identify.IdentifiedModel.chosen_order`) and options, on the first ``1 − holdout`` of every
  experiment, and that model predicts the held-out tail (initial state fitted on the tail, as in
  :func:`~.validation.validate_model`); the score is the per-channel NRMSE fit (:func:`~.validation.fit_nrmse`),
  also of the increments Δv (insensitive to a drift of w, see :mod:`.data`).  The model of the whole record
  (``ident``) never sees the tail's score; a separate record (``validation``), when given, scores ``ident``
  itself.  The fit on the identification data (:attr:`~.identify.IdentifiedModel.fit`) is reported beside it.
* **Frequency response.**  σ_max(Ḡ_apx(jω)) on a log-spaced grid from a tenth of the record's lowest
  frequency 2π/T to the Nyquist frequency π/Δt; with the true environment, σ_max(Ḡ(jω)) and the modeling
  error σ_max((Ḡ − Ḡ_apx)(jω)) (Δ of eq. modeler), whose supremum is ‖Ḡ − Ḡ_apx‖∞ (Theorem 3.2 / eq. Tul2:
  it sets the gap γ̌⁺ between ‖T_zd‖∞ and γ̂⁺).  The certified norm
  (:func:`~retrofit_control.linalg.norms.hinf_norm`, as in
  :func:`~retrofit_control.envmodels.reduction.modeling_error_hinf`) is reported too, and its peak
  frequency joins the grid when it lies inside it, so the grid's peak is the norm.
* **Structure.**  Chosen order, the singular values and their largest gap, dropped modes, stability, the
  slowest time constant, and the method's hyperparameters when it has them (``ident.hyperparameters``).
* **Warnings.**  The identification's own warnings and those of the report (no clear order gap, a held-out
  fit well below the identification fit, a model error as large as the environment).

The data-side advice (record too short or noisy, w not persistently exciting, drift) is
:func:`~.experiment.advise`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from retrofit_control.defaults import RANGES
from retrofit_control.envmodels.identification.data import as_experiments
from retrofit_control.envmodels.identification.order import GAP_RATIO
from retrofit_control.envmodels.identification.validation import fit_nrmse, simulate_environment
from retrofit_control.errors import DataError, ParameterError, RetrofitError
from retrofit_control.linalg.checks import jsonable as _jsonable
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.convert import as_environment
from retrofit_control.model.interconnect import modeling_error

#: Usable range of the held-out fraction (0: no held-out fit; 0.9 leaves a tenth of the record to identify from).
HOLDOUT_RANGE = RANGES["holdout"]
#: Default held-out fraction (the last 30 % of every experiment).
DEFAULT_HOLDOUT = 0.3
#: Points of the default frequency grid.
FREQUENCY_POINTS = 400
#: A held-out fit this much below the identification fit is reported as overfitting.
OVERFIT_MARGIN = 0.2
#: A held-out mean fit below this is reported as a poor prediction.
POOR_FIT = 0.5
#: Version of the JSON layout of :meth:`ValidationReport.as_json` (a user contract, docs/guide/identification.md).
REPORT_VERSION = 1


def jsonable(obj: Any) -> Any:
    """Plain JSON-ready copy: numpy to lists and floats, NaN and ±inf to ``None``, mappings and dataclasses to dicts.

    Parameters
    ----------
    obj : object
        Nested mappings, sequences, numpy arrays and scalars, dataclasses; anything else becomes ``str(obj)``.

    Returns
    -------
    object
    """
    return _jsonable(obj)


@dataclass(frozen=True, eq=False)
class ValidationReport:
    """What :func:`validation_report` found; :meth:`as_json` is the JSON layout of ``model_validation.json``.

    Attributes
    ----------
    method, order, chosen_order, order_rule : str, int, int, str
        From the :class:`~.identify.IdentifiedModel`.
    singular_values : numpy.ndarray
        Hankel (ERA) or projected-data (MOESP) singular values, decreasing.
    gap_order, gap_ratio : int, float
        The largest drop σ_r/σ_{r+1} (r ≤ the number of singular values − 1) and where it is.
    dropped_modes : int
        Modes removed in the continuous-time conversion.
    stable : bool
        The model is stable.
    spectral_abscissa : float
        Largest Re λ of the model (−inf for a static model).
    slowest_time_constant : float or None
        1/abs(Re λ) of the slowest stable mode (None without one).
    dt, hold : float, str
        Sample time and hold.
    samples : int
        Samples of the record (all experiments).
    duration : float
        Length of the longest experiment in seconds.
    fit : numpy.ndarray
        Per-channel fit on the identification data.
    holdout : dict or None
        The held-out score (keys in :meth:`as_json`), None when ``holdout`` is 0.
    validation : dict or None
        The score of the model on a separate record, when one was given.
    frequencies : numpy.ndarray
        The grid (rad/s).
    sigma_model : numpy.ndarray
        σ_max(Ḡ_apx(jω)) on the grid.
    sigma_truth, sigma_error : numpy.ndarray or None
        σ_max(Ḡ(jω)) and σ_max((Ḡ − Ḡ_apx)(jω)) when the truth is known.
    error : dict or None
        ``peak``, ``peak_frequency`` (on the grid), ``hinf`` (the certified ‖Ḡ − Ḡ_apx‖∞, inf when Δ is
        unstable), ``hinf_frequency``, ``truth_hinf`` (‖Ḡ‖∞).
    hyperparameters : object or None
        ``ident.hyperparameters`` when the method has them.
    warnings : list of str
        The identification's warnings and the report's.
    """

    method: str
    order: int
    chosen_order: int
    order_rule: str
    singular_values: np.ndarray
    gap_order: int
    gap_ratio: float
    dropped_modes: int
    stable: bool
    spectral_abscissa: float
    slowest_time_constant: float | None
    dt: float
    hold: str
    samples: int
    duration: float
    fit: np.ndarray
    holdout: dict | None
    validation: dict | None
    frequencies: np.ndarray
    sigma_model: np.ndarray
    sigma_truth: np.ndarray | None = None
    sigma_error: np.ndarray | None = None
    error: dict | None = None
    hyperparameters: Any = None
    warnings: list[str] = field(default_factory=list)

    def as_json(self) -> dict:
        """The report as plain JSON-ready data (NaN and ±inf as ``null``); the keys are listed in
        docs/guide/identification.md ("Validation report and experiment design").

        Returns
        -------
        dict
        """
        return jsonable({
            "version": REPORT_VERSION,
            "method": self.method,
            "order": self.order,
            "chosen_order": self.chosen_order,
            "order_rule": self.order_rule,
            "singular_values": self.singular_values,
            "singular_value_gap": {"order": self.gap_order, "ratio": self.gap_ratio},
            "dropped_modes": self.dropped_modes,
            "stable": self.stable,
            "spectral_abscissa": self.spectral_abscissa,
            "slowest_time_constant": self.slowest_time_constant,
            "dt": self.dt,
            "hold": self.hold,
            "samples": self.samples,
            "duration": self.duration,
            "fit": self.fit,
            "fit_mean": float(np.mean(self.fit)) if self.fit.size else None,
            "holdout": self.holdout,
            "validation": self.validation,
            "frequency_response": {
                "frequencies": self.frequencies,
                "sigma_max_model": self.sigma_model,
                "sigma_max_truth": self.sigma_truth,
                "sigma_max_error": self.sigma_error,
                "nyquist": np.pi / self.dt,
                "record_frequency": 2 * np.pi / self.duration,
            },
            "error": self.error,
            "hyperparameters": self.hyperparameters,
            "warnings": list(self.warnings),
        })


def sigma_max(system, frequencies: np.ndarray) -> np.ndarray:
    """σ_max(G(jω)) at each frequency (inf or NaN where jω is a pole).

    Parameters
    ----------
    system : Environment, LTI or control.StateSpace
        A continuous-time system.
    frequencies : numpy.ndarray
        Frequencies in rad/s.

    Returns
    -------
    numpy.ndarray
    """
    lti = as_environment(system, argument="system").as_lti()
    om = np.asarray(frequencies, dtype=float)
    with np.errstate(all="ignore"):
        G = lti.freqresp(om)
        if G.shape[1] == 0 or G.shape[2] == 0:
            return np.zeros(om.size)
        good = np.all(np.isfinite(G), axis=(1, 2))
        out = np.full(om.size, np.inf)
        if np.any(good):
            out[good] = np.linalg.svd(G[good], compute_uv=False)[:, 0]
    return out


def frequency_grid(dt: float, duration: float, points: int = FREQUENCY_POINTS) -> np.ndarray:
    """The default grid: log-spaced from 0.1·2π/T (a decade below the record's lowest frequency) to π/Δt.

    Parameters
    ----------
    dt : float
        Sample time (the grid ends at the Nyquist frequency π/dt).
    duration : float
        Record length T in seconds.
    points : int
        Number of frequencies.

    Returns
    -------
    numpy.ndarray
        Frequencies in rad/s, increasing.
    """
    lo, hi = 0.1 * 2 * np.pi / duration, np.pi / dt
    return np.logspace(np.log10(lo), np.log10(max(hi, 10 * lo)), int(points))


def _gap(S: np.ndarray) -> tuple[int, float]:
    if S.size < 2 or S[0] <= 0:
        return int(S.size), float("inf")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = S[:-1] / np.maximum(S[1:], 1e-300 * S[0])
    k = int(np.argmax(ratio))
    return k + 1, float(ratio[k])


def _score(model, tails: list, dt: float, hold: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean per-channel fit of ``model`` on ``tails`` (initial state fitted), and of the increments."""
    raw, inc = [], []
    for a, b in tails:
        vh = simulate_environment(model, a, dt, hold=hold, v=b)
        raw.append(fit_nrmse(b, vh))
        inc.append(fit_nrmse(np.diff(b, axis=0), np.diff(vh, axis=0)))
    return np.mean(raw, axis=0), np.mean(inc, axis=0)


def _holdout(ident, exps: list, dt: float, fraction: float, options: dict) -> dict:
    """Identify on the head of every experiment, score on the tail."""
    from retrofit_control.envmodels.identification.identify import identify_environment

    heads, tails = [], []
    for a, b in exps:
        n_val = int(round(fraction * a.shape[0]))
        k = a.shape[0] - n_val
        heads.append((a[:k], b[:k]))
        tails.append((a[k:], b[k:]))
    out: dict[str, Any] = {
        "fraction": fraction,
        "samples_identification": sum(a.shape[0] for a, _ in heads),
        "samples_validation": sum(a.shape[0] for a, _ in tails),
        "order": None, "stable": None, "fit": None, "fit_mean": None, "fit_increments": None, "error": None,
    }  # fmt: skip
    opts = {k: v for k, v in options.items() if k not in ("order", "method", "hold", "name")}
    multi = len(heads) > 1
    if opts.get("instruments") is not None:  # recorded excitation (method "iv"): cut like w and v
        recs = opts["instruments"] if multi else [opts["instruments"]]
        cut = [np.asarray(r)[: a.shape[0]] for r, (a, _) in zip(recs, heads, strict=False)]
        opts["instruments"] = cut if multi else cut[0]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            head = identify_environment(
                [a for a, _ in heads] if multi else heads[0][0], [b for _, b in heads] if multi else heads[0][1], dt,
                order=ident.chosen_order, method=ident.method, hold=ident.hold, **opts,
            )  # fmt: skip
        fit, inc = _score(head.model, tails, dt, ident.hold)
    except RetrofitError as exc:
        out["error"] = f"no held-out fit: the first {1 - fraction:.0%} of the record could not be identified ({exc})"
        return out
    out.update(order=head.order, stable=head.stable, fit=fit, fit_mean=float(np.mean(fit)), fit_increments=inc)
    return out


def _check_frequencies(frequencies) -> np.ndarray:
    om = np.asarray(frequencies, dtype=float).reshape(-1)
    if om.size == 0 or not np.all(np.isfinite(om)) or np.any(om < 0):
        raise ParameterError("frequencies must be a non-empty array of finite frequencies ≥ 0 (rad/s)")
    return np.sort(om)


def validation_report(
    ident,
    w,
    v,
    dt,
    *,
    holdout: float = DEFAULT_HOLDOUT,
    truth=None,
    frequencies=None,
    validation: tuple | None = None,
    options: dict | None = None,
) -> ValidationReport:
    """Validate an identified Ḡ_apx on its record: held-out fit, σ_max profiles, order, warnings.

    Parameters
    ----------
    ident : IdentifiedModel
        From :func:`~.identify.identify_environment` on ``(w, v, dt)``.
    w, v : array_like or list of array_like
        The record(s) ``ident`` was identified from (as for :func:`~.data.as_experiments`).
    dt : float
        Sample time in seconds.
    holdout : float
        Fraction of every experiment held out at its end (0 … 0.9; 0: no held-out fit).  The model identified
        on the rest (same method, hold, order and ``options``) predicts it.
    truth : Environment, LTI or control.StateSpace, optional
        The true Ḡ (e.g. ``environment.npz`` of ``retrofit grid export``): adds σ_max(Ḡ(jω)), the error
        profile and ‖Ḡ − Ḡ_apx‖∞ (eq. modeler).
    frequencies : array_like, optional
        The frequency grid in rad/s (default :func:`frequency_grid`: 0.1·2π/T to π/Δt).
    validation : (w, v), optional
        A separate record (same sample time) on which ``ident.model`` itself is scored.
    options : dict, optional
        The other keyword arguments given to :func:`~.identify.identify_environment` for ``ident``
        (``feedthrough``, ``rcond``, ``dc_constraint``, ``max_order``, ...), used again for the held-out fit.

    Returns
    -------
    ValidationReport

    Raises
    ------
    ParameterError
        ``holdout`` outside its range, or a bad frequency grid.
    DataError
        Unusable records, or a ``truth`` of other dimensions than the model.
    """
    holdout = float(number_in_range(holdout, "holdout", HOLDOUT_RANGE))
    exps, dt = as_experiments(w, v, dt)
    model = ident.model
    notes = list(ident.warnings)
    truth = as_environment(truth, argument="truth", allow_none=True)
    if truth is not None and (truth.n_w, truth.n_v) != (model.n_w, model.n_v):
        raise DataError(
            f"truth has {truth.n_w} inputs w and {truth.n_v} outputs v, the model {model.n_w} and {model.n_v}; "
            "give the environment the data were recorded on"
        )
    duration = max(a.shape[0] for a, _ in exps) * dt
    om = frequency_grid(dt, duration) if frequencies is None else _check_frequencies(frequencies)
    error = sig_t = sig_e = None
    if truth is not None:
        delta = modeling_error(truth, model)
        hinf, w_peak = hinf_norm(delta.as_lti(), return_frequency=True)
        t_hinf = hinf_norm(truth.as_lti())
        if frequencies is None and np.isfinite(hinf) and om[0] < w_peak < om[-1]:
            om = np.unique(np.append(om, w_peak))
        sig_t, sig_e = sigma_max(truth, om), sigma_max(delta, om)
        k = int(np.nanargmax(np.where(np.isfinite(sig_e), sig_e, -1.0)))
        error = {"peak": float(sig_e[k]), "peak_frequency": float(om[k]), "hinf": float(hinf),
                 "hinf_frequency": float(w_peak), "truth_hinf": float(t_hinf),
                 "relative": float(hinf / t_hinf) if np.isfinite(t_hinf) and t_hinf > 0 else float("nan")}  # fmt: skip
        if not np.isfinite(hinf):
            notes.append("‖Ḡ − Ḡ_apx‖∞ is infinite (the model is unstable); the error profile on the jω axis is shown")
        elif np.isfinite(t_hinf) and hinf >= t_hinf:
            notes.append(
                f"‖Ḡ − Ḡ_apx‖∞ = {hinf:.3g} is not below ‖Ḡ‖∞ = {t_hinf:.3g}: in the H∞ sense the model is no "
                "better than none (Ḡ_apx = 0); record longer or less noisy data, or lower the order"
            )
    sig_m = sigma_max(model, om)
    S = np.asarray(ident.singular_values, dtype=float)
    gap_r, gap = _gap(S)
    if ident.order_rule != "given" and S.size > 1 and gap < GAP_RATIO:
        notes.append(
            f"no clear gap in the singular values (largest σ_r/σ_(r+1) = {gap:.3g} at r = {gap_r}, below "
            f"{GAP_RATIO:g}): the order {ident.chosen_order} comes from the threshold rule or the cap max_order; "
            "compare a few orders (--order) on the held-out fit"
        )
    lam = np.linalg.eigvals(model.A) if model.n_states else np.zeros(0)
    abscissa = float(np.max(lam.real)) if lam.size else float("-inf")
    stable_re = -lam.real[lam.real < 0]
    tau = float(1.0 / np.min(stable_re)) if stable_re.size else None
    fit = np.asarray(ident.fit, dtype=float)
    held = _holdout(ident, exps, dt, holdout, options or {}) if holdout > 0 else None
    if held is not None:
        if held["error"]:
            notes.append(held["error"])
        elif held["fit_mean"] < POOR_FIT:
            notes.append(
                f"the model of the first {1 - holdout:.0%} predicts the held-out tail poorly (mean fit "
                f"{held['fit_mean']:.2f}; fit of the increments {np.mean(held['fit_increments']):.2f}); a drift of w "
                "lowers the fit without a worse model (see the advice), otherwise record longer or change the order"
            )
        elif fit.size and held["fit_mean"] < float(np.mean(fit)) - OVERFIT_MARGIN:
            notes.append(
                f"the held-out fit {held['fit_mean']:.2f} is well below the fit on the identification data "
                f"{np.mean(fit):.2f}: the model overfits; lower the order or record longer"
            )
    val = None
    if validation is not None:
        vexps, _ = as_experiments(validation[0], validation[1], dt)
        vf, vi = _score(model, vexps, dt, ident.hold)
        val = {"samples": sum(a.shape[0] for a, _ in vexps), "fit": vf, "fit_mean": float(np.mean(vf)),
               "fit_increments": vi}  # fmt: skip
    return ValidationReport(
        method=ident.method,
        order=int(ident.order),
        chosen_order=int(ident.chosen_order),
        order_rule=ident.order_rule,
        singular_values=S,
        gap_order=gap_r,
        gap_ratio=gap,
        dropped_modes=int(ident.dropped_modes),
        stable=bool(ident.stable),
        spectral_abscissa=abscissa,
        slowest_time_constant=tau,
        dt=dt,
        hold=ident.hold,
        samples=sum(a.shape[0] for a, _ in exps),
        duration=duration,
        fit=fit,
        holdout=held,
        validation=val,
        frequencies=om,
        sigma_model=sig_m,
        sigma_truth=sig_t,
        sigma_error=sig_e,
        error=error,
        hyperparameters=getattr(ident, "hyperparameters", None),
        warnings=notes,
    )


__all__ = [
    "DEFAULT_HOLDOUT",
    "HOLDOUT_RANGE",
    "REPORT_VERSION",
    "ValidationReport",
    "frequency_grid",
    "jsonable",
    "sigma_max",
    "validation_report",
]
