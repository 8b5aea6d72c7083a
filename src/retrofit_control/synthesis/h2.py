"""H2 (LQG) module controller for G⁺ on the regularized plant of eq. (Jalp), SLICOT SB10HD."""

from __future__ import annotations

from collections.abc import Sequence

from retrofit_control import defaults
from retrofit_control.errors import SynthesisError
from retrofit_control.linalg import slicot
from retrofit_control.linalg.checks import expect_type
from retrofit_control.linalg.resources import DESIGN_FACTOR, require_dense
from retrofit_control.linalg.stability import is_stable
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    StabilizationProof,
    balanced_design_model,
    check_performance_channels,
    check_stabilizable,
    controller_from_matrices,
    design_key,
    design_loop,
    design_model,
    generalized_plant,
    lft_closed_loop,
)
from retrofit_control.synthesis.weights import Weights, check_weights, performance_j


def design_h2(
    subsystem: Subsystem,
    model: Environment | None = None,
    *,
    alpha: float | Sequence[float] = defaults.ALPHA,
    regularization: Regularization | None = None,
    weights: Weights | None = None,
) -> ModuleController:
    """H2 (LQG) module controller for G⁺ on the regularized plant of :func:`design_hinf` (SLICOT SB10HD).

    Minimizes the H2 norm of d, n → (z, ε_x x⁺, αu); ``j_alpha`` reports the resulting H∞ J_α.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    model : Environment, LTI or control.StateSpace, optional
        Ḡ_apx (inputs w, outputs v); ``None`` designs for G isolated (Ḡ_apx = 0).
    alpha : float or sequence of float
        Control weight α > 0 (or one per u channel), in its range of :data:`retrofit_control.defaults.RANGES`.
    regularization : Regularization, optional
        ε_n and ε_x (defaults 1e-3), in their ranges.
    weights : Weights, optional
        Per-channel and first-order frequency weights on z and u, in the generalized plant only.

    Returns
    -------
    ModuleController
        K̂ : (ŷ, ŵ) → u, acting as u = +K̂(ŷ, ŵ).

    Raises
    ------
    SystemTypeError
        ``subsystem`` is not a Subsystem, or ``model`` is not a system w → v.
    ArgumentError
        ``regularization`` is not a Regularization.
    ParameterError
        α, ε_n or ε_x outside its usable range.
    ShapeError
        The subsystem has no disturbance input d or no performance output z (T_zd is empty).
    ResourceLimitError
        The synthesis would not fit in memory.
    UnstabilizableError
        G⁺ is not stabilizable from u or not detectable from (ŷ, ŵ).
    SynthesisError
        SB10HD failed or returned a controller that does not stabilize G⁺.
    """
    subsystem = as_subsystem(subsystem)
    model = as_environment(model, argument="model", allow_none=True)
    check_performance_channels(subsystem, "design_h2")
    alpha, weights = check_weights(subsystem, alpha, weights, "design_h2")
    if regularization is not None:
        expect_type(regularization, Regularization, "regularization", owner="design_h2")
    reg = (regularization or Regularization()).check_usable()
    n_plus = subsystem.n + (0 if model is None else model.n_states)
    require_dense(2 * n_plus, f"design_h2: the synthesis for a {n_plus}-state design model G⁺", factor=DESIGN_FACTOR,
                  hint="the synthesis is dense: reduce the subsystem or the environment model to fewer states")
    plus = balanced_design_model(design_model(subsystem.balanced(), None if model is None else model.balanced()))
    check_stabilizable(plus)
    plant, sizes = generalized_plant(plus, alpha, reg, weights)
    try:
        Ak, Bk, Ck, Dk, _ = slicot.sb10hd_h2_controller(plant.A, plant.B, plant.C, plant.D, n_u=sizes["nu"], n_y=sizes["ny"])
    except Exception as exc:
        raise SynthesisError(f"H2 synthesis (SLICOT SB10HD) failed: {exc}; try a larger regularization") from exc
    K = controller_from_matrices(Ak, Bk, Ck, Dk, sizes["ny"], plus)
    Acl = lft_closed_loop(plant, sizes, K).A  # the design loop's state matrix (eq. localstab), with the filters'
    verdict = judge(Acl if weights is None else design_loop(plus, K).A)
    if verdict.status == "unstable" or not is_stable(Acl):
        raise SynthesisError("H2 synthesis returned a controller that does not stabilize G⁺; try a larger regularization")
    info = {"stabilization": StabilizationProof(design_key(subsystem, model), verdict)}
    if weights is not None:
        info["weights"] = weights
    return ModuleController(lti=K, method="h2", j_alpha=performance_j(plus, K, alpha, weights), alpha=alpha,
                            regularization=reg, info=info)
