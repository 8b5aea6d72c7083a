"""H∞ module controller for G⁺ minimizing J_α (eq. Jalp): :func:`design_hinf`, the default design.

How: our γ iteration around SLICOT SB10FD at a fixed γ.  The returned controller's closed-loop norm is
certified (:func:`retrofit_control.linalg.norms.stable_peak_gain`); the estimates that steer the iteration
are gains attained near each loop's peak.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from retrofit_control import defaults
from retrofit_control.errors import IllConditionedDesignWarning, SynthesisError
from retrofit_control.linalg import modal, slicot
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import expect_type, number_in_range
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import modal_is_stable, stable_peak_gain
from retrofit_control.linalg.resources import DESIGN_FACTOR, require_dense
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    StabilizationProof,
    balanced_design_model,
    check_gap,
    check_performance_channels,
    check_stabilizable,
    conditioning_warning,
    controller_conditioning,
    controller_from_matrices,
    design_key,
    design_loop,
    design_model,
    generalized_plant,
    lft_closed_loop,
    loop_conditioning,
    stiffness,
)
from retrofit_control.synthesis.weights import Weights, check_weights, performance_j

#: Relative excess of a controller's closed-loop norm over the γ it was synthesized for that the γ iteration
#: tolerates: near the optimum the loops are nearly all-pass and SB10FD's controllers overshoot γ by 1e-7 to
#: 2e-6 through rounding at γ's that are feasible.  Such a controller is kept with its own (certified)
#: norm; a larger excess makes γ count as infeasible (``gamma_lower``).
OVERSHOOT = 1e-5



def _certified(candidates: list) -> tuple[LTI, float, float, modal.ModalForm | None]:
    """The accepted controller with the smallest certified closed-loop norm ≤ its γ: ``(K, norm, γ, modal form
    of its loop or None)``.

    Candidates are ``(norm estimate, γ, K, modal form, closed loop)``; the estimate is a gain attained near
    the peak (a lower bound), or the certified norm itself when the modal form is ``None``.  They are
    certified in order of their estimates by :func:`~retrofit_control.linalg.norms.stable_peak_gain` (modal
    branch-and-bound, AB13DD where it declines); candidates are skipped once the best certified norm is
    below their estimates.
    """
    best: tuple[LTI, float, float] | None = None
    for est, gamma, K, mf, cl in sorted(candidates, key=lambda c: c[0]):
        if best is not None and best[1] <= est:
            break
        norm = est if mf is None else stable_peak_gain(cl.A, cl.B, cl.C, cl.D, mf=mf)[1]
        if np.isfinite(norm) and norm <= gamma * (1 + OVERSHOOT) and (best is None or norm < best[1]):
            best = (K, float(norm), float(gamma), mf)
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
    # The root in the flip's bracket by vectorized grid refinement: each pass evaluates the mismatch at 65 points
    # and keeps the first sign change, shrinking the bracket 64-fold, to 1e-12 γ₁ in about six passes. (Brent's
    # method from scipy.optimize did this before; importing scipy.optimize for it cost a design 0.18 s of start-up,
    # `benchmarks/startup.py`; this is only the estimate of the next trial γ, any root of the bracket serves.)
    a, b = float(cand[i + 1]), float(cand[i])
    for _ in range(20):
        if not b - a > 1e-12 * G[0]:
            break
        grid = np.linspace(a, b, 65)
        r = mismatch(grid)
        sign_change = np.flatnonzero(np.isfinite(r[:-1]) & np.isfinite(r[1:]) & (np.sign(r[:-1]) != np.sign(r[1:])))
        if not sign_change.size:
            break
        j = int(sign_change[0])
        a, b = float(grid[j]), float(grid[j + 1])
    return 0.5 * (a + b)


#: The first γ of the bracket when no ``gamma_start`` is given (and where a failed small ``gamma_start`` continues).
GAMMA_FIRST = 1.0


@blas_pinned
def design_hinf(
    subsystem: Subsystem,
    model: Environment | None = None,
    *,
    alpha: float | Sequence[float] = defaults.ALPHA,
    regularization: Regularization | None = None,
    weights: Weights | None = None,
    gap: float = defaults.GAP,
    gamma_start: float | None = None,
    max_iter: int = 100,
    gamma_margin: float = defaults.GAMMA_MARGIN,
    backoff_stiffness: float = defaults.BACKOFF_STIFFNESS,
    performance: bool = True,
    certificates: bool = True,
) -> ModuleController:
    """H∞ module controller for G⁺ minimizing J_α (eq. Jalp), with a verified γ.

    The default design: ``khat = rc.design_hinf(G, model, alpha=0.2)`` designs K̂ : (ŷ, ŵ) → u for G⁺, G
    closed with the model Ḡ_apx (``None``: no model), minimizing J_α = ‖(z, αu)‖ / ‖d‖; then
    ``rc.retrofit_controller(G, khat, model)`` gives the retrofit controller.  The returned ``gamma`` is a
    certified closed-loop norm; how the γ iteration, its acceptance tolerance and the back-off from a stiff
    optimum work is in the Notes below and in the numerics guide (``docs/guide/numerics.md``).

    Parameters
    ----------
    subsystem : Subsystem
        G (a :class:`control.StateSpace` must first be split into signal groups by
        :meth:`~retrofit_control.model.systems.Subsystem.from_statespace`).
    model : Environment, LTI or control.StateSpace, optional
        Ḡ_apx (inputs w, outputs v); ``None`` designs for G isolated (Ḡ_apx = 0).
    alpha : float or sequence of float
        Control weight α > 0, or one per u channel.
    regularization : Regularization, optional
        ε_n and ε_x (defaults 1e-3).
    weights : Weights, optional
        Per-channel and first-order frequency weights on z and u (:mod:`retrofit_control.synthesis.weights`):
        they enter the generalized plant only; ``gamma`` and ``j_alpha`` are then the weighted norms.
    gap : float
        Relative stopping gap of the γ bisection.
    gamma_start : float, optional
        First γ tried (default :data:`GAMMA_FIRST`); any positive value up to 1e300.  When it fails, the
        bracket continues from :data:`GAMMA_FIRST` (growing by 4), so the start changes the iterations, never
        whether a controller is found.
    max_iter : int
        Most fixed-γ syntheses after the first accepted γ (per phase of the iteration).
    gamma_margin : float
        Relative back-off from the optimal γ for a stiff optimum, in [0, 1] (0: design at the optimum).
    backoff_stiffness : float
        Back off when the optimal controller's ‖A_K‖₁ / max(1, ‖A⁺‖₁) exceeds this (0: always).
    performance : bool
        Compute ``j_alpha`` (J_α of eq. Jalp without regularization, one more H∞ norm); ``False`` leaves it
        ``None`` for a caller that needs only the controller (the same controller either way).
    certificates : bool
        Prove at once that K̂ stabilizes G⁺ (``info["stabilization"]``, eq. localstab) and compute the conditioning
        diagnostics (``info["loop_conditioning"]``, ``info["controller_conditioning"]``, and the
        :class:`~retrofit_control.errors.IllConditionedDesignWarning` they may raise).  ``False`` leaves them out
        for a caller that only judges loops with K̂ (the same controller and ``gamma`` either way): the proof is then
        made on demand by :func:`~retrofit_control.synthesis.stabilization.stabilization_verdict` (when a retrofit
        controller is built) and :attr:`ModuleController.conditioning` computes the controller's diagnostics when
        read.

    Returns
    -------
    ModuleController
        K̂ : (ŷ, ŵ) → u, acting as u = +K̂(ŷ, ŵ), with ``gamma`` the achieved (verified) closed-loop norm of
        the regularized plant and ``j_alpha`` the unregularized J_α.

    Raises
    ------
    SystemTypeError
        ``subsystem`` is not a Subsystem, or ``model`` is not a system w → v.
    ArgumentError
        ``regularization`` is not a Regularization.
    ParameterError
        α, ε_n, ε_x, ``gap``, ``gamma_start`` or ``max_iter`` outside its usable range
        (:data:`retrofit_control.defaults.RANGES`).
    ShapeError
        The subsystem has no disturbance input d or no performance output z (T_zd is empty).
    ResourceLimitError
        The synthesis would not fit in memory.
    UnstabilizableError
        G⁺ is not stabilizable from u or not detectable from (ŷ, ŵ).
    SynthesisError
        No γ was accepted.

    Notes
    -----
    γ is iterated here, calling SLICOT SB10FD at a fixed γ (same controllers as SB10AD with ``job=4``, in
    half the time).  A γ is accepted only when the
    controller it returns makes the closed loop of the regularized plant stable and the independently
    computed norm (:func:`~retrofit_control.linalg.norms.hinf_norm`) of that loop is ≤ γ.  After the first
    accepted γ, γ is probed just below the last norm with a growing step, or set by a secant estimate of
    the fixed point γ = ‖closed loop‖∞, then bisected (in log scale) once neither applies; the iteration
    stops at a relative gap ``(γ_hi − γ_lo)/γ_hi ≤ gap``.  The norms that steer it are gains attained near
    each loop's peak (:func:`~retrofit_control.linalg.modal.modal_peak_estimate`, lower bounds: a γ is rejected
    when one exceeds it); the controller returned is the accepted one with the smallest certified norm
    (:func:`~retrofit_control.linalg.norms.stable_peak_gain`), and if that norm leaves a gap above ``gap`` the
    iteration continues from it with certified norms.  ``gamma_lower`` is the largest γ at which SB10FD
    failed, the loop was unstable, or the controller's attained gain exceeded γ by more than
    :data:`OVERSHOOT` (relative).
    BLAS runs on one thread during the design (several times faster for these small problems).

    **Back-off from a stiff optimum.**  Near the optimum the central controller's state matrix can grow without
    bound (I − γ⁻²XY nearly singular): at α = 0.01, ‖A_K‖₁ up to 8e6 on random problems.  When the best
    controller of the iteration is stiff — ‖A_K‖₁ above ``backoff_stiffness`` times max(1, ‖A⁺‖₁), both
    balanced (:data:`retrofit_control.defaults.BACKOFF_STIFFNESS`, 1e4) — K̂ is synthesized once more at
    γ = (1 + ``gamma_margin``) × the smallest norm of the iteration (:data:`retrofit_control.defaults.GAMMA_MARGIN`,
    1e-2; that norm is the gain attained near the best loop's peak) and only that controller is certified:
    ‖A_K‖₁ then stays 8–30 times smaller, for at most the margin in γ and J_α.  When SB10FD or the
    certificate fails at that γ, the best controller is certified as above and the back-off retried from its
    certified norm; if that fails too the optimal controller is returned.  Designs that are not stiff (all
    the paper's: stiffness ≤ 136) are returned at the optimum, unchanged: there the back-off would cost
    up to 2.7× in the true ‖T_zd‖∞ at α = 0.01 (``benchmarks/hinf_conditioning.py``).  ``gamma_margin=0``
    never backs off, ``backoff_stiffness=0`` always does.  ``info`` holds ``gamma_optimal`` (the norm
    backed off from, or the certified optimum), ``gamma_margin``, ``gamma_margin_applied``,
    ``gamma_synthesized``, ``stiffness_optimal`` (the best controller's stiffness) and ``loop_conditioning``
    (:func:`~retrofit_control.synthesis.module_controller.loop_conditioning`);
    :class:`~retrofit_control.errors.IllConditionedDesignWarning` is emitted when the result is still
    ill-conditioned (:func:`~retrofit_control.synthesis.module_controller.conditioning_warning`).
    """
    subsystem = as_subsystem(subsystem)
    model = as_environment(model, argument="model", allow_none=True)
    check_performance_channels(subsystem, "design_hinf")
    alpha, weights = check_weights(subsystem, alpha, weights, "design_hinf")
    gap = check_gap(gap)
    if regularization is not None:
        expect_type(regularization, Regularization, "regularization", owner="design_hinf")
    if gamma_start is not None:
        gamma_start = number_in_range(gamma_start, "gamma_start", (1e-300, 1e300))
    max_iter = number_in_range(max_iter, "max_iter", (1, 10_000), integer=True)
    gamma_margin = number_in_range(gamma_margin, "gamma_margin", defaults.RANGES["gamma_margin"])
    backoff_stiffness = number_in_range(backoff_stiffness, "backoff_stiffness", (0.0, 1e300))
    reg = (regularization or Regularization()).check_usable()
    n_plus = subsystem.n + (0 if model is None else model.n_states)
    require_dense(2 * n_plus, f"design_hinf: the synthesis for a {n_plus}-state design model G⁺", factor=DESIGN_FACTOR,
                  hint="the synthesis is dense: reduce the subsystem or the environment model to fewer states")
    plus = balanced_design_model(design_model(subsystem.balanced(), None if model is None else model.balanced()))
    check_stabilizable(plus)
    plant, sizes = generalized_plant(plus, alpha, reg, weights)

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
        K = controller_from_matrices(out[0], out[1], out[2], out[3], sizes["ny"], plus)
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

    best = None
    lo = 0.0
    # Bracket: γ_start, then GAMMA_FIRST grown by 4 until accepted.  A γ_start below GAMMA_FIRST that fails is a
    # lower bound (from 1e-100, growing γ_start itself would stop at 1e-64: "no controller"); one above that
    # fails failed numerically (SB10FD at γ = 1e300), since a larger γ is never harder: it bounds nothing.
    schedule = [GAMMA_FIRST * 4.0**k for k in range(60)]
    if gamma_start:
        schedule = [float(gamma_start), *(g for g in schedule if g > gamma_start or gamma_start > GAMMA_FIRST)]
    for gamma in schedule:
        res = attempt(gamma)
        if res is not None:
            best = res
            break
        if gamma <= GAMMA_FIRST or gamma != gamma_start:
            lo = max(lo, gamma)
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
    backed = None
    tried = False
    best_est, _, best_K, _, _ = min(candidates, key=lambda c: c[0])
    stiff = stiffness(best_K, plus)
    if gamma_margin > 0 and stiff > backoff_stiffness:
        # back off from the smallest norm of the iteration (a gain attained near the peak of the best
        # controller's loop): one certificate, of the controller returned, instead of two
        optimum = float(best_est)
        backed = _backed_off(plant, sizes, plus, (1.0 + gamma_margin) * optimum)
        iterations += 1
        tried = True
    if backed is None:  # at the optimum (not stiff, or the back-off failed): the certified best controller
        K, achieved, gamma_K, mf = _certified(candidates)
        if achieved - lo > gap * achieved:
            # the estimates were low: continue from the certified controller with certified norms only
            # (every rejection so far stands: an attained gain above γ, or no controller at γ)
            certify_each = True
            candidates[:] = [(achieved, gamma_K, K, None, None)]
            approach(gamma_K, achieved)
            K, achieved, _, mf = _certified(candidates)
        optimum = float(achieved)
        if tried:
            backed = _backed_off(plant, sizes, plus, (1.0 + gamma_margin) * optimum)
            iterations += 1
    info: dict = {"gamma_optimal": optimum, "gamma_margin": float(gamma_margin), "gamma_synthesized": optimum,
                  "gamma_margin_applied": backed is not None, "stiffness_optimal": float(stiff)}
    if backed is not None:
        K, achieved, mf = backed
        info["gamma_synthesized"] = (1.0 + gamma_margin) * optimum
    # the proof that K̂ stabilizes G⁺ (eq. localstab), on the loop's eigendecomposition already computed: the
    # regularized loop has the design loop's state matrix; retrofit_controller reuses it
    # (with frequency weights that loop also holds the filters' states: the design loop is judged itself)
    if certificates:
        filtered = weights is not None and (weights.z_filter is not None or weights.u_filter is not None)
        info["stabilization"] = StabilizationProof(
            design_key(subsystem, model),
            judge(design_loop(plus, K).A) if filtered else judge(lft_closed_loop(plant, sizes, K).A, mf))
    if weights is not None:
        info["weights"] = weights
    if certificates:
        info["loop_conditioning"] = loop_conditioning(plus, K, mf)
        info["controller_conditioning"] = controller_conditioning(K.A)  # once: ModuleController.conditioning reads it
        msg = conditioning_warning({**info["controller_conditioning"], **info["loop_conditioning"]})
        if msg is not None:
            warnings.warn(f"design_hinf: {msg}", IllConditionedDesignWarning, stacklevel=3)
    return ModuleController(
        lti=K,
        method="hinf",
        gamma=float(achieved),
        j_alpha=performance_j(plus, K, alpha, weights) if performance else None,
        alpha=alpha,
        regularization=reg,
        iterations=iterations,
        gamma_lower=float(lo),
        info=info,
    )


def _backed_off(plant: LTI, sizes: dict[str, int], plus, gamma: float) -> tuple[LTI, float, modal.ModalForm | None] | None:
    """SB10FD's controller at ``gamma`` with its certified closed-loop norm and the loop's modal form, or
    ``None`` when it fails or misses ``gamma`` by more than :data:`OVERSHOOT`."""
    try:
        out = slicot.sb10fd_hinf_controller(plant.A, plant.B, plant.C, plant.D, n_u=sizes["nu"], n_y=sizes["ny"],
                                            gamma=gamma)
    except Exception:  # noqa: BLE001 - slycot signals infeasibility through exceptions
        return None
    K = controller_from_matrices(out[0], out[1], out[2], out[3], sizes["ny"], plus)
    cl = lft_closed_loop(plant, sizes, K)
    mf = modal.modal_form(cl.A)
    stable, norm = stable_peak_gain(cl.A, cl.B, cl.C, cl.D, mf=mf)
    if not stable or not np.isfinite(norm) or norm > gamma * (1 + OVERSHOOT):
        return None
    return K, float(norm), mf
