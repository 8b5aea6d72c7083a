"""Approximate environment models Ḡ_apx built from a known environment (Section 4).

The paper stands balanced truncation in for "an ideally identified model".  Here:

* :func:`static_model` — the feedthrough of Ḡ (n̄_apx = 0);
* :func:`balanced_truncation` — SLICOT AB09AD (square-root balance & truncate), D kept;
  unstable environments use AB09MD, which keeps the unstable part;
* :func:`dc_matched_reduction` — singular-perturbation approximation, SLICOT AB09ND (the method of
  AB09BD, whose slycot 0.7.1 wrapper segfaults), which matches
  Ḡ(0) exactly.  A truncated model of a momentum-conserving environment (1ᵀḠ(0) = 0, the oscillator
  network) "grounds" it; the DC-matched model does not;
* :func:`grounded_reduction` — the DC-matched model with the smallest rank-one correction ΔD of its
  feedthrough that makes the design model G⁺ (eq. defGpls) Hurwitz with spectral abscissa −σ: the
  common-angle mode, which DC matching keeps exactly at 0, is grounded on purpose.

Every builder returns :class:`ReducedModel`: the model as an :class:`Environment` plus the Hankel
singular values and any warning (e.g. a truncation order that cuts between nearly equal values).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import NumericalError, ParameterError, TruncationWarning
from retrofit_control.linalg import slicot
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.linalg.stability import is_hurwitz, spectral_abscissa
from retrofit_control.linalg.verdicts import StabilityVerdict, judge
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.interconnect import modeling_error, plus_subsystem
from retrofit_control.model.systems import Environment, Subsystem

#: Relative gap below which two neighbouring Hankel singular values count as "nearly equal".
HSV_TIE_RTOL = 0.01
#: Default margin σ (rad/s) of :func:`grounded_reduction`: G⁺'s spectral abscissa is moved to −σ.
GROUNDED_MARGIN = 0.01
#: The final spectral abscissa of G⁺ lies in [−σ (1 + GROUNDED_RTOL), −σ].
GROUNDED_RTOL = 1e-6
#: ‖Lᵀℓ‖ or ‖Γ r‖ below this fraction of ‖L‖, ‖Γ‖ (unit eigenvectors): the mode is out of reach of ΔD.
REACH_RTOL = 1e-8
#: abs(Im λ) above this fraction of max(1, abs(λ)): the mode is complex.
COMPLEX_RTOL = 1e-8
#: The corrections tried are at most this multiple of max(‖Ḡ(0)‖_F, ‖D‖_F, the first-order estimate).
CORRECTION_CAP = 10.0


@dataclass(frozen=True, eq=False)
class ReducedModel:
    """An approximate environment model and how it was obtained.

    Attributes
    ----------
    model : Environment
        Ḡ_apx.
    kind : str
        ``"static"``, ``"balanced_truncation"``, ``"dc_matched"`` or ``"grounded"``.
    order : int
        State dimension n̄_apx.
    hsv : numpy.ndarray
        Hankel singular values of the (stable part of the) environment, decreasing.
    warnings : list of str
    correction : numpy.ndarray or None
        ``"grounded"``: ΔD, the rank-one correction added to the DC-matched model's feedthrough (zeros when
        none was needed), so that Ḡ_apx(0) = Ḡ(0) + ΔD.
    margin : float or None
        ``"grounded"``: σ, G⁺'s spectral abscissa is at most −σ.
    moved : numpy.ndarray
        ``"grounded"``: the eigenvalues of G⁺ with the DC-matched model that had Re λ > −σ.
    plus_verdict : StabilityVerdict or None
        ``"grounded"``: the three-valued verdict of G⁺'s state matrix with the corrected model
        (:func:`retrofit_control.linalg.verdicts.judge`), proven stable.
    """

    model: Environment
    kind: str
    order: int
    hsv: np.ndarray = field(default_factory=lambda: np.zeros(0))
    warnings: list[str] = field(default_factory=list)
    correction: np.ndarray | None = None
    margin: float | None = None
    moved: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=complex))
    plus_verdict: StabilityVerdict | None = None


def static_model(environment: Environment) -> ReducedModel:
    """The static model v = D̄ w: the feedthrough of Ḡ (n̄_apx = 0, Section 4).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    ReducedModel
        ``.model`` is Ḡ_apx.
    """
    environment = as_environment(environment)
    D = environment.D
    model = Environment(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D, name="static model",
                        labels=environment.labels)
    return ReducedModel(model, "static", 0)


def _check_order(environment: Environment, order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise ParameterError(f"model order must be a non-negative integer, got {order!r}")
    if order > environment.n_states:
        raise ParameterError(
            f"model order {order} exceeds the environment's {environment.n_states} states; "
            f"choose an order from 0 to {environment.n_states}"
        )
    return int(order)


def _tie_warning(hsv: np.ndarray, order: int) -> list[str]:
    if 0 < order < hsv.size and hsv[order - 1] > 0:
        rel = (hsv[order - 1] - hsv[order]) / hsv[order - 1]
        if rel < HSV_TIE_RTOL:
            msg = (
                f"order {order} cuts between nearly equal Hankel singular values "
                f"σ{order} = {hsv[order - 1]:.6g} and σ{order + 1} = {hsv[order]:.6g} (relative gap {rel:.2%}); "
                "the truncated model is sensitive to rounding, consider order "
                f"{order - 1} or {order + 1}"
            )
            warnings.warn(msg, TruncationWarning, stacklevel=3)
            return [msg]
    return []


def balanced_truncation(environment: Environment, order: int) -> ReducedModel:
    """Balanced truncation of Ḡ to ``order`` states, D kept (SLICOT AB09AD; AB09MD if Ḡ is unstable).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    order : int
        n̄_apx, from 0 (the static model) to the states of Ḡ.

    Returns
    -------
    ReducedModel
        ``.model`` is Ḡ_apx; with the Hankel singular values and warnings (e.g. an order that cuts between
        nearly equal values, :class:`~retrofit_control.errors.TruncationWarning`).

    Raises
    ------
    ParameterError
        ``order`` is negative or larger than the environment's state dimension.
    SystemTypeError
        ``environment`` is not a system w → v.
    """
    environment = as_environment(environment)
    order = _check_order(environment, order)
    E = environment
    if order == 0:
        rm = static_model(E)
        return ReducedModel(rm.model, "balanced_truncation", 0, _hsv(E), [])
    try:
        nr, Ar, Br, Cr, hsv = slicot.ab09_balanced_truncation(E.A, E.B, E.C, order, stable=is_hurwitz(E.A))
    except Exception as exc:
        raise NumericalError(f"balanced truncation (SLICOT) failed: {exc}") from exc
    model = Environment(
        Ar[:nr, :nr], Br[:nr], Cr[:, :nr], E.D.copy(), name=f"balanced truncation, order {nr}", labels=E.labels
    )
    warn = _tie_warning(hsv, order)
    if nr < order:
        warn.append(f"the environment's minimal order is {nr}; the model has {nr} states, not {order}")
    return ReducedModel(model, "balanced_truncation", nr, hsv, warn)


def dc_matched_reduction(environment: Environment, order: int) -> ReducedModel:
    """Singular-perturbation approximation of Ḡ (Liu & Anderson 1989; SLICOT AB09ND): matches Ḡ(0) exactly.

    For a momentum-conserving environment (1ᵀḠ(0) = 0) the model conserves momentum too, which removes
    the steady-state effect of truncated models (see the reproduction report).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        A stable Ḡ : w → v.
    order : int
        n̄_apx.

    Returns
    -------
    ReducedModel

    Raises
    ------
    ParameterError
        A bad order, or an unstable environment.
    """
    environment = as_environment(environment)
    order = _check_order(environment, order)
    E = environment
    if not is_hurwitz(E.A):
        raise ParameterError("DC-matched reduction needs a stable environment; use balanced_truncation instead")
    if order == 0:
        D0 = E.D - E.C @ np.linalg.solve(E.A, E.B)
        return ReducedModel(Environment.static(D0, name="DC gain"), "dc_matched", 0, _hsv(E), [])
    try:
        nr, Ar, Br, Cr, Dr, hsv = slicot.ab09nd_singular_perturbation(E.A, E.B, E.C, E.D, order)
    except Exception as exc:
        raise NumericalError(f"singular-perturbation reduction (SLICOT AB09ND) failed: {exc}") from exc
    name = f"DC-matched reduction, order {nr}"
    model = Environment(Ar[:nr, :nr], Br[:nr], Cr[:, :nr], Dr, name=name, labels=E.labels)
    return ReducedModel(model, "dc_matched", nr, hsv, _tie_warning(hsv, order))



def _fmt_eig(z: complex) -> str:
    if z.imag == 0:
        return f"{z.real:.4g}"
    return f"{z.real:.4g} ± {abs(z.imag):.4g}j"


def _check_margin(margin: float) -> float:
    if isinstance(margin, bool) or not isinstance(margin, int | float | np.integer | np.floating) or not (
        np.isfinite(margin) and margin > 0
    ):
        raise ParameterError(f"margin must be a positive finite number (rad/s), got {margin!r}")
    return float(margin)


def _grounding_direction(A: np.ndarray, Lp: np.ndarray, Gp: np.ndarray, where: str):
    """The rightmost eigenvalue of ``A`` and the unit rank-one ΔD that moves it left fastest (first order).

    dλ = ℓᵀ L ΔD Γ r / (ℓᵀ r) for a simple eigenvalue λ with left/right eigenvectors ℓ, r; over ΔD of unit
    Frobenius norm, −g / ‖g‖_F with g = (Lᵀℓ)(Γ r)ᵀ / (ℓᵀ r) decreases Re λ fastest, at the rate ‖g‖_F.
    """
    import scipy.linalg as sla

    lam, vl, vr = sla.eig(A, left=True, right=True)
    i = int(np.argmax(lam.real))
    z = complex(lam[i])
    if abs(z.imag) > COMPLEX_RTOL * max(1.0, abs(z)):
        fix = (
            f"choose margin < {-z.real:.4g} (that mode's decay rate) or another model order" if z.real < 0
            else "G⁺ with the DC-matched model is unstable through it; choose another model order (or kind)"
        )  # fmt: skip
        raise ParameterError(
            f"{where}: the mode λ = {_fmt_eig(z)} of G⁺ (eq. defGpls) is complex; a rank-one static correction "
            f"of the model's D moves a real mode only; {fix}"
        )
    ell = np.real(vl[:, i].conj())
    r = np.real(vr[:, i])
    ell, r = ell / np.linalg.norm(ell), r / np.linalg.norm(r)
    a, b = Lp.T @ ell, Gp @ r
    if np.linalg.norm(a) <= REACH_RTOL * max(np.linalg.norm(Lp, 2), 1e-300):
        raise ParameterError(
            f"{where}: the mode λ = {_fmt_eig(z)} of G⁺ (eq. defGpls) is not excited through v (ℓᵀL ≈ 0), so no "
            f"correction of the model's D can move it; choose margin < {max(-z.real, 0.0):.4g} or, if that mode "
            "is unstable, a subsystem G in which it is stabilizable"
        )
    if np.linalg.norm(b) <= REACH_RTOL * max(np.linalg.norm(Gp, 2), 1e-300):
        raise ParameterError(
            f"{where}: the mode λ = {_fmt_eig(z)} of G⁺ (eq. defGpls) is not seen by w (Γ r ≈ 0), so no "
            f"correction of the model's D can move it; choose margin < {max(-z.real, 0.0):.4g} or, if that mode "
            "is unstable, a subsystem G in which it is detectable"
        )
    s = float(ell @ r)
    if abs(s) < 1e-300:
        s = 1e-300
    g = np.outer(a, b) / s
    rate = float(np.linalg.norm(g))
    return z, -g / rate, rate


def _solve_shift(phi, sigma: float, t_first: float, t_cap: float) -> tuple[float, float, float]:
    """Smallest t on a geometric scan with phi(t) ≤ −σ, refined to phi(t) ∈ [−σ(1 + rtol), −σ(1 + rtol/10)].

    The refinement aims a little left of −σ so that another eigensolver (or a balanced matrix) also finds the
    abscissa ≤ −σ.  Returns (t, phi(t), the least phi seen); t is nan when no t ≤ t_cap reaches −σ.
    """
    goal = sigma * (1 + GROUNDED_RTOL / 10)
    lo, f_lo = 0.0, phi(0.0) + goal
    best = f_lo
    t = max(t_first / 8.0, t_cap * 1e-12)
    hi = f_hi = None
    while t <= t_cap * (1 + 1e-12):
        f = phi(t) + goal
        best = min(best, f)
        if f <= 0:
            hi, f_hi = t, f
            break
        lo, f_lo = t, f
        t *= 2.0 ** 0.25
    if hi is None:
        return float("nan"), float("nan"), best - goal
    # regula falsi (Illinois) on [lo, hi], every fourth step a bisection (phi has kinks where the rightmost
    # eigenvalue changes); phi(hi) ≤ −σ throughout
    w_lo, w_hi, side = f_lo, f_hi, 0
    for k in range(200):
        if f_hi >= -0.9 * GROUNDED_RTOL * sigma or hi - lo <= 1e-15 * hi:
            break
        t = hi - w_hi * (hi - lo) / (w_hi - w_lo)
        if k % 4 == 3 or not lo < t < hi:
            t = 0.5 * (lo + hi)
        f = phi(t) + goal
        if f <= 0:
            hi, f_hi, w_hi = t, f, f
            w_lo, side = (0.5 * w_lo if side == -1 else w_lo), -1
        else:
            lo, w_lo = t, f
            w_hi, side = (0.5 * w_hi if side == 1 else w_hi), 1
    return hi, f_hi - goal, min(best, f_hi) - goal


def grounded_reduction(
    environment: Environment, order: int, subsystem: Subsystem, *, margin: float = GROUNDED_MARGIN
) -> ReducedModel:
    """The DC-matched model of Ḡ with the smallest rank-one correction of its D that makes G⁺ Hurwitz.

    The singular-perturbation approximation (Liu & Anderson 1989; :func:`dc_matched_reduction`) matches
    Ḡ(0), so for a momentum-conserving network the design model G⁺ = G closed with Ḡ_apx (eq. defGpls)
    keeps the whole network's common-angle mode at λ = 0: neither stable nor unstable.  Here its
    feedthrough is corrected by a static ΔD so that G⁺ has spectral abscissa −σ ("grounding" the model):
    with ℓ, r the left and right eigenvectors of G⁺'s rightmost eigenvalue λ (real),
    dλ = ℓᵀ L ΔD Γ r / (ℓᵀ r) to first order, so the direction of smallest Frobenius norm is the rank-one
    ΔD ∝ −(Lᵀℓ)(Γ r)ᵀ / (ℓᵀ r); its size is the smallest multiple of that direction at which the spectral
    abscissa of G⁺ reaches −σ (a geometric scan from the first-order estimate in steps of 2^(1/4), then a
    secant/bisection search), since the first order is a poor guide once λ meets a neighbour (on a power
    grid the common-frequency mode: the pair turns complex and keeps moving left).  Theorem 3.3 holds for
    any model, so the retrofit loop stays stable under every admissible environment; the price is a
    modeling error Δ = Ḡ − Ḡ_apx (eq. modeler) with Δ(0) = −ΔD.  G⁺ with the result is proven Hurwitz by
    :func:`retrofit_control.linalg.verdicts.judge`.

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        A stable Ḡ : w → v.
    order : int
        n̄_apx, from 0 to the states of Ḡ.
    subsystem : Subsystem
        The subsystem G (G⁺ is built from it, :func:`retrofit_control.model.interconnect.plus_subsystem`).
    margin : float
        σ > 0 in rad/s (default :data:`GROUNDED_MARGIN`): G⁺'s spectral abscissa ends in
        [−σ (1 + :data:`GROUNDED_RTOL`), −σ].  When the DC-matched G⁺ already has abscissa ≤ −σ, ΔD = 0.

    Returns
    -------
    ReducedModel
        ``kind = "grounded"``; ``.model`` is Ḡ_apx with D + ΔD, ``.correction`` is ΔD, ``.margin`` is σ,
        ``.moved`` the eigenvalues of the uncorrected G⁺ with Re λ > −σ, ``.plus_verdict`` the verdict of
        the corrected G⁺.

    Raises
    ------
    ParameterError
        A bad order or margin; an unstable environment; or a mode of G⁺ that ΔD cannot move to −σ: a complex
        rightmost mode, one that v does not excite (ℓᵀL ≈ 0) or w does not see (Γ r ≈ 0), or a margin no
        correction up to :data:`CORRECTION_CAP` reaches (the message names the mode and the best margin).
    NumericalError
        The corrected G⁺ could not be proven Hurwitz.
    ShapeError
        ``environment`` does not map w of G to v of G.
    """
    environment = as_environment(environment)
    G = as_subsystem(subsystem)
    G.check_environment(environment)
    sigma = _check_margin(margin)
    where = f"grounded_reduction (order {order}, margin {sigma:g})"
    dc = dc_matched_reduction(environment, order)
    M = dc.model
    P = plus_subsystem(G, M)
    A0, Lp, Gp = P.A, P.L, P.Gamma
    lam0 = np.linalg.eigvals(A0)
    moved = np.sort_complex(lam0[lam0.real > -sigma])
    correction = np.zeros_like(M.D)
    if moved.size:
        z, direction, rate = _grounding_direction(A0, Lp, Gp, where)
        step = Lp @ direction @ Gp

        def phi(t: float) -> float:
            return spectral_abscissa(A0 + t * step)

        t_first = (z.real + sigma) / rate
        dc_gain = M.D - (M.C @ np.linalg.solve(M.A, M.B) if M.n_states else 0.0)
        t_cap = CORRECTION_CAP * max(np.linalg.norm(dc_gain), np.linalg.norm(M.D), t_first)
        t, _, best = _solve_shift(phi, sigma, t_first, t_cap)
        if not np.isfinite(t):
            fix = (
                f"choose margin ≤ {0.99 * -best:.3g}" if best < 0
                else "no margin is reachable this way; choose another model order or kind"
            )  # fmt: skip
            raise ParameterError(
                f"{where}: the mode λ = {_fmt_eig(z)} of G⁺ (eq. defGpls) cannot be moved to −{sigma:g} by a static "
                f"correction of the model's D: along the rank-one correction up to ‖ΔD‖_F = {t_cap:.3g} the spectral "
                f"abscissa of G⁺ reaches at best {best:.4g}; {fix}"
            )
        correction = t * direction
    model = Environment(
        M.A, M.B, M.C, M.D + correction,
        name=f"grounded DC-matched reduction, order {dc.order}, margin {sigma:g}", labels=M.labels,
    )  # fmt: skip
    verdict = judge(plus_subsystem(G, model).A)
    if not verdict.stable:
        raise NumericalError(f"{where}: G⁺ with the corrected model could not be proven Hurwitz: {verdict.reason}")
    return ReducedModel(model, "grounded", dc.order, dc.hsv, list(dc.warnings), correction, sigma, moved, verdict)


def _hsv(environment: Environment) -> np.ndarray:
    E = as_environment(environment)
    if E.n_states == 0 or not is_hurwitz(E.A):
        return np.zeros(0)
    import scipy.linalg as sla

    P = sla.solve_continuous_lyapunov(E.A, -E.B @ E.B.T)
    Q = sla.solve_continuous_lyapunov(E.A.T, -E.C.T @ E.C)
    ev = np.sort(np.abs(np.linalg.eigvals(P @ Q)))[::-1]
    return np.sqrt(ev)


def hankel_singular_values(environment: Environment) -> np.ndarray:
    """Hankel singular values of a stable Ḡ, decreasing (empty for a static or unstable Ḡ).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    numpy.ndarray
    """
    return _hsv(as_environment(environment))


def modeling_error_hinf(environment: Environment, model: Environment) -> float:
    """‖Ḡ − Ḡ_apx‖∞ (eq. modeler); ``inf`` when the difference is unstable.

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ.
    model : Environment, LTI or control.StateSpace
        Ḡ_apx.

    Returns
    -------
    float
    """
    return hinf_norm(modeling_error(environment, model).as_lti())
