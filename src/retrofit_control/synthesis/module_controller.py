"""Module-controller design for the design model G⁺ (eq. Jalp, Theorem 3.3, eq. localstab).

A module controller K̂ : (ŷ, ŵ) → u stabilizes G⁺_(y,w)u.  Three sources:

* :func:`design_hinf` — H∞ output feedback minimizing J_α = ‖(z, αu)‖ / ‖d‖ (eq. Jalp), with our own
  γ iteration around SLICOT SB10FD (Glover–Doyle formulas) at a fixed γ;
* :func:`design_h2` — H2 (LQG) output feedback on the same plant, SLICOT SB10HD;
* :func:`module_controller_from_matrices` — a controller the user brings.

The paper's plant is singular: the measurement is noiseless and G may have a marginal mode that z
cannot see (the oscillator network's common angle).  A documented regularization makes the standard
H∞/H2 assumptions hold: measurement-noise channels ε_n·n added to (ŷ, ŵ) and a state penalty ε_x·x
added to the performance output.  Both are reported with the design.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import ParameterError, SynthesisError, UnstabilizableError
from retrofit_control.linalg import modal, slicot
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm, is_stable, modal_is_stable, stable_peak_gain
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.systems import Dims, Environment, Subsystem

DEFAULT_EPS_N = 1e-3
DEFAULT_EPS_X = 1e-3
DEFAULT_GAP = 1e-3
#: Relative excess of a controller's closed-loop norm over the γ it was synthesized for that the γ iteration
#: tolerates: near the optimum the loops are nearly all-pass and SB10FD's controllers overshoot γ by 1e-7 to
#: 2e-6 through rounding at γ's that are feasible.  Such a controller is kept with its own (certified)
#: norm; a larger excess makes γ count as infeasible (``gamma_lower``).
OVERSHOOT = 1e-5


@dataclass(frozen=True)
class Regularization:
    """Regularization of the H∞/H2 plant.

    Attributes
    ----------
    eps_n : float
        Gain of the measurement-noise channels added to ŷ and ŵ.
    eps_x : float
        Gain of the state penalty ε_x·x⁺ added to the performance output.
    """

    eps_n: float = DEFAULT_EPS_N
    eps_x: float = DEFAULT_EPS_X

    def __post_init__(self) -> None:
        for k in ("eps_n", "eps_x"):
            v = getattr(self, k)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ParameterError(f"regularization {k} must be a positive finite number, got {v!r}")


@dataclass(frozen=True, eq=False)
class ModuleController:
    """A module controller K̂ : (ŷ, ŵ) → u (eq. modcons), with how it was obtained.

    Attributes
    ----------
    lti : LTI
        Realization; inputs ordered (ŷ, ŵ), outputs u.
    method : str
        ``"hinf"``, ``"h2"`` or ``"file"`` / ``"matrices"``.
    gamma : float or None
        For H∞: the achieved closed-loop norm of the regularized plant (≤ the accepted γ).
    j_alpha : float or None
        J_α of eq. (Jalp) for G⁺ closed with K̂, without regularization.
    alpha : float or None
        The control weight α.
    regularization : Regularization or None
    iterations : int
        Number of fixed-γ syntheses tried.
    gamma_lower : float or None
        Largest γ found infeasible (the optimum lies in [gamma_lower, gamma]).
    """

    lti: LTI
    method: str
    gamma: float | None = None
    j_alpha: float | None = None
    alpha: float | None = None
    regularization: Regularization | None = None
    iterations: int = 0
    gamma_lower: float | None = None
    info: dict = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        """Controller order."""
        return self.lti.n_states


# --------------------------------------------------------------------------------- plants
def _design_model(subsystem: Subsystem, model: Environment | None) -> Subsystem:
    if model is None:
        model = Environment.zero(subsystem.dims.v, subsystem.dims.w)
    return plus_subsystem(subsystem, model)


def generalized_plant(plus: Subsystem, alpha: float, reg: Regularization) -> tuple[LTI, dict[str, int]]:
    """The regularized generalized plant for G⁺ (eq. Jalp).

    Inputs ``(d, n, u)`` with measurement noise n of size dim ŷ + dim ŵ; outputs
    ``(z, ε_x x⁺, α u, ŷ + ε_n n_y, ŵ + ε_n n_w)``.

    Returns
    -------
    plant : LTI
    sizes : dict
        ``{"nw": exogenous inputs, "nu": controls, "nz": performance outputs, "ny": measurements}``.
    """
    G = plus
    d = G.dims
    n, mu, md = G.n, d.u, d.d
    ny = d.y + d.w
    C2 = np.vstack([G.C, G.Gamma])
    C1 = np.vstack([G.S, reg.eps_x * np.eye(n), np.zeros((mu, n))])
    B1 = np.hstack([G.W, np.zeros((n, ny))])
    D12 = np.vstack([np.zeros((d.z + n, mu)), alpha * np.eye(mu)])
    D21 = np.hstack([np.zeros((ny, md)), reg.eps_n * np.eye(ny)])
    A = G.A
    B = np.hstack([B1, G.B])
    C = np.vstack([C1, C2])
    D = np.block([[np.zeros((C1.shape[0], B1.shape[1])), D12], [D21, np.zeros((ny, mu))]])
    sizes = {"nw": B1.shape[1], "nu": mu, "nz": C1.shape[0], "ny": ny}
    return LTI(A, B, C, D), sizes


def lft_closed_loop(plant: LTI, sizes: dict[str, int], K: LTI) -> LTI:
    """Lower LFT of a generalized plant (with D22 = 0) and a controller, state (plant, K)."""
    nw, nz = sizes["nw"], sizes["nz"]
    A = plant.A
    B1, B2 = plant.B[:, :nw], plant.B[:, nw:]
    C1, C2 = plant.C[:nz], plant.C[nz:]
    D11, D12 = plant.D[:nz, :nw], plant.D[:nz, nw:]
    D21 = plant.D[nz:, :nw]
    Acl = np.block([[A + B2 @ K.D @ C2, B2 @ K.C], [K.B @ C2, K.A]])
    Bcl = np.vstack([B1 + B2 @ K.D @ D21, K.B @ D21])
    Ccl = np.hstack([C1 + D12 @ K.D @ C2, D12 @ K.C])
    Dcl = D11 + D12 @ K.D @ D21
    return LTI(Acl, Bcl, Ccl, Dcl)


def design_loop(plus: Subsystem, K: LTI) -> LTI:
    """G⁺ closed with K̂ (eq. localstab): d → (z, u, ŵ), state (x⁺, x_K)."""
    G = plus
    C2 = np.vstack([G.C, G.Gamma])
    A = np.block([[G.A + G.B @ K.D @ C2, G.B @ K.C], [K.B @ C2, K.A]])
    B = np.vstack([G.W, np.zeros((K.n_states, G.W.shape[1]))])
    Cz = np.hstack([G.S, np.zeros((G.S.shape[0], K.n_states))])
    Cu = np.hstack([K.D @ C2, K.C])
    Cw = np.hstack([G.Gamma, np.zeros((G.Gamma.shape[0], K.n_states))])
    C = np.vstack([Cz, Cu, Cw])
    return LTI(A, B, C, np.zeros((C.shape[0], B.shape[1])))


def j_alpha(plus: Subsystem, K: LTI, alpha: float) -> float:
    """J_α of eq. (Jalp): the H∞ norm of d → (z, αu) for G⁺ closed with K̂ (no regularization)."""
    loop = design_loop(plus, K)
    pz, pu = plus.dims.z, plus.dims.u
    sel = loop.select(outputs=list(range(pz + pu)))
    C = sel.C.copy()
    C[pz:] *= alpha
    return hinf_norm(LTI(sel.A, sel.B, C, sel.D))


def stabilizes(subsystem: Subsystem, module_controller: ModuleController | LTI, model: Environment | None = None) -> bool:
    """Does K̂ stabilize G⁺ (the matrix of eq. (localstab) is stable, generalized to dynamic K̂, Ḡ_apx)?"""
    K = module_controller.lti if isinstance(module_controller, ModuleController) else module_controller
    return is_stable(design_loop(_design_model(subsystem, model), K).A)


def check_stabilizable(plus: Subsystem) -> None:
    """Raise :class:`UnstabilizableError` unless (A⁺, B) is stabilizable and (C⁺; Γ⁺, A⁺) detectable.

    PBH test on every eigenvalue with Re λ ≥ 0.
    """
    A = plus.A
    n = A.shape[0]
    eig = np.linalg.eigvals(A)
    scale = modal.matrix_scale(A)
    Cm = np.vstack([plus.C, plus.Gamma])
    for lam in eig[eig.real >= -1e-9 * scale]:
        M = A - lam * np.eye(n)
        sc = np.linalg.svd(np.hstack([M, plus.B]), compute_uv=False)
        so = np.linalg.svd(np.vstack([M, Cm]), compute_uv=False)
        if sc[n - 1] <= 1e-9 * scale:
            raise UnstabilizableError(
                f"the design model G⁺ has an eigenvalue {complex(np.round(lam, 6))} that u cannot reach "
                "(not stabilizable): no module controller can stabilize it; choose another approximate "
                "environment model or give u access to that mode"
            )
        if so[n - 1] <= 1e-9 * scale:
            raise UnstabilizableError(
                f"the design model G⁺ has an eigenvalue {complex(np.round(lam, 6))} that (y, w) cannot see "
                "(not detectable): no module controller can stabilize it; choose another approximate "
                "environment model or measure that mode"
            )


# ------------------------------------------------------------------------------ synthesis
def _to_controller(Ak, Bk, Ck, Dk, nmeas: int, d: Dims) -> LTI:
    names_in = tuple(f"yhat[{i}]" for i in range(d.y)) + tuple(f"what[{i}]" for i in range(d.w))
    names_out = tuple(f"u[{i}]" for i in range(d.u))
    return LTI(
        np.atleast_2d(Ak),
        np.asarray(Bk).reshape(-1, nmeas),
        np.asarray(Ck).reshape(d.u, -1),
        np.asarray(Dk).reshape(d.u, nmeas),
        inputs=names_in,
        outputs=names_out,
    )


def _check_alpha(alpha: float) -> float:
    if isinstance(alpha, bool) or not isinstance(alpha, int | float) or not np.isfinite(alpha) or alpha <= 0:
        raise ParameterError(f"alpha must be a positive finite number (the control weight of eq. Jalp), got {alpha!r}")
    return float(alpha)


def _certified(candidates: list) -> tuple[LTI, float, float]:
    """The accepted controller with the smallest certified closed-loop norm ≤ its γ: ``(K, norm, γ)``.

    Candidates are ``(norm estimate, γ, K, modal form, closed loop)``; the estimate is a gain attained near
    the peak (a lower bound), or the certified norm itself when the modal form is ``None``.  They are
    certified in order of their estimates by :func:`~retrofit_control.norms.stable_peak_gain` (modal
    branch-and-bound, AB13DD where it declines); candidates are skipped once the best certified norm is
    below their estimates.
    """
    best: tuple[LTI, float, float] | None = None
    for est, gamma, K, mf, cl in sorted(candidates, key=lambda c: c[0]):
        if best is not None and best[1] <= est:
            break
        norm = est if mf is None else stable_peak_gain(cl.A, cl.B, cl.C, cl.D, mf=mf)[1]
        if np.isfinite(norm) and norm <= gamma * (1 + OVERSHOOT) and (best is None or norm < best[1]):
            best = (K, float(norm), float(gamma))
    if best is None:
        raise SynthesisError(
            "H∞ synthesis: no controller of the γ iteration passed the certified closed-loop norm check; "
            "try a larger regularization (eps_n, eps_x)"
        )
    return best


def _secant_gamma(accepted: list[tuple[float, float]], lo: float, hi: float, gap: float) -> float | None:
    """Next γ from a model of the lag f(γ) = γ − a(γ) of the accepted (γ, norm a) pairs, or ``None``.

    f ≥ 0 vanishes at the optimum γ* (the fixed point a(γ*) = γ*): linearly where an accepted controller's
    norm stays a fixed fraction below γ, quadratically where it tracks γ (both seen on the reproduction
    sweep's designs).  With three accepted pairs, f = k (γ − γ*)^q is fitted through the three smallest γ
    (γ* makes log f collinear in log(γ − γ*)); with two, or when that fit fails, γ* is the mean of the
    secant's root (q = 1) and the root of the secant through √f (q = 2).  Measured on the 56 designs of
    the sweep, replayed offline: 402 fixed-γ syntheses instead of 534 with the secant of a alone.  When
    the estimate is within ``gap`` below ``hi`` one probe just below ``hi`` can close the bracket;
    otherwise γ* (1 + 0.3 gap) is tried, just above the estimate.
    """
    if len(accepted) < 2:
        return None
    est = _power_fit_root(sorted(accepted)[:3], lo) if len(accepted) >= 3 else None
    if est is None or not lo < est < hi:
        (g1, a1), (g2, a2) = sorted(accepted)[:2]
        if not g2 > g1:
            return None
        roots = []
        slope = (a2 - a1) / (g2 - g1)
        if 0.0 <= slope < 1.0:
            roots.append((a1 - slope * g1) / (1.0 - slope))
        r1, r2 = np.sqrt(max(g1 - a1, 0.0)), np.sqrt(max(g2 - a2, 0.0))
        if r2 > r1:
            roots.append(g1 - r1 * (g2 - g1) / (r2 - r1))
        roots = [r for r in roots if lo < r < hi]
        if not roots:
            return None
        est = float(np.mean(roots))
    cand = hi * (1.0 - 0.9 * gap) if est >= hi * (1.0 - gap) else est * (1.0 + 0.3 * gap)
    return cand if lo < cand < hi else None


def _power_fit_root(points: list[tuple[float, float]], lo: float) -> float | None:
    """γ* of f = k (γ − γ*)^q through three (γ, a) pairs with increasing γ, f = γ − a: the largest γ* < γ₁
    (above ``lo``) where the log-log slopes of the two segments agree; ``None`` when there is none."""
    G = np.array([g for g, _ in points])
    F = np.array([g - a for g, a in points])
    if not (0 < F[0] < F[1] < F[2]):
        return None
    span = G[0] - lo if lo > 0 else 0.5 * G[0]
    if not span > 1e-9 * G[0]:
        return None
    y = np.log(F)

    def mismatch(gs):
        with np.errstate(invalid="ignore", divide="ignore"):
            x = np.log(G[None, :] - np.atleast_1d(gs)[:, None])
            return (y[1] - y[0]) / (x[:, 1] - x[:, 0]) - (y[2] - y[1]) / (x[:, 2] - x[:, 1])

    cand = G[0] - np.geomspace(1e-9 * G[0], span, 300)
    r = mismatch(cand)
    ok = np.isfinite(r)
    flips = np.flatnonzero(ok[:-1] & ok[1:] & (np.sign(r[:-1]) != np.sign(r[1:])))
    if not flips.size:
        return None
    i = int(flips[0])
    from scipy.optimize import brentq

    return float(brentq(lambda g: float(mismatch(g)[0]), cand[i + 1], cand[i], xtol=1e-12 * G[0]))


@blas_pinned
def design_hinf(
    subsystem: Subsystem,
    model: Environment | None = None,
    *,
    alpha: float = 0.2,
    regularization: Regularization | None = None,
    gap: float = DEFAULT_GAP,
    gamma_start: float | None = None,
    max_iter: int = 100,
) -> ModuleController:
    """H∞ module controller for G⁺ minimizing J_α (eq. Jalp), with a verified γ.

    γ is iterated here, calling SLICOT SB10FD at a fixed γ (same controllers as SB10AD with ``job=4``, in
    half the time).  A γ is accepted only when the
    controller it returns makes the closed loop of the regularized plant stable and the independently
    computed norm (:func:`~retrofit_control.norms.hinf_norm`) of that loop is ≤ γ.  After the first
    accepted γ, γ is probed just below the last norm with a growing step, or set by a secant estimate of
    the fixed point γ = ‖closed loop‖∞, then bisected (in log scale) once neither applies; the iteration
    stops at a relative gap ``(γ_hi − γ_lo)/γ_hi ≤ gap``.  The norms that steer it are gains attained near
    each loop's peak (:func:`~retrofit_control.modal.modal_peak_estimate`, lower bounds: a γ is rejected
    when one exceeds it); the controller returned is the accepted one with the smallest certified norm
    (:func:`~retrofit_control.norms.stable_peak_gain`), and if that norm leaves a gap above ``gap`` the
    iteration continues from it with certified norms.  ``gamma_lower`` is the largest γ at which SB10FD
    failed, the loop was unstable, or the controller's attained gain exceeded γ by more than
    :data:`OVERSHOOT` (relative).
    BLAS runs on one thread during the design (several times faster for these small problems).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    model : Environment, optional
        Ḡ_apx; ``None`` designs for G isolated (Ḡ_apx = 0).
    alpha : float
        Control weight α > 0.
    regularization : Regularization, optional
        ε_n and ε_x (defaults 1e-3).
    gap : float
        Relative stopping gap of the γ bisection.
    gamma_start : float, optional
        First γ tried (defaults to a bound from the plant).

    Returns
    -------
    ModuleController
        With ``gamma`` the achieved (verified) closed-loop norm of the regularized plant and ``j_alpha``
        the unregularized J_α.

    Raises
    ------
    UnstabilizableError
        G⁺ is not stabilizable from u or not detectable from (ŷ, ŵ).
    SynthesisError
        No γ was accepted.
    """
    alpha = _check_alpha(alpha)
    reg = regularization or Regularization()
    plus = _design_model(subsystem, model)
    check_stabilizable(plus)
    plant, sizes = generalized_plant(plus, alpha, reg)
    d = plus.dims

    iterations = 0
    certify_each = False  # True once estimates have misled the iteration (see below)
    candidates: list[tuple[float, float, LTI, modal.ModalForm | None, LTI | None]] = []

    def attempt(gamma: float):
        nonlocal iterations
        iterations += 1
        try:
            out = slicot.sb10fd_hinf_controller(
                plant.A, plant.B, plant.C, plant.D, n_u=sizes["nu"], n_y=sizes["ny"], gamma=gamma
            )
        except Exception:  # slycot signals infeasibility through exceptions
            return None
        K = _to_controller(out[0], out[1], out[2], out[3], sizes["ny"], d)
        cl = lft_closed_loop(plant, sizes, K)
        mf = modal.modal_form(cl.A)
        certified = mf is None or certify_each
        if certified:  # the certified norm at once (AB13DD for a nearly defective loop)
            stable, achieved = stable_peak_gain(cl.A, cl.B, cl.C, cl.D, mf=mf)
        else:  # a gain attained near the peak steers the iteration; the result is certified at the end
            stable = modal_is_stable(mf)
            achieved = modal.modal_peak_estimate(mf, cl.B, cl.C, cl.D)[0] if stable else np.inf
        if not stable:
            return None
        if not np.isfinite(achieved) or achieved > gamma * (1 + OVERSHOOT):
            return None  # a gain above γ is attained: the controller misses γ (also without certification)
        candidates.append((achieved, gamma, K, None if certified else mf, cl))
        return K, achieved

    gamma = float(gamma_start) if gamma_start else 1.0
    best = None
    lo = 0.0
    # Bracket: grow γ until accepted.
    for _ in range(60):
        res = attempt(gamma)
        if res is not None:
            best = res
            break
        lo = gamma
        gamma *= 4.0
    if best is None:
        raise SynthesisError(
            f"H∞ synthesis found no stabilizing controller up to γ = {gamma:.3g}; the plant may be badly scaled "
            "or nearly unstabilizable; try a larger regularization (eps_n, eps_x) or another model"
        )

    def approach(gamma: float, hi: float) -> None:
        # Approach from above: the norm a(γ) of an accepted controller is close to the optimum γ* and
        # a(γ) → γ* as γ ↓ γ*; try the secant estimate of the fixed point a(γ*) = γ*, or probe just below the
        # last norm with a growing step; bisect (in log scale) when neither applies.
        nonlocal lo
        accepted = [(gamma, hi)]
        step = 0.9 * gap
        probing = True
        for _ in range(max_iter):
            if hi - lo <= gap * hi:
                break
            mid = _secant_gamma(accepted, lo, hi, gap)
            probe = hi * (1.0 - step)
            if probing and probe > lo and (mid is None or (mid < hi * (1.0 - gap) and probe < mid)):
                mid = probe  # the more aggressive of the two, unless the secant closes the bracket
            if mid is None:
                probing = False
                mid = np.sqrt(lo * hi) if lo > 0 else hi / 2
                if (hi - mid) <= 0.25 * gap * hi or (mid - lo) <= 0.25 * gap * hi:
                    mid = 0.5 * (lo + hi)
            res = attempt(mid)
            if res is None:
                lo = mid
                probing = False
            else:
                accepted.append((mid, res[1]))
                hi = min(hi, res[1])
                step *= 4.0

    approach(gamma, best[1])
    K, achieved, gamma_K = _certified(candidates)
    if achieved - lo > gap * achieved:
        # the estimates were low: continue from the certified controller with certified norms only
        # (every rejection so far stands: an attained gain above γ, or no controller at γ)
        certify_each = True
        candidates[:] = [(achieved, gamma_K, K, None, None)]
        approach(gamma_K, achieved)
        K, achieved, _ = _certified(candidates)
    return ModuleController(
        lti=K,
        method="hinf",
        gamma=float(achieved),
        j_alpha=j_alpha(plus, K, alpha),
        alpha=alpha,
        regularization=reg,
        iterations=iterations,
        gamma_lower=float(lo),
    )


def design_h2(
    subsystem: Subsystem,
    model: Environment | None = None,
    *,
    alpha: float = 0.2,
    regularization: Regularization | None = None,
) -> ModuleController:
    """H2 (LQG) module controller for G⁺ on the regularized plant of :func:`design_hinf` (SLICOT SB10HD).

    Minimizes the H2 norm of d, n → (z, ε_x x⁺, αu); ``j_alpha`` reports the resulting H∞ J_α.
    """
    alpha = _check_alpha(alpha)
    reg = regularization or Regularization()
    plus = _design_model(subsystem, model)
    check_stabilizable(plus)
    plant, sizes = generalized_plant(plus, alpha, reg)
    try:
        Ak, Bk, Ck, Dk, _ = slicot.sb10hd_h2_controller(plant.A, plant.B, plant.C, plant.D, n_u=sizes["nu"], n_y=sizes["ny"])
    except Exception as exc:
        raise SynthesisError(f"H2 synthesis (SLICOT SB10HD) failed: {exc}; try a larger regularization") from exc
    K = _to_controller(Ak, Bk, Ck, Dk, sizes["ny"], plus.dims)
    if not is_stable(lft_closed_loop(plant, sizes, K).A):
        raise SynthesisError("H2 synthesis returned a controller that does not stabilize G⁺; try a larger regularization")
    return ModuleController(lti=K, method="h2", j_alpha=j_alpha(plus, K, alpha), alpha=alpha, regularization=reg)


def module_controller_from_matrices(
    subsystem: Subsystem,
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    *,
    model: Environment | None = None,
    require_stabilizing: bool = True,
    method: str = "matrices",
) -> ModuleController:
    """A module controller supplied as matrices, inputs ordered (ŷ, ŵ), outputs u.

    Raises
    ------
    ShapeError
        The sizes do not fit the subsystem (inputs dim y + dim w, outputs dim u).
    UnstabilizableError
        ``require_stabilizing`` and K̂ does not stabilize G⁺ (Theorem 3.3 needs it to).
    """
    d = subsystem.dims
    K = LTI(A, B, C, D)
    subsystem.check_module_controller(K)
    K = _to_controller(K.A, K.B, K.C, K.D, K.n_inputs, d)
    if require_stabilizing and not stabilizes(subsystem, K, model):
        raise UnstabilizableError(
            "the given module controller does not stabilize the design model G⁺ (eq. localstab is unstable); "
            "Theorem 3.3 needs a stabilizing K̂: redesign it for G closed with the approximate model"
        )
    alpha = None
    return ModuleController(lti=K, method=method, alpha=alpha)
