"""Marginal modes hidden from the output (or unreachable from the input), removed before a norm or a verdict.

A mode on the imaginary axis (within :data:`MARGINAL_TOL`) that the output ``C`` cannot see or the input
``B`` cannot reach does not change the transfer function ``C (sI − A)⁻¹ B``, but ``control.norm`` turns it
into ``inf`` and an eigenvalue test calls the system marginally stable.  The oscillator network of the
paper has one such mode, the common angle (Definition 3.1): :func:`remove_hidden_marginal_modes` deflates
it from the realization (Schur-based, both the unobservable and the uncontrollable ones), and
:func:`stability_up_to_hidden_modes` judges ``x' = A x`` up to the modes ``y = C x`` cannot see.  Used by
:func:`retrofit_control.linalg.norms.hinf_norm`; the names are also importable from
:mod:`retrofit_control.linalg.norms`, where they were first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.linalg import modal
from retrofit_control.linalg.resources import ANALYSIS_FACTOR, require_dense
from retrofit_control.linalg.scaling import balanced
from retrofit_control.linalg.stability import STABILITY_TOL, spectral_abscissa

#: Relative tolerance (times ``max(1, ‖A‖₁)``) of the marginal band ``−STABILITY_TOL·s ≤ Re λ ≤ MARGINAL_TOL·s``:
#: such modes are candidates for removal when the output cannot see them (or the input cannot reach them).
#: A mode that passes the stability verdict is never removed (an earlier band ``|Re λ| ≤ MARGINAL_TOL·s``
#: dropped the visible −0.1 mode of diag(−0.1, −1e8), whose ‖A‖₁ is 1e8).
MARGINAL_TOL = 1e-8
#: Relative tolerance under which the output (input) coupling of a mode counts as zero.
COUPLING_TOL = 1e-7


def _scale(A: np.ndarray) -> float:
    return modal.matrix_scale(A)


@dataclass(frozen=True)
class ModeReport:
    """What :func:`remove_hidden_marginal_modes` found.

    Attributes
    ----------
    stable : bool
        True when every remaining eigenvalue has ``Re λ < −STABILITY_TOL·max(1, ‖A‖₁)`` (after removal).
    removed : numpy.ndarray
        Marginal eigenvalues removed because they are unobservable or uncontrollable.
    max_real : float
        Largest real part among the eigenvalues that were kept.
    """

    stable: bool
    removed: np.ndarray
    max_real: float


def _deflate(A: np.ndarray, B: np.ndarray, C: np.ndarray, tol: float, ctol: float, stol: float):
    """Remove the marginal modes with zero output coupling. Returns (A, B, C, removed eigenvalues).

    The marginal modes (``−stol ≤ Re λ ≤ tol``: a mode that passes the stability verdict is never a
    candidate, keeping it is always correct) are moved to the leading block of an ordered real Schur
    form; inside that A-invariant block, the unobservable subspace of (T₁₁, C₁) is A-invariant and
    invisible in the output, so it is removed.  Observable marginal modes in the same block are kept (an
    earlier version kept the whole block as soon as one of its modes was observable).  The removal is
    skipped when the computed subspace is not invariant to ``tol`` (its rank decision was borderline).
    """
    n = A.shape[0]
    empty = np.zeros(0, dtype=complex)
    if n == 0:
        return A, B, C, empty
    T, Z, sdim = sla.schur(A, output="real", sort=lambda re, im: -stol <= re <= tol)
    if sdim == 0:
        return A, B, C, empty
    c_scale = max(1.0, float(np.linalg.norm(C)) if C.size else 1.0)
    N = _unobservable_basis(T[:sdim, :sdim], (C @ Z)[:, :sdim], ctol * c_scale)
    k = N.shape[1]
    if k == 0:
        return A, B, C, empty
    # orthonormal basis (N, N⊥) of the marginal block, then the stable block unchanged
    Q = np.linalg.qr(N, mode="complete")[0] if k < sdim else np.eye(sdim)
    Z2 = Z.copy()
    Z2[:, :sdim] = Z[:, :sdim] @ Q
    T2 = Z2.T @ A @ Z2
    if k < n and np.linalg.norm(T2[k:, :k], 2) > tol:
        return A, B, C, empty  # the kept states would be driven by the removed ones
    removed = np.linalg.eigvals(T2[:k, :k])
    return T2[k:, k:], (Z2.T @ B)[k:], (C @ Z2)[:, k:], removed


def _unobservable_basis(T: np.ndarray, C: np.ndarray, atol: float) -> np.ndarray:
    """Orthonormal basis of the unobservable subspace of (T, C) (columns), by an SVD of the observability
    matrix of the scaled pair (T/‖T‖, C); directions with ‖O x‖ ≤ atol count as unobservable.  The scaling
    is by ‖T‖ itself, also when it is below 1 (a slow marginal pair ±jω₀ would otherwise give singular
    values c·ω₀ and lose an observable direction)."""
    s = T.shape[0]
    if C.size == 0:
        return np.eye(s)
    t_norm = float(np.linalg.norm(T, 2))
    Ts = T / t_norm if t_norm > 0 else T
    blocks = [C]
    for _ in range(s - 1):
        blocks.append(blocks[-1] @ Ts)
    _, sv, Vt = np.linalg.svd(np.vstack(blocks))
    rank = int(np.sum(sv > atol))
    return Vt[rank:].T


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

    Notes
    -----
    A badly scaled realization is balanced first (:func:`retrofit_control.linalg.scaling.balanced`); the
    returned realization is then the balanced one.
    """
    A, B, C, _ = balanced(A, B, C)
    atol = tol * _scale(A)
    stol = STABILITY_TOL * _scale(A)
    A1, B1, C1, rem_obs = _deflate(A, B, C, atol, ctol, stol)
    eig = np.linalg.eigvals(A1) if A1.size else np.zeros(0)
    if np.any((eig.real >= -stol) & (eig.real <= atol)):
        # Dual step: uncontrollable marginal modes are unobservable modes of the transpose.
        At, Ct, Bt, rem_ctr = _deflate(A1.T, C1.T, B1.T, atol, ctol, stol)
        A2, B2, C2 = At.T, Bt.T, Ct.T
        eig = np.linalg.eigvals(A2) if A2.size else np.zeros(0)
    else:  # no marginal mode left: the dual step would remove nothing
        A2, B2, C2, rem_ctr = A1, B1, C1, np.zeros(0, dtype=complex)
    max_real = float(np.max(eig.real)) if eig.size else -np.inf
    removed = np.concatenate([rem_obs, rem_ctr])
    stable = bool(max_real < -STABILITY_TOL * _scale(A))
    return A2, B2, C2, ModeReport(stable=stable, removed=removed, max_real=max_real)


def stability_up_to_hidden_modes(A: np.ndarray, C: np.ndarray) -> tuple[bool, float, np.ndarray]:
    """Internal stability of ``x' = A x`` up to marginal modes that the output ``y = C x`` cannot see.

    Marginal modes (``|Re λ| ≤ MARGINAL_TOL·max(1, ‖A‖₁)``) unobservable from ``C`` are removed
    (Definition 3.1: the oscillator network's common angle); every other mode must satisfy
    ``Re λ < −STABILITY_TOL·max(1, ‖A‖₁)``.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    C : numpy.ndarray
        Output matrix.

    Returns
    -------
    stable : bool
    max_real : float
        Largest real part of the modes that were kept.
    removed : numpy.ndarray
        The removed (hidden marginal) eigenvalues.

    A badly scaled realization is balanced first (:func:`retrofit_control.linalg.scaling.balanced`): the
    verdict does not depend on how the states are scaled.
    """
    require_dense(A.shape[0], f"the stability analysis of a {A.shape[0]}-state system", factor=ANALYSIS_FACTOR,
                  hint="reduce the system to fewer states")
    A, _, C, _ = balanced(A, None, C)
    scale = _scale(A)
    A1, _, _, removed = _deflate(
        A, np.zeros((A.shape[0], 0)), C, MARGINAL_TOL * scale, COUPLING_TOL, STABILITY_TOL * scale
    )
    mr = spectral_abscissa(A1)
    return bool(mr < -STABILITY_TOL * scale), mr, removed
