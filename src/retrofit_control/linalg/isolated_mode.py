"""A verified verdict for a large matrix whose slowest eigenvalue is real and isolated, however near the axis.

The Lyapunov certificate (:mod:`retrofit_control.linalg.lyapunov`) fails on a matrix with one real eigenvalue very
near the imaginary axis: ``P`` of ``Aᵀ P + P A = −I`` grows like ``1 / (2 |λ|)`` along that mode, and ``P ≻ 0``
can no longer be proven against its rounding.  This is the case of a held N−1 pairing on a large grid (the nominal
G with the post-contingency Ḡ, :func:`~retrofit_control.workflows.grid.contingencies.judge.judge_andes_contingency`):
the pairing is not a consistent linearization, so the grid's common-angle null mode is no longer exactly 0 but a
real eigenvalue within about 1e-5 of the axis (WECC 179: between −2.0e-5 and −2.0e-8 at 544 states, where Arb's
enclosure of the whole spectrum takes hours and the eigenvalue disks are infinite).

The certificate here separates that mode and proves the rest with Lyapunov's certificate.

1. ``(λ, x)``, the computed eigenpair of the eigenvalue with the largest real part, must be real; ``x`` is scaled to
   ``x_k = 1`` at its largest entry and refined by two Newton steps whose residual is computed in ball arithmetic
   (:func:`~retrofit_control.linalg.flint.eigenpair_residual`), so that ``x = x_hi + x_lo`` and
   ``λ = λ_hi + λ_lo`` (sums of doubles, taken exactly) leave a residual ``r = A x − λ x`` of about 1e-28.
2. **Wielandt deflation** (Y. Saad, *Numerical Methods for Large Eigenvalue Problems*, 2nd ed., SIAM 2011,
   §4.2): with ``T = I + (x − e_k) e_kᵀ``, ``T⁻¹ = I − (x − e_k) e_kᵀ``, the exact similarity
   ``M = T⁻¹ A T`` has, ordering k first,

   ``M = [[a, bᵀ], [c, D]]``, ``a = λ + r_k``, ``b = A[k, ~k]``, ``c = r[~k] − x[~k] r_k``,
   ``D = A[~k, ~k] − x[~k] bᵀ``

   (the null-mode deflation of :func:`~retrofit_control.linalg.null_modes.deflate` is the case ``r = 0``).  ``a``
   and ``|c|`` are bounded in ball arithmetic (:func:`~retrofit_control.linalg.flint.deflation_coupling`), ``D`` is
   formed in double precision with its rounding bounded entrywise.
3. ``D`` (the spectrum without the slow mode) is proven Hurwitz by the verified Lyapunov certificate: ``P ≻ 0``,
   ``Q = −(Dᵀ P + P D) ⪰ q I`` (q > 0), ``λ_max(P) ≤ p``, for every ``D`` within its error bound.  For
   ``Re s ≥ −σ``, ``0 ≤ σ < q / (2 p)``, this bounds the resolvent: with ``y = (D − s I) z``,
   ``Re z* P y = −½ z* Q z − Re(s) z* P z ≤ −(q/2 − σ p) ‖z‖²``, so ``‖(D − s I)⁻¹‖₂ ≤ p / (q/2 − σ p) = κ_σ``.
4. **Schur complement**: for ``s`` not an eigenvalue of ``D``,
   ``det(M − s I) = det(D − s I) · (a − s − bᵀ (D − s I)⁻¹ c)``.  An eigenvalue ``s`` of ``A`` with
   ``Re s ≥ −σ`` therefore satisfies ``|a − s| ≤ ‖b‖₂ ‖c‖₂ κ_σ = μ_σ``.

   * **Stable**, with ``σ = q / (4 p)`` (``κ = 4 p / q``): every eigenvalue has ``Re s ≤ max(−σ, a + μ_σ)``;
     stable when ``a + μ_σ < 0``.
   * **Unstable**, with ``σ = 0``: when ``a − μ₀ > 0``, ``f(s) = a − s − bᵀ (D − s I)⁻¹ c`` is holomorphic on the
     closed disk ``|s − a| ≤ μ'`` (``μ₀ < μ' < a``, in the open right half plane, where ``D − s I`` is
     invertible) and ``|f(s) − (a − s)| ≤ μ₀ < |a − s|`` on its boundary: by Rouché's theorem ``f``, and with it
     ``det(M − s I)``, has a zero there — an eigenvalue with ``Re s > 0``.
   * Otherwise no certificate (the caller goes on; never "stable").

A bound ``|E| ≤ extra`` of an error already in ``A`` is carried through every step (``r`` by ``extra |x|``, ``b``
by ``extra[k, ~k]``, ``D`` by ``extra[~k, ~k] + |x[~k]| extra[k, ~k]``), so the certificate holds for every such
``A + E``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from retrofit_control.linalg.lyapunov import lyapunov_certificate

_EPS = float(np.finfo(float).eps)
#: Newton steps refining the eigenpair (each roughly squares the relative residual; two reach twice double).
REFINEMENTS = 2
#: Smallest nonzero entry magnitude (and the inverse of the largest) the certificate accepts: its rounding bounds,
#: and those of the Lyapunov certificate, are relative, so no product of the data may underflow (2⁻³⁰⁰ squared and
#: times n² is still far above the smallest normal double).
TINY = 2.0**-300


@dataclass(frozen=True)
class IsolatedModeCertificate:
    """What :func:`isolated_mode_certificate` proved.

    Attributes
    ----------
    status : str or None
        ``"stable"``, ``"unstable"`` or ``None`` (no certificate).
    upper : float
        For "stable": a verified upper bound (< 0) of the largest real part; else ``nan``.
    mode : float
        The isolated real eigenvalue as computed (``λ_hi``), ``nan`` when none was tried.
    zero_free : bool
        The certificate also holds with the ``probe`` perturbation added (every such matrix is then nonsingular).
    reason : str
        What was proven, or why nothing was.
    """

    status: str | None
    upper: float = float("nan")
    mode: float = float("nan")
    zero_free: bool = False
    reason: str = ""


def _up(x: float) -> float:
    """``x`` rounded up by a relative margin that dominates the rounding of the few operations that formed it."""
    return float(np.nextafter(x * (1.0 + 1e-12) if x > 0 else x * (1.0 - 1e-12), np.inf))


def _norm_up(v: np.ndarray) -> float:
    """An upper bound of the 2-norm of a nonnegative vector: ``m ‖v / m‖₂`` with ``m = max v`` (no square underflows
    or overflows), the rounded sum of squares widened."""
    m = float(np.max(v)) if v.size else 0.0
    if not m > 0 or not np.isfinite(m):
        return m if v.size else 0.0
    t = v / m  # |fl(v/m) − v/m| ≤ u v/m: covered by the widening
    return _up(m * _up(float(np.sqrt(np.sum(t * t) * (1.0 + 4.0 * (v.size + 4) * _EPS)))))


def _bounds(a_lo: float, a_hi: float, b_norm: float, c_norm: float, q: float, p: float) -> tuple[str | None, float]:
    """The verdict of step 4 (module docstring) from the bounds: (status, upper bound for "stable")."""
    if not (q > 0 and np.isfinite(p) and p > 0):
        return None, float("nan")
    sigma = q / (4.0 * p) * (1.0 - 1e-12)  # rounded down: still below q / (2 p)
    mu = _up(_up(b_norm * c_norm) * _up(4.0 * p / q))
    top = _up(a_hi + mu)
    if top < 0:
        return "stable", max(-sigma, top)
    mu0 = _up(_up(b_norm * c_norm) * _up(2.0 * p / q))
    if float(np.nextafter(a_lo - mu0, -np.inf)) > 0:
        return "unstable", float("nan")
    return None, float("nan")


def isolated_mode_certificate(
    A: np.ndarray, *, extra: np.ndarray | None = None, probe: tuple[np.ndarray, np.ndarray] | None = None,
    eigenpairs: tuple[np.ndarray, np.ndarray] | None = None,
) -> IsolatedModeCertificate:
    """A verified verdict for every ``A + E`` (``|E| ≤ extra``) from its slowest eigenvalue, real and isolated, and a
    Lyapunov certificate of the rest (module docstring: Wielandt deflation, a resolvent bound, the Schur complement).

    Parameters
    ----------
    A : numpy.ndarray
        Real square matrix (taken as exact).
    extra, probe : optional
        As for :func:`~retrofit_control.linalg.lyapunov.lyapunov_certificate`: the entrywise bound of an error already
        in ``A``, and ``(u, w)`` for ``zero_free`` (the certificate also holds for every further ``|E| ≤ u wᵀ``).
    eigenpairs : (numpy.ndarray, numpy.ndarray), optional
        ``(λ, V)``, a double-precision eigendecomposition of ``A`` already computed (the verdict's fast path); only a
        starting point of the refinement, so any approximation is safe.

    Returns
    -------
    IsolatedModeCertificate
        ``status=None`` when the slowest computed eigenvalue is complex, the rest is not proven Hurwitz, or the
        coupling bound ``μ`` reaches the axis from the slow mode.

    Examples
    --------
    >>> import numpy as np
    >>> A = np.array([[-2.0**-30, 1.0, 0.0], [0.0, -1.0, 1.0], [0.0, 0.0, -2.0]])
    >>> isolated_mode_certificate(A).status, isolated_mode_certificate(A + 2.0**-29 * np.eye(3)).status
    ('stable', 'unstable')
    """
    import scipy.linalg

    from retrofit_control.linalg import flint as _flint  # python-flint is imported only when needed

    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    if n < 2 or not np.all(np.isfinite(A)):
        return IsolatedModeCertificate(None, reason="fewer than two states, or entries that are not finite")
    mags = np.abs(A[A != 0])
    if mags.size and (float(mags.min()) < TINY or float(mags.max()) > 1.0 / TINY):
        # the rounding bounds here and in the Lyapunov certificate are relative: no underflow may occur
        return IsolatedModeCertificate(None, reason=f"entries outside [{TINY:.0e}, {1 / TINY:.0e}] in magnitude: the "
                                       "bounds assume no underflow; scale the matrix")  # fmt: skip
    if eigenpairs is None:
        try:
            eigenpairs = np.linalg.eig(A)
        except np.linalg.LinAlgError as exc:
            return IsolatedModeCertificate(None, reason=f"the eigendecomposition failed ({exc})")
    lam_all, V = eigenpairs
    i = int(np.argmax(lam_all.real))
    if lam_all[i].imag != 0 or not np.isfinite(lam_all[i].real):
        return IsolatedModeCertificate(None, reason=f"the slowest computed eigenvalue {lam_all[i]:.4g} is not real")
    lam = float(lam_all[i].real)
    k = int(np.argmax(np.abs(V[:, i])))
    if not V[k, i] != 0:
        return IsolatedModeCertificate(None, lam, reason="the computed eigenvector is zero")
    x = np.array((V[:, i] / V[k, i]).real, dtype=float)  # real for a real eigenvalue, whatever V's phase
    x[k] = 1.0
    J = A - lam * np.eye(n)
    J[:, k] = -x  # Newton on A x − λ x = 0 with x_k = 1: the unknowns (x[~k], λ)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an ill-conditioned J only makes the refinement poor, which the bounds see
        lu = scipy.linalg.lu_factor(J, check_finite=False)
    x_lo, lam_lo = np.zeros(n), 0.0
    A_ball = _flint.arb_matrix(A)  # exact: built once for every residual below
    for _ in range(REFINEMENTS):
        r = _flint.eigenpair_residual(A_ball, x, x_lo, lam, lam_lo)
        step = scipy.linalg.lu_solve(lu, -r, check_finite=False)
        if not np.all(np.isfinite(step)):
            return IsolatedModeCertificate(None, lam, reason="the Newton refinement of the slow eigenpair failed")
        lam_lo += float(step[k])
        step[k] = 0.0
        x_lo = x_lo + step
    c_up, a_lo, a_hi = _flint.deflation_coupling(A_ball, x, x_lo, lam, lam_lo, k)
    idx = np.array([j for j in range(n) if j != k], dtype=int)
    b = A[k, idx]
    ax = np.abs(x) + np.abs(x_lo)
    D = A[np.ix_(idx, idx)] - np.outer(x[idx], b)
    err = (np.outer(np.abs(x_lo[idx]), np.abs(b)) * (1.0 + 4.0 * _EPS)
           + 2.0 * _EPS * (np.abs(A[np.ix_(idx, idx)]) + np.outer(np.abs(x[idx]), np.abs(b))))  # fmt: skip
    g = 1.0 + 4.0 * (n + 2) * _EPS
    E = np.zeros((n, n)) if extra is None else np.asarray(extra, dtype=float)
    if extra is not None:
        err = err + (E[np.ix_(idx, idx)] + np.outer(ax[idx], E[k, idx])) * g
    probe_D = None
    if probe is not None:
        u, w = (np.asarray(t, dtype=float) for t in probe)
        probe_D = ((u[idx] + ax[idx] * u[k]) * g, w[idx])
    lc = lyapunov_certificate(D, extra=err, probe=probe_D)
    if lc.status != "stable":
        return IsolatedModeCertificate(None, lam, reason=f"the matrix without its slowest eigenvalue {lam:.4g} is not "
                                       f"proven Hurwitz ({lc.reason})")  # fmt: skip

    def verdict(ex: np.ndarray, b_extra: np.ndarray, q: float) -> tuple[str | None, float, float]:
        """Step 4 with ``|E x| ≤ ex`` and ``|ΔA[k, ~k]| ≤ b_extra``: (status, upper, bound of ‖b‖‖c‖)."""
        b_norm = _norm_up(np.abs(b) + b_extra)
        c_norm = _norm_up((c_up + ex[idx] + ax[idx] * ex[k]) * g)
        a_bounds = float(np.nextafter(a_lo - ex[k] * g, -np.inf)), _up(a_hi + ex[k] * g)
        return (*_bounds(*a_bounds, b_norm, c_norm, q, lc.p_upper), b_norm * c_norm)

    ex = (E @ ax) * g
    status, upper, coupling = verdict(ex, E[k, idx], lc.q_lower)
    how = (f"the slowest eigenvalue λ = {lam:.6g} (real, isolated) separated by a Wielandt deflation, the rest "
           f"proven Hurwitz by a verified Lyapunov certificate (‖P‖ ≤ {lc.p_upper:.3g}, λ_min(Q) ≥ {lc.q_lower:.3g}), "
           f"the coupling ‖b‖‖c‖ ≤ {coupling:.3g}")  # fmt: skip
    if status is None:
        return IsolatedModeCertificate(None, lam, reason=f"{how}: the bound on the slow mode contains the axis")
    zero_free = False
    if probe is not None:  # the same bounds with the probe's |E'| ≤ u wᵀ added to extra
        zero_free = verdict(ex + u * float(w @ ax) * g, E[k, idx] + u[k] * w[idx], lc.q_lower_probe)[0] == status
    if status == "stable":
        return IsolatedModeCertificate("stable", upper, lam, zero_free, f"{how}: every Re λ ≤ {upper:.3g}")
    return IsolatedModeCertificate("unstable", mode=lam, zero_free=zero_free,
                                   reason=f"{how}: an eigenvalue with Re λ > 0 near λ (Rouché's theorem)")


__all__ = ["REFINEMENTS", "TINY", "IsolatedModeCertificate", "isolated_mode_certificate"]
