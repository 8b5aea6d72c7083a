"""The matrix exponential of a zero-order hold with a proven entrywise error bound, in double precision.

:func:`zoh_exponential` computes ``P = e^{At} − I`` and ``Ψ = ∫₀ᵗ e^{As} ds`` (the blocks of the exponential
of the augmented matrix ``[[A, I], [0, 0]] t``, Franklin, Powell & Workman 1998, eq. 4.58) by scaling and
squaring of a Taylor polynomial, and carries beside them matrices ``E_P``, ``E_Ψ`` with

    abs(P̃ − P) ≤ E_P,   abs(Ψ̃ − Ψ) ≤ E_Ψ   (entrywise),

``P``, ``Ψ`` the exact values for the matrix ``A`` and the time ``t`` as given (doubles, exact rationals).  The
bound is an a-priori rounding-error analysis, proven for IEEE double precision with rounding to nearest and
any order of summation inside the matrix products (the BLAS's): a product of inner dimension ``k`` is off by at
most ``γ_k abs(X) abs(Y)`` with ``γ_k = k u / (1 − k u)``, u = 2⁻⁵³ (Higham, *Accuracy and Stability of
Numerical Algorithms*, 2nd ed., 2002, §3.5), and by ``k`` times the smallest normal number where it may underflow.
Every bound matrix is itself computed in floating point from non-negative terms and inflated for its own rounding.

1. **Scaling**: ``C̃ = fl(A · h)``, ``h = t 2^{−s}`` with ``s`` the least such that
   ``min(‖C‖₁, ‖C‖∞) ≤`` :data:`THETA`; ``abs(C̃ − C) ≤ u abs(C̃)`` (no entry may be near underflow: else the
   bound is ``inf``).
2. **Taylor** (Horner's rule for ``φ₁(C) = Σ_{k=0}^m C^k / (k+1)!``): ``S ← I + C S / j`` for j = m+1, …, 2, with
   the error recursion ``e ← (1 + u) abs(C̃) (e + (γ_{n+3} + u) abs(S̃)) / j + γ_{n+3} I``
   (the rounding of this step, the scaling's and the propagated error; the factor ``abs(C)/j`` contracts it),
   then the remainder ``Σ_{k>m} abs(C)^k / (k+1)!`` bounded entrywise by the smaller of a row bound
   ``(abs(C)^{m+1} 1)_a / ((m+2)! (1 − ‖C‖∞/(m+3)))`` and the matching column bound.  ``m`` is the least
   degree whose remainder is below 2⁻⁶⁰ in norm.  Then ``P₀ = C̃ S̃`` (``e^C − I = C φ₁(C)``) and
   ``Ψ₀ = h S̃``.
3. **Squaring**, ``s`` times: ``P ← 2P + P²`` (``e^{2C} − I`` without the cancellation of ``X² − I``) and
   ``Ψ ← 2Ψ + P Ψ`` (``∫₀^{2τ} = (I + e^{Aτ}) ∫₀^τ``), with

       E_P ← γ_{n+1} (2 abs(P̃) + abs(P̃) abs(P̃)) + abs(X̃) E_P + E_P (abs(X̃) + E_P),
       E_Ψ ← γ_{n+1} (2 abs(Ψ̃) + abs(P̃) abs(Ψ̃)) + (abs(X̃) + I) E_Ψ + E_P (abs(Ψ̃) + E_Ψ),

   ``X̃ = I + P̃`` (from ``X̃² − X² = X̃ D + D X̃ − D²``, ``D = X̃ − X``): four products of n × 2n per squaring,
   the cost of one squaring of the 2n × 2n augmented matrix.

Truncation follows Higham, "The scaling and squaring method for the matrix exponential revisited", SIAM J.
Matrix Anal. Appl. 26 (2005) 1179–1193 (the remainder of the scaled series), the squaring recurrences the
augmented exponential of Van Loan, "Computing integrals involving the matrix exponential", IEEE TAC 23 (1978)
395–404.  Arb's ``arb_mat_exp`` (Johansson, the certified path of :mod:`retrofit_control.linalg.schur`)
cross-checks the enclosure in the tests.

:func:`bounded_product` and :func:`bounded_sum` carry such bounds through the products and sums that assemble
a sampled-data loop (:func:`retrofit_control.analysis.sampled.sampled_loop`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Scaling target: the scaled matrix has ``min(‖C‖₁, ‖C‖∞) ≤ THETA``.
THETA = 0.5
#: The Taylor remainder (in norm, relative) is pushed below this.
TRUNCATION = 2.0**-60
#: Largest Taylor degree tried.
MAX_DEGREE = 30

_U = 2.0**-53
_TINY = 2.0**-1022  # the smallest normal number: an upper bound of the absolute error of a product that underflows


def _gamma(k: int) -> float:
    """``γ_k = k u / (1 − k u)`` (Higham 2002, Lemma 3.1)."""
    return k * _U / (1.0 - k * _U)


def _up(X: np.ndarray, k: int) -> np.ndarray:
    """A rigorous upper bound of a non-negative expression whose floating-point value ``X`` was formed with at
    most ``k`` roundings on every path (``X ≥ (1 − γ_k)`` × the exact value, less ``k`` underflows)."""
    return X * (1.0 + 2.0 * _gamma(k + 2)) + (k + 2) * _TINY


def _finite_or_inf(E: np.ndarray) -> np.ndarray:
    return E if np.all(np.isfinite(E)) else np.full(E.shape, np.inf)


@dataclass(frozen=True)
class ZohExponential:
    """``e^{At} − I`` and ``∫₀ᵗ e^{As} ds`` with proven entrywise error bounds (:func:`zoh_exponential`).

    Attributes
    ----------
    increment : numpy.ndarray
        ``P̃ ≈ e^{At} − I``.
    integral : numpy.ndarray
        ``Ψ̃ ≈ ∫₀ᵗ e^{As} ds`` (times ``B`` when given).
    increment_error : numpy.ndarray
        ``E_P ≥ abs(P̃ − (e^{At} − I))`` entrywise (``inf`` where nothing is proven).
    integral_error : numpy.ndarray
        ``E_Ψ ≥ abs(Ψ̃ − ∫₀ᵗ e^{As} ds)`` entrywise.
    squarings : int
        ``s``.
    degree : int
        ``m`` (Taylor degree of ``φ₁``).
    """

    increment: np.ndarray
    integral: np.ndarray
    increment_error: np.ndarray
    integral_error: np.ndarray
    squarings: int
    degree: int


def _degree(c: float) -> int:
    """The least ``m`` with ``c^{m+1} / ((m+2)! (1 − c/(m+3))) ≤ TRUNCATION``."""
    for m in range(1, MAX_DEGREE + 1):
        if c < m + 3 and c ** (m + 1) / (math.factorial(m + 2) * (1.0 - c / (m + 3))) <= TRUNCATION:
            return m
    return MAX_DEGREE


def _tail(Cabs: np.ndarray, m: int) -> np.ndarray:
    """Entrywise bound of ``Σ_{k>m} abs(C)^k / (k+1)!`` for ``abs(C) ≤ Cabs``: the smaller of the row and column
    bounds (module docstring, step 2)."""
    n = Cabs.shape[0]
    k = (m + 1) * (n + 2)
    r = np.ones(n)
    q = np.ones(n)
    for _ in range(m + 1):
        r = Cabs @ r
        q = q @ Cabs
    r, q = _up(r, k), _up(q, k)
    f = float(math.factorial(m + 2))
    c_inf = float(_up(np.array(np.max(Cabs.sum(axis=1))), n)[()])
    c_one = float(_up(np.array(np.max(Cabs.sum(axis=0))), n)[()])
    R = np.full((n, n), np.inf)
    with np.errstate(all="ignore"):
        if c_inf < m + 3:
            R = np.minimum(R, r[:, None] * (1.0 / (f * (1.0 - c_inf / (m + 3)))))
        if c_one < m + 3:
            R = np.minimum(R, q[None, :] * (1.0 / (f * (1.0 - c_one / (m + 3)))))
    return _up(R, 6)


def zoh_exponential(A: np.ndarray, t: float, B: np.ndarray | None = None) -> ZohExponential:
    """``e^{At} − I`` and ``∫₀ᵗ e^{As} ds`` (or ``∫₀ᵗ e^{As} ds B``) with proven entrywise error bounds (module
    docstring).

    With ``B`` the squaring carries ``Γ = Ψ B`` itself (``Γ ← 2Γ + P Γ``, the same bound with ``Γ`` for ``Ψ``):
    cheaper for a few columns, and tighter than ``Ψ``'s bound times ``abs(B)``.

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix (taken as exact).
    t : float
        The time (e.g. the sample time Ts; taken as exact).
    B : numpy.ndarray, optional
        An n × m matrix (taken as exact): the integral returned is then ``Ψ B``.

    Returns
    -------
    ZohExponential
        The bounds are ``inf`` where nothing could be proven (an entry of ``A t`` near underflow, an overflow).
    """
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    t = float(t)
    eye = np.eye(n)
    if n == 0:
        z = np.zeros((0, 0))
        zb = z if B is None else np.zeros((0, np.shape(B)[1]))
        return ZohExponential(z, zb, z, zb, 0, 0)
    absA = np.abs(A)
    norm = min(float(absA.sum(axis=0).max()), float(absA.sum(axis=1).max())) * abs(t)
    s = 0
    if np.isfinite(norm) and norm > THETA:
        s = int(math.ceil(math.log2(norm / THETA)))
        while math.ldexp(norm, -s) * (1 + 4 * n * _U) > THETA:
            s += 1
    h = math.ldexp(t, -s)
    C = A * h
    Cabs = _up(np.abs(C), 1)  # abs(C) ≤ (1 + u) abs(C̃): the scaling's rounding
    near_underflow = (not np.isfinite(norm) or (h != 0 and abs(h) < 2.0**-1000)
                      or bool(np.any((A != 0) & (np.abs(C) < 2.0**-960))))
    c = math.ldexp(norm, -s) * (1 + 4 * n * _U)
    m = _degree(c)
    g = _gamma(n + 3)
    # Horner's rule for φ₁(C) = Σ C^k/(k+1)!, with its error e (module docstring, step 2)
    S = eye.copy()
    e = np.zeros((n, n))
    with np.errstate(all="ignore"):
        for j in range(m + 1, 1, -1):
            e = _up(Cabs @ (e + (g + _U) * np.abs(S)) / j + g * eye, n + 5)
            S = eye + (C @ S) / j
        e = e + _tail(Cabs, m)
        P = C @ S
        EP = _up(Cabs @ (e + (_gamma(n) + _U) * np.abs(S)), n + 3)
        G = h * S
        EG = _up(abs(h) * (e + _U * np.abs(S)), 3)
        if B is not None:
            G, EG = bounded_product(G, EG, np.asarray(B, dtype=float))
        g1 = _gamma(n + 1)
        for _ in range(s):
            aP, aG = np.abs(P), np.abs(G)
            aX = _up(np.abs(P + eye), 1)
            prod = P @ np.hstack([P, G])
            rnd = aP @ np.hstack([aP, aG])
            prop = aX @ np.hstack([EP, EG])
            cross = EP @ np.hstack([aX + EP, aG + EG])
            EP = _up(g1 * (2 * aP + rnd[:, :n]) + prop[:, :n] + cross[:, :n], n + 6)
            EG = _up(g1 * (2 * aG + rnd[:, n:]) + prop[:, n:] + EG + cross[:, n:], n + 7)
            P = 2 * P + prod[:, :n]
            G = 2 * G + prod[:, n:]
    EP, EG = _finite_or_inf(EP), _finite_or_inf(EG)
    if near_underflow or not (np.all(np.isfinite(P)) and np.all(np.isfinite(G))):
        EP, EG = np.full(P.shape, np.inf), np.full(G.shape, np.inf)
    return ZohExponential(P, G, EP, EG, s, m)


def bounded_product(X: np.ndarray, EX: np.ndarray | None, Y: np.ndarray, EY: np.ndarray | None = None):
    """``Z = fl(X Y)`` and ``E_Z ≥ abs(Z − X* Y*)`` for exact ``X*``, ``Y*`` within ``EX``, ``EY`` of ``X``, ``Y``.

    ``Z − X* Y* = (Z − X Y) + X (Y − Y*) + (X − X*) Y*``, so ``E_Z = abs(X) (γ_k abs(Y) + EY) + EX (abs(Y) + EY)``
    (k the inner dimension; Higham 2002, §3.5), inflated for its own rounding.

    Parameters
    ----------
    X : numpy.ndarray
        Left factor (p × k).
    EX : numpy.ndarray or None
        Entrywise bound of its error (``None``: exact).
    Y : numpy.ndarray
        Right factor (k × q).
    EY : numpy.ndarray, optional
        Entrywise bound of its error (``None``: exact).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    k = X.shape[1]
    Z = X @ Y
    aY = np.abs(Y)
    with np.errstate(all="ignore"):
        inner = _gamma(k) * aY + (0.0 if EY is None else EY)
        E = np.abs(X) @ inner
        if EX is not None:
            E = E + EX @ (aY if EY is None else aY + EY)
        E = _up(E + k * _TINY, k + 3)
    return Z, _finite_or_inf(E)


def bounded_sum(X: np.ndarray, EX: np.ndarray | None, Y: np.ndarray, EY: np.ndarray | None = None):
    """``Z = fl(X + Y)`` and ``E_Z = EX + EY + u abs(Z)`` (inflated): ``E_Z ≥ abs(Z − (X* + Y*))``.

    Parameters
    ----------
    X : numpy.ndarray
        First term.
    EX : numpy.ndarray or None
        Entrywise bound of its error (``None``: exact).
    Y : numpy.ndarray
        Second term (same shape).
    EY : numpy.ndarray, optional
        Entrywise bound of its error (``None``: exact).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    Z = X + Y
    with np.errstate(all="ignore"):
        E = 2 * _U * np.abs(Z)
        for B in (EX, EY):
            if B is not None:
                E = E + B
        E = _up(E, 3)
    return Z, _finite_or_inf(E)


__all__ = ["MAX_DEGREE", "THETA", "TRUNCATION", "ZohExponential", "bounded_product", "bounded_sum",
           "zoh_exponential"]
