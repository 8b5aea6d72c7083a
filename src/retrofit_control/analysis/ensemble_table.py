"""The per-draw table of a prediction over an ensemble of environments, and one design's record of it.

For each draw Ḡᵢ of an ensemble standing in for the environment, :func:`draw_table` judges the pre-existing
network G ∘ Ḡᵢ (eq. timepre) and computes ‖T_zd‖∞ of it and of each retrofit loop (Theorem 3.2, eq. Tul2)
with :func:`~retrofit_control.analysis.evaluation.evaluate_loop`, the draws in the outer loop so that the
pre-existing block's modal form and verdict are shared by every design of the same draw.
:func:`column_prediction` turns one design's column into a :class:`PerformancePrediction` over the admissible
draws (pre-existing loop proven stable, Definition 3.2): medians and empirical central intervals at a credible
level of ‖T_zd‖∞, of the no-control ‖T_zd‖∞ and of their ratio.

The model-error term: a second, *nonparametric* stand-in for the truth (:class:`StandIn`, frequency-response
draws; :mod:`retrofit_control.analysis.stand_in`, whose names are importable from here too).
:class:`PerformancePrediction` then reports the envelope of both stand-ins' intervals.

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
from retrofit_control.analysis.stand_in import (  # noqa: F401  (re-exported: the names before the split)
    FREQUENCY_MIN,
    FREQUENCY_POINTS,
    StandIn,
    basic_interval_samples,
    frequency_grid,
    grid_hinf,
    response_table,
    stand_in_table,
)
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
    stand_in : numpy.ndarray or None
        The grid ‖T_zd‖∞ of the loop with each draw of a :class:`StandIn` (the model-error term), or ``None``.
    stand_in_no_control : numpy.ndarray or None
        The same of the pre-existing network.
    stand_in_point, stand_in_point_no_control : numpy.ndarray or None
        The same with the estimate each stand-in draw is drawn around (:attr:`StandIn.point`), one per draw.

    With a stand-in, :attr:`interval` and :attr:`ratio_interval` are the *envelope* of the ensemble's and the
    stand-in's intervals at :attr:`level` (the truth is covered when either stand-in covers it: the ensemble
    on bases has the right poles where the data carry them, the nonparametric one has no structural error);
    :attr:`median` and :attr:`ratio_median` stay the ensemble's.  With the stand-in's point, the stand-in's
    interval of ‖T_zd‖∞ is itself the envelope of its percentile interval and its basic bootstrap interval
    (:func:`basic_interval_samples`; Davison & Hinkley 1997, §5.2): ‖T_zd‖∞ is a peak over frequency, which
    the estimate's noise raises, so the draws lie above the truth by about twice as much as the point does,
    and the percentile interval alone can lie wholly above the truth.  The ratio's interval (the rule's,
    :func:`~retrofit_control.analysis.prediction.choose_model`) stays the percentile one: a ratio of two
    raised peaks is not raised in one direction (measured, docs/guide/identification.md), and reflecting it
    moved the interval away from the truth.
    """

    label: str
    level: float
    samples: np.ndarray
    no_control: np.ndarray
    draws: np.ndarray
    preexisting: dict
    loop: dict
    excluded: tuple = field(default=())
    stand_in: np.ndarray | None = None
    stand_in_no_control: np.ndarray | None = None
    stand_in_point: np.ndarray | None = None
    stand_in_point_no_control: np.ndarray | None = None

    @property
    def ratios(self) -> np.ndarray:
        """Retrofit / no-control ‖T_zd‖∞ per admissible draw (below 1: the controller helps)."""
        return self.samples / self.no_control

    def _q(self, values: np.ndarray) -> tuple[float, float, float]:
        a = (1.0 - self.level) / 2.0
        lo, med, hi = _quantiles(values, (a, 0.5, 1.0 - a))
        return float(med), float(lo), float(hi)

    def _envelope(self, own: tuple, *others: np.ndarray | None) -> tuple[float, float]:
        lo, hi = own
        for other in others:
            if other is not None and np.size(other):
                _, slo, shi = self._q(other)
                lo, hi = np.fmin(lo, slo), np.fmax(hi, shi)
        return float(lo), float(hi)

    @property
    def median(self) -> float:
        """Median of :attr:`samples` (nan without admissible draws)."""
        return self._q(self.samples)[0]

    @property
    def ensemble_interval(self) -> tuple[float, float]:
        """``(low, high)``: the empirical (1 ∓ level)/2 quantiles of :attr:`samples` (the ensemble alone)."""
        return self._q(self.samples)[1:]

    @property
    def stand_in_basic(self) -> np.ndarray | None:
        """The stand-in's draws reflected about their point, :func:`basic_interval_samples` (``None`` without
        a point)."""
        if self.stand_in is None or self.stand_in_point is None:
            return None
        return basic_interval_samples(self.stand_in_point, self.stand_in)

    @property
    def stand_in_percentile_interval(self) -> tuple[float, float] | None:
        """``(low, high)``: the (1 ∓ level)/2 quantiles of :attr:`stand_in` (``None`` without a stand-in)."""
        return None if self.stand_in is None else self._q(self.stand_in)[1:]

    @property
    def stand_in_basic_interval(self) -> tuple[float, float] | None:
        """``(low, high)``: the basic bootstrap interval, the quantiles of :attr:`stand_in_basic` (``None``
        without the stand-in's point)."""
        b = self.stand_in_basic
        return None if b is None else self._q(b)[1:]

    @property
    def stand_in_interval(self) -> tuple[float, float] | None:
        """``(low, high)`` of the stand-in at :attr:`level`: its percentile interval, and with its point the
        envelope of that and its basic bootstrap interval (``None`` without a stand-in)."""
        return None if self.stand_in is None else self._envelope(self.stand_in_percentile_interval, self.stand_in_basic)

    @property
    def stand_in_ratios(self) -> np.ndarray | None:
        """Retrofit / no-control grid ‖T_zd‖∞ per stand-in draw (``None`` without a stand-in)."""
        return None if self.stand_in is None else self.stand_in / self.stand_in_no_control

    @property
    def interval(self) -> tuple[float, float]:
        """``(low, high)``: the empirical (1 ∓ level)/2 quantiles of :attr:`samples`; with a stand-in, the
        envelope of those and of the stand-in's (:attr:`stand_in_interval`)."""
        p = self.percentile_interval
        return self._envelope(p, self.stand_in_basic) if np.size(self.samples) else p

    @property
    def percentile_interval(self) -> tuple[float, float]:
        """:attr:`interval` without the stand-in's basic bootstrap interval (the percentile intervals alone)."""
        if not np.size(self.samples):
            return self.ensemble_interval
        return self._envelope(self.ensemble_interval, self.stand_in)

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
        """``(low, high)`` of :attr:`ratios` at :attr:`level` (the quantiles of the per-draw ratios); with a
        stand-in, the envelope of those and of :attr:`stand_in_ratios`'."""
        if not np.size(self.samples):
            return self._q(self.ratios)[1:]
        return self._envelope(self._q(self.ratios)[1:], self.stand_in_ratios)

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
        """The numbers, JSON-safe (non-finite values as ``None``), without the per-draw arrays.

        ``hinf`` and ``ratio`` carry :attr:`interval` and :attr:`ratio_interval` (with a stand-in, the
        envelope); with a stand-in also ``ensemble`` and ``stand_in``: each ``{"hinf", "ratio"}`` of that
        stand-in alone (``{"median", "low", "high"}``; the stand-in's ‖T_zd‖∞ interval is
        :attr:`stand_in_interval`), and under ``stand_in`` its ``percentile`` and, with its point, ``basic``
        intervals of ‖T_zd‖∞ (each ``{"hinf"}``).
        """
        def trio(med, lo, hi):
            return {"median": finite_or_none(med), "low": finite_or_none(lo), "high": finite_or_none(hi)}

        med = self._q(self.samples)[0]
        rmed = self._q(self.ratios)[0]
        out = {
            "label": self.label, "level": float(self.level), "n_draws": self.n_draws,
            "n_admissible": self.n_admissible, "preexisting": dict(self.preexisting), "loop": dict(self.loop),
            "hinf": trio(med, *self.interval), "ratio": trio(rmed, *self.ratio_interval),
            "no_control": trio(*self._q(self.no_control)),
        }  # fmt: skip
        if self.stand_in is not None:
            out["ensemble"] = {"hinf": trio(*self._q(self.samples)), "ratio": trio(*self._q(self.ratios))}
            out["stand_in"] = {"n_draws": int(np.size(self.stand_in)),
                               "hinf": trio(self._q(self.stand_in)[0], *self.stand_in_interval),
                               "ratio": trio(*self._q(self.stand_in_ratios)),
                               "percentile": {"hinf": trio(*self._q(self.stand_in))}}  # fmt: skip
            if self.stand_in_point is not None:
                out["stand_in"]["basic"] = {"hinf": trio(*self._q(self.stand_in_basic))}
        return out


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


def column_prediction(label, level, pre_status, pre_reason, nc, column, loop_status,
                      stand_in: tuple | None = None) -> PerformancePrediction:  # fmt: skip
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
    stand_in : tuple of numpy.ndarray, optional
        ``(no_control, column)`` of :func:`response_table` for this design: the model-error term; or
        ``(no_control, column, point_no_control, point_column)`` of :func:`stand_in_table` with the point.

    Returns
    -------
    PerformancePrediction
        Over the draws whose pre-existing loop is proven stable; the others are listed as excluded.
    """
    ok = np.array([s == "stable" for s in pre_status], dtype=bool)
    idx = np.flatnonzero(ok)
    excluded = tuple((int(i), pre_status[i], pre_reason[i]) for i in np.flatnonzero(~ok))
    si_nc, si, pt_nc, pt = (*stand_in, None, None)[:4] if stand_in is not None else (None,) * 4
    return PerformancePrediction(
        label=label, level=level, samples=np.asarray(column[idx], dtype=float), no_control=nc[idx].copy(), draws=idx,
        preexisting=verdict_counts(pre_status), loop=verdict_counts(loop_status[idx]), excluded=excluded,
        stand_in=_floats(si), stand_in_no_control=_floats(si_nc), stand_in_point=_floats(pt),
        stand_in_point_no_control=_floats(pt_nc),
    )  # fmt: skip


def _floats(x) -> np.ndarray | None:
    return None if x is None else np.asarray(x, dtype=float)


__all__ = [  # the stand-in's names are importable from here too, documented in analysis.stand_in
    "PerformancePrediction",
    "column_prediction",
    "draw_table",
    "finite_or_none",
    "verdict_counts",
]
