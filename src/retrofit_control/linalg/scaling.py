"""Diagonal state scaling of badly scaled realizations, so that no verdict depends on the realization's scaling.

A realization (A, B, C) and (D⁻¹AD, D⁻¹B, CD) for a diagonal D describe the same system: the same
eigenvalues, stability, stabilizability, transfer function and norms.  Floating-point algorithms do not
see it so: relative tolerances scaled by ‖A‖ (a state scaled by 1e150 makes ‖A‖ ~ 1e150), Schur forms
and eigenvectors computed without balancing lose every digit.  :func:`balanced` applies the balancing
of LAPACK's ``gebal`` (``scipy.linalg.matrix_balance``, a diagonal scaling by powers of two, so exact) when
the realization needs it, i.e. when the scaling factors spread over more than :data:`BALANCE_SPREAD`;
well-scaled realizations (the oscillator networks' spread is at most 512) are returned unchanged, bit for
bit, so that balancing never perturbs a result it cannot improve.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import get_lapack_funcs

#: Balance a state matrix only when its balancing factors spread over more than this (2²⁰ ≈ 1e6).
BALANCE_SPREAD = 2.0**20


def balancing(A: np.ndarray, *, force: bool = False) -> np.ndarray | None:
    """The diagonal scaling d (powers of two) such that diag(d)⁻¹ A diag(d) is balanced, or None when not needed.

    Parameters
    ----------
    A : numpy.ndarray
        A square matrix (finite).
    force : bool
        Balance whenever gebal's factors are not all one, however small their spread (for tests such as
        PBH, whose rank decisions are relative to ‖A‖ and so depend on the scaling at any spread).

    Returns
    -------
    numpy.ndarray or None
        ``d``, or ``None`` when ``A`` is empty or its factors spread over at most :data:`BALANCE_SPREAD`.

    Examples
    --------
    >>> A = np.array([[-1.0, 1e30], [0.0, -2.0]])
    >>> balancing(A) is None, balancing(np.eye(2)) is None
    (False, True)
    """
    if A.size == 0:
        return None
    d = _gebal_scaling(A)
    if not np.all(np.isfinite(d)) or d.min() <= 0 or d.max() / d.min() <= (1.0 if force else BALANCE_SPREAD):
        return None
    return d


def _gebal_scaling(A: np.ndarray) -> np.ndarray:
    """The scaling of LAPACK's ``xGEBAL`` (job "S"): ``scipy.linalg.matrix_balance(A, permute=False)``'s, bit for
    bit, without its per-call checks and permutation bookkeeping (a tenth of a millisecond each, and the study
    balances thousands of matrices)."""
    A = np.asarray(A)
    if not np.issubdtype(A.dtype, np.inexact):
        A = A.astype(float)
    with np.errstate(all="ignore"):
        gebal = get_lapack_funcs("gebal", (A,))
        _, lo, hi, ps, info = gebal(A, scale=1, permute=0)
    if info < 0:  # pragma: no cover - the arguments above are valid
        raise ValueError(f"xGEBAL: illegal value in argument {-info}")
    d = np.ones(A.shape[0])
    d[lo : hi + 1] = ps[lo : hi + 1]
    return d


def balanced(
    A: np.ndarray, B: np.ndarray | None = None, C: np.ndarray | None = None, *, force: bool = False
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
    """``(D⁻¹AD, D⁻¹B, CD, d)``: a well-scaled equivalent realization, or the inputs unchanged and ``None``.

    Two steps, each only when needed: D balances ``A`` (:func:`balancing`); then, with ``B`` and ``C``
    given, a common power of two c equalizes ‖B‖ and ‖C‖ when their ratio is beyond
    :data:`BALANCE_SPREAD` (a realization with B × 1e150 and C × 1e-150 describes the same system, but
    its loops with anything else are numerically hopeless).  D = diag(d) includes c.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix (n × n).
    B, C : numpy.ndarray, optional
        Input (n × m) and output (p × n) matrices, transformed with ``A``.
    force : bool
        Balance ``A`` at any spread of its factors (:func:`balancing`).

    Returns
    -------
    (A, B, C, d)
        The balanced realization and the scaling (``None``: unchanged).

    Examples
    --------
    >>> A = np.array([[-1.0, 1e30], [0.0, -2.0]])
    >>> Ab, _, _, d = balanced(A)
    >>> bool(np.abs(Ab).max() < 1e16), np.allclose(np.sort(np.linalg.eigvals(Ab)), [-2.0, -1.0])
    (True, True)
    """
    d = balancing(A, force=force)
    if d is not None:
        A = A * (d[None, :] / d[:, None])
        B = None if B is None else B / d[:, None]
        C = None if C is None else C * d[None, :]
    if B is not None and C is not None and B.size and C.size and A.size:
        nb, nc = float(np.linalg.norm(B)), float(np.linalg.norm(C))
        if nb > 0 and nc > 0 and not 1.0 / BALANCE_SPREAD <= nb / nc <= BALANCE_SPREAD:
            c = float(2.0 ** np.round(0.5 * (np.log2(nb) - np.log2(nc))))
            B, C = B / c, C * c
            d = (np.ones(A.shape[0]) if d is None else d) * c
    return A, B, C, d


__all__ = ["BALANCE_SPREAD", "balanced", "balancing"]
