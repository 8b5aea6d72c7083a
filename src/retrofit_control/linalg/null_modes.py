"""Proven structural null modes: the common angle of a momentum-conserving network, which z cannot see.

The one exception to "no mode is dropped because an output cannot see it" of
:mod:`retrofit_control.linalg.verdicts`: the **null mode** of a momentum-conserving network (θ = 1, θ̇ = 0,
eq. timesys with zero ground springs).  :func:`find_null_modes` accepts a vector ``v`` (``v_k = 1``) only
when ``|A v|`` and ``|C v|`` are, row by row, below :data:`NULL_TOL` times the row's magnitude (bounded
rigorously with the a priori rounding error of the product): ``A`` is then within that relative perturbation
(the data's rounding) of ``A₀ = A − (A v) e_kᵀ``, which has ``v`` as an exact null vector that z cannot see.
That mode is set aside and the rest of the spectrum of ``A₀``, ``A[~k, ~k] − v[~k] A[k, ~k]``
(:func:`deflate`), is judged.

What is judged must not hold a **structural zero**: an eigenvalue that is 0 within the same rounding, whose
sign (±1e-15) rounding decides.  :func:`zero_structure` proves that the judged (deflated) matrix is
nonsingular under every entrywise relative perturbation up to :data:`ZERO_TOL`, or else exhibits its
near-null vector and classifies it: a **Jordan chain at 0** over the proven null modes (``A x = Σ cᵢ vᵢ``
solvable within :data:`NULL_TOL`: the state grows without bound), or a null vector of ``A`` that was not
set aside; either makes the verdict "unstable", and where neither proof succeeds it is "undecided".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import moved_names
from retrofit_control.linalg.modal import ModalForm, matrix_scale
from retrofit_control.linalg.scaling import balanced

#: Row-relative residual under which a vector counts as a structural null vector (θ = 1, θ̇ = 0) of a
#: state matrix and as invisible in an output: ``|(A v)ᵢ| ≤ NULL_TOL · Σⱼ|Aᵢⱼ| · ‖v‖∞`` for every row.
NULL_TOL = 1e-12
#: Eigenvalues with ``|λ| ≤ NULL_BAND · max(1, ‖A‖₁)`` are the candidates for the null mode.
NULL_BAND = 1e-8

#: With no eigenvector proven, the smallest singular vector is tried when an eigenvalue has
#: ``|λ| ≤ CHAIN_BAND · max(1, ‖A‖₁)``: a null vector inside a Jordan block at 0 that rounding split into
#: eigenvalues ``ε^(1/k)`` (``k ≤ 4``) apart.
CHAIN_BAND = 1e-3

#: Distances to an integer within which an entry of a candidate null vector (an eigenvector, or a controller
#: extension) is snapped to it, tried in turn (the candidate is then proven or refused by
#: :func:`verify_null_mode` alike): 1e-9 for a well-conditioned problem; 1e-6 for stiff controllers
#: (measured: a three-operator loop at α = 0.01 with ‖A_K‖₁ ≈ 3.8e3 has its copied entries 3e-9 off 1 and
#: 2.7e-9 off 0).
SNAP_TOLS = (1e-9, 1e-6)

#: Entrywise relative perturbation of the data (its rounding, with a wide margin: about 450 ulps) under
#: which :func:`zero_structure` must prove the judged matrix nonsingular before 0 is excluded from its
#: spectrum; between this and :data:`NULL_TOL` the structure is undecided.
ZERO_TOL = 1e-13

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class NullMode:
    """A proven structural null vector of a state matrix, invisible in the output (:func:`find_null_mode`).

    Attributes
    ----------
    vector : numpy.ndarray
        ``v`` with ``v[index] == 1``.
    index : int
        ``k``.
    eigenvalue : complex
        The double-precision eigenvalue of the mode (a rounding-level number).
    residual : float
        Largest row-relative residual of ``A v`` and ``C v``.
    """

    vector: np.ndarray
    index: int
    eigenvalue: complex
    residual: float


def eigendecomposition(A: np.ndarray, mf: ModalForm | None = None):
    """``(λ, V, V⁻¹)`` of ``A`` in double precision, from ``mf`` when it is a modal form of ``A``.

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix.
    mf : ModalForm, optional
        A modal form of ``A`` already computed.

    Returns
    -------
    tuple of numpy.ndarray or None
        ``None`` when the decomposition fails or is not finite.
    """
    if mf is not None and mf.n == A.shape[0]:
        return mf.lam, mf.V, mf.W
    try:
        lam, V = np.linalg.eig(A)
        with np.errstate(all="ignore"):
            W = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    if not (np.all(np.isfinite(lam)) and np.all(np.isfinite(W))):
        return None
    return lam.astype(complex), V.astype(complex), W.astype(complex)


def as_modes(null_mode) -> tuple:
    """``null_mode`` as a tuple of :class:`NullMode` (``None``: empty; one mode: a 1-tuple).

    Parameters
    ----------
    null_mode : NullMode, sequence of NullMode or None
        The modes.
    """
    if null_mode is None:
        return ()
    if isinstance(null_mode, NullMode):
        return (null_mode,)
    return tuple(null_mode)


def deflated_modal_form(mf: ModalForm | None, A: np.ndarray, modes: tuple) -> ModalForm | None:
    """A modal form of :func:`deflate` ``(A, modes)`` from one of ``A``, without a new eigendecomposition.

    For ``A vᵢ = λᵢ vᵢ`` (i other than the null mode's eigenvalue j), ``vᵢ[~k] − v[~k] vᵢ[k]`` is an
    eigenvector of the deflated matrix, and the rows ``W[~j, ~k]`` are its left eigenvectors up to ``wᵢ v``
    (≈ 0).  Approximations are harmless:
    :func:`~retrofit_control.linalg.verdicts.eigenvalue_radii` measures the residual and ``W V − I`` of what it
    is given.

    Parameters
    ----------
    mf : ModalForm or None
        A modal form of ``A``.
    A : numpy.ndarray
        The matrix.
    modes : tuple of NullMode
        Its proven null modes.

    Returns
    -------
    ModalForm or None
        ``None`` (decompose afresh) when ``mf`` is absent or does not fit.
    """
    if mf is None or mf.n != A.shape[0]:
        return None
    lam, V, W = mf.lam, mf.V, mf.W
    for m in modes:
        n = lam.shape[0]
        j = int(np.argmin(np.abs(lam)))
        k = m.index
        rows, cols = _others(n, k), _others(n, j)
        V = V[np.ix_(rows, cols)] - np.outer(m.vector[rows], V[k, cols])
        W = W[np.ix_(cols, rows)]
        lam = lam[cols]
    return ModalForm(lam, V, W, mf.scale, mf.condition)


def _others(n: int, k: int) -> np.ndarray:
    return np.array([i for i in range(n) if i != k], dtype=int)


def _deflate_one(A: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
    idx = _others(A.shape[0], k)
    return A[np.ix_(idx, idx)] - np.outer(v[idx], A[k, idx])


def deflate_with_error(A: np.ndarray, modes: tuple) -> tuple[np.ndarray, np.ndarray]:
    """:func:`deflate` and an entrywise bound of its rounding (propagated through the steps).

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.
    modes : tuple of NullMode
        Its proven null modes, in order.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The deflated matrix and the bound.
    """
    A, err, _ = _deflate_with_bounds(A, modes)
    return A, err


def _deflate_with_bounds(A: np.ndarray, modes: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`deflate`, the bound of its rounding, and the magnitude ``M`` of its data: an entrywise relative
    perturbation ``|ΔA| ≤ τ |A|`` perturbs the deflated matrix by at most ``τ M`` (the deflation is linear in A)."""
    err = np.zeros_like(A)
    mag = deflated_bound(np.abs(A), modes)
    for m in modes:
        k, v = m.index, m.vector
        idx = _others(A.shape[0], k)
        av = np.abs(v[idx])
        err = (err[np.ix_(idx, idx)] + np.outer(av, err[k, idx])
               + 2 * _EPS * (np.abs(A[np.ix_(idx, idx)]) + np.outer(av, np.abs(A[k, idx]))))
        A = _deflate_one(A, v, k)
    return A, err, mag


def deflated_bound(P: np.ndarray, modes: tuple) -> np.ndarray:
    """An entrywise bound ``P`` of a perturbation of ``A`` carried through the deflation by ``modes``:
    ``P[~k, ~k] + abs(v[~k]) P[k, ~k]`` per mode (the deflation is linear in ``A``).

    Parameters
    ----------
    P : numpy.ndarray
        Entrywise bound of the perturbation of ``A`` (non-negative, square).
    modes : tuple of NullMode
        The null modes, in the order :func:`deflate` removes them.

    Returns
    -------
    numpy.ndarray
        The bound in the deflated coordinates.
    """
    for m in modes:
        idx = _others(P.shape[0], m.index)
        P = P[np.ix_(idx, idx)] + np.outer(np.abs(m.vector[idx]), P[m.index, idx])
    return P


def deflate(A: np.ndarray, mode) -> np.ndarray:
    """``A[~k, ~k] − v[~k] A[k, ~k]`` for each null mode in turn: the spectrum of ``A`` without their zeros.

    With ``v_k = 1``, ``P = I + (v − e_k) e_kᵀ`` has ``P⁻¹ = I − (v − e_k) e_kᵀ``; ``A₀ = A − (A v) e_kᵀ`` has
    ``A₀ v = 0``, so column k of ``P⁻¹ A₀ P`` is zero and its other columns are those of ``P⁻¹ A``;
    deleting row and column k leaves this matrix.  ``A₀ − A`` is of the size of the residual ``A v`` (the
    data's rounding, :func:`verify_null_mode`).  A second mode is given in the coordinates left by the
    first (:func:`find_null_modes`).

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.
    mode : NullMode or sequence of NullMode
        Its null modes.

    Returns
    -------
    numpy.ndarray
        The deflated matrix (formed in double precision), one state fewer per mode.
    """
    for m in as_modes(mode):
        A = _deflate_one(A, m.vector, m.index)
    return A


def verify_null_mode(
    A: np.ndarray, C: np.ndarray, v: np.ndarray, eigenvalue: complex = 0j, index: int | None = None, *,
    zero_rows: bool = False, row_scale: np.ndarray | None = None,
) -> NullMode | None:
    """``v`` as a :class:`NullMode` of ``(A, C)`` when the rigorous row-relative residuals pass :data:`NULL_TOL`.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix (n × n).
    C : numpy.ndarray
        Output matrix (p × n) that must not see the mode.
    v : numpy.ndarray
        Candidate vector (normalized here so that its entry ``index`` is exactly 1).
    eigenvalue : complex
        The double-precision eigenvalue of the candidate, for the report.
    index : int, optional
        The entry to normalize (default: the largest in magnitude).
    zero_rows : bool
        Accept rows of ``A`` that are exactly zero (their residual is exactly 0).  By default such a row (a
        state whose derivative is 0) refuses every vector: no null mode is set aside through it.
    row_scale : numpy.ndarray, optional
        The rows' magnitudes the residual of ``A v`` is measured against (default ``Σⱼ|Aᵢⱼ|``; e.g. the rows
        of ``|I + A|`` when ``A`` is the increment of a transition matrix).

    Returns
    -------
    NullMode or None
    """
    v = np.asarray(v, dtype=float)
    if not v.size or not np.all(np.isfinite(v)):
        return None
    k = int(np.argmax(np.abs(v))) if index is None else int(index)
    if v[k] == 0:
        return None
    v = v / v[k]
    v[k] = 1.0
    worst = 0.0
    for M, scale in ((A, row_scale), (C, None)):
        if not M.size:
            continue
        res = _residual_upper(M, v)
        rows = (np.abs(M).sum(axis=1) if scale is None else scale) * float(np.max(np.abs(v)))
        if zero_rows:
            res = np.where(np.any(M != 0, axis=1), res, 0.0)
        if np.any(res > NULL_TOL * rows):
            return None
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(rows > 0, res / rows, 0.0)
        worst = max(worst, float(np.max(rel, initial=0.0)))
    return NullMode(vector=v, index=k, eigenvalue=complex(eigenvalue), residual=worst)


def _residual_upper(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """A rigorous upper bound of ``|M v|`` (componentwise): ``|fl(M v)| + γₙ₊₁ |M| |v|`` (Higham, Thm. 3.5),
    the magnitude term inflated for its own rounding."""
    n = M.shape[1]
    g = (n + 2) * _EPS / (1 - (n + 2) * _EPS)
    mag = (np.abs(M) @ np.abs(v)) * (1 + 2 * g)
    return np.nextafter(np.abs(M @ v) * (1 + _EPS) + g * mag, np.inf)


def _lift(v: np.ndarray, removed: list[int]) -> np.ndarray:
    """A vector of the deflated coordinates back in the original ones (zeros at the removed states)."""
    for k in reversed(removed):
        v = np.insert(v, k, 0.0)
    return v


@blas_pinned
def find_null_modes(A: np.ndarray, C: np.ndarray, mf: ModalForm | None = None, max_modes: int = 4) -> tuple:
    """The structural null modes of ``A`` invisible in ``C``: the common angle of a momentum-conserving network
    (and, e.g., an integrator of the environment that v cannot see).

    The real eigenvalues with ``|λ| ≤ NULL_BAND·max(1, ‖A‖₁)`` are the candidates, nearest 0 first; a
    candidate's eigenvector, with entries within each of :data:`SNAP_TOLS` of an integer snapped to it
    (θ = 1, θ̇ = 0), or else as computed, must pass :func:`verify_null_mode` (failing every eigenvector, the
    smallest singular vector is tried when an eigenvalue is within :data:`CHAIN_BAND`: the null vector of a
    Jordan block that rounding split); then ``A`` is deflated
    (:func:`deflate`) and the next is sought in what is left.  Each mode, lifted back to the original
    coordinates, must again be a null vector of ``A`` invisible in ``C`` (so that a Jordan chain at 0, whose
    second vector is not, is never set aside).  An empty tuple when there is no such mode or none can be proven.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix of the pre-existing network (eq. timepre).
    C : numpy.ndarray
        Its performance output matrix (z).
    mf : ModalForm, optional
        A modal form of ``A`` already computed.
    max_modes : int
        At most this many modes are set aside.

    Returns
    -------
    tuple of NullMode
        In the coordinates left by the previous ones.
    """
    A0 = np.asarray(A, dtype=float)
    C0 = np.asarray(C, dtype=float)
    if not A0.size:
        return ()
    scale = matrix_scale(A0)
    modes: list[NullMode] = []
    removed: list[int] = []
    Acur, Ccur, dec = A0, C0, eigendecomposition(A0, mf)
    while dec is not None and len(modes) < max_modes and Acur.shape[0]:
        lam, V, _ = dec
        cand = np.flatnonzero((np.abs(lam) <= NULL_BAND * scale) & (np.abs(lam.imag) <= NULL_BAND * scale))
        found = None
        for j in cand[np.argsort(np.abs(lam[cand]))]:
            v = V[:, j]
            v = (v / v[int(np.argmax(np.abs(v)))]).real
            tries = [np.where(np.abs(v - np.round(v)) <= tol, np.round(v), v) for tol in SNAP_TOLS] + [v]
            for w in tries:
                mode = verify_null_mode(Acur, Ccur, w, lam[j])
                if mode is not None and verify_null_mode(A0, C0, _lift(mode.vector, removed), lam[j],
                                                         index=_lift_index(mode.index, removed)) is not None:
                    found = mode
                    break
            if found is not None:
                break
        via_svd = False
        if found is None and lam.size and float(np.min(np.abs(lam))) <= CHAIN_BAND * scale:
            # a null vector in a (rounded) Jordan block: its eigenvectors are only √ε accurate, the smallest
            # singular vector is accurate to ε
            found = _svd_candidate(Acur, Ccur, A0, C0, removed, complex(lam[int(np.argmin(np.abs(lam)))]))
            via_svd = found is not None
        if found is None:
            break
        modes.append(found)
        removed.append(_lift_index(found.index, removed))
        Acur = _deflate_one(Acur, found.vector, found.index)
        Ccur = Ccur[:, _others(Ccur.shape[1], found.index)] if Ccur.size else Ccur[:, : Acur.shape[0]]
        dec = eigendecomposition(Acur, None) if cand.size > 1 or via_svd else None
    return tuple(modes)


def _svd_candidate(A: np.ndarray, C: np.ndarray, A0: np.ndarray, C0: np.ndarray, removed: list[int],
                   eigenvalue: complex) -> NullMode | None:
    """The smallest singular vector of ``A`` (balanced), snapped like an eigenvector, as a null mode candidate
    (proven on ``A`` and, lifted, on ``A0`` as in :func:`find_null_modes`)."""
    Ab, _, _, d = balanced(A)
    u = _near_null_vector(Ab)
    if u is None:
        return None
    u = u if d is None else u * d
    u = u / u[int(np.argmax(np.abs(u)))]
    for w in [np.where(np.abs(u - np.round(u)) <= tol, np.round(u), u) for tol in SNAP_TOLS] + [u]:
        mode = verify_null_mode(A, C, w, eigenvalue)
        if mode is not None and verify_null_mode(A0, C0, _lift(mode.vector, removed), eigenvalue,
                                                 index=_lift_index(mode.index, removed)) is not None:
            return mode
    return None


def _lift_index(k: int, removed: list[int]) -> int:
    """The original index of state ``k`` of the deflated coordinates."""
    for r in sorted(removed):
        if k >= r:
            k += 1
    return k


def find_null_mode(A: np.ndarray, C: np.ndarray, mf: ModalForm | None = None) -> NullMode | None:
    """The first of :func:`find_null_modes` (``None`` when there is none).

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    C : numpy.ndarray
        Output matrix (z).
    mf : ModalForm, optional
        A modal form of ``A`` already computed.

    Returns
    -------
    NullMode or None
    """
    modes = find_null_modes(A, C, mf, max_modes=1)
    return modes[0] if modes else None


@blas_pinned
def extended_null_modes(A: np.ndarray, C: np.ndarray, head, *, verify=None) -> tuple:
    """The null modes of a loop built around a network whose null modes ``head`` are proven (first states).

    For each mode in turn, candidates verified by :func:`verify_null_mode` on the (deflated) loop: the
    network's vector extended by zeros (a controller that cannot see the mode), then extended by the
    least-squares solution ``x_K`` of ``A [v; x_K] = 0`` (a controller that follows the mode, e.g. a
    retrofit controller's copy of the state), entries within each of :data:`SNAP_TOLS` of an integer
    snapped to it, then as solved.  Stops at the first mode that fails (the ones before it stay proven).

    Parameters
    ----------
    A : numpy.ndarray
        The loop's state matrix; its first states are the network's.
    C : numpy.ndarray
        The loop's performance output matrix (z).
    head : NullMode or sequence of NullMode
        The network's proven null modes (:func:`find_null_modes`).
    verify : callable, optional
        ``verify(A, C, v, h) -> NullMode or None`` proving candidate ``v`` of head mode ``h`` (default
        :func:`verify_null_mode` with ``h``'s eigenvalue and index).

    Returns
    -------
    tuple of NullMode
    """
    if verify is None:
        def verify(A, C, v, h):
            return verify_null_mode(A, C, v, h.eigenvalue, index=h.index)
    out: list[NullMode] = []
    for h in as_modes(head):
        n0, n = h.vector.size, A.shape[0]
        v0 = h.vector
        cands = [np.concatenate([v0, np.zeros(n - n0)])]
        if n > n0:
            try:
                xk = np.linalg.lstsq(A[:, n0:], -A[:, :n0] @ v0, rcond=None)[0]
            except np.linalg.LinAlgError:
                xk = None
            if xk is not None and np.all(np.isfinite(xk)):
                # snapped at growing distances: an ill-conditioned solve (a stiff controller) misses the
                # integer entries of a copied state by ~1e-8; every candidate is proven or refused alike
                cands += [np.concatenate([v0, np.where(np.abs(xk - np.round(xk)) <= tol, np.round(xk), xk)])
                          for tol in SNAP_TOLS]
                cands.append(np.concatenate([v0, xk]))
        mode = None
        for v in cands:
            mode = verify(A, C, v, h)
            if mode is not None:
                break
        if mode is None:
            break
        out.append(mode)
        A = _deflate_one(A, mode.vector, mode.index)
        C = C[:, _others(C.shape[1], mode.index)]
    return tuple(out)


def _near_null_vector(M: np.ndarray) -> np.ndarray | None:
    """The right singular vector of the smallest singular value of ``M`` with its rows normalized."""
    rows = np.abs(M).sum(axis=1)
    rows[rows == 0] = 1.0
    try:
        _, _, vt = np.linalg.svd(M / rows[:, None])
    except np.linalg.LinAlgError:
        return None
    u = vt[-1]
    return u if np.all(np.isfinite(u)) else None


#: Names that moved to :mod:`retrofit_control.linalg.zero_structure`, still importable from here (imported on first use:
#: that module imports this one; not in ``__all__``, documented there).
_MOVED = {name: "retrofit_control.linalg.zero_structure" for name in (
    "ZeroStructure",
    "singularity_bound",
    "zero_structure",
)}


__getattr__ = moved_names(__name__, _MOVED)  # PEP 562: the names first defined here


__all__ = [
    "NULL_BAND",
    "NULL_TOL",
    "CHAIN_BAND",
    "SNAP_TOLS",
    "ZERO_TOL",
    "NullMode",
    "as_modes",
    "deflate",
    "deflate_with_error",
    "deflated_bound",
    "deflated_modal_form",
    "eigendecomposition",
    "extended_null_modes",
    "find_null_mode",
    "find_null_modes",
    "verify_null_mode",
]
