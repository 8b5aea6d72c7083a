"""Verified linear algebra through python-flint (Arb ball arithmetic): the only module that imports flint.

Used by :mod:`retrofit_control.linalg.verdicts` where double precision cannot decide a stability verdict:

* :func:`real_part_enclosures` — rigorous enclosures of the real parts of the eigenvalues of a real
  matrix (the roots of its exact characteristic polynomial, or ``acb_mat.eig`` for large matrices,
  escalating the working precision), optionally of the matrix with structural null vectors deflated
  (the deflated matrix is formed exactly);
* :func:`residual_bound` — a rigorous componentwise upper bound of ``|A v|`` and of ``|A| |v|``;
* :func:`is_exactly_singular` — the exact rank test of a double matrix (its entries are rationals);
* :func:`eigenpair_residual` and :func:`deflation_coupling` — the residual of an approximate real eigenpair given
  to twice double precision, and the coupling it leaves after a Wielandt deflation, in ball arithmetic
  (:mod:`retrofit_control.linalg.isolated_mode`).

Every input double is converted exactly (a double is a dyadic rational), so the enclosures are those of
the matrix as given, not of a rounded copy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import flint
import numpy as np

#: Working precisions (bits) tried in turn by :func:`real_part_enclosures`.
PRECISIONS = (53, 128, 256, 512)
#: Largest matrix whose eigenvalues :func:`real_part_enclosures` encloses from the exact characteristic
#: polynomial (measured: 60 states in 0.05 s, 90 in 0.4 s; ``acb_mat.eig`` takes 0.4 s and 1.3 s).
EXACT_LIMIT = 120


@dataclass(frozen=True)
class Enclosures:
    """Rigorous enclosures of the real parts of a matrix's eigenvalues.

    Attributes
    ----------
    lower, upper : numpy.ndarray
        Outward-rounded bounds ``lower[i] ≤ Re λᵢ ≤ upper[i]`` (one entry per eigenvalue, with
        multiplicity; a cluster that could not be separated is repeated).
    exact_zero : numpy.ndarray
        Boolean mask: the enclosure is the exact point 0 (the eigenvalue is proven to be 0).
    prec : int
        The working precision (bits) that produced them.
    clustered : bool
        Some eigenvalues are multiple (or could only be enclosed as a cluster).
    method : str
        ``"exact characteristic polynomial"`` or ``"acb_mat.eig"``.
    on_axis : int
        Eigenvalues proven to lie exactly on the imaginary axis (exact polynomial arithmetic; 0 when not
        computed).
    """

    lower: np.ndarray
    upper: np.ndarray
    exact_zero: np.ndarray
    prec: int
    clustered: bool
    method: str = "acb_mat.eig"
    on_axis: int = 0


def _float_up(x) -> float:
    """The smallest double ≥ the exact arb point ``x`` (outward rounding)."""
    f = float(x)
    if not np.isfinite(f):
        return f
    while flint.arb(f) < x:
        f = float(np.nextafter(f, np.inf))
    return f


def _float_down(x) -> float:
    f = float(x)
    if not np.isfinite(f):
        return f
    while flint.arb(f) > x:
        f = float(np.nextafter(f, -np.inf))
    return f


def _arb_matrix(A: np.ndarray):
    return flint.arb_mat([[float(a) for a in row] for row in np.asarray(A, dtype=float)])


def _q(x: float):
    return flint.fmpq(*float(x).as_integer_ratio())


def _exact_deflated(A: np.ndarray, modes):
    """The deflations ``M ← M[~k, ~k] − v[~k] M[k, ~k]`` for each ``(v, k)`` of ``modes`` in turn, in exact
    rational arithmetic (see :func:`retrofit_control.linalg.verdicts.deflate`)."""
    M = [[_q(a) for a in row] for row in np.asarray(A, dtype=float)]
    for v, k in modes:
        n = len(M)
        idx = [i for i in range(n) if i != k]
        rowk = M[k]
        M = [[M[i][j] - _q(v[i]) * rowk[j] for j in idx] for i in idx]
    return M


def _ball_deflated(A: np.ndarray, modes, scaling: np.ndarray | None = None):
    """The same deflations in ball arithmetic; then ``diag(scaling)⁻¹ M diag(scaling)``."""
    M = _arb_matrix(A)
    for v, k in modes:
        n = M.nrows()
        idx = [i for i in range(n) if i != k]
        D = flint.arb_mat(n - 1, n - 1)
        for a, i in enumerate(idx):
            vi = flint.arb(float(v[i]))
            for b, j in enumerate(idx):
                D[a, b] = M[i, j] - vi * M[k, j]
        M = D
    if scaling is not None:  # powers of two: exact
        n = M.nrows()
        for a in range(n):
            for b in range(n):
                M[a, b] *= flint.arb(float(scaling[b])) / flint.arb(float(scaling[a]))
    return M


def _decided(enc: Enclosures) -> bool:
    return bool(np.all((enc.upper < 0) | (enc.lower > 0) | enc.exact_zero))


def imaginary_axis_roots(poly) -> int:
    """How many roots (with multiplicity) the integer polynomial ``p`` has exactly on the imaginary axis.

    ``p(jy) = R(y) + j I(y)`` with real polynomials R, I; ``jy₀`` (y₀ real) is a root of multiplicity m
    exactly when ``(y − y₀)^m`` divides both, i.e. ``gcd(R, I)``, whose real roots (isolated by
    ``complex_roots``, returned with an exactly zero imaginary part) are counted.

    Parameters
    ----------
    poly : flint.fmpz_poly
        The polynomial.

    Returns
    -------
    int
    """
    c = [int(x) for x in poly.coeffs()]
    R = [c[k] * (-1) ** (k // 2) if k % 2 == 0 else 0 for k in range(len(c))]
    imag = [c[k] * (-1) ** ((k - 1) // 2) if k % 2 == 1 else 0 for k in range(len(c))]
    h = flint.fmpz_poly(R).gcd(flint.fmpz_poly(imag))
    if h.degree() <= 0:
        return 0
    return sum(int(m) for z, m in h.complex_roots() if z.imag.is_exact() and z.imag.is_zero())


def _from_roots(roots, prec: int, clustered: bool) -> Enclosures | None:
    re = []
    for z, mult in roots:
        re += [z.real] * int(mult)
        clustered = clustered or int(mult) > 1
    if not all(r.is_finite() for r in re):
        return None
    lower = np.array([_float_down(r.lower()) for r in re])
    upper = np.array([_float_up(r.upper()) for r in re])
    zero = np.array([r.is_exact() and r.is_zero() for r in re], dtype=bool)
    return Enclosures(lower, upper, zero, prec, clustered)


def real_part_enclosures(
    A: np.ndarray,
    *,
    null_vectors=(),
    scaling: np.ndarray | None = None,
    precisions=PRECISIONS,
    exact_limit: int | None = None,
) -> Enclosures | None:
    """Rigorous enclosures of ``Re λ`` for every eigenvalue of ``A`` (or of its deflation), or ``None``.

    Up to ``exact_limit`` states: the exact characteristic polynomial of the matrix read as rationals
    (``fmpq_mat.charpoly``) and its roots isolated with multiplicities (``fmpz_poly.complex_roots``), so
    multiple eigenvalues and Jordan blocks are enclosed and an eigenvalue exactly 0 (or exactly on the axis)
    is recognised as such.  Beyond: Arb's ``acb_mat.eig`` (isolation, then ``multiple=True`` for clusters).
    The working precision escalates until every enclosure excludes 0 (or is exactly 0); else the tightest
    found is returned.

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix (converted exactly).
    null_vectors : sequence of (numpy.ndarray, int)
        Pairs ``(v, k)`` with ``v[k] == 1``, applied in turn: the enclosures are then those of the deflated
        matrix, ``M[~k, ~k] − v[~k] M[k, ~k]`` after each (the spectrum of ``M − (M v) e_kᵀ`` without the
        zero of ``v``), formed exactly (or in ball arithmetic beyond ``exact_limit``).
    scaling : numpy.ndarray, optional
        A diagonal similarity (powers of two, exact) applied to the (deflated) matrix in the ball-arithmetic
        branch, ``diag(scaling)⁻¹ M diag(scaling)`` (its balancing).
    precisions : sequence of int
        Working precisions (bits) to try.
    exact_limit : int, optional
        Largest size handled by the exact characteristic polynomial (default :data:`EXACT_LIMIT`).

    Returns
    -------
    Enclosures or None
        ``None`` when no precision gives finite enclosures.
    """
    A = np.asarray(A, dtype=float)
    modes = [(np.asarray(v, float), int(k)) for v, k in null_vectors]
    n = A.shape[0] - len(modes)
    if n <= 0:
        return Enclosures(np.zeros(0), np.zeros(0), np.zeros(0, bool), precisions[0], False)
    best = None
    if exact_limit is None:
        exact_limit = EXACT_LIMIT
    if n <= exact_limit:
        poly = flint.fmpq_mat(_exact_deflated(A, modes)).charpoly().numer()
        for prec in (*precisions, 4 * precisions[-1]):
            with flint.ctx.workprec(prec):
                enc = _from_roots(poly.complex_roots(), prec, False)
            if enc is None:
                continue
            enc = dataclasses.replace(enc, method="exact characteristic polynomial")
            best = enc
            if _decided(enc):
                return enc
            axis = imaginary_axis_roots(poly)
            if axis:  # an eigenvalue exactly on the imaginary axis: no precision will separate it
                return dataclasses.replace(enc, on_axis=axis)
        return best
    for prec in precisions:
        with flint.ctx.workprec(prec):
            C = flint.acb_mat(_ball_deflated(A, modes, scaling))
            clustered = False
            try:
                E = C.eig()
            except ValueError:
                clustered = True
                try:
                    E = C.eig(multiple=True)
                except ValueError:
                    continue
            enc = _from_roots([(e, 1) for e in E], prec, clustered)  # method: acb_mat.eig
        if enc is None:
            continue
        best = enc
        if _decided(enc):
            return enc
    return best


def residual_bound(A: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous upper bounds of ``|A v|`` and of ``|A| |v|``, componentwise (exact inputs, ball arithmetic).

    Parameters
    ----------
    A : numpy.ndarray
        Real matrix (p × n).
    v : numpy.ndarray
        Real vector (n).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Upper bounds of ``|(A v)ᵢ|`` and of ``Σⱼ |Aᵢⱼ| |vⱼ|``.
    """
    A = np.asarray(A, dtype=float)
    v = np.asarray(v, dtype=float)
    if A.size == 0:
        return np.zeros(A.shape[0]), np.zeros(A.shape[0])
    with flint.ctx.workprec(128):
        M = _arb_matrix(A)
        x = flint.arb_mat([[float(t)] for t in v])
        r = M * x
        res = np.array([_float_up(abs(r[i, 0]).upper()) for i in range(A.shape[0])])
    mag = np.abs(A) @ np.abs(v)
    mag = np.nextafter(mag * (1 + 4 * A.shape[1] * np.finfo(float).eps), np.inf)  # a bound of the rounded sum
    return res, mag


def _pair_residual(A, x_hi, x_lo, lam_hi: float, lam_lo: float):
    """``r = A x − λ x`` as a ball column, ``x = x_hi + x_lo`` and ``λ = lam_hi + lam_lo`` exactly, and ``x``
    (``A`` a double matrix, or the ``arb_mat`` of one: :func:`arb_matrix`, exact whatever the precision)."""
    M = A if isinstance(A, flint.arb_mat) else _arb_matrix(A)
    x = [flint.arb(float(a)) + flint.arb(float(b)) for a, b in zip(x_hi, x_lo, strict=True)]
    X = flint.arb_mat([[t] for t in x])
    lam = flint.arb(float(lam_hi)) + flint.arb(float(lam_lo))
    return M * X - X * lam, x, lam


def eigenpair_residual(A, x_hi: np.ndarray, x_lo: np.ndarray, lam_hi: float, lam_lo: float,
                       *, prec: int = 192) -> np.ndarray:  # fmt: skip
    """The residual ``A x − λ x`` of an approximate eigenpair given as sums of doubles, rounded to double.

    ``x = x_hi + x_lo`` and ``λ = lam_hi + lam_lo`` are taken exactly; the residual is computed in ball
    arithmetic at ``prec`` bits and its midpoints returned (for a Newton step in double precision; not a bound).

    Parameters
    ----------
    A : numpy.ndarray or flint.arb_mat
        Real square matrix (exact), or its :func:`arb_matrix` (built once by a caller that needs several residuals).
    x_hi, x_lo : numpy.ndarray
        The vector, as the sum of two doubles per entry.
    lam_hi, lam_lo : float
        The eigenvalue, as the sum of two doubles.
    prec : int
        Working precision (bits).

    Returns
    -------
    numpy.ndarray
    """
    with flint.ctx.workprec(int(prec)):
        R, _, _ = _pair_residual(A, x_hi, x_lo, lam_hi, lam_lo)
        return np.array([float(R[i, 0].mid()) for i in range(R.nrows())])


def deflation_coupling(A, x_hi: np.ndarray, x_lo: np.ndarray, lam_hi: float, lam_lo: float, k: int,
                       *, prec: int = 192) -> tuple[np.ndarray, float, float]:  # fmt: skip
    """What a Wielandt deflation of ``A`` by the real vector ``x`` (``x_k = 1``) leaves outside its block triangle.

    With ``T = I + (x − e_k) e_kᵀ`` and ``r = A x − λ x``, column k of ``T⁻¹ A T`` is ``λ e_k + T⁻¹ r``: the diagonal
    entry ``a = λ + r_k`` and below it ``c_i = r_i − x_i r_k`` (``i ≠ k``); the other columns are exactly those of
    the deflated matrix (:mod:`retrofit_control.linalg.isolated_mode`).  Computed in ball arithmetic from the exact
    inputs.

    Parameters
    ----------
    A : numpy.ndarray or flint.arb_mat
        Real square matrix (exact), or its :func:`arb_matrix`.
    x_hi, x_lo : numpy.ndarray
        The vector (``x_hi[k] = 1``, ``x_lo[k] = 0``), as the sum of two doubles per entry.
    lam_hi, lam_lo : float
        The eigenvalue, as the sum of two doubles.
    k : int
        The pivot.
    prec : int
        Working precision (bits).

    Returns
    -------
    (numpy.ndarray, float, float)
        Upper bounds of ``|c_i|`` (``n − 1`` entries, k left out), and ``a_lower ≤ a ≤ a_upper``.
    """
    with flint.ctx.workprec(int(prec)):
        R, x, lam = _pair_residual(A, x_hi, x_lo, lam_hi, lam_lo)
        rk = R[k, 0]
        c = np.array([_float_up(abs(R[i, 0] - x[i] * rk).upper()) for i in range(R.nrows()) if i != k])
        a = lam + rk
        return c, _float_down(a.lower()), _float_up(a.upper())


def is_exactly_singular(A: np.ndarray) -> bool:
    """True when the double matrix ``A``, read as exact rationals, is singular (exact rank by fmpq_mat).

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix.

    Returns
    -------
    bool
    """
    A = np.asarray(A, dtype=float)
    if A.size == 0:
        return False
    M = flint.fmpq_mat([[flint.fmpq(*float(a).as_integer_ratio()) for a in row] for row in A])
    return int(M.rank()) < A.shape[0]


def working_precision(prec: int):
    """A context in which Arb works at ``prec`` bits (``flint.ctx.workprec``), e.g. for
    :func:`retrofit_control.linalg.schur.zoh_loop_ball`.

    Parameters
    ----------
    prec : int
        Bits.
    """
    return flint.ctx.workprec(int(prec))


def arb_matrix(A: np.ndarray):
    """The double matrix ``A`` as an exact ``flint.arb_mat`` (every double is a dyadic rational).

    Parameters
    ----------
    A : numpy.ndarray
        Real matrix.

    Returns
    -------
    flint.arb_mat
    """
    return _arb_matrix(A)


def arb_bounds(M) -> tuple[np.ndarray, np.ndarray]:
    """Doubles ``lower ≤ x ≤ upper`` for every entry ``x`` of a ball matrix (outward rounded).

    Parameters
    ----------
    M : flint.arb_mat
        The ball matrix.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``lower`` and ``upper``, ``M.nrows() × M.ncols()``.
    """
    p, q = M.nrows(), M.ncols()
    lo, hi = np.empty((p, q)), np.empty((p, q))
    for i in range(p):
        for j in range(q):
            lo[i, j] = _float_down(M[i, j].lower())
            hi[i, j] = _float_up(M[i, j].upper())
    return lo, hi


def exponential_bounds(A: np.ndarray, t: float = 1.0, *, prec: int = 128,
                       minus_identity: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Rigorous doubles ``lower ≤ e^{At} ≤ upper`` (entrywise) from Arb's ``arb_mat.exp`` (``A t`` formed in ball
    arithmetic, the data taken as exact).

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix.
    t : float
        The time.
    prec : int
        Working precision (bits).
    minus_identity : bool
        Enclose ``e^{At} − I`` instead (the identity subtracted in ball arithmetic).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    with flint.ctx.workprec(prec):
        E = (_arb_matrix(A) * flint.arb(float(t))).exp()
        if minus_identity:
            for i in range(n):
                E[i, i] = E[i, i] - 1
        return arb_bounds(E)


__all__ = [
    "EXACT_LIMIT",
    "PRECISIONS",
    "Enclosures",
    "arb_bounds",
    "arb_matrix",
    "deflation_coupling",
    "eigenpair_residual",
    "exponential_bounds",
    "working_precision",
    "imaginary_axis_roots",
    "is_exactly_singular",
    "real_part_enclosures",
    "residual_bound",
]
