"""The H∞ norm used everywhere in the package, and the handling of marginal modes.

``hinf_norm`` wraps SLICOT AB13DD (through slycot).  Two things are added on top of it:

* an unstable system is reported as ``inf`` (AB13DD and ``control.norm`` return its finite
  L∞ norm instead);
* marginal modes (eigenvalues on the imaginary axis within a tolerance) that are unobservable from
  the output or uncontrollable from the input are removed first.  The oscillator network has one
  such mode, the common angle, which ``control.norm`` turns into ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import slycot

from .errors import RetrofitError
from .lti import LTI

#: Relative tolerance (times ``max(1, ‖A‖₁)``) under which ``|Re λ|`` counts as marginal.
MARGINAL_TOL = 1e-8
#: Relative tolerance under which the output (input) coupling of a mode counts as zero.
COUPLING_TOL = 1e-7


def _scale(A: np.ndarray) -> float:
    return max(1.0, float(np.linalg.norm(A, 1))) if A.size else 1.0


@dataclass(frozen=True)
class ModeReport:
    """What :func:`remove_hidden_marginal_modes` found.

    Attributes
    ----------
    stable : bool
        True when every remaining eigenvalue has ``Re λ < −tol`` (after removal).
    removed : numpy.ndarray
        Marginal eigenvalues removed because they are unobservable or uncontrollable.
    max_real : float
        Largest real part among the eigenvalues that were kept.
    """

    stable: bool
    removed: np.ndarray
    max_real: float


def _deflate(A: np.ndarray, B: np.ndarray, C: np.ndarray, tol: float, ctol: float):
    """Remove marginal modes with zero output coupling. Returns (A, B, C, removed eigenvalues)."""
    n = A.shape[0]
    if n == 0:
        return A, B, C, np.zeros(0, dtype=complex)
    T, Z, sdim = sla.schur(A, output="real", sort=lambda re, im: abs(re) <= tol)
    if sdim == 0:
        return A, B, C, np.zeros(0, dtype=complex)
    Cz = C @ Z
    Bz = Z.T @ B
    c_scale = max(1.0, float(np.linalg.norm(C)) if C.size else 1.0)
    # Marginal block first: it is unobservable iff its output columns vanish (then the stable
    # part, which does not depend on it, carries the whole transfer function).
    if Cz[:, :sdim].size == 0 or np.linalg.norm(Cz[:, :sdim]) <= ctol * c_scale:
        removed = np.linalg.eigvals(T[:sdim, :sdim])
        return T[sdim:, sdim:], Bz[sdim:], Cz[:, sdim:], removed
    return A, B, C, np.zeros(0, dtype=complex)


def remove_hidden_marginal_modes(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, *, tol: float = MARGINAL_TOL, ctol: float = COUPLING_TOL
) -> tuple[np.ndarray, np.ndarray, np.ndarray, ModeReport]:
    """Remove marginal modes that are unobservable from ``C`` or uncontrollable from ``B``.

    The transfer function ``C (sI − A)⁻¹ B`` is unchanged.  Strictly unstable modes are never
    removed: the system is then reported unstable.

    Parameters
    ----------
    A, B, C : numpy.ndarray
        Realization (``D`` plays no role).
    tol, ctol : float
        Relative tolerances for "marginal" and for "zero coupling".

    Returns
    -------
    A, B, C : numpy.ndarray
        The reduced realization.
    report : ModeReport
        Stability of what remains and the removed eigenvalues.
    """
    atol = tol * _scale(A)
    A1, B1, C1, rem_obs = _deflate(A, B, C, atol, ctol)
    # Dual step: uncontrollable marginal modes are unobservable modes of the transpose.
    At, Ct, Bt, rem_ctr = _deflate(A1.T, C1.T, B1.T, atol, ctol)
    A2, B2, C2 = At.T, Bt.T, Ct.T
    eig = np.linalg.eigvals(A2) if A2.size else np.zeros(0)
    max_real = float(np.max(eig.real)) if eig.size else -np.inf
    removed = np.concatenate([rem_obs, rem_ctr])
    return A2, B2, C2, ModeReport(stable=bool(max_real < -atol), removed=removed, max_real=max_real)


def hinf_norm(system, *, return_frequency: bool = False, tol: float = 1e-10):
    """H∞ norm ‖G‖∞ of a continuous-time system, ``inf`` when it is unstable.

    Parameters
    ----------
    system : LTI or control.StateSpace or tuple (A, B, C, D)
        The system.
    return_frequency : bool
        Also return the peak frequency (rad/s).
    tol : float
        Relative accuracy passed to SLICOT AB13DD.

    Returns
    -------
    float, or (float, float) with ``return_frequency``
        The norm (``inf`` for an unstable system: a strictly unstable mode, or a marginal mode that is
        both observable and controllable).

    Notes
    -----
    The norm is the L∞ norm of Section 1 (Notation), equal to the H∞ norm for stable systems.
    Marginal modes hidden from the input or output are removed first
    (:func:`remove_hidden_marginal_modes`).
    """
    A, B, C, D = _matrices(system)
    if A.shape[0]:
        A, B, C, rep = remove_hidden_marginal_modes(A, B, C)
        if not rep.stable:
            return (np.inf, np.nan) if return_frequency else np.inf
    val, freq = _peak_gain(A, B, C, D, tol)
    return (val, freq) if return_frequency else val


def _peak_gain(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, tol: float = 1e-10) -> tuple[float, float]:
    """SLICOT AB13DD on a realization already known to be stable: ``(peak gain, peak frequency)``."""
    n, m, p = A.shape[0], D.shape[1], D.shape[0]
    if m == 0 or p == 0:
        return 0.0, 0.0
    if n == 0:
        return float(np.linalg.norm(D, 2)), 0.0
    jobd = "D" if np.any(D) else "Z"
    try:
        gpeak, fpeak = slycot.ab13dd("C", "I", "S", jobd, n, m, p, A, np.eye(n), B, C, D, tol=tol)
    except Exception as exc:  # slycot raises several exception types
        raise RetrofitError(f"SLICOT AB13DD failed on a {n}-state system: {exc}") from exc
    return float(gpeak), float(fpeak)


def _matrices(system) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(system, LTI):
        return system.A, system.B, system.C, system.D
    if isinstance(system, tuple) and len(system) == 4:
        lti = LTI(*system)
        return lti.A, lti.B, lti.C, lti.D
    lti = LTI.from_statespace(system)
    return lti.A, lti.B, lti.C, lti.D


def is_stable(A: np.ndarray, *, tol: float = MARGINAL_TOL) -> bool:
    """True when every eigenvalue of ``A`` has real part below ``−tol·max(1, ‖A‖₁)``."""
    if not A.size:
        return True
    return bool(np.max(np.linalg.eigvals(A).real) < -tol * _scale(A))


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A`` (``−inf`` for an empty matrix)."""
    return float(np.max(np.linalg.eigvals(A).real)) if A.size else -np.inf
