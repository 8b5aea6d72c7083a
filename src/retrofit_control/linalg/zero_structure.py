"""Structural zeros: is 0 an eigenvalue of a judged matrix within the data's rounding?

What a stability verdict judges after the proven null modes are set aside
(:mod:`retrofit_control.linalg.null_modes`) must not hold a **structural zero**: an eigenvalue that is 0
within the data's rounding, whose sign (±1e-15) rounding decides.  :func:`zero_structure` proves that the
judged (deflated) matrix is nonsingular under every entrywise relative perturbation up to
:data:`~retrofit_control.linalg.null_modes.ZERO_TOL` (:func:`singularity_bound`: a Collatz–Wielandt bound of
``ρ(|I − X M| + |X| P)``, Higham Thm. 3.5 for the rounding), or else exhibits its near-null vector and
classifies it: a **Jordan chain at 0** over the proven null modes (``A x = Σ cᵢ vᵢ`` solvable within
:data:`~retrofit_control.linalg.null_modes.NULL_TOL`: the state grows without bound), or a null vector of
``A`` that was not set aside; either makes the verdict "unstable", and where neither proof succeeds it is
"undecided".  The names are also importable from :mod:`retrofit_control.linalg.null_modes`, where they were
first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.null_modes import (
    _EPS,
    NULL_TOL,
    ZERO_TOL,
    _deflate_with_bounds,
    _lift,
    _lift_index,
    _near_null_vector,
    as_modes,
    verify_null_mode,
)
from retrofit_control.linalg.scaling import balanced


@dataclass(frozen=True)
class ZeroStructure:
    """Whether 0 is an eigenvalue of a judged matrix within the data's rounding (:func:`zero_structure`).

    Attributes
    ----------
    status : str
        ``"nonsingular"`` (proven: no matrix within :data:`ZERO_TOL` of the judged one is singular, so no
        structural zero is left), ``"chain"`` (proven within :data:`NULL_TOL`: a Jordan chain at 0 over the
        proven null modes, ``A x = Σ cᵢ vᵢ``), ``"null"`` (proven within :data:`NULL_TOL`: a null vector of
        ``A`` that is not set aside) or ``"unknown"`` (neither could be proven).
    reason : str
        What was proven, for a verdict's reason.
    vector : numpy.ndarray or None
        For ``"chain"`` and ``"null"``: ``x`` in the coordinates of ``A``.
    bound : float
        The bound of the nonsingularity proof (< 1 proves it).
    """

    status: str
    reason: str
    vector: np.ndarray | None = None
    bound: float = float("inf")

    @property
    def structural_zero(self) -> bool:
        """True for a proven structural zero (``"chain"`` or ``"null"``): the matrix is not stable."""
        return self.status in ("chain", "null")


def singularity_bound(M: np.ndarray, P: np.ndarray, iterations: int = 40) -> float:
    """A rigorous upper bound ``β`` of the spectral radius of ``|I − X M| + |X| P`` for ``X ≈ M⁻¹``: ``β < 1``
    proves that ``M + E`` is nonsingular for every ``|E| ≤ P`` (entrywise).

    ``X (M + E) = I − F + X E`` with ``F = I − X M``, and ``ρ(−F + X E) ≤ ρ(|F| + |X| P) = ρ(B)``: below 1, the
    product is nonsingular.  ``ρ(B) ≤ maxᵢ (B y)ᵢ / yᵢ`` for every positive ``y`` (Collatz–Wielandt); ``y``
    is a few power iterations of ``B`` (close to its Perron vector, so the bound is invariant under the
    diagonal scaling of ``M``, unlike ‖B‖∞).  The rounding of the computed ``X M`` (``γₙ |X| |M|``, Higham
    Thm. 3.5) and of the products is bounded a priori.

    Parameters
    ----------
    M : numpy.ndarray
        Real square matrix.
    P : numpy.ndarray
        Nonnegative entrywise bound of the perturbations, same shape.
    iterations : int
        Power iterations for ``y``.

    Returns
    -------
    float
        ``inf`` when ``M`` cannot be inverted in double precision.
    """
    n = M.shape[0]
    if n == 0:
        return 0.0
    try:
        with np.errstate(all="ignore"):
            X = np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return float("inf")
    if not np.all(np.isfinite(X)):
        return float("inf")
    g = (n + 2) * _EPS / (1 - (n + 2) * _EPS)
    with np.errstate(all="ignore"):
        B = np.abs(np.eye(n) - X @ M) + np.abs(X) @ (2 * g * np.abs(M) + P)
        if not np.all(np.isfinite(B)):
            return float("inf")
        B = B * (1 + 4 * g)  # the rounding of the products and of |I − X M|
        y = np.ones(n)
        for _ in range(iterations):
            y = B @ y
            top = float(np.max(y))
            if not (np.isfinite(top) and top > 0):
                return float(np.max(B.sum(axis=1))) if top == 0 else float("inf")
            y = y / top + 1e-30
        b = float(np.max((B @ y) / y)) * (1 + 2 * g)
    return b if np.isfinite(b) else float("inf")


def _lifted_modes(modes: tuple) -> tuple[list[np.ndarray], list[int]]:
    """The modes' vectors in the original coordinates (zeros at the states removed before each) and the
    original indices removed."""
    vectors: list[np.ndarray] = []
    removed: list[int] = []
    for m in modes:
        vectors.append(_lift(m.vector, removed))
        removed.append(_lift_index(m.index, removed))
    return vectors, removed


@blas_pinned
def zero_structure(A: np.ndarray, null_mode=None) -> ZeroStructure:
    """Is 0 an eigenvalue of ``A`` within the data's rounding, besides its proven null modes?  Decided
    structurally, never by the sign of a rounding residue.

    The matrix judged is the deflation ``D`` of ``A`` (:func:`deflate`; ``A`` itself without modes), balanced.

    1. **No structural zero**: :func:`singularity_bound` proves ``D + E`` nonsingular for every perturbation
       ``|E|`` of the size of an entrywise relative change :data:`ZERO_TOL` of ``A``: 0 is a simple
       eigenvalue of each proven null mode, and nothing else is 0.
    2. Otherwise the near-null vector ``u`` of ``D`` (smallest singular vector) must pass
       :func:`verify_null_mode` on ``D`` (``D`` is within :data:`NULL_TOL` of a singular matrix, the standard
       by which the null modes themselves are proven).  Lifted to ``x`` (zeros at the deflated states),
       ``A x = Σ cᵢ vᵢ + (D u, lifted)`` over the null vectors ``vᵢ``: ``x`` is either a null vector of ``A``
       (``A x ≈ 0``: a zero that is not set aside) or, proven by :func:`verify_null_mode` of ``[A, −V]`` on
       ``[x; c]``, the second vector of a **Jordan chain at 0** (``A² x ≈ 0 ≠ A x``: the state grows
       without bound).
    3. Neither proof: ``"unknown"``.

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.
    null_mode : NullMode or sequence of NullMode, optional
        Its proven null modes (:func:`find_null_modes`, :func:`extended_null_modes`), set aside.

    Returns
    -------
    ZeroStructure
    """
    A = np.asarray(A, dtype=float)
    modes = as_modes(null_mode)
    D, err, mag = _deflate_with_bounds(A, modes)
    if D.shape[0] == 0:
        return ZeroStructure("nonsingular", "no state besides the null modes", bound=0.0)
    Db, _, _, d = balanced(D)
    P = ZERO_TOL * mag + err
    if d is not None:
        P = P * (d[None, :] / d[:, None])
    bound = singularity_bound(Db, P)
    what = "the matrix with its proven null mode(s) deflated" if modes else "the matrix"
    if bound < 1:
        return ZeroStructure("nonsingular", f"{what} is nonsingular under every relative change up to {ZERO_TOL:g} "
                             f"of its entries (bound {bound:.2g} < 1)", bound=bound)
    ub = _near_null_vector(Db)
    u = None if ub is None else (ub if d is None else ub * d)
    proof = None if u is None else verify_null_mode(D, np.zeros((0, D.shape[0])), u, zero_rows=True)
    if proof is None:
        return ZeroStructure(
            "unknown", f"an eigenvalue of {what} may be 0 within the data's rounding: it is neither proven "
            f"nonsingular under relative changes up to {ZERO_TOL:g} (bound {bound:.2g} ≥ 1) nor within {NULL_TOL:g} of "
            "a singular matrix", bound=bound)
    vectors, removed = _lifted_modes(modes)
    x = _lift(proof.vector, removed)
    n = A.shape[0]
    if verify_null_mode(A, np.zeros((0, n)), x, zero_rows=True) is not None:
        if len(modes) + 1 < n:  # set that zero aside too: a chain over it is the likelier structure
            deeper = zero_structure(A, (*modes, proof))
            if deeper.status == "chain":
                return ZeroStructure("chain", deeper.reason, deeper.vector, bound)
        besides = " besides the proven null mode(s)" if modes else ""
        return ZeroStructure(
            "null", f"0 is an eigenvalue of the matrix within the data's rounding (A x ≈ 0, residual ≤ {NULL_TOL:g} "
            f"of each row, for a vector x that is not a proven null mode z cannot see){besides}", x, bound)
    if vectors:
        V = np.column_stack(vectors)
        c = np.linalg.lstsq(V, A @ x, rcond=None)[0]
        chain = verify_null_mode(np.hstack([A, -V]), np.zeros((0, n + V.shape[1])), np.concatenate([x, c]),
                                 zero_rows=True)
        if chain is not None:
            return ZeroStructure(
                "chain", f"a Jordan chain at 0: A x = Σ cᵢ vᵢ over the proven null vector(s) vᵢ is solvable within "
                f"the data's rounding (residual ≤ {NULL_TOL:g} of each row: rank A > rank A² structurally), so the state "
                "grows without bound", x, bound)
    return ZeroStructure(
        "unknown", f"{what} is within {NULL_TOL:g} of a singular matrix, but its near-null vector is neither a null "
        "vector of the matrix nor a Jordan chain over its proven null mode(s)", x, bound)


__all__ = ["ZeroStructure", "singularity_bound", "zero_structure"]
