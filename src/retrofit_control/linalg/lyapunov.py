"""A verified Lyapunov certificate of (in)stability: a large matrix with nearly defective eigenvalues decided in
double precision, with every rounding bounded.

The eigenvalue path of :func:`retrofit_control.linalg.verdicts.judge` puts a disk around each computed
eigenvalue in eigenvector coordinates; a cluster of nearly defective eigenvalues (a lead-lag with two equal time
constants, eigenvector condition above 1e12) makes every disk infinite, and Arb's enclosure of the whole
spectrum is then the only way left, far too slow beyond a few hundred states.  A Lyapunov function does not see
the eigenvectors: for a Hurwitz ``A`` the solution of ``Aᵀ P + P A = −I`` is ``P = ∫₀^∞ e^{Aᵀt} e^{At} dt``, whose
size is set by the transient growth of ``e^{At}``, not by the eigenvector condition (a Jordan block at −a has
``‖P‖`` about ``1/a²``).

The certificate (Lyapunov's theorem; with the inertia theorem of Ostrowski and Schneider for the unstable side):
``P`` symmetric, ``Q = −(Aᵀ P + P A)``.

* ``Q ≻ 0`` and ``P ≻ 0``: ``A`` is Hurwitz, and every eigenvalue has ``Re λ ≤ −λ_min(Q) / (2 λ_max(P))``
  (``x* Q x = −2 Re λ x* P x`` for ``A x = λ x``);
* ``Q ≻ 0`` and ``xᵀ P x < 0`` for some ``x``: ``A`` has an eigenvalue with ``Re λ > 0`` (no eigenvalue on
  the axis, where ``x* Q x = 0``, and a Hurwitz ``A`` would give ``P = ∫ e^{Aᵀt} Q e^{At} dt ≻ 0``);
* anything else: no certificate (the caller goes on to its next path; never "stable").

``P`` is solved in double precision (Bartels–Stewart, ``scipy.linalg.solve_continuous_lyapunov``) and
symmetrized exactly; then only inequalities are checked, each with its rounding bounded a priori
(``|fl(X Y) − X Y| ≤ γ |X| |Y|``, γ = 8 (n + 2) u as in
:func:`~retrofit_control.linalg.verdicts.eigenvalue_radii`; N. J. Higham, *Accuracy and Stability of Numerical
Algorithms*, 2nd ed., SIAM 2002, Theorem 3.5).  A lower bound of the smallest eigenvalue of a symmetric ``M``
comes from the residual of a floating-point Cholesky factor ``R`` of ``M − s I``: ``M − s I = Rᵀ R − Δ`` with
``Rᵀ R ⪰ 0``, so ``λ_min(M) ≥ s − ‖Δ‖₂``, ``Δ`` bounded entrywise (the factor itself need not be accurate; cf.
S. M. Rump, "Verification of positive definiteness", *BIT* 46, 2006).  The certificate holds for every
``A + E`` with ``|E| ≤ extra`` entrywise (``‖E P + P E‖₂ ≤ 2 ‖ |P| |E| ‖₂``), so a matrix formed in floating
point with a known error bound (a deflation) is judged as the exact one.

The stability of the pre-existing network (Definition 2.1 of the paper) is what it decides, for the grids whose
eigenvalue disks cannot (WECC 179, 498 states: about 4 s here, where the ball-arithmetic enclosure did not finish
in 15 CPU-minutes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Smallest matrix for which :func:`retrofit_control.linalg.verdicts.judge` tries the certificate before Arb's
#: enclosures: one more than :data:`retrofit_control.linalg.flint.EXACT_LIMIT` (below it the exact characteristic
#: polynomial decides in under a second, and its verdicts are kept as they were).
LYAPUNOV_MIN_STATES = 121

_EPS = float(np.finfo(float).eps)
_SAFETY = 1.0 + 1e-6


@dataclass(frozen=True)
class LyapunovCertificate:
    """What :func:`lyapunov_certificate` proved.

    Attributes
    ----------
    status : str or None
        ``"stable"``, ``"unstable"`` or ``None`` (no certificate).
    upper : float
        For "stable": a verified upper bound (< 0) of the largest real part; else ``nan``.
    q_lower : float
        A verified lower bound of ``λ_min(Q)`` over every ``A + E`` considered (``−inf`` when none).
    zero_free : bool
        The certificate also holds with the ``probe`` perturbation added (every such matrix is then nonsingular).
    reason : str
        What was proven, or why nothing was.
    p_upper : float
        For "stable": a verified upper bound of ``λ_max(P) = ‖P‖₂`` (the ``‖P‖∞`` bound); else ``nan``.
    q_lower_probe : float
        With ``probe``: a verified lower bound of ``λ_min(Q)`` over every ``A + E`` with the probe perturbation
        added as well (``−inf`` without it).
    """

    status: str | None
    upper: float = float("nan")
    q_lower: float = -np.inf
    zero_free: bool = False
    reason: str = ""
    p_upper: float = float("nan")
    q_lower_probe: float = -np.inf


def _two_norm_bound(B: np.ndarray) -> float:
    """An upper bound of ``‖B‖₂`` for an entrywise nonnegative ``B`` (``√(‖B‖₁ ‖B‖∞)``, the sums rounded up)."""
    if B.size == 0:
        return 0.0
    n = max(B.shape)
    grow = 1.0 + 2.0 * (n + 2) * _EPS
    one, inf = float(np.max(B.sum(axis=0))) * grow, float(np.max(B.sum(axis=1))) * grow
    return float(np.sqrt(one * inf)) * _SAFETY


def min_eigenvalue_lower(M: np.ndarray) -> float:
    """A verified lower bound of the smallest eigenvalue of the symmetric double matrix ``M`` (``−inf`` when the
    computation fails).

    ``s`` is 0.9 (else 0.5) times the smallest eigenvalue computed in double precision (1.1 or 1.5 times it when that
    is negative),
    ``R`` the floating-point Cholesky factor of ``M − s I``; ``λ_min(M) ≥ s − ‖Δ‖₂`` for the exact
    ``Δ = Rᵀ R − (M − s I)``, bounded entrywise by the computed residual and the a priori rounding of
    ``Rᵀ R`` and of the shift (module docstring).

    Parameters
    ----------
    M : numpy.ndarray
        Real symmetric matrix (taken as exact; only its upper triangle is read by the factorization, so it must
        be exactly symmetric).

    Returns
    -------
    float
    """
    M = np.asarray(M, dtype=float)
    n = M.shape[0]
    if n == 0:
        return np.inf
    if not np.all(np.isfinite(M)):
        return -np.inf
    try:
        lam = float(np.linalg.eigvalsh(M)[0])
    except np.linalg.LinAlgError:
        return -np.inf
    scale = float(np.max(np.abs(M)))
    g = 8.0 * (n + 2) * _EPS
    for f in (0.9, 0.5):  # a shift below λ_min, so that M − s I is positive definite
        s = f * lam if lam > 0 else (2.0 - f) * lam - 1e-3 * scale
        S = M - s * np.eye(n)  # |S − (M − s I)| ≤ u |S| on the diagonal
        try:
            R = np.linalg.cholesky(S).T  # S = Rᵀ R, upper triangular R
            break
        except np.linalg.LinAlgError:
            continue
    else:
        return -np.inf
    aR = np.abs(R)
    D = R.T @ R - S  # the computed residual
    bound = np.abs(D) * (1.0 + g) + g * (aR.T @ aR) + g * np.diag(np.abs(np.diag(S)))
    if not np.all(np.isfinite(bound)):
        return -np.inf
    return float(np.nextafter(s - _two_norm_bound(bound), -np.inf))  # fl(s − b) is within half an ulp of s − b


def lyapunov_certificate(
    A: np.ndarray, *, extra: np.ndarray | None = None, probe: tuple[np.ndarray, np.ndarray] | None = None
) -> LyapunovCertificate:
    """A verified Lyapunov certificate that every ``A + E``, ``|E| ≤ extra``, is Hurwitz, or has an eigenvalue with
    ``Re λ > 0`` (module docstring); ``status=None`` when neither could be proven.

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix (taken as exact).
    extra : numpy.ndarray, optional
        Entrywise bound of an error already in ``A`` (e.g. of a deflation formed in floating point).
    probe : (numpy.ndarray, numpy.ndarray), optional
        ``(u, w)``, nonnegative: ``zero_free`` tells whether the certificate also holds for every further error
        ``|E| ≤ u wᵀ`` (the perturbations of the structural-zero check,
        :func:`retrofit_control.linalg.verdicts._zero_probe`).

    Returns
    -------
    LyapunovCertificate

    Examples
    --------
    >>> import numpy as np
    >>> jordan = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -1.0]])
    >>> lyapunov_certificate(jordan).status, lyapunov_certificate(-jordan).status
    ('stable', 'unstable')
    """
    import scipy.linalg

    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n == 0:
        return LyapunovCertificate("stable", -np.inf, np.inf, True, "no state")
    if not np.all(np.isfinite(A)):
        return LyapunovCertificate(None, reason="the matrix has entries that are not finite")
    try:
        P0 = scipy.linalg.solve_continuous_lyapunov(A.T, -np.eye(n))
    except (np.linalg.LinAlgError, ValueError) as exc:
        return LyapunovCertificate(None, reason=f"the Lyapunov equation could not be solved ({exc})")
    if not np.all(np.isfinite(P0)):
        return LyapunovCertificate(None, reason="the Lyapunov equation has no finite solution in double precision")
    P = 0.5 * (P0 + P0.T)  # exactly symmetric (fl(a + b) = fl(b + a))
    g = 8.0 * (n + 2) * _EPS
    aP, aA = np.abs(P), np.abs(A)
    X = P @ A
    Q = -(X + X.T)  # exactly symmetric; Q_exact = Qt + e, |e| ≤ γ (|P||A| + (|P||A|)ᵀ) + u |Q|
    PA = aP @ aA
    q_err = _two_norm_bound(g * (PA + PA.T) + g * np.abs(Q))
    e_err = 2.0 * _two_norm_bound(aP @ extra) if extra is not None else 0.0
    q_low = float(np.nextafter(np.nextafter(min_eigenvalue_lower(Q) - q_err, -np.inf) - e_err, -np.inf))
    if not q_low > 0:
        size = float(np.max(aP.sum(axis=1)))
        return LyapunovCertificate(None, q_lower=q_low, reason=f"−(AᵀP + PA) is not proven positive definite (its "
                                   f"smallest eigenvalue only known to be ≥ {q_low:.3g}; ‖P‖∞ ≈ {size:.3g})")
    zero_free, q_probe = False, -np.inf
    if probe is not None:
        u, w = (np.asarray(t, dtype=float) for t in probe)
        p_err = 2.0 * float(np.linalg.norm(aP @ u)) * float(np.linalg.norm(w)) * _SAFETY ** 2
        q_probe = float(np.nextafter(q_low - p_err, -np.inf))
        zero_free = bool(q_probe > 0)
    p_low = min_eigenvalue_lower(P)
    if p_low > 0:
        p_high = float(np.max(aP.sum(axis=1))) * (1.0 + 2.0 * (n + 2) * _EPS) * _SAFETY  # ≥ ‖P‖∞ ≥ λ_max(P)
        upper = -q_low / (2.0 * p_high) / _SAFETY  # rounded towards 0: still an upper bound
        return LyapunovCertificate("stable", upper, q_low, zero_free, p_upper=p_high, q_lower_probe=q_probe,
                                   reason="verified Lyapunov certificate: AᵀP + PA ≺ 0 (λ_min of −(AᵀP + PA) ≥ "
                                   f"{q_low:.3g}) with P ≻ 0 (λ_min(P) ≥ {p_low:.3g}, ‖P‖∞ ≤ {p_high:.3g}): every Re λ ≤ "
                                   f"{upper:.3g}")
    lam, vec = np.linalg.eigh(P)
    x = vec[:, 0]
    ax = np.abs(x)
    t = float(x @ (P @ x))
    t_err = (g * float(ax @ (aP @ ax)) + abs(t) * g) * _SAFETY
    if lam[0] < 0 and t + t_err < 0:
        return LyapunovCertificate("unstable", q_lower=q_low, zero_free=zero_free,
                                   reason=f"verified Lyapunov certificate: AᵀP + PA ≺ 0 (λ_min of −(AᵀP + PA) ≥ "
                                   f"{q_low:.3g}) with xᵀPx ≤ {t + t_err:.3g} < 0 for some x: an eigenvalue has Re λ > 0 "
                                   "(inertia theorem)")
    return LyapunovCertificate(None, q_lower=q_low, reason="AᵀP + PA ≺ 0 is proven, but neither P ≻ 0 nor an x with "
                               "xᵀPx < 0 could be")


__all__ = ["LYAPUNOV_MIN_STATES", "LyapunovCertificate", "lyapunov_certificate", "min_eigenvalue_lower"]
