"""Small-signal analysis of a loop: eigenvalues with frequency and damping, participation factors, and a
subsystem's share in the least-damped modes.

The tools a power engineer reads next to a design (Kundur, *Power System Stability and Control*, 1994,
§12.2–12.3; Pérez-Arriaga, Verghese and Schweppe, "Selective modal analysis", IEEE Trans. PAS, 1982):

* for each eigenvalue λ = σ + jω of a state matrix: the frequency ω/2π (Hz) and the damping ratio
  ζ = −σ/abs(λ) (:func:`modes`);
* the **participation factors** of mode i, ``p_ki = abs(v_ki · w_ik)`` with ``v`` the right and ``w`` the left
  eigenvectors (``W = V⁻¹``), normalized to sum 1 over the states k: how much state k takes part in mode i
  (scaling-invariant: a diagonal change of coordinates leaves them unchanged);
* the **share** of a group of states (one generator's, the controller's) in a mode: the sum of their
  participation factors (:func:`share`).

:func:`loop_modes` judges the network without control (the pre-existing loop, eq. (ssG) with (ssGbar)) and
with a controller u = K(y, w, v) (Theorem 3.3's loop), with the states named ``G``'s, ``Ḡ``'s and ``K``'s.
Eigenvalues here are those of double-precision eigendecompositions: a table for engineering judgement;
stability verdicts come from :func:`retrofit_control.analysis.evaluation.evaluate_loop` (three-valued).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.model.interconnect import loop_matrices
from retrofit_control.model.systems import Environment, Subsystem

#: Eigenvalues with abs(Im λ) below this (rad/s) are treated as real (frequency 0, damping ±1).
REAL_TOL = 1e-9


@dataclass(frozen=True)
class Mode:
    """One eigenvalue of a state matrix with its frequency, damping ratio and participation factors.

    Attributes
    ----------
    eigenvalue : complex
        λ (rad/s); of a complex pair, the one with Im λ > 0.
    frequency_hz : float
        Im λ / 2π.
    damping : float
        ζ = −Re λ / abs(λ) (1 for a real stable eigenvalue, −1 for a real unstable one, nan at λ = 0).
    participation : numpy.ndarray
        Participation factors over the states, summing to 1 (Kundur 1994, eq. 12.82, in magnitude).
    """

    eigenvalue: complex
    frequency_hz: float
    damping: float
    participation: np.ndarray

    def dominant(self, names: Sequence[str], top: int = 3) -> list[tuple[str, float]]:
        """The ``top`` states that participate most, as (name, participation factor).

        Parameters
        ----------
        names : sequence of str
            State names, one per state.
        top : int
            How many.
        """
        order = np.argsort(-self.participation)[:top]
        return [(str(names[i]), float(self.participation[i])) for i in order]

    def as_json(self, names: Sequence[str] | None = None, top: int = 3) -> dict:
        """JSON-safe: eigenvalue [re, im], frequency_hz, damping and (with names) the dominant states.

        Parameters
        ----------
        names : sequence of str, optional
            State names.
        top : int
            Dominant states listed.
        """
        out = {"eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)],
               "frequency_hz": float(self.frequency_hz),
               "damping": float(self.damping) if np.isfinite(self.damping) else None}  # fmt: skip
        if names is not None:
            out["dominant_states"] = [{"state": n, "participation": p} for n, p in self.dominant(names, top)]
        return out


def modes(A: np.ndarray) -> list[Mode]:
    """Every mode of ``A`` (one per real eigenvalue and per complex pair), least damped first.

    Parameters
    ----------
    A : numpy.ndarray
        A real square state matrix.

    Returns
    -------
    list of Mode
        Sorted by damping ratio (then by frequency); a complex pair appears once, with Im λ > 0.

    Raises
    ------
    ShapeError
        ``A`` is not a finite real square matrix.
    """
    A = np.asarray(A)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.dtype.kind not in "iuf" or not np.all(np.isfinite(A)):
        raise ShapeError(f"modes needs a finite real square state matrix, got shape {A.shape} of {A.dtype}")
    n = A.shape[0]
    if n == 0:
        return []
    lam, V = sla.eig(A.astype(float))
    try:
        W = np.linalg.inv(V)  # rows: left eigenvectors normalized so that W V = I
    except np.linalg.LinAlgError:
        W = np.linalg.pinv(V)
    P = np.abs(V * W.T)  # P[k, i] = abs(v_ki w_ik)
    out = []
    for i in range(n):
        if lam[i].imag < -REAL_TOL:
            continue  # the conjugate of a listed eigenvalue
        mag = abs(lam[i])
        zeta = float(-lam[i].real / mag) if mag > 0 else float("nan")
        col = P[:, i]
        total = float(col.sum())
        part = col / total if total > 0 else col
        out.append(Mode(complex(lam[i]), float(max(lam[i].imag, 0.0) / (2 * np.pi)), zeta, part))
    out.sort(key=lambda m: (np.nan_to_num(m.damping, nan=-np.inf), m.frequency_hz))
    return out


def least_damped(all_modes: Sequence[Mode], n: int = 5, *, band_hz: tuple[float, float] | None = None) -> list[Mode]:
    """The ``n`` least damped oscillatory modes (frequency within ``band_hz`` when given).

    Parameters
    ----------
    all_modes : sequence of Mode
        From :func:`modes`.
    n : int
        How many.
    band_hz : (float, float), optional
        Frequency band (Hz), e.g. the inter-area band (0.1, 1.0).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ParameterError(f"n must be a positive integer (how many modes), got {n!r}")
    osc = [m for m in all_modes if m.frequency_hz > 0 and np.isfinite(m.damping)]
    if band_hz is not None:
        lo, hi = band_hz
        osc = [m for m in osc if lo <= m.frequency_hz <= hi]
    return sorted(osc, key=lambda m: m.damping)[: int(n)]


def share(mode: Mode, states: Sequence[int] | np.ndarray) -> float:
    """The share of a group of states in a mode: the sum of their participation factors (0..1).

    Parameters
    ----------
    mode : Mode
        A mode of :func:`modes`.
    states : sequence of int
        Indices of the states (e.g. one generator's).
    """
    idx = np.asarray(states, dtype=int)
    return float(np.sum(mode.participation[idx])) if idx.size else 0.0


def kept_eigenvalues(preexisting: np.ndarray, loop: np.ndarray) -> float:
    """How far the pre-existing network's eigenvalues are from a loop's: the largest, over the pre-existing ones,
    of the distance to the nearest eigenvalue of the loop, relative to max(1, abs(λ)).

    A retrofit loop keeps every pre-existing eigenvalue (its spectrum is the cascade's, Theorem 3.1): this is ~0
    for it, and the shift of the modes for any other controller.

    Parameters
    ----------
    preexisting : numpy.ndarray
        Eigenvalues of the network without control (one of each conjugate pair suffices when ``loop`` has both or
        the same half).
    loop : numpy.ndarray
        Eigenvalues of the loop with the controller.
    """
    pre, lam = np.asarray(preexisting), np.asarray(loop)
    if pre.size == 0:
        return 0.0
    dist = np.min(np.abs(pre[:, None] - lam[None, :]), axis=1) / np.maximum(1.0, np.abs(pre))
    return float(np.max(dist))


@dataclass(frozen=True)
class LoopModes:
    """The modes of one loop with its state names and the groups of states (subsystem, environment, controller).

    Attributes
    ----------
    name : str
        ``"no control"`` or the controller's name.
    modes : list of Mode
    names : tuple of str
        One per state.
    groups : dict
        ``"subsystem"``, ``"environment"`` and (with a controller) ``"controller"`` → state indices.
    """

    name: str
    modes: list
    names: tuple
    groups: dict

    def table(self, n: int = 5, *, band_hz: tuple[float, float] | None = None, top: int = 3) -> list[dict]:
        """The ``n`` least damped oscillatory modes as JSON rows, with each group's share.

        Parameters
        ----------
        n : int
            How many modes.
        band_hz : (float, float), optional
            Frequency band in Hz.
        top : int
            Dominant states listed per mode.
        """
        rows = []
        for m in least_damped(self.modes, n, band_hz=band_hz):
            row = m.as_json(self.names, top)
            row["share"] = {g: share(m, idx) for g, idx in self.groups.items()}
            rows.append(row)
        return rows


def loop_modes(
    subsystem: Subsystem,
    environment: Environment,
    controller=None,
    *,
    subsystem_names: Sequence[str] | None = None,
    environment_names: Sequence[str] | None = None,
    name: str | None = None,
) -> LoopModes:
    """Modes and participation factors of the network without control (``controller=None``) or with
    u = +K(y, w, v) (Theorem 3.3's loop; state (x, x̄, x_K)).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI or None
        Inputs (y, w, v), u = +K(y, w, v).
    subsystem_names, environment_names : sequence of str, optional
        State names (default ``x[i]`` and ``xbar[i]``); the controller's states are ``K[i]``.
    name : str, optional
        Name of the loop (default ``"no control"`` or ``"with controller"``).

    Returns
    -------
    LoopModes
    """
    G, E = subsystem, environment
    n, ne = G.n, E.n_states
    sn = tuple(subsystem_names) if subsystem_names is not None else tuple(f"x[{i}]" for i in range(n))
    en = tuple(environment_names) if environment_names is not None else tuple(f"xbar[{i}]" for i in range(ne))
    if len(sn) != n or len(en) != ne:
        raise ShapeError(f"{len(sn)} subsystem and {len(en)} environment state names for {n} and {ne} states")
    groups = {"subsystem": np.arange(n), "environment": n + np.arange(ne)}
    if controller is None:
        A, names = loop_matrices(G, E), sn + en
    else:
        A = closed_loop(G, E, controller).A
        nk = A.shape[0] - n - ne
        names = sn + en + tuple(f"K[{i}]" for i in range(nk))
        groups["controller"] = n + ne + np.arange(nk)
    label = name or ("no control" if controller is None else "with controller")
    return LoopModes(label, modes(A), names, groups)


__all__ = ["REAL_TOL", "LoopModes", "Mode", "kept_eigenvalues", "least_damped", "loop_modes", "modes", "share"]
