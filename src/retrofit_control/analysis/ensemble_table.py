"""The per-draw table of a prediction over an ensemble of environments, and one design's record of it.

For each draw Ḡᵢ of an ensemble standing in for the environment, :func:`draw_table` judges the pre-existing
network G ∘ Ḡᵢ (eq. timepre) and computes ‖T_zd‖∞ of it and of each retrofit loop (Theorem 3.2, eq. Tul2)
with :func:`~retrofit_control.analysis.evaluation.evaluate_loop`, the draws in the outer loop so that the
pre-existing block's modal form and verdict are shared by every design of the same draw.
:func:`column_prediction` turns one design's column into a :class:`PerformancePrediction` over the admissible
draws (pre-existing loop proven stable, Definition 3.2): medians and empirical central intervals at a credible
level of ‖T_zd‖∞, of the no-control ‖T_zd‖∞ and of their ratio.

:func:`~retrofit_control.analysis.prediction.predict_performance` and
:func:`~retrofit_control.analysis.prediction.choose_model` are the entry points (``PerformancePrediction``
is importable from :mod:`retrofit_control.analysis.prediction` too).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.verdicts import STATUSES
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import RetrofitController


def _quantiles(values: np.ndarray, qs: Sequence[float]) -> np.ndarray:
    """Empirical quantiles by linear interpolation of the order statistics (numpy's default ``"linear"``),
    with ``inf`` entries (loops not proven stable) kept: a quantile that interpolates towards one is ``inf``."""
    x = np.sort(np.asarray(values, dtype=float))
    if x.size == 0:
        return np.full(len(qs), np.nan)
    if np.all(np.isfinite(x)):
        return np.quantile(x, qs)
    out = []
    for q in qs:
        h = (x.size - 1) * float(q)
        lo, hi = math.floor(h), math.ceil(h)
        if lo == hi or not np.isfinite(x[hi]):
            out.append(x[lo] if lo == hi else np.inf)
        else:
            out.append(x[lo] + (h - lo) * (x[hi] - x[lo]))
    return np.asarray(out, dtype=float)


def finite_or_none(x: float) -> float | None:
    """``float(x)``, or ``None`` where x is not finite (JSON has no inf or nan).

    Parameters
    ----------
    x : float
        A number.

    Returns
    -------
    float or None
    """
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True)
class PerformancePrediction:
    """‖T_zd‖∞ of one retrofit design (or of no control) over an ensemble of environments.

    Attributes
    ----------
    label : str
        The design's label.
    level : float
        Credible level of the intervals (e.g. 0.9: the 5 % and 95 % empirical quantiles).
    samples : numpy.ndarray
        ‖T_zd‖∞ of the loop with each admissible draw (``inf`` where that loop is not proven stable).
    no_control : numpy.ndarray
        ‖T_zd‖∞ of the pre-existing network (no controller) with each admissible draw.
    draws : numpy.ndarray
        Indices into the ensemble of the admissible draws (those of ``samples``).
    preexisting : dict
        ``{"stable", "unstable", "undecided"}``: verdicts of the pre-existing loop over all draws.
    loop : dict
        The same verdicts of the loop with the controller over the admissible draws.
    excluded : tuple
        ``(index, verdict, reason)`` of each draw excluded (pre-existing loop not proven stable).
    """

    label: str
    level: float
    samples: np.ndarray
    no_control: np.ndarray
    draws: np.ndarray
    preexisting: dict
    loop: dict
    excluded: tuple = field(default=())

    @property
    def ratios(self) -> np.ndarray:
        """Retrofit / no-control ‖T_zd‖∞ per admissible draw (below 1: the controller helps)."""
        return self.samples / self.no_control

    def _q(self, values: np.ndarray) -> tuple[float, float, float]:
        a = (1.0 - self.level) / 2.0
        lo, med, hi = _quantiles(values, (a, 0.5, 1.0 - a))
        return float(med), float(lo), float(hi)

    @property
    def median(self) -> float:
        """Median of :attr:`samples` (nan without admissible draws)."""
        return self._q(self.samples)[0]

    @property
    def interval(self) -> tuple[float, float]:
        """``(low, high)``: the empirical (1 ∓ level)/2 quantiles of :attr:`samples`."""
        return self._q(self.samples)[1:]

    @property
    def low(self) -> float:
        """Lower end of :attr:`interval`."""
        return self.interval[0]

    @property
    def high(self) -> float:
        """Upper end of :attr:`interval`."""
        return self.interval[1]

    @property
    def ratio_median(self) -> float:
        """Median of :attr:`ratios`."""
        return self._q(self.ratios)[0]

    @property
    def ratio_interval(self) -> tuple[float, float]:
        """``(low, high)`` of :attr:`ratios` at :attr:`level` (the quantiles of the per-draw ratios)."""
        return self._q(self.ratios)[1:]

    @property
    def no_control_interval(self) -> tuple[float, float]:
        """``(low, high)`` of :attr:`no_control` at :attr:`level`."""
        return self._q(self.no_control)[1:]

    @property
    def n_draws(self) -> int:
        """Draws in the ensemble."""
        return int(sum(self.preexisting.values()))

    @property
    def n_admissible(self) -> int:
        """Draws whose pre-existing loop is proven stable (those predicted over)."""
        return int(self.preexisting["stable"])

    def as_json(self) -> dict:
        """The numbers, JSON-safe (non-finite values as ``None``), without the per-draw arrays."""
        med, lo, hi = self._q(self.samples)
        rmed, rlo, rhi = self._q(self.ratios)
        nmed, nlo, nhi = self._q(self.no_control)
        return {
            "label": self.label, "level": float(self.level), "n_draws": self.n_draws,
            "n_admissible": self.n_admissible, "preexisting": dict(self.preexisting), "loop": dict(self.loop),
            "hinf": {"median": finite_or_none(med), "low": finite_or_none(lo), "high": finite_or_none(hi)},
            "ratio": {"median": finite_or_none(rmed), "low": finite_or_none(rlo), "high": finite_or_none(rhi)},
            "no_control": {"median": finite_or_none(nmed), "low": finite_or_none(nlo), "high": finite_or_none(nhi)},
        }  # fmt: skip


def verdict_counts(statuses) -> dict:
    """How many of ``statuses`` are each verdict of :data:`~retrofit_control.linalg.verdicts.STATUSES`.

    Parameters
    ----------
    statuses : iterable of str
        Verdicts (``"stable"``, ``"unstable"``, ``"undecided"``; an empty string counts as none).

    Returns
    -------
    dict
        ``{status: count}`` for every status.
    """
    return {s: int(sum(1 for x in statuses if x == s)) for s in STATUSES}


@blas_pinned
def draw_table(G: Subsystem, controllers: Sequence[RetrofitController | None], ensemble: Sequence[Environment]):
    """Per draw: the pre-existing verdict and ‖T_zd‖∞, and each controller's loop verdict and ‖T_zd‖∞.

    The draws are the outer loop, so that the pre-existing network's modal form and verdict (cached per
    matrix, :func:`~retrofit_control.linalg.modal.cached_modal_form`,
    :func:`~retrofit_control.linalg.verdicts.network_verdict`) are computed once per draw and shared by the
    no-control loop and every controller's cascade.  G, each draw and each controller are balanced once.

    Parameters
    ----------
    G : Subsystem
        The subsystem.
    controllers : sequence of RetrofitController or None
        The designs (None: no controller, the pre-existing network).
    ensemble : sequence of Environment
        The draws standing in for the environment.

    Returns
    -------
    tuple
        ``(pre_status, pre_reason, nc, vals, loop_status)``: the pre-existing loop's verdict and its reason
        per draw, its ‖T_zd‖∞ per draw (nan where not proven stable), ‖T_zd‖∞ of each controller's loop
        (draws × controllers; ``inf`` where that loop is not proven stable) and those loops' verdicts.
    """
    Gb = G.balanced()
    ks = [None if K is None else _balanced_controller(K) for K in controllers]
    n, m = len(ensemble), len(ks)
    pre_status, pre_reason = [""] * n, [""] * n
    nc = np.full(n, np.nan)
    vals = np.full((n, m), np.nan)
    loop_status = np.full((n, m), "", dtype=object)
    for i, E in enumerate(ensemble):
        Eb = E.balanced()
        pre = evaluate_loop(Gb, Eb, None)
        pre_status[i], pre_reason[i] = pre.status, pre.reason
        if not pre.stable:
            continue
        nc[i] = pre.hinf
        for j, K in enumerate(ks):
            if K is None:
                vals[i, j], loop_status[i, j] = pre.hinf, pre.status
                continue
            lv = evaluate_loop(Gb, Eb, K)
            vals[i, j], loop_status[i, j] = lv.hinf, lv.status
    return pre_status, pre_reason, nc, vals, loop_status


def _balanced_controller(K: RetrofitController) -> RetrofitController:
    """The retrofit controller with its K̂ and Ḡ_apx balanced once (as
    :func:`~retrofit_control.analysis.evaluation.evaluate_loop` balances them; it then reuses them as given)."""
    khat = K.module_controller
    model, klti = K.model.balanced(), khat.lti.balanced()
    if model is K.model and klti is khat.lti:
        return K
    return RetrofitController(lti=K.lti, module_controller=ModuleController(lti=klti, method=khat.method), model=model)


def column_prediction(label, level, pre_status, pre_reason, nc, column, loop_status) -> PerformancePrediction:
    """One design's :class:`PerformancePrediction` from its column of :func:`draw_table`, over the admissible draws.

    Parameters
    ----------
    label : str
        The design's label.
    level : float
        Credible level of the intervals.
    pre_status, pre_reason : sequence of str
        The pre-existing loop's verdict and reason per draw (:func:`draw_table`).
    nc : numpy.ndarray
        The pre-existing loop's ‖T_zd‖∞ per draw.
    column : numpy.ndarray
        The design's loop ‖T_zd‖∞ per draw.
    loop_status : numpy.ndarray
        The design's loop verdict per draw.

    Returns
    -------
    PerformancePrediction
        Over the draws whose pre-existing loop is proven stable; the others are listed as excluded.
    """
    ok = np.array([s == "stable" for s in pre_status], dtype=bool)
    idx = np.flatnonzero(ok)
    excluded = tuple((int(i), pre_status[i], pre_reason[i]) for i in np.flatnonzero(~ok))
    return PerformancePrediction(
        label=label, level=level, samples=np.asarray(column[idx], dtype=float), no_control=nc[idx].copy(), draws=idx,
        preexisting=verdict_counts(pre_status), loop=verdict_counts(loop_status[idx]), excluded=excluded,
    )  # fmt: skip


__all__ = ["PerformancePrediction", "column_prediction", "draw_table", "finite_or_none", "verdict_counts"]
