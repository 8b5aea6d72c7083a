"""Three-valued stability verdicts: stable, unstable, or undecided with the reason; never a false "stable".

A verdict on a state matrix ``A`` is reached in two steps:

1. **Fast path** (double precision): the eigendecomposition ``A V ≈ V Λ`` (usually already computed for the
   norms) and Gerschgorin's theorem on the exact similarity ``V⁻¹ A V = Λ + V⁻¹ (A V − V Λ)``: every
   eigenvalue lies in a disk of radius ``rᵢ`` (a row sum of the residual in eigenvector coordinates, with
   the rounding bounded a priori, :func:`eigenvalue_radii`) around a computed one; a well-conditioned
   eigenvalue gets a small radius whatever the others.  All disks in the open left half plane: stable; a
   disk in the right half plane apart from every other disk: unstable (it holds exactly one eigenvalue);
   otherwise undecided.
2. **Certified path**, only for the matrices the fast path leaves undecided: Arb ball-arithmetic
   enclosures of the eigenvalues of the matrix as given (:mod:`retrofit_control.linalg.flint`), at
   escalating precision, and an exact rank test for an eigenvalue exactly at 0.  If that cannot decide
   either, the verdict is "undecided" with the reason.

No mode is dropped because an output cannot see it, with one exception proven from the structure: the
**null mode** of a momentum-conserving network (the common angle θ = 1, θ̇ = 0, eq. timesys with
zero ground springs), which z = θ̇ cannot see.  :func:`find_null_modes` accepts a vector ``v``
(``v_k = 1``) only when ``|A v|`` and ``|C v|`` are, row by row, below :data:`NULL_TOL` times the row's
magnitude (bounded rigorously with the a priori rounding error of the product): ``A`` is then within that
relative perturbation (the data's rounding) of ``A₀ = A − (A v) e_kᵀ``, which has ``v`` as an exact null
vector that z cannot see.  That mode is set aside and the rest of the spectrum of ``A₀``,
``A[~k, ~k] − v[~k] A[k, ~k]`` (:func:`deflate`), is judged as above.  Any other mode with ``Re λ ≥ 0``,
visible or not, makes the verdict "unstable".

The retrofit loop is judged block by block (Theorem 3.3, eq. sstzd): see
:func:`retrofit_control.analysis.cascade.cascade_verdict`.
"""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.modal import ModalForm, matrix_scale, modal_form
from retrofit_control.linalg.scaling import balanced

#: The three verdicts.
STATUSES = ("stable", "unstable", "undecided")
#: Row-relative residual under which a vector counts as a structural null vector (θ = 1, θ̇ = 0) of a
#: state matrix and as invisible in an output: ``|(A v)ᵢ| ≤ NULL_TOL · Σⱼ|Aᵢⱼ| · ‖v‖∞`` for every row.
NULL_TOL = 1e-12
#: Eigenvalues with ``|λ| ≤ NULL_BAND · max(1, ‖A‖₁)`` are the candidates for the null mode.
NULL_BAND = 1e-8

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class StabilityVerdict:
    """Internal stability of ``x' = A x``, three-valued (Theorem 3.3, Definition 2.1).

    Attributes
    ----------
    status : str
        ``"stable"``, ``"unstable"`` or ``"undecided"``.
    max_real : float
        Largest real part of the double-precision eigenvalues that were judged (``−inf`` when none).
    upper : float
        A verified upper bound of the largest real part (``nan`` when not stable; for "stable", < 0).
    reason : str
        How the verdict was reached (and, when undecided, why).
    certified : bool
        Decided (or left undecided) by the certified ball-arithmetic path.
    hidden : numpy.ndarray
        Eigenvalues set aside as the proven structural null mode (double-precision values).
    worst : complex
        A double-precision eigenvalue with real part ``max_real`` (nan when none).
    null_modes : tuple of NullMode
        The null modes set aside, with their vectors (for the deflation of a realization).
    """

    status: str
    max_real: float
    upper: float = float("nan")
    reason: str = ""
    certified: bool = False
    hidden: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    worst: complex = complex("nan")
    null_modes: tuple = ()

    @property
    def stable(self) -> bool:
        """True exactly when the status is ``"stable"``."""
        return self.status == "stable"

    def as_json(self) -> dict:
        """``{"verdict", "reason", "certified", "hidden_modes"}``, JSON-safe."""
        return {
            "verdict": self.status,
            "reason": self.reason,
            "certified": bool(self.certified),
            "hidden_modes": [[float(z.real), float(z.imag)] for z in np.atleast_1d(self.hidden)],
        }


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


# ---------------------------------------------------------------------------------------------------------
# statistics of the certified path (for ``retrofit bench``)

_STATS = {"fast": 0, "certified": 0, "certified_seconds": 0.0, "undecided": 0}


def certified_statistics() -> dict:
    """Counts since the last :func:`reset_statistics`: ``fast`` and ``certified`` verdicts, ``undecided`` ones,
    and the seconds spent in the certified path."""
    return dict(_STATS)


def reset_statistics() -> None:
    """Zero the counters of :func:`certified_statistics`."""
    for k in _STATS:
        _STATS[k] = 0 if k != "certified_seconds" else 0.0


# ---------------------------------------------------------------------------------------------------------
# fast path


def _eig(A: np.ndarray, mf: ModalForm | None):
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


def eigenvalue_radii(
    A: np.ndarray, lam: np.ndarray, V: np.ndarray, W: np.ndarray, extra: np.ndarray | None = None
) -> np.ndarray:
    """Radii ``rᵢ``: every eigenvalue of ``A + E`` (``|E| ≤ extra`` entrywise) lies in a disk ``|z − lamᵢ| ≤ rᵢ``.

    Gerschgorin's theorem on the exact similarity ``V⁻¹ (A + E) V = Λ + (I + E₁)⁻¹ W (R + E V)``, with
    ``R = A V − V Λ`` and ``E₁ = W V − I`` (``W``, the computed inverse of ``V``): ``rᵢ`` is the i-th absolute
    row sum of the second term, bounded with the rounding of the computed ``R``, ``W R`` and ``W V``
    (a priori, ``γ = 8 (n + 2) u``) and ``‖(I + E₁)⁻¹ − I‖∞ ≤ e / (1 − e)``, ``e ≥ ‖E₁‖∞``.  A union of disks
    apart from the others holds as many eigenvalues as disks.  ``inf`` everywhere when ``e ≥ 1/2``.

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix.
    lam : numpy.ndarray
        Computed eigenvalues.
    V : numpy.ndarray
        Computed right eigenvectors (columns).
    W : numpy.ndarray
        Computed inverse of ``V``.
    extra : numpy.ndarray, optional
        Entrywise bound of an error ``E`` already in ``A`` (e.g. of a matrix formed in floating point).

    Returns
    -------
    numpy.ndarray
        ``(n,)`` radii.
    """
    n = A.shape[0]
    if n == 0:
        return np.zeros(0)
    g = 8.0 * (n + 2) * _EPS
    aV, aW = np.abs(V), np.abs(W)
    one = np.ones(n)
    Vsum = aV @ one
    R = A @ V - V * lam[None, :]
    WR = W @ R
    aR = np.abs(R)
    # |ΔR| ≤ g (|A||V| + |V||Λ|); then |W|(|ΔR| + |E||V|) 1, and the rounding of W R
    dR = g * (np.abs(A) @ Vsum + aV @ np.abs(lam))
    if extra is not None:
        dR = dR + extra @ Vsum
    rows = np.abs(WR) @ one + aW @ dR + g * (aW @ (aR @ one))
    E1 = W @ V - np.eye(n)
    e = float(np.max(np.abs(E1) @ one + g * (aW @ Vsum)))
    if not (np.isfinite(e) and e < 0.5 and np.all(np.isfinite(rows))):
        return np.full(n, np.inf)
    return (rows + e / (1.0 - e) * float(np.max(rows))) * (1.0 + 1e-6)


@blas_pinned
def fast_verdict(A: np.ndarray, mf: ModalForm | None = None, *, extra: np.ndarray | None = None) -> StabilityVerdict:
    """The double-precision verdict with a verified radius per eigenvalue (:func:`eigenvalue_radii`).

    Stable when every disk lies in the open left half plane; unstable when a disk in the open right
    half plane is apart from every other disk (it holds exactly one eigenvalue); otherwise undecided.

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.
    mf : ModalForm, optional
        A modal form of ``A`` already computed (saves the eigendecomposition).
    extra : numpy.ndarray, optional
        Entrywise bound of an error already in ``A`` (see :func:`eigenvalue_radii`).

    Returns
    -------
    StabilityVerdict
        Status "undecided" when some disk touches the imaginary axis.
    """
    _STATS["fast"] += 1
    n = A.shape[0]
    if n == 0:
        return StabilityVerdict("stable", -np.inf, -np.inf, "no state")
    dec = _eig(A, mf)
    if dec is None:
        return StabilityVerdict("undecided", np.nan, reason="the eigendecomposition failed in double precision")
    lam, V, W = dec
    rho = eigenvalue_radii(A, lam, V, W, extra)
    re = lam.real
    i = int(np.argmax(re))
    mr, worst = float(re[i]), complex(lam[i])
    top = re + rho
    if np.all(top < 0):
        return StabilityVerdict("stable", mr, float(np.max(top)),
                                f"double-precision eigenvalues with verified radii ≤ {float(np.max(rho)):.2g}",
                                worst=worst)
    for j in np.flatnonzero(re - rho > 0):
        d = np.abs(lam - lam[j]) - rho - rho[j]
        d[j] = np.inf
        if np.all(d > 0):
            return StabilityVerdict(
                "unstable", mr, reason=f"eigenvalue {_fmt(lam[j])} (verified radius {rho[j]:.2g}) is in the right "
                "half plane", worst=worst)
    near = np.flatnonzero(np.abs(re) <= rho)
    rmax = float(np.max(rho[near])) if near.size else float(np.max(rho))
    return StabilityVerdict(
        "undecided", mr,
        reason=f"{max(near.size, 1)} eigenvalue(s) within their double-precision error radius (up to {rmax:.2g}) of "
        "the imaginary axis",
        worst=worst)


def _fmt(z: complex) -> str:
    return f"{z.real:.4g}{z.imag:+.4g}j"


# ---------------------------------------------------------------------------------------------------------
# certified path


def _as_modes(null_mode) -> tuple:
    if null_mode is None:
        return ()
    if isinstance(null_mode, NullMode):
        return (null_mode,)
    return tuple(null_mode)


def certified_verdict(A: np.ndarray, *, null_mode=None, scaling: np.ndarray | None = None) -> StabilityVerdict:
    """The verdict from verified eigenvalue enclosures (Arb, :func:`retrofit_control.linalg.flint.real_part_enclosures`).

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix (taken exactly as given).
    null_mode : NullMode or sequence of NullMode, optional
        Proven null modes of ``A`` (:func:`find_null_modes`): the enclosures are those of the deflated
        matrix (:func:`deflate`), formed in ball arithmetic.
    scaling : numpy.ndarray, optional
        With ``null_mode``: the balancing (powers of two) of the deflated matrix.

    Returns
    -------
    StabilityVerdict
        ``certified=True``; "undecided" (with the enclosure that straddles the axis) when no precision tried
        separates every eigenvalue from the imaginary axis.
    """
    from retrofit_control.linalg import flint as _flint  # python-flint is imported only when needed (0.1 s)

    t0 = time.perf_counter()
    _STATS["certified"] += 1
    modes = _as_modes(null_mode)
    try:
        enc = _flint.real_part_enclosures(A, null_vectors=[(m.vector, m.index) for m in modes],
                                          scaling=scaling if modes else None)
        hidden = np.array([m.eigenvalue for m in modes], dtype=complex)
        if enc is None:
            return StabilityVerdict("undecided", np.nan, reason="ball arithmetic could not enclose the eigenvalues",
                                    certified=True, hidden=hidden)
        if enc.upper.size == 0:
            return StabilityVerdict("stable", -np.inf, -np.inf, "no state besides the null modes", True, hidden)
        up = float(np.max(enc.upper))
        mid = float(np.max(0.5 * (enc.lower + enc.upper)))
        how = f"verified enclosures ({enc.method}, {enc.prec} bits)"
        if up < 0:
            return StabilityVerdict("stable", mid, up, f"{how}: every Re λ ≤ {up:.3g}", True, hidden)
        if np.any(enc.lower > 0):
            lo = float(np.max(enc.lower))
            return StabilityVerdict("unstable", mid, reason=f"{how}: an eigenvalue has Re λ ≥ {lo:.3g} > 0",
                                    certified=True, hidden=hidden)
        if np.any(enc.exact_zero) or enc.on_axis or (not modes and _flint.is_exactly_singular(A)):
            return StabilityVerdict("unstable", mid, reason=f"{how}: an eigenvalue is exactly on the imaginary axis "
                                    "(exact test: not asymptotically stable)", certified=True, hidden=hidden)
        k = int(np.argmax(enc.upper))
        return StabilityVerdict(
            "undecided", mid,
            reason=f"{how}: an eigenvalue's real part is only known to lie in [{enc.lower[k]:.3g}, {enc.upper[k]:.3g}], "
            "which contains 0 (it is on the imaginary axis within the matrix's rounding)",
            certified=True, hidden=hidden)
    finally:
        _STATS["certified_seconds"] += time.perf_counter() - t0


@blas_pinned
def judge(A: np.ndarray, mf: ModalForm | None = None, *, null_mode=None) -> StabilityVerdict:
    """Three-valued internal stability of ``x' = A x``: the fast path, the certified path where it cannot decide.

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.
    mf : ModalForm, optional
        A modal form of ``A`` already computed (ignored with ``null_mode``).
    null_mode : NullMode or sequence of NullMode, optional
        Proven structural null modes of ``A`` (:func:`find_null_modes`), set aside.

    Returns
    -------
    StabilityVerdict
    """
    A = np.asarray(A, dtype=float)
    modes = _as_modes(null_mode)
    hidden = np.array([m.eigenvalue for m in modes], dtype=complex)
    if not modes:
        Ab, _, _, d = balanced(A)  # an exact similarity (powers of two): same eigenvalues, better numerics
        v = fast_verdict(Ab, mf if d is None else None)
    else:
        Ad, err = _deflate_with_error(A, modes)
        Ab, _, _, d = balanced(Ad)
        if d is not None:
            err = err * (d[None, :] / d[:, None])
        v = fast_verdict(Ab, _deflated_modal_form(mf, A, modes) if d is None else None, extra=err)
    note = f"; {len(modes)} null mode(s) θ = 1 set aside (proven)" if modes else ""
    if v.status != "undecided":
        return StabilityVerdict(v.status, v.max_real, v.upper, v.reason + note, v.certified, hidden, v.worst, modes)
    c = certified_verdict(A if modes else Ab, null_mode=modes, scaling=d if modes else None)
    if c.status == "undecided":
        _STATS["undecided"] += 1
    reason = f"{c.reason} (the double-precision path: {v.reason}){note}"
    return StabilityVerdict(c.status, v.max_real if np.isfinite(v.max_real) else c.max_real, c.upper, reason, True,
                            hidden, v.worst, modes)


def _deflated_modal_form(mf: ModalForm | None, A: np.ndarray, modes: tuple) -> ModalForm | None:
    """A modal form of :func:`deflate` ``(A, modes)`` from one of ``A``, without a new eigendecomposition.

    For ``A vᵢ = λᵢ vᵢ`` (i other than the null mode's eigenvalue j), ``vᵢ[~k] − v[~k] vᵢ[k]`` is an
    eigenvector of the deflated matrix, and the rows ``W[~j, ~k]`` are its left eigenvectors up to ``wᵢ v``
    (≈ 0).  Approximations are harmless: :func:`eigenvalue_radii` measures the residual and ``W V − I`` of
    what it is given.  ``None`` (decompose afresh) when ``mf`` is absent or does not fit.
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


# ---------------------------------------------------------------------------------------------------------
# the structural null modes


def _deflate_one(A: np.ndarray, v: np.ndarray, k: int) -> np.ndarray:
    idx = _others(A.shape[0], k)
    return A[np.ix_(idx, idx)] - np.outer(v[idx], A[k, idx])


def _deflate_with_error(A: np.ndarray, modes: tuple) -> tuple[np.ndarray, np.ndarray]:
    """:func:`deflate` and an entrywise bound of its rounding (propagated through the steps)."""
    err = np.zeros_like(A)
    for m in modes:
        k, v = m.index, m.vector
        idx = _others(A.shape[0], k)
        av = np.abs(v[idx])
        err = (err[np.ix_(idx, idx)] + np.outer(av, err[k, idx])
               + 2 * _EPS * (np.abs(A[np.ix_(idx, idx)]) + np.outer(av, np.abs(A[k, idx]))))
        A = _deflate_one(A, v, k)
    return A, err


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
    for m in _as_modes(mode):
        A = _deflate_one(A, m.vector, m.index)
    return A


def verify_null_mode(
    A: np.ndarray, C: np.ndarray, v: np.ndarray, eigenvalue: complex = 0j, index: int | None = None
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
    for M in (A, C):
        if not M.size:
            continue
        res = _residual_upper(M, v)
        rows = np.abs(M).sum(axis=1) * float(np.max(np.abs(v)))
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
    candidate's eigenvector, with entries within 1e-9 of an integer snapped to it (θ = 1, θ̇ = 0), or else
    as computed, must pass :func:`verify_null_mode`; then ``A`` is deflated (:func:`deflate`) and the next is
    sought in what is left.  Each mode, lifted back to the original coordinates, must again be a null
    vector of ``A`` invisible in ``C`` (so that a Jordan chain at 0, whose second vector is not, is never set
    aside).  An empty tuple when there is no such mode or none can be proven.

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
    Acur, Ccur, dec = A0, C0, _eig(A0, mf)
    while dec is not None and len(modes) < max_modes and Acur.shape[0]:
        lam, V, _ = dec
        cand = np.flatnonzero((np.abs(lam) <= NULL_BAND * scale) & (np.abs(lam.imag) <= NULL_BAND * scale))
        found = None
        for j in cand[np.argsort(np.abs(lam[cand]))]:
            v = V[:, j]
            v = (v / v[int(np.argmax(np.abs(v)))]).real
            snapped = np.where(np.abs(v - np.round(v)) <= 1e-9, np.round(v), v)
            for w in (snapped, v):
                mode = verify_null_mode(Acur, Ccur, w, lam[j])
                if mode is not None and verify_null_mode(A0, C0, _lift(mode.vector, removed), lam[j],
                                                         index=_lift_index(mode.index, removed)) is not None:
                    found = mode
                    break
            if found is not None:
                break
        if found is None:
            break
        modes.append(found)
        removed.append(_lift_index(found.index, removed))
        Acur = _deflate_one(Acur, found.vector, found.index)
        Ccur = Ccur[:, _others(Ccur.shape[1], found.index)] if Ccur.size else Ccur[:, : Acur.shape[0]]
        dec = _eig(Acur, None) if cand.size > 1 else None
    return tuple(modes)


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
def extended_null_modes(A: np.ndarray, C: np.ndarray, head) -> tuple:
    """The null modes of a loop built around a network whose null modes ``head`` are proven (first states).

    For each mode in turn, candidates verified by :func:`verify_null_mode` on the (deflated) loop: the
    network's vector extended by zeros (a controller that cannot see the mode), then extended by the
    least-squares solution ``x_K`` of ``A [v; x_K] = 0`` (a controller that follows the mode, e.g. a
    retrofit controller's copy of the state), entries within 1e-9 of an integer snapped to it, then as
    solved.  Stops at the first mode that fails (the ones before it stay proven).

    Parameters
    ----------
    A : numpy.ndarray
        The loop's state matrix; its first states are the network's.
    C : numpy.ndarray
        The loop's performance output matrix (z).
    head : NullMode or sequence of NullMode
        The network's proven null modes (:func:`find_null_modes`).

    Returns
    -------
    tuple of NullMode
    """
    out: list[NullMode] = []
    for h in _as_modes(head):
        n0, n = h.vector.size, A.shape[0]
        v0 = h.vector
        cands = [np.concatenate([v0, np.zeros(n - n0)])]
        if n > n0:
            try:
                xk = np.linalg.lstsq(A[:, n0:], -A[:, :n0] @ v0, rcond=None)[0]
            except np.linalg.LinAlgError:
                xk = None
            if xk is not None and np.all(np.isfinite(xk)):
                snapped = np.where(np.abs(xk - np.round(xk)) <= 1e-9, np.round(xk), xk)
                cands += [np.concatenate([v0, snapped]), np.concatenate([v0, xk])]
        mode = None
        for v in cands:
            mode = verify_null_mode(A, C, v, h.eigenvalue, index=h.index)
            if mode is not None:
                break
        if mode is None:
            break
        out.append(mode)
        A = _deflate_one(A, mode.vector, mode.index)
        C = C[:, _others(C.shape[1], mode.index)]
    return tuple(out)


def combine(verdicts: list[StabilityVerdict], labels: list[str]) -> StabilityVerdict:
    """The verdict of a block triangular matrix from its diagonal blocks' (the spectrum is their union).

    Unstable when a block is; otherwise undecided when a block is; stable when every block is.  The null
    modes of the blocks are kept, each in its own block's coordinates.

    Parameters
    ----------
    verdicts : list of StabilityVerdict
        The blocks' verdicts.
    labels : list of str
        A name per block, for the reason.

    Returns
    -------
    StabilityVerdict
    """
    if not verdicts:
        return StabilityVerdict("stable", -np.inf, -np.inf, "no state")
    order = {"unstable": 0, "undecided": 1, "stable": 2}
    status = min((v.status for v in verdicts), key=order.__getitem__)
    mrs = [v.max_real for v in verdicts]
    i = int(np.nanargmax(mrs)) if not all(np.isnan(mrs)) else 0
    upper = max(v.upper for v in verdicts) if status == "stable" else np.nan
    reason = "; ".join(f"{lab}: {v.status} ({v.reason})" for lab, v in zip(labels, verdicts, strict=True))
    hidden = np.concatenate([np.atleast_1d(v.hidden) for v in verdicts]).astype(complex)
    modes = tuple(m for v in verdicts for m in v.null_modes)  # in the coordinates of their own blocks
    return StabilityVerdict(status, float(mrs[i]), float(upper), reason, any(v.certified for v in verdicts), hidden,
                            verdicts[i].worst, modes)


_CACHE: OrderedDict[tuple, tuple[np.ndarray, np.ndarray, StabilityVerdict, tuple]] = OrderedDict()
_CACHE_SIZE = 64


@blas_pinned
def network_verdict(A: np.ndarray, C: np.ndarray, mf: ModalForm | None = None) -> tuple[StabilityVerdict, tuple]:
    """Verdict of a pre-existing network (eq. timepre) with its proven null mode set aside, memoized per matrix.

    The pre-existing block of the retrofit cascade is the same for every design under one environment,
    so it is judged once (like :func:`retrofit_control.linalg.modal.cached_modal_form`).

    Parameters
    ----------
    A : numpy.ndarray
        The pre-existing network's state matrix.
    C : numpy.ndarray
        Its performance output matrix (z).
    mf : ModalForm, optional
        A modal form of ``A`` already computed.

    Returns
    -------
    (StabilityVerdict, tuple of NullMode)
        The verdict and the null modes set aside (:func:`find_null_modes`).
    """
    A = np.ascontiguousarray(A, dtype=float)
    C = np.ascontiguousarray(C, dtype=float)
    h = hashlib.blake2b(A.tobytes(), digest_size=16)
    h.update(C.tobytes())
    key = (A.shape, C.shape, h.digest())
    hit = _CACHE.get(key)
    if hit is not None and np.array_equal(hit[0], A) and np.array_equal(hit[1], C):
        _CACHE.move_to_end(key)
        return hit[2], hit[3]
    if mf is None:  # one eigendecomposition serves the null-mode search and the verdict
        mf = modal_form(A, max_condition=np.inf)
    mode = find_null_modes(A, C, mf)
    verdict = judge(A, mf, null_mode=mode)
    _CACHE[key] = (A.copy(), C.copy(), verdict, mode)
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return verdict, mode


def cached_judge(A: np.ndarray, mf: ModalForm | None = None) -> StabilityVerdict:
    """:func:`judge` of ``A`` (no mode set aside), memoized on its content.

    Used for the upstream block of the retrofit cascade (G⁺ with K̂), the same for every environment.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    mf : ModalForm, optional
        A modal form of ``A`` already computed.

    Returns
    -------
    StabilityVerdict
    """
    A = np.ascontiguousarray(A, dtype=float)
    key = ("judge", A.shape, hashlib.blake2b(A.tobytes(), digest_size=16).digest())
    hit = _CACHE.get(key)
    if hit is not None and np.array_equal(hit[0], A):
        _CACHE.move_to_end(key)
        return hit[2]
    verdict = judge(A, mf)
    _CACHE[key] = (A.copy(), None, verdict, ())
    if len(_CACHE) > _CACHE_SIZE:
        _CACHE.popitem(last=False)
    return verdict


def clear_cache(*, keep_networks: bool = False) -> None:
    """Empty the caches of :func:`network_verdict` and :func:`cached_judge`.

    Parameters
    ----------
    keep_networks : bool
        Keep the networks' verdicts (empty only that of :func:`cached_judge`; the benchmark times a new
        design under a known environment).
    """
    if not keep_networks:
        _CACHE.clear()
        return
    for key in [k for k in _CACHE if k[0] == "judge"]:
        del _CACHE[key]


__all__ = [
    "NULL_BAND",
    "NULL_TOL",
    "STATUSES",
    "NullMode",
    "StabilityVerdict",
    "eigenvalue_radii",
    "certified_statistics",
    "cached_judge",
    "certified_verdict",
    "clear_cache",
    "combine",
    "deflate",
    "fast_verdict",
    "extended_null_modes",
    "find_null_mode",
    "find_null_modes",
    "judge",
    "network_verdict",
    "reset_statistics",
    "verify_null_mode",
]
