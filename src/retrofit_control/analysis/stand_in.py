"""The nonparametric stand-in for the true environment: frequency-response draws, and the loops they close.

An ensemble on bases (fixed poles, a reduced structure) leaves out the error of the structure itself.  A
:class:`StandIn` is a second, *nonparametric* stand-in for the truth: frequency responses Ḡᵢ(jω) on a grid (e.g.
draws of a long FIR estimate with its covariance, not projected on any basis).  The retrofit loop's ‖T_zd‖∞ is a
function of Ḡ with the designed controller fixed (Theorem 3.2), so :func:`response_table` evaluates it with each
Ḡᵢ(jω) by the linear fractional transformation T_zd = P_zd + P_zv Ḡ (I − P_wv Ḡ)⁻¹ P_wd of the plant P = G with
K (inputs v, d; outputs w, z) on the grid, and takes the largest singular value over the grid (a grid norm, not
certified; the loop's stability is not judged: the stand-in is a frequency response, not a realization).

A peak over frequency is raised by the noise of the estimate: every draw's ‖T_zd‖∞ then lies above the truth by
about as much as the draws lie above their point estimate's.  With the point (:attr:`StandIn.point`),
:func:`stand_in_table` also closes the loop with it, and :func:`basic_interval_samples` reflects the draws about
it (the basic bootstrap interval, Davison & Hinkley 1997, §5.2), which
:class:`~retrofit_control.analysis.ensemble_table.PerformancePrediction` adds to its envelope.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.model.convert import as_controller
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.retrofit import RetrofitController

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
    point : numpy.ndarray, optional
        The estimate the draws are drawn around (e.g. the FIR's point estimate), shape (C, F, dim v, dim w):
        the draws are C equal consecutive blocks, block c drawn around ``point[c]``.  With it the prediction
        adds the stand-in's basic bootstrap interval (:func:`basic_interval_samples`), which corrects for a
        bias of ‖T_zd‖∞ that the noise of the estimate causes (its peak is raised by the noise).
    """

    omegas: np.ndarray
    responses: np.ndarray
    description: str = "nonparametric stand-in"
    point: np.ndarray | None = None

    @property
    def n_draws(self) -> int:
        """Number of draws N."""
        return int(self.responses.shape[0])

    @property
    def point_index(self) -> np.ndarray | None:
        """Per draw, the index into :attr:`point` of the estimate it is drawn around (``None`` without a point):
        the N draws are C equal consecutive blocks, block c around ``point[c]``."""
        if self.point is None:
            return None
        c = int(np.shape(self.point)[0])
        return np.arange(self.n_draws) // max(self.n_draws // c, 1)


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
    return _grid_table(_plants(G, controllers, stand_in.omegas), stand_in.responses)


def _plants(G: Subsystem, controllers, omegas) -> tuple:
    """(the no-control plant, one plant per controller) on the grid: each (P_wv, P_wd, P_zv, P_zd), one solve per
    frequency; the no-control plant stands for every ``None``."""
    om = np.asarray(omegas, dtype=float)

    def plant(K):
        A, Bv, Bd, Cw, Cz = _plant_matrices(G, K)
        R = _frequency_response(A, np.hstack([Bv, Bd]), np.vstack([Cw, Cz]), om)
        mw, mv = Cw.shape[0], Bv.shape[1]
        return R[:, :mw, :mv], R[:, :mw, mv:], R[:, mw:, :mv], R[:, mw:, mv:]

    none = plant(None)
    return none, [none if K is None else plant(K) for K in controllers]


def _grid_table(plants: tuple, responses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(no-control, per-controller) grid ‖T_zd‖∞ of the plants of :func:`_plants` with each response."""
    none, each = plants
    nc = grid_hinf(none, responses)
    vals = np.column_stack([nc if P is none else grid_hinf(P, responses) for P in each]) if each \
        else np.zeros((nc.size, 0))  # fmt: skip
    return nc, vals


def basic_interval_samples(point: np.ndarray, samples: np.ndarray) -> np.ndarray:
    """The draws reflected about their point, 2 θ̂ − θᵢ*, whose quantiles are the basic bootstrap interval.

    For a statistic θ̂ = f(ĥ) of an estimate ĥ and draws θᵢ* = f(hᵢ*) around it, the basic (pivotal)
    bootstrap interval takes θ̂ − θ as distributed like θ* − θ̂ (Davison & Hinkley 1997, *Bootstrap Methods
    and their Application*, §5.2.1, eq. 5.6): its ends are 2θ̂ − q₁₋ₐ(θ*) and 2θ̂ − qₐ(θ*).  Where f is
    biased by the noise of ĥ (a peak over frequency is raised by it), the reflection removes that bias to
    first order, which the percentile interval of θ* keeps twice.

    Parameters
    ----------
    point : numpy.ndarray
        θ̂ for each draw (the statistic of the estimate that draw is drawn around), shape (N,).
    samples : numpy.ndarray
        θᵢ*, shape (N,); ``inf`` where the draw's loop is not finite.

    Returns
    -------
    numpy.ndarray
        max(2θ̂ − θᵢ*, 0) (a norm is not negative): ``0`` where θᵢ* is ``inf`` and θ̂ finite, ``inf`` where
        θ̂ is not finite.
    """
    p, x = np.asarray(point, dtype=float), np.asarray(samples, dtype=float)
    with np.errstate(invalid="ignore"):
        r = 2.0 * p - x
    r = np.where(np.isfinite(p), r, np.inf)
    return np.maximum(np.nan_to_num(r, nan=np.inf, posinf=np.inf, neginf=0.0), 0.0)


def stand_in_table(G: Subsystem, controllers: Sequence[RetrofitController | None], stand_in: StandIn) -> tuple:
    """:func:`response_table` of the stand-in's draws and, with its point, of the point each draw is drawn around.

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
        ``(nc, vals, point_nc, point_vals)``: as :func:`response_table`, then the same of
        :attr:`StandIn.point` repeated per draw (shapes (N,) and (N, M)), or ``None, None`` without a point.
    """
    plants = _plants(G, controllers, stand_in.omegas)  # once, for the draws and the point
    nc, vals = _grid_table(plants, stand_in.responses)
    if stand_in.point is None:
        return nc, vals, None, None
    pnc, pvals = _grid_table(plants, np.asarray(stand_in.point))
    k = stand_in.point_index
    return nc, vals, pnc[k], pvals[k]


__all__ = [
    "FREQUENCY_MIN",
    "FREQUENCY_POINTS",
    "StandIn",
    "basic_interval_samples",
    "frequency_grid",
    "grid_hinf",
    "response_table",
    "stand_in_table",
]
