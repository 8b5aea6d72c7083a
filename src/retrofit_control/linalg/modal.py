"""Modal forms of state matrices: ``A = V Λ V⁻¹``, cached, assembled by blocks, and which modes an output sees.

:func:`modal_form` diagonalizes a state matrix when its eigenvectors are well conditioned
(:data:`MAX_CONDITION`) and returns ``None`` otherwise; inside a
:func:`~retrofit_control.linalg.modal_cache.modal_cache` block it decomposes each distinct matrix once (looked
up by content).  The certified H∞ norm computed from a modal form (its
partial fractions and a branch-and-bound over frequency) is in :mod:`retrofit_control.linalg.modal_norm`
(its names are still importable from here).

The pre-existing block of the retrofit cascade is the same for every design at one network, so its modal
form is computed once (:func:`cached_modal_form`) and combined with the small upstream block of each
design (:func:`block_lower_triangular_modal_form`): the per-design cost does not grow with the
eigendecomposition of the environment.  :func:`hidden_marginal_modes` is the stability rule up to marginal
modes hidden from the output, in modal coordinates.

Everything here returns ``None`` where it cannot vouch for the result cheaply (a nearly defective ``A``,
clustered marginal modes); :func:`retrofit_control.linalg.norms.hinf_norm` then falls back to SLICOT AB13DD.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ShapeError
from retrofit_control.linalg.checks import moved_names
from retrofit_control.linalg.modal_cache import active_cache, process_cache
from retrofit_control.linalg.scaling import balanced

#: Largest eigenvalue condition number ‖vᵢ‖‖wᵢ‖ accepted in a modal form; beyond it the partial fractions
#: cancel badly and the bound of the branch-and-bound loses its meaning.
MAX_CONDITION = 1e6


@dataclass(frozen=True)
class ModalForm:
    """``A = V diag(lam) W`` with ``W = V⁻¹``.

    Attributes
    ----------
    lam : numpy.ndarray
        Eigenvalues ``(n,)``.
    V, W : numpy.ndarray
        Right eigenvectors (columns) and ``V⁻¹`` (rows are left eigenvectors).
    scale : float
        ``max(1, ‖A‖₁)``, the scale of the marginal and stability tolerances (as in :mod:`.norms`).
    condition : float
        Largest eigenvalue condition number ``‖vᵢ‖ ‖wᵢ‖``.
    """

    lam: np.ndarray
    V: np.ndarray
    W: np.ndarray
    scale: float
    condition: float

    @property
    def n(self) -> int:
        return int(self.lam.shape[0])


def matrix_scale(A: np.ndarray) -> float:
    """``max(1, ‖A‖₁)``: the scale of every relative tolerance on eigenvalues in the package.

    For a badly scaled ``A`` the norm is that of its balanced form
    (:func:`retrofit_control.linalg.scaling.balanced`), so the tolerances, like the eigenvalues, do not
    depend on how the states are scaled.

    Parameters
    ----------
    A : numpy.ndarray
        A square matrix.

    Returns
    -------
    float
    """
    if not A.size:
        return 1.0
    return max(1.0, float(np.linalg.norm(balanced(A)[0], 1)))


def _condition(V: np.ndarray, W: np.ndarray) -> float:
    if not V.size:
        return 1.0
    with np.errstate(over="ignore", invalid="ignore"):
        cond = float(np.max(np.linalg.norm(V, axis=0) * np.linalg.norm(W, axis=1)))
    return cond if np.isfinite(cond) else np.inf


def modal_form(A: np.ndarray, *, max_condition: float = MAX_CONDITION) -> ModalForm | None:
    """Eigendecomposition of ``A`` as a :class:`ModalForm`, or ``None`` when ``A`` is (nearly) defective.

    Inside a :func:`retrofit_control.linalg.modal_cache.modal_cache` block the decomposition is looked up by
    the matrix's content (one eigendecomposition per distinct matrix in the block; the arrays are then shared
    and read-only); outside one it is computed each time.

    Parameters
    ----------
    A : numpy.ndarray
        Square state matrix.
    max_condition : float
        Largest eigenvalue condition number accepted (``inf``: any diagonalization that inverts, for uses
        that only propose frequencies).
    """
    if np.iscomplexobj(A):
        raise ShapeError("modal_form needs a real state matrix (the H∞ search covers ω ≥ 0 only)")
    A = np.asarray(A, dtype=float)
    cache = active_cache()
    raw = decompose(A) if cache is None else cache.lookup("modal_form", A, decompose)
    return accepted_form(raw, max_condition)


def decompose(A: np.ndarray) -> ModalForm | None:
    """The eigendecomposition behind :func:`modal_form`, whatever its condition number (not cached).

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix (float).

    Returns
    -------
    ModalForm or None
        ``None`` when the eigenvectors do not invert to finite numbers.
    """
    n = A.shape[0]
    scale = matrix_scale(A)
    if n == 0:
        e = np.zeros((0, 0), dtype=complex)
        return ModalForm(np.zeros(0, dtype=complex), e, e, scale, 1.0)
    try:
        lam, V = np.linalg.eig(A)
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            W = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    if not (np.all(np.isfinite(W)) and np.all(np.isfinite(lam))):
        return None
    cond = _condition(V, W)
    return ModalForm(lam.astype(complex, copy=False), V.astype(complex, copy=False), W.astype(complex, copy=False),
                     scale, cond)


def accepted_form(raw: ModalForm | None, max_condition: float) -> ModalForm | None:
    """``raw`` (from :func:`decompose`) when its eigenvalue condition number is at most ``max_condition``.

    Parameters
    ----------
    raw : ModalForm or None
        A decomposition.
    max_condition : float
        Largest eigenvalue condition number accepted.

    Returns
    -------
    ModalForm or None
    """
    return None if raw is None or raw.condition > max_condition else raw


def cached_modal_form(A: np.ndarray) -> ModalForm | None:
    """:func:`modal_form` of ``A``, memoized on its content in a small process-wide cache (bounded in bytes).

    Used for the pre-existing block of the cascade (eq. sstzd), which is the same for every design
    evaluated under one environment.  A hit is confirmed by comparing the stored matrix, so a hash
    collision cannot return a wrong form; inside a :func:`retrofit_control.linalg.modal_cache.modal_cache`
    block a matrix that block decomposed already is not decomposed again (nor, after, the other way round).

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    """
    A = np.ascontiguousarray(A, dtype=float)
    cache = active_cache()
    compute = decompose if cache is None else (lambda M: cache.lookup("modal_form", M, decompose))
    return accepted_form(process_cache().lookup("modal_form", A, compute), MAX_CONDITION)


def clear_cache() -> None:
    """Empty the cache of :func:`cached_modal_form` (the benchmark times cold and warm runs)."""
    process_cache().clear()


def block_lower_triangular_modal_form(
    upper: ModalForm, lower: ModalForm, A21: np.ndarray, A_scale: float | None = None
) -> ModalForm | None:
    """Modal form of ``[[A₁₁, 0], [A₂₁, A₂₂]]`` from those of ``A₁₁`` (``upper``) and ``A₂₂`` (``lower``).

    The eigenvectors of ``A₂₂`` extend by zeros; an eigenvector ``v`` of ``A₁₁`` (eigenvalue ``μ``)
    extends to ``(v, V₂ y)`` with ``yᵢ = (W₂ A₂₁ v)ᵢ / (μ − λ₂ᵢ)`` (a Sylvester equation solved in
    modal coordinates).  Returns ``None`` when an eigenvalue is shared (or nearly) by the two blocks or
    the result is too ill-conditioned; the caller then decomposes the whole matrix.

    Parameters
    ----------
    upper, lower : ModalForm
        Modal forms of the diagonal blocks ``A₁₁`` (n₁) and ``A₂₂`` (n₂).
    A21 : numpy.ndarray
        The coupling block ``(n₂, n₁)``.
    A_scale : float, optional
        ``max(1, ‖A‖₁)`` of the whole matrix (computed from the blocks' bound when omitted).
    """
    n1, n2 = upper.n, lower.n
    M = lower.W @ (A21 @ upper.V)  # (n2, n1)
    gap = upper.lam[None, :] - lower.lam[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        Y = M / gap
    if not np.all(np.isfinite(Y)):
        return None
    V = np.zeros((n1 + n2, n1 + n2), dtype=complex)
    W = np.zeros_like(V)
    V[:n1, :n1] = upper.V
    V[n1:, :n1] = lower.V @ Y
    V[n1:, n1:] = lower.V
    W[:n1, :n1] = upper.W
    W[n1:, :n1] = -Y @ upper.W
    W[n1:, n1:] = lower.W
    cond = _condition(V, W)
    if cond > MAX_CONDITION:
        return None
    if A_scale is None:
        A_scale = max(upper.scale + float(np.linalg.norm(A21, 1)), lower.scale)
    return ModalForm(np.concatenate([upper.lam, lower.lam]), V, W, float(A_scale), cond)


@dataclass(frozen=True)
class ModalVerdict:
    """Which modes of a modal form a given output (and input) can see.

    Attributes
    ----------
    stable : bool
        Every visible mode has ``Re λ < −stability_tol·scale``, and no mode is in the right half-plane.
    max_real : float
        Largest real part of the modes kept (``−inf`` when none).
    kept : numpy.ndarray
        Boolean mask of the modes kept (not hidden marginal modes).
    removed : numpy.ndarray
        The hidden marginal eigenvalues.
    """

    stable: bool
    max_real: float
    kept: np.ndarray
    removed: np.ndarray


def hidden_marginal_modes(
    mf: ModalForm,
    C: np.ndarray,
    B: np.ndarray | None = None,
    *,
    marginal_tol: float,
    coupling_tol: float,
    stability_tol: float,
) -> ModalVerdict | None:
    """Stability up to marginal modes hidden from ``C`` (or unreachable from ``B``), in modal coordinates.

    The rule of :func:`retrofit_control.linalg.norms.remove_hidden_marginal_modes`, applied to eigenvectors: a
    mode with ``−stability_tol·scale ≤ Re λ ≤ marginal_tol·scale`` is removed when
    ``‖C vᵢ‖ ≤ coupling_tol·‖C‖·‖vᵢ‖`` (or the same for ``wᵢᵀ B``); every other mode must have
    ``Re λ < −stability_tol·scale``.  For a simple eigenvalue the eigenvector spans the mode's invariant
    subspace, so both rules agree up to the rank decisions near ``coupling_tol``.  Returns ``None`` when
    two marginal eigenvalues (nearly) coincide: then the eigenvectors do not define the hidden subspace and
    the Schur-based rule must be used.

    Parameters
    ----------
    mf : ModalForm
        Modal form of the state matrix.
    C : numpy.ndarray
        Output matrix.
    B : numpy.ndarray, optional
        Input matrix (modes it cannot reach are hidden too).
    marginal_tol : float
        Relative width of the marginal band above the imaginary axis.
    coupling_tol : float
        Relative coupling under which a mode counts as hidden.
    stability_tol : float
        Relative stability margin.
    """
    lam = mf.lam
    atol = marginal_tol * mf.scale
    # a mode that passes the stability verdict is never a candidate: keeping it is always correct
    marginal = (lam.real >= -stability_tol * mf.scale) & (lam.real <= atol)
    kept = np.ones(lam.shape[0], dtype=bool)
    if np.any(marginal):
        idx = np.flatnonzero(marginal)
        if idx.size > 1:
            ml = lam[idx]
            dist = np.abs(ml[:, None] - ml[None, :])
            np.fill_diagonal(dist, np.inf)
            if np.min(dist) <= max(atol, 1e-6 * float(np.max(np.abs(ml)))):
                return None
        Vm, Wm = mf.V[:, idx], mf.W[idx]
        c_scale = max(1.0, float(np.linalg.norm(C))) if C.size else 1.0
        hidden = np.linalg.norm(C @ Vm, axis=0) <= coupling_tol * c_scale * np.linalg.norm(Vm, axis=0)
        if B is not None:
            b_scale = max(1.0, float(np.linalg.norm(B))) if B.size else 1.0
            hidden |= np.linalg.norm(Wm @ B, axis=1) <= coupling_tol * b_scale * np.linalg.norm(Wm, axis=1)
        kept[idx[hidden]] = False
    max_real = float(np.max(lam.real[kept])) if np.any(kept) else -np.inf
    stable = bool(max_real < -stability_tol * mf.scale)
    return ModalVerdict(stable=stable, max_real=max_real, kept=kept, removed=lam[~kept])


#: Names that moved to :mod:`retrofit_control.linalg.modal_norm`, still importable from here (imported on first use:
#: that module imports this one).
_MOVED = {name: "retrofit_control.linalg.modal_norm" for name in (
    "FLAT_FRACTION",
    "FLAT_TOL",
    "MAX_EVALUATIONS",
    "MAX_SPLIT",
    "MODAL_ACCURACY",
    "MODAL_CHECK",
    "PartialFractions",
    "RTOL",
    "VERIFY_CONDITION",
    "modal_hinf_norm",
    "modal_peak_estimate",
    "partial_fractions",
)}


__getattr__ = moved_names(__name__, _MOVED)  # PEP 562: the names first defined here
