"""Three-valued stability verdicts: stable, unstable, or undecided with the reason; never a false "stable".

A verdict on a state matrix ``A`` is reached in two steps:

1. **Fast path** (double precision): the eigendecomposition ``A V ≈ V Λ`` (usually already computed for the
   norms) and Gerschgorin's theorem on the exact similarity ``V⁻¹ A V = Λ + V⁻¹ (A V − V Λ)``: every
   eigenvalue lies in a disk of radius ``rᵢ`` (a row sum of the residual in eigenvector coordinates, with
   the rounding bounded a priori, :func:`eigenvalue_radii`) around a computed one; a well-conditioned
   eigenvalue gets a small radius whatever the others.  All disks in the open left half plane: stable; a
   disk in the right half plane apart from every other disk: unstable (it holds exactly one eigenvalue);
   otherwise undecided.
2. **Lyapunov certificate**, for a matrix of :data:`~retrofit_control.linalg.lyapunov.LYAPUNOV_MIN_STATES` states
   or more that the fast path leaves undecided (nearly defective eigenvalues make every disk infinite):
   ``Aᵀ P + P A = −I`` solved in double precision, ``P ≻ 0`` and ``Aᵀ P + P A ≺ 0`` (or ``xᵀ P x < 0``: unstable)
   verified with every rounding bounded (:mod:`retrofit_control.linalg.lyapunov`); where it fails, one real
   eigenvalue very near the axis is separated (:mod:`retrofit_control.linalg.isolated_mode`); else on to step 3.
3. **Certified path**, only for the matrices the fast path leaves undecided: Arb ball-arithmetic
   enclosures of the eigenvalues of the matrix as given (:mod:`retrofit_control.linalg.flint`), at
   escalating precision, and an exact rank test for an eigenvalue exactly at 0.  If that cannot decide
   either, the verdict is "undecided" with the reason.

No mode is dropped because an output cannot see it, with one exception proven from the structure: the
**null mode** of a momentum-conserving network (the common angle θ = 1, θ̇ = 0), which z = θ̇ cannot see,
found and proven by :mod:`retrofit_control.linalg.null_modes` and set aside exactly (the rest of the spectrum
is judged as above).  Any other mode with ``Re λ ≥ 0``, visible or not, makes the verdict "unstable".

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
from retrofit_control.linalg.isolated_mode import isolated_mode_certificate
from retrofit_control.linalg.lyapunov import LYAPUNOV_MIN_STATES, lyapunov_certificate
from retrofit_control.linalg.modal import ModalForm, matrix_scale, modal_form
from retrofit_control.linalg.null_modes import (
    NULL_BAND,
    NULL_TOL,
    NullMode,
    _deflate_with_bounds,
    as_modes,
    deflate,
    deflated_modal_form,
    eigendecomposition,
    extended_null_modes,
    find_null_mode,
    find_null_modes,
    verify_null_mode,
)
from retrofit_control.linalg.scaling import balanced
from retrofit_control.linalg.zero_structure import zero_structure

#: The three verdicts.
STATUSES = ("stable", "unstable", "undecided")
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
        Decided (or left undecided) beyond the double-precision disks: by the verified Lyapunov certificate or the
        certified ball-arithmetic path.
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


# ---------------------------------------------------------------------------------------------------------
# statistics of the certified path (for ``retrofit bench``)

_STATS = {"fast": 0, "certified": 0, "certified_seconds": 0.0, "undecided": 0, "lyapunov": 0, "isolated": 0}


def certified_statistics() -> dict:
    """Counts since the last :func:`reset_statistics`: ``fast`` and ``certified`` verdicts, ``undecided`` ones,
    the seconds in the certified path, the Lyapunov and isolated-mode certificates tried (``lyapunov``, ``isolated``)."""
    return dict(_STATS)


def reset_statistics() -> None:
    """Zero the counters of :func:`certified_statistics`."""
    for k in _STATS:
        _STATS[k] = 0 if k != "certified_seconds" else 0.0


# ---------------------------------------------------------------------------------------------------------
# fast path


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
    return _radii(A, lam, V, W, extra)[0]


def _radii(A, lam, V, W, extra=None, probe=None) -> tuple[np.ndarray, np.ndarray | None]:
    """:func:`eigenvalue_radii`, and with ``probe = (u, w)`` also the radii for ``extra`` plus every further
    error ``|E| ≤ u wᵀ`` (a rank-one entrywise bound, u, w ≥ 0), from the same products (two more
    matrix-vector products)."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0), (None if probe is None else np.zeros(0))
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
        return np.full(n, np.inf), (None if probe is None else np.full(n, np.inf))
    rho = (rows + e / (1.0 - e) * float(np.max(rows))) * (1.0 + 1e-6)
    if probe is None:
        return rho, None
    u, w = probe
    rows_p = rows + (aW @ u) * float(w @ Vsum)  # |W| (u wᵀ) |V| 1
    if not np.all(np.isfinite(rows_p)):
        return rho, np.full(n, np.inf)
    return rho, (rows_p + e / (1.0 - e) * float(np.max(rows_p))) * (1.0 + 1e-6)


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
    return _fast_verdict(A, mf, extra)[0]


def _fast_verdict(A: np.ndarray, mf: ModalForm | None = None, extra: np.ndarray | None = None,
                  probe: tuple | None = None) -> tuple[StabilityVerdict, bool, tuple | None]:
    """:func:`fast_verdict`, whether 0 is proven to be an eigenvalue of no ``A + E`` with ``|E| ≤ extra + u wᵀ``
    (``probe = (u, w)``: every disk of those radii excludes 0; ``False`` without ``probe``), and ``(λ, V, V⁻¹)``."""
    _STATS["fast"] += 1
    n = A.shape[0]
    if n == 0:
        return StabilityVerdict("stable", -np.inf, -np.inf, "no state"), probe is not None, None
    dec = eigendecomposition(A, mf)
    if dec is None:
        return StabilityVerdict("undecided", np.nan, reason="the eigendecomposition failed in double precision"), False, None
    lam, V, W = dec
    rho, rho_p = _radii(A, lam, V, W, extra, probe)
    zero_free = rho_p is not None and bool(np.all(np.abs(lam) * (1.0 - 1e-9) > rho_p))
    return _disk_verdict(lam, rho), zero_free, dec


def _disk_verdict(lam: np.ndarray, rho: np.ndarray) -> StabilityVerdict:
    """The verdict of :func:`fast_verdict` from the eigenvalues and their verified radii."""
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


#: Largest matrix (besides the proven null modes) whose spectrum :func:`certified_verdict` encloses in Arb; beyond
#: it "undecided" at once.  ``acb_mat.eig``: 1.8, 6.2, 15 s of CPU at 120, 180, 250 states (about n³), > 11 min at 544.
BALL_LIMIT = 400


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
        separates every eigenvalue from the imaginary axis, or without trying above :data:`BALL_LIMIT` states.
    """
    t0 = time.perf_counter()
    _STATS["certified"] += 1
    modes = as_modes(null_mode)
    n = A.shape[0] - len(modes)
    if n > BALL_LIMIT:  # not tried: the whole-spectrum enclosure would take hours (decided by the size, not a clock)
        return StabilityVerdict(
            "undecided", np.nan,
            reason=f"{n} states: the verified enclosure of the whole spectrum is tried up to {BALL_LIMIT} (Arb's "
            "acb_mat.eig costs about n³ at every precision; over 11 CPU-minutes at 544 states), and the "
            "double-precision disks and the Lyapunov certificate could not decide",
            certified=True, hidden=np.array([m.eigenvalue for m in modes], dtype=complex))  # fmt: skip
    from retrofit_control.linalg import flint as _flint  # python-flint is imported only when needed (0.1 s)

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

    From :data:`~retrofit_control.linalg.lyapunov.LYAPUNOV_MIN_STATES` states on, the verified Lyapunov certificate
    (:func:`~retrofit_control.linalg.lyapunov.lyapunov_certificate`, of the same balanced, deflated matrix and error
    bound as the fast path) is tried between the two, then the isolated-mode certificate
    (:func:`~retrofit_control.linalg.isolated_mode.isolated_mode_certificate`); where neither proves anything the
    certified path runs as before.

    Then the structural-zero check (:func:`~retrofit_control.linalg.zero_structure.zero_structure`: is 0 an
    eigenvalue within the data's rounding?), except where the fast path has decided and its verified disks, widened
    to every perturbation that check considers, all exclude 0 (:func:`_zero_probe`): no structural zero can be
    proven there, so the check could only keep the verdict.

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
    modes = as_modes(null_mode)
    hidden = np.array([m.eigenvalue for m in modes], dtype=complex)
    if not modes:
        Ab, _, _, d = balanced(A)  # an exact similarity (powers of two): same eigenvalues, better numerics
        err, probe = None, _zero_probe(np.abs(A), d)
        v, zero_free, dec = _fast_verdict(Ab, mf if d is None else None, probe=probe)
    else:
        Ad, err, mag = _deflate_with_bounds(A, modes)  # deflate_with_error's matrix and bound, and the data's size
        Ab, _, _, d = balanced(Ad)
        if d is not None:
            err = err * (d[None, :] / d[:, None])
        probe = _zero_probe(mag, d)
        v, zero_free, dec = _fast_verdict(Ab, deflated_modal_form(mf, A, modes) if d is None else None, extra=err,
                                          probe=probe)
    note = f"; {len(modes)} null mode(s) θ = 1 set aside (proven)" if modes else ""
    decided = v.status != "undecided"
    lc = None
    if not decided and Ab.shape[0] >= LYAPUNOV_MIN_STATES:  # before Arb's enclosures, too slow at this size
        lc = lyapunov_certificate(Ab, extra=err, probe=probe)
        _STATS["lyapunov"] += 1
        if lc.status is None:  # one real eigenvalue near the axis: separate it (isolated_mode)
            lc = isolated_mode_certificate(Ab, extra=err, probe=probe, eigenpairs=None if dec is None else dec[:2])
            _STATS["isolated"] += 1
    if decided:
        out = StabilityVerdict(v.status, v.max_real, v.upper, v.reason + note, v.certified, hidden, v.worst, modes)
    elif lc is not None and lc.status is not None:
        decided, zero_free = True, lc.zero_free
        out = StabilityVerdict(lc.status, v.max_real, lc.upper, f"{lc.reason} (the double-precision path: {v.reason})"
                               f"{note}", True, hidden, v.worst, modes)
    else:
        c = certified_verdict(A if modes else Ab, null_mode=modes, scaling=d if modes else None)
        reason = f"{c.reason} (the double-precision path: {v.reason}){note}"
        out = StabilityVerdict(c.status, v.max_real if np.isfinite(v.max_real) else c.max_real, c.upper, reason, True,
                               hidden, v.worst, modes)
    if not (zero_free and decided):  # else 0 is proven far from the judged spectrum (_zero_probe)
        out = _structural_zero_check(A, modes, out)
    if out.status == "undecided":
        _STATS["undecided"] += 1
    return out


#: The probe of :func:`_zero_probe`, in units of :data:`NULL_TOL` (twice it: beyond the rounding of the rows' sums
#: that :func:`verify_null_mode` measures its residuals against).
ZERO_PROBE = 2.0


def _zero_probe(mag: np.ndarray, d: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``(u, w)``: the rank-one entrywise bound ``u wᵀ`` of every perturbation the structural-zero check of the judged
    (deflated, then balanced by ``d``) matrix ``D`` considers.

    ``P = ZERO_PROBE · NULL_TOL · r 1ᵀ`` with ``r`` the row sums of ``mag`` (``|A|`` carried through the deflation,
    ``mag ≥ |D|``), in the balanced coordinates ``P[i, j] d[j] / d[i]``.  ``P`` dominates both perturbations of
    :func:`~retrofit_control.linalg.zero_structure.zero_structure`: the relative change ``ZERO_TOL · mag`` of its
    nonsingularity proof (``ZERO_TOL`` ≤ ``NULL_TOL`` / 10) and, by Oettli–Prager, every vector its null-vector proof
    can accept (``|D x| ≤ NULL_TOL · rowsums(|D|) · ‖x‖∞`` row by row makes ``D − (D x) e_kᵀ / x_k`` singular, a change
    of column k by at most ``NULL_TOL · r``).  When the verified disks of ``D + E`` for ``|E| ≤ err + P`` all exclude 0
    (:func:`_fast_verdict`), ``D`` is proven nonsingular under every change the check tries, and no structural zero
    (no Jordan chain at 0, no zero not set aside) can be proven: the check would return the verdict unchanged, or
    undecided only because its own Collatz–Wielandt bound was looser than the disks, and it is skipped.
    """
    r = ZERO_PROBE * NULL_TOL * mag.sum(axis=1)
    if d is None:
        return r, np.ones(mag.shape[0])
    return r / d, d


def _structural_zero_check(A: np.ndarray, modes: tuple, v: StabilityVerdict) -> StabilityVerdict:
    """``v`` unless 0 may be an eigenvalue of what was judged (:func:`zero_structure`): a verdict that a residue
    of rounding could have decided (stable, undecided, or unstable by a real part of rounding size) is
    re-decided structurally — unstable for a proven Jordan chain at 0 or a zero not set aside; a stable
    verdict becomes undecided when neither that nor nonsingularity is proven (an unstable one stays)."""
    if v.status == "unstable" and v.max_real > NULL_BAND * max(1.0, matrix_scale(A)):
        return v
    z = zero_structure(A, modes)
    if z.status == "nonsingular" or (v.status == "unstable" and not z.structural_zero):
        return v  # an instability proven on the matrix as given is kept
    if z.structural_zero:
        return StabilityVerdict("unstable", v.max_real, reason=f"structural zero: {z.reason} (the eigenvalues: {v.status}, "
                                f"{v.reason})", certified=v.certified, hidden=v.hidden, worst=v.worst,
                                null_modes=v.null_modes)
    return StabilityVerdict("undecided", v.max_real, reason=f"{z.reason} (the eigenvalues: {v.status}, {v.reason})",
                            certified=v.certified, hidden=v.hidden, worst=v.worst, null_modes=v.null_modes)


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
    "BALL_LIMIT",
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
