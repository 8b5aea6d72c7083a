"""The per-draw table of a prediction over an ensemble of environments, and one design's record of it.

For each draw Ḡᵢ of an ensemble standing in for the environment, :func:`draw_table` judges the pre-existing
network G ∘ Ḡᵢ (eq. timepre) and computes ‖T_zd‖∞ of it and of each retrofit loop (Theorem 3.2, eq. Tul2)
with :func:`~retrofit_control.analysis.evaluation.evaluate_loop`, the draws in the outer loop so that the
pre-existing block's modal form and verdict are shared by every design of the same draw.
:func:`column_prediction` turns one design's column into a :class:`PerformancePrediction` over the admissible
draws (pre-existing loop proven stable, Definition 3.2): medians and empirical central intervals at a credible
level of ‖T_zd‖∞, of the no-control ‖T_zd‖∞ and of their ratio.

The model-error term: an ensemble on bases (fixed poles, a reduced structure) leaves out the error of the
structure itself.  A :class:`StandIn` is a second, *nonparametric* stand-in for the truth: frequency responses
Ḡᵢ(jω) on a grid (e.g. draws of a long kernel FIR estimate with its posterior covariance, not projected on any
basis).  The retrofit loop's ‖T_zd‖∞ is a function of Ḡ with the designed controller fixed (Theorem 3.2), so
:func:`response_table` evaluates it with each Ḡᵢ(jω) by the linear fractional transformation
T_zd = P_zd + P_zv Ḡ (I − P_wv Ḡ)⁻¹ P_wd of the plant P = G with K (inputs v, d; outputs w, z) on the grid, and
takes the largest singular value over the grid (a grid norm, not certified; the loop's stability is not
judged: the stand-in is a frequency response, not a realization).  :class:`PerformancePrediction` then reports
the envelope of both stand-ins' intervals.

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
from retrofit_control.model.convert import as_controller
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


#: Points of the default logarithmic frequency grid of a :class:`StandIn` (:func:`frequency_grid`).
FREQUENCY_POINTS = 4000
#: Lowest frequency (rad/s) of the default grid.
FREQUENCY_MIN = 1e-4


def frequency_grid(dt: float, n_points: int = FREQUENCY_POINTS) -> np.ndarray:
    """The default frequency grid of a sampled stand-in: logarithmic from :data:`FREQUENCY_MIN` to 0.9 π/dt.

    Parameters
    ----------
    dt : float
        Sample time (s) of the records the stand-in is estimated from (the grid ends below its Nyquist
        frequency π/dt).
    n_points : int
        Number of frequencies.

    Returns
    -------
    numpy.ndarray
        Increasing frequencies (rad/s).
    """
    return np.logspace(np.log10(FREQUENCY_MIN), np.log10(0.9 * np.pi / float(dt)), int(n_points))


@dataclass(frozen=True, eq=False)
class StandIn:
    """A nonparametric stand-in for the true environment: draws of its frequency response on a grid.

    Attributes
    ----------
    omegas : numpy.ndarray
        Frequencies (rad/s), shape (F,).
    responses : numpy.ndarray
        Ḡᵢ(jω), complex, shape (N, F, dim v, dim w): one row per draw.
    description : str
        What the draws are (reported with the prediction).
    """

    omegas: np.ndarray
    responses: np.ndarray
    description: str = "nonparametric stand-in"

    @property
    def n_draws(self) -> int:
        """Number of draws N."""
        return int(self.responses.shape[0])


def _plant_matrices(G: Subsystem, K):
    """(A, B_v, B_d, C_w, C_z) of G with u = +K(y, w, v) closed, environment removed (state (x, x_K))."""
    if K is None:
        return G.A, G.L, G.W, G.Gamma, G.S
    d = G.dims
    k = as_controller(K, subsystem=G)
    My = np.vstack([G.C, G.Gamma, np.zeros((d.v, G.n))])
    Kv, Bkv = k.D[:, d.y + d.w :], k.B[:, d.y + d.w :]
    A = np.block([[G.A + G.B @ k.D @ My, G.B @ k.C], [k.B @ My, k.A]])
    Bv = np.vstack([G.L + G.B @ Kv, Bkv])
    Bd = np.vstack([G.W, np.zeros((k.n_states, d.d))])
    nk = k.n_states
    return A, Bv, Bd, np.hstack([G.Gamma, np.zeros((d.w, nk))]), np.hstack([G.S, np.zeros((d.z, nk))])


def _frequency_response(A, B, C, omegas: np.ndarray) -> np.ndarray:
    """C (jωI − A)⁻¹ B on the grid, shape (F, rows C, columns B), one solve per frequency."""
    n = A.shape[0]
    if n == 0:
        return np.zeros((omegas.size, C.shape[0], B.shape[1]), dtype=complex)
    M = 1j * omegas[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (omegas.size, *B.shape)))
    return C[None] @ X


def grid_hinf(P: tuple, responses: np.ndarray) -> np.ndarray:
    """max over the grid of σ_max(T_zd(jω)) of the loop of P = (P_wv, P_wd, P_zv, P_zd) with each Ḡᵢ(jω).

    Parameters
    ----------
    P : tuple of numpy.ndarray
        The plant's frequency responses (each shape (F, ·, ·)): v → w, d → w, v → z, d → z.
    responses : numpy.ndarray
        Ḡᵢ(jω), shape (N, F, dim v, dim w).

    Returns
    -------
    numpy.ndarray
        Shape (N,); ``inf`` where I − P_wv Ḡᵢ is singular on the grid.
    """
    Pwv, Pwd, Pzv, Pzd = P
    R = np.asarray(responses)
    m = Pwv.shape[1]
    M = np.eye(m)[None, None] - Pwv[None] @ R
    try:
        X = np.linalg.solve(M, np.broadcast_to(Pwd[None], (R.shape[0], *Pwd.shape)))
    except np.linalg.LinAlgError:
        out = np.empty(R.shape[0])
        for i in range(R.shape[0]):
            out[i] = grid_hinf(P, R[i : i + 1])[0] if R.shape[0] > 1 else np.inf
        return out
    T = Pzd[None] + Pzv[None] @ R @ X
    s = np.linalg.svd(T, compute_uv=False)[..., 0]
    out = np.max(s, axis=1)
    return np.where(np.isfinite(out), out, np.inf)


def response_table(G: Subsystem, controllers: Sequence[RetrofitController | None], stand_in: StandIn):
    """Per stand-in draw: the grid ‖T_zd‖∞ of the pre-existing network and of each controller's loop.

    The plant P of G with each controller (environment removed) is computed once on the grid; the loop with
    each Ḡᵢ(jω) is the linear fractional transformation of the module docstring (the same loop as
    :func:`~retrofit_control.analysis.closed_loop.closed_loop` with Ḡ realized, Theorem 3.2's T_zd).

    Parameters
    ----------
    G : Subsystem
        The subsystem.
    controllers : sequence of RetrofitController or None
        The designs (None: no controller).
    stand_in : StandIn
        The frequency responses standing in for the environment.

    Returns
    -------
    tuple
        ``(nc, vals)``: the no-control grid ‖T_zd‖∞ per draw, shape (N,), and each controller's, (N, M).
    """
    om = np.asarray(stand_in.omegas, dtype=float)

    def plant(K):
        A, Bv, Bd, Cw, Cz = _plant_matrices(G, K)
        R = _frequency_response(A, np.hstack([Bv, Bd]), np.vstack([Cw, Cz]), om)
        mw, mv = Cw.shape[0], Bv.shape[1]
        return R[:, :mw, :mv], R[:, :mw, mv:], R[:, mw:, :mv], R[:, mw:, mv:]

    nc = grid_hinf(plant(None), stand_in.responses)
    vals = np.column_stack([nc if K is None else grid_hinf(plant(K), stand_in.responses) for K in controllers]) \
        if controllers else np.zeros((nc.size, 0))
    return nc, vals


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

    With a stand-in, :attr:`interval` and :attr:`ratio_interval` are the *envelope* of the ensemble's and the
    stand-in's intervals at :attr:`level` (the truth is covered when either stand-in covers it: the ensemble
    on bases has the right poles where the data carry them, the nonparametric one has no structural error);
    :attr:`median` and :attr:`ratio_median` stay the ensemble's.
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

    @property
    def ratios(self) -> np.ndarray:
        """Retrofit / no-control ‖T_zd‖∞ per admissible draw (below 1: the controller helps)."""
        return self.samples / self.no_control

    def _q(self, values: np.ndarray) -> tuple[float, float, float]:
        a = (1.0 - self.level) / 2.0
        lo, med, hi = _quantiles(values, (a, 0.5, 1.0 - a))
        return float(med), float(lo), float(hi)

    def _envelope(self, own: tuple, other: np.ndarray | None) -> tuple[float, float]:
        lo, hi = own
        if other is None or np.size(other) == 0 or not np.size(self.samples):
            return lo, hi
        _, slo, shi = self._q(other)
        return float(np.fmin(lo, slo)), float(np.fmax(hi, shi))

    @property
    def median(self) -> float:
        """Median of :attr:`samples` (nan without admissible draws)."""
        return self._q(self.samples)[0]

    @property
    def ensemble_interval(self) -> tuple[float, float]:
        """``(low, high)``: the empirical (1 ∓ level)/2 quantiles of :attr:`samples` (the ensemble alone)."""
        return self._q(self.samples)[1:]

    @property
    def stand_in_interval(self) -> tuple[float, float] | None:
        """``(low, high)`` of :attr:`stand_in` at :attr:`level` (``None`` without a stand-in)."""
        return None if self.stand_in is None else self._q(self.stand_in)[1:]

    @property
    def stand_in_ratios(self) -> np.ndarray | None:
        """Retrofit / no-control grid ‖T_zd‖∞ per stand-in draw (``None`` without a stand-in)."""
        return None if self.stand_in is None else self.stand_in / self.stand_in_no_control

    @property
    def interval(self) -> tuple[float, float]:
        """``(low, high)``: the empirical (1 ∓ level)/2 quantiles of :attr:`samples`; with a stand-in, the
        envelope of those and of the stand-in's (:attr:`stand_in_interval`)."""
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
        stand-in alone (``{"median", "low", "high"}``).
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
            out["stand_in"] = {"n_draws": int(np.size(self.stand_in)), "hinf": trio(*self._q(self.stand_in)),
                               "ratio": trio(*self._q(self.stand_in_ratios))}  # fmt: skip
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
        ``(no_control, column)`` of :func:`response_table` for this design: the model-error term.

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
        stand_in=None if stand_in is None else np.asarray(stand_in[1], dtype=float),
        stand_in_no_control=None if stand_in is None else np.asarray(stand_in[0], dtype=float),
    )  # fmt: skip


__all__ = [
    "FREQUENCY_MIN",
    "FREQUENCY_POINTS",
    "PerformancePrediction",
    "StandIn",
    "column_prediction",
    "draw_table",
    "finite_or_none",
    "frequency_grid",
    "grid_hinf",
    "response_table",
    "verdict_counts",
]
