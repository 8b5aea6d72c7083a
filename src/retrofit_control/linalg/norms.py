"""The H∞ norm used everywhere in the package, and the handling of marginal modes.

``hinf_norm`` computes the norm from a modal form of the realization by a certified branch-and-bound
over frequency intervals (:mod:`.modal`; several times faster than AB13DD, see ``retrofit bench``), and
falls back to SLICOT AB13DD (through slycot) where the modal form cannot vouch for the result (a nearly
defective state matrix, clustered marginal modes).  Two things are added on top of either:

* an unstable system is reported as ``inf`` (AB13DD and ``control.norm`` return its finite
  L∞ norm instead);
* marginal modes (eigenvalues on the imaginary axis within a tolerance) that are unobservable from
  the output or uncontrollable from the input are removed first.  The oscillator network has one
  such mode, the common angle, which ``control.norm`` turns into ``inf``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import NormFallbackWarning, NumericalError, ParameterError
from retrofit_control.linalg import modal, modal_norm, slicot
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.hidden_modes import (  # noqa: F401 - moved there, re-exported
    COUPLING_TOL,
    MARGINAL_TOL,
    ModeReport,
    remove_hidden_marginal_modes,
    stability_up_to_hidden_modes,
)
from retrofit_control.linalg.lti import LTI, as_lti
from retrofit_control.linalg.scaling import balanced
from retrofit_control.linalg.stability import STABILITY_TOL, is_stable

#: Points of the modal sweep between 0.8 and 1.25 times AB13DD's peak frequency (:func:`_sweep_polish`): a
#: 3.8e-7 shortfall of AB13DD on a stiff loop sat 8e-4 (relative) off its frequency; 97 points cost about
#: one linear solve of the realization.
ZOOM_POINTS = 97


#: The algorithms :func:`hinf_norm` can use.
NORM_METHODS = ("auto", "modal", "ab13dd")
#: :func:`hinf_peak` calls a supremum at ω = 0 a limit ``"0+"`` when the given realization's gain at s = 0 is
#: below it by more than this (relative), or s = 0 is a pole of it (a hidden marginal mode at the origin, as
#: the oscillator network's common angle: z = θ̇ then has T_zd(0) = 0 on the closed loop's own terms).
LIMIT_TOL = 1e-6


@dataclass(frozen=True)
class HinfPeak:
    """The H∞ norm with where it is reached (:func:`hinf_peak`).

    Attributes
    ----------
    value : float
        ‖G‖∞, ``inf`` when unstable; never below ``lower``.
    frequency : float
        Where the supremum is attained, or approached: ``0.0`` for ``limit="0+"``, ``inf`` for ``limit="inf"``
        (``nan`` when unstable).
    attained : bool
        The gain at ``frequency`` equals ``value`` (False for a limit, or when unstable).
    limit : str or None
        ``"0+"`` (approached as ω → 0⁺, not attained at ω = 0), ``"inf"`` (approached as ω → ∞: ``‖D‖``), or
        ``None``.
    lower : float
        σ̄(G(jω)) at ``frequency`` (near 0 for ``"0+"``) by a linear solve on the realization: a verified lower
        bound of the norm.
    relative_accuracy : float
        Relative accuracy of ``value``: the certificate's tolerance, or the gap between ``value`` and ``lower``
        when that is larger.
    method : str
        ``"modal"``, ``"ab13dd"``, ``"constant"`` (no state) or ``"unstable"``.
    """

    value: float
    frequency: float
    attained: bool
    limit: str | None
    lower: float
    relative_accuracy: float
    method: str


@blas_pinned
def hinf_peak(system, *, tol: float = 1e-10, method: str = "auto") -> HinfPeak:
    """‖G‖∞ with its peak frequency, whether it is attained there, and a verified lower bound.

    The norm of :func:`hinf_norm` (same ``method``), then checked on the given realization: σ̄(G(jω)) at the
    peak frequency by a linear solve is a lower bound, and the value returned is never below it.  A
    supremum at ω = 0 that the realization does not attain at s = 0 (:data:`LIMIT_TOL`; a hidden marginal mode
    at the origin, as in a loop with z = θ̇) is reported as ``limit="0+"``, one at infinite frequency (‖D‖)
    as ``limit="inf"``.

    Parameters
    ----------
    system : LTI, control.StateSpace, tuple (A, B, C, D) or an object of the package
        The system.
    tol : float
        Relative accuracy of the norm.
    method : {"auto", "modal", "ab13dd"}
        As in :func:`hinf_norm`.

    Returns
    -------
    HinfPeak

    Raises
    ------
    ParameterError
        Unknown ``method``.
    RetrofitError
        ``method="modal"`` and the modal form cannot certify the norm.

    Notes
    -----
    The L∞ norm of Section 1 (Notation); the supremum over ω ≥ 0 of σ̄(G(jω)) need not be attained.
    """
    if method not in NORM_METHODS:
        raise ParameterError(f"unknown H∞ norm method {method!r}; choose one of {list(NORM_METHODS)}")
    A0, B0, C0, D = _matrices(system)
    value, freq, used = _norm(A0, B0, C0, D, tol, method)
    if not np.isfinite(value):
        return HinfPeak(float(value), float("nan"), False, None, float(value), 0.0, used)
    Ab, Bb, Cb, _ = balanced(A0, B0, C0)
    A, B, C = Ab, Bb, Cb
    if A.shape[0]:
        A, B, C, _ = remove_hidden_marginal_modes(A, B, C)
    reduced = LTI(A, B, C, D)
    d_norm = float(np.linalg.norm(D, 2)) if D.size else 0.0
    limit = None
    if not np.isfinite(freq):
        limit, lower = "inf", d_norm
    else:
        lower = _gain(reduced, freq)
        if freq == 0.0 and A.shape[0] and not _attained_at_zero(Ab, Bb, Cb, D, value):
            limit = "0+"
            slow = float(np.min(np.abs(np.linalg.eigvals(A))))
            lower = max(lower if np.isfinite(lower) else 0.0, _gain(reduced, 1e-9 * max(slow, 1e-300)))
    if np.isfinite(lower) and lower > value:
        value = lower
    accuracy = max(tol, (value - lower) / value if value > 0 and np.isfinite(lower) else 0.0)
    return HinfPeak(float(value), float(freq), limit is None, limit, float(lower), float(accuracy), used)


def _gain(system: LTI, w: float) -> float:
    """σ̄(G(jω)) by a linear solve (``nan`` when jω is a pole)."""
    try:
        G = system.evaluate(1j * w)
    except np.linalg.LinAlgError:
        return float("nan")
    return float(np.linalg.norm(G, 2)) if G.size else 0.0


def _attained_at_zero(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, value: float) -> bool:
    """Does the realization itself (no mode removed; balanced by the caller) reach ``value`` at s = 0?"""
    if np.min(np.abs(np.linalg.eigvals(A))) <= MARGINAL_TOL * modal.matrix_scale(A):
        return False  # s = 0 is (numerically) a pole of the realization: the value is a limit
    g = _gain(LTI(A, B, C, D), 0.0)
    return bool(np.isfinite(g) and g >= value * (1 - LIMIT_TOL))


@blas_pinned
def hinf_norm(system, *, return_frequency: bool = False, tol: float = 1e-10, method: str = "auto"):
    """H∞ norm ‖G‖∞ of a continuous-time system, ``inf`` when it is unstable.

    Parameters
    ----------
    system : LTI, control.StateSpace, tuple (A, B, C, D) or an object of the package
        The system; anything :func:`~retrofit_control.linalg.lti.as_lti` takes (an environment, a controller).
    return_frequency : bool
        Also return the peak frequency (rad/s; ``inf`` when the supremum is ``‖D‖`` at infinity; ``0.0`` also
        when the supremum is only approached as ω → 0⁺: :func:`hinf_peak` tells the two apart).
    tol : float
        Relative accuracy: of the modal branch-and-bound's certificate, or passed to SLICOT AB13DD.
    method : {"auto", "modal", "ab13dd"}
        ``"auto"``: the modal branch-and-bound (:func:`retrofit_control.linalg.modal_norm.modal_hinf_norm`), AB13DD
        where it cannot vouch for its result; ``"modal"``: the same but raise instead of falling back;
        ``"ab13dd"``: always AB13DD (with a modal sweep cross-check, :func:`_peak_gain`).

    Returns
    -------
    float, or (float, float) with ``return_frequency``
        The norm (``inf`` for an unstable system: a strictly unstable mode, or a marginal mode that is
        both observable and controllable).

    Raises
    ------
    ParameterError
        Unknown ``method``.
    RetrofitError
        ``method="modal"`` and the modal form cannot certify the norm.

    Notes
    -----
    The norm is the L∞ norm of Section 1 (Notation), equal to the H∞ norm for stable systems.
    Marginal modes hidden from the input or output are removed first
    (:func:`remove_hidden_marginal_modes`, or the same rule on the modal form).  BLAS runs on one thread
    during the call (:func:`retrofit_control.linalg.blas.blas_pinned`).
    """
    if method not in NORM_METHODS:
        raise ParameterError(f"unknown H∞ norm method {method!r}; choose one of {list(NORM_METHODS)}")
    A, B, C, D = _matrices(system)
    val, freq, _ = _norm(A, B, C, D, tol, method)
    return (val, freq) if return_frequency else val


def _norm(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, tol: float, method: str) -> tuple[float, float, str]:
    """The computation of :func:`hinf_norm`: ``(norm, peak frequency, method used)``."""
    A, B, C, _ = balanced(A, B, C)  # the norm does not depend on the state scaling; the numerics do
    if method != "ab13dd" and A.shape[0]:
        out = hinf_norm_from_modal_form(modal.modal_form(A), B, C, D, tol=tol, A=A)
        if out is not None:
            return float(out[0]), float(out[1]), "modal" if np.isfinite(out[0]) else "unstable"
        if method == "modal":
            raise NumericalError(
                f"the modal form of this {A.shape[0]}-state system cannot certify its H∞ norm "
                "(nearly defective state matrix, clustered marginal modes, a flat gain or a rounding-sensitive "
                "modal form); use method='auto'"
            )
    if A.shape[0]:
        A, B, C, rep = remove_hidden_marginal_modes(A, B, C)
        if not rep.stable:
            return np.inf, np.nan, "unstable"
    val, freq = _peak_gain(A, B, C, D, tol)
    return float(val), float(freq), "ab13dd" if A.shape[0] else "constant"


def hinf_norm_from_modal_form(
    mf: modal.ModalForm | None,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    *,
    tol: float = 1e-10,
    A: np.ndarray | None = None,
) -> tuple[float, float] | None:
    """``(‖D + C (sI − A)⁻¹ B‖∞, peak frequency)`` from a modal form of ``A``, or ``None`` to fall back.

    The hidden marginal modes are dropped by the rule of :func:`remove_hidden_marginal_modes` applied to
    the eigenvectors (:func:`retrofit_control.linalg.modal.hidden_marginal_modes`); ``(inf, nan)`` when what is
    left is not stable.  ``None`` (use :func:`hinf_norm` with ``method="ab13dd"``) when ``mf`` is ``None``,
    marginal eigenvalues cluster, or the branch-and-bound declines (flat gain, budget, rounding; ``A``, the
    state matrix, lets it check a rounding-sensitive modal form against the realization).

    Parameters
    ----------
    mf : ModalForm or None
        Modal form of ``A``.
    B : numpy.ndarray
        Input matrix.
    C : numpy.ndarray
        Output matrix.
    D : numpy.ndarray
        Feedthrough.
    tol : float
        Relative accuracy of the certificate.
    A : numpy.ndarray, optional
        The state matrix, to check a rounding-sensitive modal form.
    """
    verdict = _modal_verdict(mf, C, B)
    if verdict is None:
        return None
    if not verdict.stable:
        return np.inf, np.nan
    return modal_norm.modal_hinf_norm(mf, B, C, D, verdict.kept, rtol=tol, A=A)


def modal_or_ab13dd_norm(mf: modal.ModalForm | None, system: LTI) -> float:
    """‖system‖∞ from a modal form of its state matrix, by AB13DD where the modal form cannot certify it.

    Parameters
    ----------
    mf : ModalForm or None
        A modal form of ``system.A`` (``None``: go straight to AB13DD).
    system : LTI
        The system; marginal modes hidden from its output or input are removed as in :func:`hinf_norm`.

    Returns
    -------
    float
        The norm (``inf`` for an unstable system).
    """
    out = hinf_norm_from_modal_form(mf, system.B, system.C, system.D, A=system.A)
    return float(out[0]) if out is not None else hinf_norm(system, method="ab13dd")


def stability_from_modal_form(mf: modal.ModalForm | None, C: np.ndarray) -> tuple[bool, float] | None:
    """:func:`stability_up_to_hidden_modes` (``stable, max_real``) on a modal form; ``None`` to fall back.

    Parameters
    ----------
    mf : ModalForm or None
        Modal form of the state matrix.
    C : numpy.ndarray
        Output matrix.
    """
    verdict = _modal_verdict(mf, C, None)
    return None if verdict is None else (verdict.stable, verdict.max_real)


def _modal_verdict(mf: modal.ModalForm | None, C: np.ndarray, B: np.ndarray | None) -> modal.ModalVerdict | None:
    """The hidden-marginal-mode rule with this module's tolerances, on a modal form (``None`` passes through)."""
    if mf is None:
        return None
    return modal.hidden_marginal_modes(
        mf, C, B, marginal_tol=MARGINAL_TOL, coupling_tol=COUPLING_TOL, stability_tol=STABILITY_TOL
    )


def modal_is_stable(mf: modal.ModalForm) -> bool:
    """:func:`is_stable` on the eigenvalues of a modal form (no mode is removed).

    Parameters
    ----------
    mf : ModalForm
        Modal form of the state matrix.
    """
    return bool(np.max(mf.lam.real, initial=-np.inf) < -STABILITY_TOL * mf.scale)


def stable_peak_gain(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, tol: float = 1e-10, mf: modal.ModalForm | None = None
) -> tuple[bool, float]:
    """``(is_stable(A), ‖D + C (sI − A)⁻¹ B‖∞)`` with one eigendecomposition (no mode is removed).

    ``mf``, a modal form of ``A`` already computed, saves it.

    The norm is ``inf`` when ``A`` is not stable.  Used by the γ iteration of
    :func:`~retrofit_control.synthesis.hinf.design_hinf` on loops that must be strictly stable.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    B : numpy.ndarray
        Input matrix.
    C : numpy.ndarray
        Output matrix.
    D : numpy.ndarray
        Feedthrough.
    tol : float
        Relative accuracy of the norm.
    mf : ModalForm, optional
        A modal form of ``A`` when already computed.
    """
    if mf is None:
        mf = modal.modal_form(A)
    if mf is not None:
        if not modal_is_stable(mf):
            return False, np.inf
        out = modal_norm.modal_hinf_norm(mf, B, C, D, rtol=tol, A=A)
        if out is not None:
            return True, out[0]
    elif not is_stable(A):
        return False, np.inf
    return True, _peak_gain(A, B, C, D, tol, mf)[0]


def _peak_gain(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, tol: float = 1e-10, mf: modal.ModalForm | None = None
) -> tuple[float, float]:
    """SLICOT AB13DD on a realization already known to be stable: ``(peak gain, peak frequency)``.

    AB13DD's imaginary-axis test of the Hamiltonian eigenvalues can miss a flat peak at a tight ``tol``
    (seen: 0.99603 = ‖D‖ returned for a true peak 0.99800).  Its result is always a gain attained at the
    returned frequency, i.e. a lower bound, so it is checked by a modal frequency sweep
    (:func:`_sweep_polish`: the poles' frequencies and a logarithmic grid, one eigendecomposition, much
    cheaper than a second AB13DD run); when the sweep finds more, the peak is polished by a bounded scalar
    search on the exact frequency response.
    """
    n, m, p = A.shape[0], D.shape[1], D.shape[0]
    if m == 0 or p == 0:
        return 0.0, 0.0
    if n == 0:
        return float(np.linalg.norm(D, 2)), 0.0
    try:
        gpeak, fpeak = slicot.ab13dd_peak_gain(A, B, C, D, tol=tol)
    except Exception as exc:  # slycot raises several exception types
        gpeak, fpeak = ab13dd_on_equivalent_realizations(A, B, C, D, tol, exc)
    return _sweep_polish(A, B, C, D, float(gpeak), float(fpeak), mf)


def ab13dd_on_equivalent_realizations(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, tol: float, first: Exception
) -> tuple[float, float]:
    """AB13DD on equivalent realizations after a failure (seen once: a 60-state modeling error).

    ``tol`` is AB13DD's; ``first`` is the failure, quoted in the warning and in the error.
    Also used by the python-control baseline of ``retrofit bench``.  Returns ``(peak gain, frequency)``.

    The norm does not depend on the realization: the state is rescaled (``scipy.linalg.matrix_balance``),
    then rotated by a fixed orthogonal matrix.  Emits :class:`NormFallbackWarning` naming the one used.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    B : numpy.ndarray
        Input matrix.
    C : numpy.ndarray
        Output matrix.
    D : numpy.ndarray
        Feedthrough.
    tol : float
        AB13DD's relative tolerance.
    first : Exception
        The failure on the given realization (raised again when every retry fails).
    """
    import warnings

    n = A.shape[0]
    _, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    Q, _ = np.linalg.qr(np.random.default_rng(0).standard_normal((n, n)))
    candidates = (("diagonal balancing", np.diag(scale), np.diag(1.0 / scale)), ("orthogonal change of state", Q, Q.T))
    for label, P, Pi in candidates:
        try:
            out = slicot.ab13dd_peak_gain(Pi @ A @ P, Pi @ B, C @ P, D, tol=tol)
        except Exception:  # noqa: BLE001 - try the next realization
            continue
        reason = str(first).replace("\n", " ").strip()
        warnings.warn(
            f"SLICOT AB13DD failed on a {n}-state system ({reason}); computed after a {label} of the realization",
            NormFallbackWarning,
            stacklevel=4,
        )
        return out
    raise NumericalError(f"SLICOT AB13DD failed on a {n}-state system and on two equivalent realizations: {first}")


def _sweep_polish(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, val: float, freq: float, mf: modal.ModalForm | None = None
):
    """Return ``(val, freq)``, or a larger gain found by a modal sweep and confirmed on the exact response.

    The sweep evaluates ``C V (jω − Λ)⁻¹ V⁻¹ B + D`` at ω = 0, at |Im λ| and |λ| of every pole and on a
    logarithmic grid from 1e-2 × the slowest pole's |λ| to 1e2 × the fastest's, and at
    :data:`ZOOM_POINTS` frequencies around ``freq``; it only proposes frequencies (an ill-conditioned
    eigenbasis cannot make the result wrong): every value returned is ``σ̄(C (jωI − A)⁻¹ B + D)`` computed
    by a linear solve, and never below that gain at ``freq`` itself.
    """
    lti = LTI(A, B, C, D)
    if np.isfinite(freq):  # AB13DD's value can be below the exact gain at its own frequency on stiff loops
        g = _gain(lti, freq)
        if g > val:
            val = g
    if mf is None:  # any diagonalization will do: the sweep only proposes frequencies
        mf = modal.modal_form(A, max_condition=np.inf)
        if mf is None:
            return val, freq
    lam = mf.lam
    s = max(1.0, float(np.max(np.abs(lam))))
    # from below the slowest pole (a flat low-frequency peak was missed by a grid starting at 1e-4·s)
    slow = max(float(np.min(np.abs(lam))), 1e-12 * s)
    # and densely around AB13DD's frequency: on a stiff loop (‖A‖₁ = 1.7e7) it stopped 8e-4 off a smooth
    # peak, 3.8e-7 (relative) below it, between two points of the logarithmic grid
    zoom = freq * np.linspace(0.8, 1.25, ZOOM_POINTS) if np.isfinite(freq) and freq > 0 else np.zeros(0)
    at = [freq] if np.isfinite(freq) else []
    grid = np.unique(np.concatenate([[0.0], np.abs(lam.imag), np.abs(lam), np.geomspace(1e-2 * slow, 1e2 * s, 100),
                                     zoom, at]))
    # σ̄ only where the Frobenius norm exceeds the AB13DD value (a non-finite entry gives nan, never above)
    floor = val * (1 + 1e-9)
    part = modal_norm.partial_fractions(mf, B, C, D)
    gains, _ = part.evaluate(grid, val * (1 - 1e-6), resolvent=False)
    gains = np.where(np.isfinite(gains), gains, -np.inf)
    k = int(np.argmax(gains))
    if not gains[k] > floor:
        if not at:
            return val, freq
        k = int(np.searchsorted(grid, freq))  # polish around AB13DD's own frequency
    from scipy.optimize import minimize_scalar

    lo = grid[k - 1] if k > 0 else 0.0
    hi = grid[k + 1] if k + 1 < len(grid) else 2.0 * grid[k] + 1.0

    def modal_gain(w: float) -> float:
        g = part.evaluate(np.array([w]), 0.0, resolvent=False)[0][0]
        return float(g) if np.isfinite(g) else -np.inf

    # the bounded search runs on the modal response (one small evaluation per step); its result, like every
    # value returned, is confirmed by a linear solve on the realization
    res = minimize_scalar(lambda w: -modal_gain(w), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * hi})
    for w in (float(grid[k]), float(res.x)):
        g = _gain(lti, w)  # nan at a pole: never above val
        if g > val:
            val, freq = g, w
    if freq > 0 and np.isfinite(freq):  # the modal peak is off the exact one by its rounding: a short exact search
        res = minimize_scalar(lambda w: -np.nan_to_num(_gain(lti, w), nan=-np.inf),
                              bounds=(freq * (1 - 1e-3), freq * (1 + 1e-3)), method="bounded",
                              options={"xatol": 1e-12 * freq, "maxiter": 30})
        if -float(res.fun) > val:
            val, freq = -float(res.fun), float(res.x)
    return val, freq


def _matrices(system) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    if isinstance(system, LTI):
        return system.A, system.B, system.C, system.D
    if isinstance(system, tuple) and len(system) == 4:
        lti = LTI(*system)
        return lti.A, lti.B, lti.C, lti.D
    lti = as_lti(system, argument="system")
    return lti.A, lti.B, lti.C, lti.D


