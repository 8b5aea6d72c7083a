"""A certified H∞ norm from a modal form: partial fractions and a branch-and-bound over frequency.

A realization with a diagonalizable state matrix ``A = V Λ V⁻¹`` (a
:class:`~retrofit_control.linalg.modal.ModalForm`) has the partial-fraction form::

    G(s) = D + Σᵢ Rᵢ / (s − λᵢ),      Rᵢ = (C vᵢ)(wᵢᵀ B)  (rank one),

where ``vᵢ`` is a column of ``V`` and ``wᵢᵀ`` a row of ``V⁻¹``.  From it :func:`modal_hinf_norm` computes
‖G‖∞ by a branch-and-bound over frequency intervals: on ``[a, b]`` the linear interpolation of ``G(jω)``
between the end points is within::

    (ω − a)(b − ω) Σᵢ ‖Rᵢ‖ / (|ja − λᵢ| |jb − λᵢ| dᵢ),      dᵢ = min over ω ∈ [a, b] of |jω − λᵢ|,

of ``G(jω)`` (the interpolation error of ``1/(jω − λ)``), and σ̄ is convex, so::

    max over [a, b] of σ̄(G(jω)) ≤ max(σ̄(G(ja)), σ̄(G(jb))) + h² Σᵢ ‖Rᵢ‖ / (|ja − λᵢ| |jb − λᵢ| dᵢ)

with ``h = (b − a)/2``.  Intervals are bisected until every upper bound is within ``rtol`` of the largest
gain seen, which is then the norm: a lower bound attained at a frequency, certified from above.  The bound
is second order in ``h``, so the number of live intervals stays small near a sharp resonance.

Everything here returns ``None`` where it cannot vouch for the result cheaply (clustered marginal modes, a
flat gain, an exhausted budget); :func:`retrofit_control.linalg.norms.hinf_norm` then falls back to SLICOT
AB13DD.  The names are also importable from :mod:`retrofit_control.linalg.modal`, where they were first.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import ModalForm

#: Relative accuracy of :func:`modal_hinf_norm` (upper bound ≤ (1 + rtol) × attained gain).
RTOL = 1e-9
#: Largest estimated effect of the eigendecomposition's rounding on the norm (relative) that
#: :func:`modal_hinf_norm` accepts: Σᵢ κᵢ ε ‖A‖₁ ‖Rᵢ‖ / Re(λᵢ)² ≤ MODAL_ACCURACY × norm.  Measured: a slow pole
#: with κ = 3.4e3 moved a norm by 2.2e-6, as this estimate predicts; such a case falls back to AB13DD.  The
#: paper's loops estimate ≤ 2e-9 (the −ε regularization poles next to ‖A‖₁ ≈ 3.7e3).
MODAL_ACCURACY = 1e-7
#: Where that estimate is exceeded and the realization is given, the modal response must match a linear
#: solve to ``MODAL_CHECK`` × norm at the peak and at the dominant modes' resonances.
MODAL_CHECK = 1e-9
#: Above this largest eigenvalue condition number the modal result is always compared with a linear solve
#: on the realization (``A`` given; at the peak and at the dominant modes' resonances, to MODAL_CHECK), even
#: when the estimate above passes: that estimate covers the eigenvalues' perturbation, not the residues',
#: whose left eigenvectors W = V⁻¹ lose about log₁₀ κ digits.  The paper's loops have κ ≤ 4.2e3 (α = 0.01,
#: 8-state model) and skip the check; random α = 0.01 loops reach κ = 1e6 (``benchmarks/hinf_conditioning.py``).
VERIFY_CONDITION = 1e4
#: Largest number of pieces a live interval is split into per round of the branch-and-bound.
MAX_SPLIT = 16
#: Frequencies evaluated before :func:`modal_hinf_norm` gives up (and the caller falls back).
MAX_EVALUATIONS = 4_000
#: A gain within ``FLAT_TOL`` of its maximum on more than ``FLAT_FRACTION`` of the initial grid is "flat"
#: (H∞-optimal loops are nearly all-pass): the interpolation bound cannot see that the phase rotates while
#: σ̄ stays put, so it would need a very fine grid, and :func:`modal_hinf_norm` declines at once (measured:
#: 75–385 ms for such loops against 5 ms for AB13DD).
FLAT_TOL = 1e-4
FLAT_FRACTION = 0.25


#: From this many matrices on, :func:`_sigma_max` brackets σ̄² by power iterations (:func:`_power_bracket`) and
#: calls ``eigvalsh`` only where the bracket is not tight; below it, ``eigvalsh`` on the whole stack (measured on the
#: γ iteration's 21 × 12 loops: 2000 matrices 10 ms instead of 33 ms; 9 matrices 0.3 ms instead of 0.2 ms;
#: ``python benchmarks/sigma_max_bracket.py``).
POWER_MIN = 48
#: Power iterations of :func:`_power_bracket` (σ₂/σ₁ ≈ 0.4 on those loops: the bracket is within
#: :data:`POWER_RTOL` after 6 to 8).
POWER_STEPS = 8
#: Widest bracket of σ̄² (relative) that :func:`_sigma_max` accepts from :func:`_power_bracket`.
POWER_RTOL = 2.0**-45


def _sigma_max(G: np.ndarray) -> np.ndarray:
    """Largest singular value of each matrix of a stack ``(N, p, m)``.

    ``eigvalsh`` of the smaller Gram matrix, or for a stack of :data:`POWER_MIN` matrices or more the upper end of
    a verified bracket of σ̄² (:func:`_power_bracket`, within :data:`POWER_RTOL` relative, rounding included), with
    ``eigvalsh`` where the bracket is wider: an upper bound of σ̄ within 2⁻⁴⁶ relative either way.
    """
    N, p, m = G.shape
    if p == 1 or m == 1:
        return np.sqrt(np.sum(G.real**2 + G.imag**2, axis=(1, 2)))
    H = np.conj(np.swapaxes(G, 1, 2)) @ G if m <= p else G @ np.conj(np.swapaxes(G, 1, 2))
    if N < POWER_MIN:
        return np.sqrt(np.maximum(np.linalg.eigvalsh(H)[:, -1], 0.0))
    lam = _power_bracket(H)
    wide = ~np.isfinite(lam)
    if np.any(wide):
        lam[wide] = np.linalg.eigvalsh(H[wide])[:, -1]
    return np.sqrt(np.maximum(lam, 0.0))


def _power_bracket(H: np.ndarray) -> np.ndarray:
    """Upper bounds of λ_max of each Hermitian positive semidefinite ``H`` of a stack ``(N, m, m)`` within
    :data:`POWER_RTOL` relative, ``inf`` where that is not proven.

    :data:`POWER_STEPS` power iterations from the column of ``H`` with the largest diagonal entry give a unit
    vector ``x``, its Rayleigh quotient ``θ ≤ λ₁`` and residual ``r = H x − θ x``.  Every other eigenvalue is at
    most ``α = tr H − θ`` (``λ₂ ≤ tr H − λ₁``, all are ≥ 0), so where ``θ > α`` the eigenvalue λ₁ is the only one
    in ``(α, ∞)`` and the Kato–Temple inequality bounds it: ``θ ≤ λ₁ ≤ θ + ‖r‖² / (θ − α)`` (Parlett, *The
    Symmetric Eigenvalue Problem*, Theorem 10.3.1).  The rounding of ``θ``, ``r`` and ``α`` (each within
    ``δ = 4 (m + 2) ε tr H``, a priori) is added to the bound.
    """
    N, m, _ = H.shape
    tr = np.einsum("nii->n", H).real
    rows = np.arange(N)
    x = H[rows, :, np.argmax(np.einsum("nii->ni", H).real, axis=1)]
    for _ in range(POWER_STEPS):
        x = (H @ x[:, :, None])[:, :, 0]
        nx = np.sqrt(np.sum(x.real**2 + x.imag**2, axis=1))
        x = x / np.where(nx > 0, nx, 1.0)[:, None]
    y = (H @ x[:, :, None])[:, :, 0]
    xx = np.sum(x.real**2 + x.imag**2, axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        theta = np.sum((x.conj() * y).real, axis=1) / xx
        r = np.sqrt(np.sum(np.abs(y - theta[:, None] * x) ** 2, axis=1) / xx)
        delta = 4.0 * (m + 2) * np.finfo(float).eps * tr
        gap = 2.0 * theta - tr - 2.0 * delta  # θ − α, less the rounding of both
        up = theta + (r + delta) ** 2 / gap + delta
    ok = (gap > 0) & (xx > 0) & np.isfinite(up) & (up - theta <= POWER_RTOL * theta)
    return np.where(ok, up, np.inf)


@dataclass
class PartialFractions:
    """The partial-fraction data of one transfer function (:func:`partial_fractions`).

    Attributes
    ----------
    lam : numpy.ndarray, (n,)
        The kept eigenvalues λᵢ.
    residues : numpy.ndarray, (n, p·m)
        The residues Rᵢ, flattened.
    rnorm : numpy.ndarray, (n,)
        ‖Rᵢ‖₂ (rank one: ‖C vᵢ‖‖wᵢᵀ B‖).
    D : numpy.ndarray, (p, m)
        The feedthrough.
    kappa : numpy.ndarray, (n,)
        Eigenvalue condition numbers ‖vᵢ‖‖wᵢ‖.
    """

    lam: np.ndarray  # (n,)
    residues: np.ndarray  # (n, p*m)
    rnorm: np.ndarray  # (n,)  ‖Rᵢ‖₂ (rank one: ‖C vᵢ‖‖wᵢᵀ B‖)
    D: np.ndarray  # (p, m)
    kappa: np.ndarray  # (n,)  eigenvalue condition numbers ‖vᵢ‖‖wᵢ‖

    def resolvent(self, w: np.ndarray) -> np.ndarray:
        """``1/(jω − λᵢ)``, shape ``(len(w), n)``.

        Parameters
        ----------
        w : numpy.ndarray
            Frequencies (rad/s).
        """
        return 1.0 / (1j * w[:, None] - self.lam[None, :])

    def response(self, w: np.ndarray) -> np.ndarray:
        """``G(jω)`` from the partial fractions, shape ``(len(w), p, m)``.

        Parameters
        ----------
        w : numpy.ndarray
            Frequencies (rad/s).
        """
        p, m = self.D.shape
        return (self.resolvent(w) @ self.residues).reshape(-1, p, m) + self.D

    def evaluate(
        self, w: np.ndarray, floor: float | None = None, *, resolvent: bool = True
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Upper bounds of σ̄(G(jω)) and of ``|1/(jω − λᵢ)|`` at the frequencies ``w``.

        The bound is σ̄ itself where the Frobenius norm (an upper bound of σ̄) reaches ``floor``, and the
        Frobenius norm elsewhere: a point whose Frobenius norm is below the best gain found cannot raise
        it, and the interval bound stays valid with any upper bound at the end points.  Without ``floor``,
        the σ̄ of the point with the largest Frobenius norm serves as one.

        Parameters
        ----------
        w : numpy.ndarray
            Frequencies (rad/s).
        floor : float, optional
            The best gain found so far: σ̄ is computed only where the Frobenius norm reaches it.
        resolvent : bool
            Also return ``|1/(jω − λᵢ)|`` (``False``: ``None`` in its place, for a caller that reads the gains only).
        """
        R = self.resolvent(w)
        p, m = self.D.shape
        flat = R @ self.residues + self.D.reshape(1, p * m)
        s = np.sqrt(np.sum(flat.real**2 + flat.imag**2, axis=1))
        if min(p, m) > 1:
            if floor is None:  # no gain known yet: the largest Frobenius norm's σ̄ is one
                k = int(np.argmax(s))
                s[k] = _sigma_max(flat[k : k + 1].reshape(-1, p, m))[0]
                floor = s[k]
            exact = np.flatnonzero(s >= floor)
            if exact.size:
                s[exact] = _sigma_max(flat[exact].reshape(-1, p, m))
        return s, (np.abs(R) if resolvent else None)


def modal_hinf_norm(
    mf: ModalForm,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    kept: np.ndarray | None = None,
    *,
    rtol: float = RTOL,
    max_evaluations: int = MAX_EVALUATIONS,
    A: np.ndarray | None = None,
) -> tuple[float, float] | None:
    """‖D + C (sI − A)⁻¹ B‖∞ of a stable system from a modal form of ``A``: ``(norm, peak frequency)``.

    Certified to ``rtol`` for the computed modal form: the returned gain is attained at the returned
    frequency (``inf`` when the supremum is ``‖D‖`` at infinite frequency) and no frequency has a gain
    above ``(1 + rtol)`` times it, by the bound of the module docstring.  Against the exact system the
    accuracy is that of the eigendecomposition, accepted only when estimated (or checked) below
    :data:`MODAL_ACCURACY` relative.  Returns ``None`` when the gain is
    flat on the initial grid (:data:`FLAT_TOL`, :data:`FLAT_FRACTION`), the budget of ``max_evaluations``
    frequencies is exhausted, or rounding in the modal form could move the norm by more than
    :data:`MODAL_ACCURACY` (relative) or the eigenvector basis is ill-conditioned (largest eigenvalue
    condition number above :data:`VERIFY_CONDITION`) and, with ``A`` given, the modal response differs from a
    linear solve on ``(A, B, C, D)`` by more than :data:`MODAL_CHECK` at the peak or at the resonances of the
    modes that dominate that estimate (without ``A``: always ``None`` then).

    Parameters
    ----------
    mf : ModalForm
        Modal form of ``A``; the modes masked out by ``kept`` must be hidden (their residues are dropped).
    B, C, D : numpy.ndarray
        The realization's input, output and feedthrough matrices.
    kept : numpy.ndarray, optional
        Boolean mask of the modes to keep (default all); every kept mode must have ``Re λ < 0``.
    A : numpy.ndarray, optional
        The state matrix itself, for the rounding check.
    rtol : float
        Relative accuracy of the certificate.
    max_evaluations : int
        Budget of frequency-interval evaluations before declining.
    """
    p, m = D.shape
    if p == 0 or m == 0:
        return 0.0, 0.0
    if np.iscomplexobj(B) or np.iscomplexobj(C) or np.iscomplexobj(D):
        raise ShapeError("modal_hinf_norm needs a real system (its search covers ω ≥ 0 only)")
    part = partial_fractions(mf, B, C, D, kept)
    out = _branch_and_bound(part, rtol, max_evaluations)
    if out is None or not part.lam.size:
        return out
    # rounding in the eigendecomposition: |δλᵢ| ≈ κᵢ ε ‖A‖ moves the term Rᵢ/(jω − λᵢ) by up to
    # ‖Rᵢ‖ |δλᵢ| / Re(λᵢ)²; decline when that can exceed MODAL_ACCURACY × the norm
    terms = np.finfo(float).eps * mf.scale * part.kappa * part.rnorm / part.lam.real**2
    if np.sum(terms) <= MODAL_ACCURACY * max(out[0], np.finfo(float).tiny) and mf.condition <= VERIFY_CONDITION:
        return out
    if A is None:
        return None
    # The estimate is pessimistic where nearly defective pairs cancel (measured: estimate 1e-7, actual
    # 1e-11).  Compare the modal response with a linear solve on the realization at the peak and at the
    # resonances of the modes that dominate the estimate, where rounding would show most.
    top = np.argsort(terms)[::-1][:3]
    lam = part.lam[top]
    res = np.where(np.abs(lam.imag) > np.abs(lam.real), np.abs(lam.imag), np.abs(lam))
    w = np.concatenate([[out[1]] if np.isfinite(out[1]) else [], res])
    hidden = mf.lam[~kept] if kept is not None else np.zeros(0)
    if hidden.size:  # near a dropped (hidden) mode the realization's solve sees its leakage: skip there
        floor = 1e-3 * np.maximum(w, float(np.min(np.abs(part.lam))))
        w = w[np.min(np.abs(1j * w[:, None] - hidden[None, :]), axis=1) > floor]
        if not w.size:
            return None  # nothing left to check against
    lti = LTI(A, B, C, D)
    try:  # a few points: one solve each (LTI.freqresp's Hessenberg path would import python-control)
        exact = np.stack([lti.evaluate(1j * wk) for wk in w])
    except np.linalg.LinAlgError:  # singular: nothing vouches for the modal form
        return None
    if not np.all(np.linalg.norm(exact - part.response(w), 2, axis=(1, 2)) <= MODAL_CHECK * out[0]):
        return None
    return out


def partial_fractions(
    mf: ModalForm, B: np.ndarray, C: np.ndarray, D: np.ndarray, kept: np.ndarray | None = None
) -> PartialFractions:
    """``D + Σᵢ Rᵢ/(s − λᵢ)`` of ``(A, B, C, D)`` from a modal form of ``A`` (modes masked out by ``kept``
    and modes with a zero residue dropped), with its evaluation on frequency grids.

    Parameters
    ----------
    mf : ModalForm
        Modal form of ``A``.
    B : numpy.ndarray
        Input matrix.
    C : numpy.ndarray
        Output matrix.
    D : numpy.ndarray
        Feedthrough.
    kept : numpy.ndarray of bool, optional
        Modes to keep (default all).
    """
    lam, V, W = mf.lam, mf.V, mf.W
    if kept is not None:
        lam, V, W = lam[kept], V[:, kept], W[kept]
    p, m = D.shape
    Ct = C @ V  # (p, n)
    Bt = W @ B  # (n, m)
    residues = (Ct.T[:, :, None] * Bt[:, None, :]).reshape(lam.shape[0], p * m)
    rnorm = np.linalg.norm(Ct, axis=0) * np.linalg.norm(Bt, axis=1)
    kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(W, axis=1)
    live = rnorm > 0
    return PartialFractions(lam[live], residues[live], rnorm[live], np.asarray(D, dtype=complex), kappa[live])


def modal_peak_estimate(
    mf: ModalForm, B: np.ndarray, C: np.ndarray, D: np.ndarray, *, rounds: int = 4, points: int = 9
) -> tuple[float, float]:
    """A gain attained by ``D + C (sI − A)⁻¹ B`` near its peak: ``(gain, frequency)``, a lower bound of the norm.

    A coarse grid (the lightly damped poles' frequencies and a logarithmic grid), then ``rounds`` zooms of
    ``points`` frequencies between the best point's neighbours.  Not certified from above:
    :func:`~retrofit_control.synthesis.hinf.design_hinf` uses it to steer its γ iteration and certifies
    the controller it returns with :func:`modal_hinf_norm`.

    Parameters
    ----------
    mf : ModalForm
        Modal form of ``A``.
    B : numpy.ndarray
        Input matrix.
    C : numpy.ndarray
        Output matrix.
    D : numpy.ndarray
        Feedthrough.
    rounds : int
        Refinement rounds around the largest gain.
    points : int
        Frequencies per round.
    """
    p, m = D.shape
    if p == 0 or m == 0:
        return 0.0, 0.0
    part = partial_fractions(mf, B, C, D, None)
    if not part.lam.size:
        return float(np.linalg.norm(part.D, 2)), np.inf
    w = _frequency_grid(part.lam, coarse=True)
    s, _ = part.evaluate(w, resolvent=False)
    k = int(np.argmax(s))
    # ‖D‖ (the gain at infinite frequency) only when the grid's best does not exceed its upper bound ‖D‖_F
    if not s[k] > np.sqrt(np.sum(part.D.real**2 + part.D.imag**2)):
        d_norm = float(np.linalg.norm(part.D, 2))
        if not s[k] > d_norm:
            return d_norm, np.inf
    best, best_w = float(s[k]), float(w[k])
    lo, hi = (w[k - 1] if k > 0 else w[0]), (w[k + 1] if k + 1 < w.size else 2.0 * w[k] + 1.0)
    inner = np.arange(1, points + 1)
    for _ in range(rounds):
        wz = inner * ((hi - lo) / (points + 1)) + lo  # np.linspace(lo, hi, points + 2)[1:-1], the same numbers
        sz, _r = part.evaluate(wz, best, resolvent=False)
        j = int(np.argmax(sz))
        if sz[j] > best:
            best, best_w = float(sz[j]), float(wz[j])
        # the neighbours of best_w among lo, hi and wz (best_w is one of them): the next bracket
        nodes = [float(lo), float(hi), *wz.tolist()]
        lo = max((x for x in nodes if x < best_w), default=best_w)
        hi = min((x for x in nodes if x > best_w), default=best_w)
    return best, best_w


def _frequency_grid(lam: np.ndarray, *, coarse: bool = False) -> np.ndarray:
    """Starting frequencies: 0, the poles' resonances and a logarithmic grid over their range.

    The full grid (branch-and-bound) has each pole's |Im λ| and |Im λ| ± |Re λ| and 40 logarithmic points;
    the ``coarse`` one (peak estimates) only |Im λ| of the modes with damping ratio below 0.5 (a well-damped
    mode makes no peak that the logarithmic grid would miss) and 30 points.
    """
    if not lam.size:
        return np.array([0.0, 1.0])
    mag = np.abs(lam)
    lo, hi = max(float(np.min(mag)), 1e-12), float(np.max(mag))
    im, re = np.abs(lam.imag), np.abs(lam.real)
    if coarse:
        poles = [im[re < 0.5 * mag]]
    else:
        poles = [im, im + re, np.maximum(im - re, 0.0)]
    return np.unique(np.concatenate([[0.0], *poles, np.geomspace(1e-2 * lo, 10.0 * hi, 30 if coarse else 40)]))


def _tail_bound(part: PartialFractions, w_max: float) -> float:
    """Upper bound of σ̄(G(jω)) for ω ≥ w_max: ‖D‖ + Σ ‖Rᵢ‖ / dist(λᵢ, j[w_max, ∞))."""
    lam = part.lam
    dim = np.maximum(w_max - lam.imag, 0.0)
    d = np.sqrt(lam.real**2 + dim**2)
    return float(np.linalg.norm(part.D, 2) + np.sum(part.rnorm / d))


def _interval_remainder(part: PartialFractions, a: np.ndarray, b: np.ndarray, ra: np.ndarray, rb: np.ndarray) -> np.ndarray:
    """h² Σᵢ ‖Rᵢ‖ |1/(ja − λᵢ)| |1/(jb − λᵢ)| / dᵢ for intervals ``[a, b]`` (rows of ``ra``, ``rb``)."""
    im, re = part.lam.imag[None, :], part.lam.real[None, :]
    gap = np.maximum(np.maximum(a[:, None] - im, im - b[:, None]), 0.0)
    d = np.sqrt(re**2 + gap**2)
    h = 0.5 * (b - a)
    return h**2 * np.sum(part.rnorm[None, :] * ra * rb / d, axis=1)


def _branch_and_bound(part: PartialFractions, rtol: float, max_evaluations: int) -> tuple[float, float] | None:
    if not part.lam.size:  # a constant gain, attained everywhere (as for n = 0 in norms)
        return float(np.linalg.norm(part.D, 2)), 0.0
    if np.any(part.lam.real >= 0):
        raise ParameterError("modal_hinf_norm needs a stable system (every kept mode with Re λ < 0)")
    d_norm = float(np.linalg.norm(part.D, 2))
    best, best_w = d_norm, np.inf  # the supremum at infinite frequency
    w = _frequency_grid(part.lam)
    s, r = part.evaluate(w)
    evaluations = w.size
    k = int(np.argmax(s))
    if s[k] > best:
        best, best_w = float(s[k]), float(w[k])
    if np.mean(s >= best * (1 - FLAT_TOL)) > FLAT_FRACTION:
        return None  # a flat (near all-pass) gain: interval bounds would need a very fine grid
    # tail: extend the last interval's end until the bound beyond it is below the target
    w_max = float(w[-1])
    while _tail_bound(part, w_max) > best * (1 + rtol):
        w_new = np.geomspace(w_max, 10.0 * w_max, 9)[1:]
        s_new, r_new = part.evaluate(w_new, best)
        evaluations += w_new.size
        w, s, r = np.concatenate([w, w_new]), np.concatenate([s, s_new]), np.vstack([r, r_new])
        k = int(np.argmax(s_new))
        if s_new[k] > best:
            best, best_w = float(s_new[k]), float(w_new[k])
        w_max = float(w[-1])
        if evaluations > max_evaluations or w_max > 1e300:
            return None
    # live intervals: [a, b] with end-point gains and resolvent magnitudes
    a, b = w[:-1], w[1:]
    sa, sb, ra, rb = s[:-1], s[1:], r[:-1], r[1:]
    while True:
        top = np.maximum(sa, sb)
        rem = _interval_remainder(part, a, b, ra, rb)
        target = best * (1 + rtol)
        live = ~(top + rem <= target)  # a NaN bound stays live (and exhausts the budget)
        if not np.any(live):
            return best, best_w
        a, b, sa, sb, ra, rb = a[live], b[live], sa[live], sb[live], ra[live], rb[live]
        # split each live interval into k pieces, k from the width at which its bound would certify
        # (the bound is h² K; the coefficient K shrinks or grows on the pieces, so this is a guess, ≥ 2)
        h = 0.5 * (b - a)
        with np.errstate(divide="ignore", invalid="ignore"):
            h_ok = h * np.sqrt(np.maximum(target - top[live], 0.0) / rem[live])
            k = np.clip(np.ceil(h / h_ok), 2, MAX_SPLIT)
        k = np.where(np.isfinite(k), k, MAX_SPLIT).astype(int)
        a, b, sa, sb, ra, rb, c, sc = _split(part, a, b, sa, sb, ra, rb, k, best)
        evaluations += c.size
        if evaluations > max_evaluations or not np.all(b > a):
            return None
        j = int(np.argmax(sc))
        if sc[j] > best:
            best, best_w = float(sc[j]), float(c[j])


def _split(part: PartialFractions, a, b, sa, sb, ra, rb, k, floor):
    """Split interval ``i`` into ``k[i]`` equal pieces; evaluate the new points.  Returns the pieces'
    ``a, b, sa, sb, ra, rb`` and the new points with their gains."""
    L = a.shape[0]
    inner = k - 1
    owner = np.repeat(np.arange(L), inner)
    offset = np.arange(owner.size) - np.repeat(np.cumsum(inner) - inner, inner) + 1
    c = a[owner] + (b - a)[owner] * (offset / k[owner])
    sc, rc = part.evaluate(c, floor)
    # nodes of interval i: a_i, its new points, b_i (blocks of k_i + 1 nodes)
    starts = np.cumsum(k + 1) - (k + 1)
    ends = starts + k
    total = int(np.sum(k + 1))
    is_new = np.ones(total, dtype=bool)
    is_new[starts] = False
    is_new[ends] = False
    nw, ns = np.empty(total), np.empty(total)
    nr = np.empty((total, ra.shape[1]))
    nw[starts], ns[starts], nr[starts] = a, sa, ra
    nw[ends], ns[ends], nr[ends] = b, sb, rb
    nw[is_new], ns[is_new], nr[is_new] = c, sc, rc
    left = np.ones(total, dtype=bool)
    left[ends] = False
    li = np.flatnonzero(left)
    ri = li + 1
    return nw[li], nw[ri], ns[li], ns[ri], nr[li], nr[ri], c, sc
