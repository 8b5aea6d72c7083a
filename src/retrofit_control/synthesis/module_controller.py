"""Module-controller design for the design model G⁺ (eq. Jalp, Theorem 3.3, eq. localstab).

A module controller K̂ : (ŷ, ŵ) → u stabilizes G⁺_(y,w)u.  Three sources:

* :func:`retrofit_control.synthesis.hinf.design_hinf` — H∞ output feedback minimizing J_α = ‖(z, αu)‖ / ‖d‖
  (eq. Jalp), with our own γ iteration around SLICOT SB10FD (Glover–Doyle formulas) at a fixed γ;
* :func:`retrofit_control.synthesis.h2.design_h2` — H2 (LQG) output feedback on the same plant, SLICOT SB10HD;
* :func:`module_controller_from_matrices` — a controller the user brings.

This module holds what they share: the :class:`ModuleController` type, the regularized generalized plant
and the design loop of eq. (localstab).  The checks before a synthesis (α, the gap, the channels, the
stabilizability test) are in :mod:`retrofit_control.synthesis.design_checks`, the conditioning of a design in
:mod:`retrofit_control.synthesis.conditioning`, the proof that K̂ stabilizes G⁺ in
:mod:`retrofit_control.synthesis.stabilization`; their names are still importable from here.

The paper's plant is singular: the measurement is noiseless and G may have a marginal mode that z
cannot see (the oscillator network's common angle).  A documented regularization makes the standard
H∞/H2 assumptions hold: measurement-noise channels ε_n·n added to (ŷ, ŵ) and a state penalty ε_x·x
added to the performance output.  Both are reported with the design.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from retrofit_control import defaults
from retrofit_control.errors import ParameterError, SystemTypeError
from retrofit_control.linalg.checks import moved_names, number_in_range
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.convert import ControllerSystem, as_controller, as_environment, as_subsystem
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.conditioning import (  # noqa: F401 - moved there, re-exported
    CONDITION_WARN,
    STIFF_RATIO,
    conditioning_warning,
    controller_conditioning,
    loop_conditioning,
    stiffness,
)
from retrofit_control.synthesis.design_checks import (  # noqa: F401 - moved there, re-exported
    STIFF_SCALE,
    check_alpha,
    check_gap,
    check_performance_channels,
    check_stabilizable,
)

#: Defaults of the regularization and of the γ iteration's gap (:mod:`retrofit_control.defaults`).
DEFAULT_EPS_N = defaults.EPS_N
DEFAULT_EPS_X = defaults.EPS_X
DEFAULT_GAP = defaults.GAP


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
        for k in ("eps_n", "eps_x"):  # any positive value describes a plant; the syntheses need their RANGES
            v = getattr(self, k)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v) or v <= 0:
                raise ParameterError(f"regularization {k} must be a positive finite number, got {v!r}")

    def check_usable(self) -> Regularization:
        """``self`` if ε_n and ε_x are in the ranges a synthesis can handle (:data:`retrofit_control.defaults.RANGES`).

        Raises
        ------
        ParameterError
            ε_n or ε_x outside its range (the message names it and the range).
        """
        for k in ("eps_n", "eps_x"):
            number_in_range(getattr(self, k), f"regularization {k}", defaults.RANGES[k])
        return self


def _field(name: str, doc: str) -> property:
    """A read-only attribute of a controller, stored with its constructor arguments."""
    return property(lambda self: self._fields[name], doc=doc)


class ModuleController(ControllerSystem):
    """A module controller K̂ : (ŷ, ŵ) → u (eq. modcons), with how it was obtained.

    A labelled :class:`control.StateSpace` (``control.bode(khat)`` works), inputs (ŷ, ŵ) named after G's
    y and w signals (``theta2`` → ``theta2_hat``; default names ``yhat[i]``, ``what[i]``), outputs u.  It
    acts as u = +K̂(ŷ, ŵ).

    Parameters
    ----------
    lti : LTI
        Realization; inputs ordered (ŷ, ŵ), outputs u.
    method : str
        ``"hinf"``, ``"h2"``, ``"file"``, ``"matrices"`` or ``"given"``.
    gamma : float or None
        For H∞: the achieved closed-loop norm of the regularized plant (≤ the accepted γ).
    j_alpha : float or None
        J_α of eq. (Jalp) for G⁺ closed with K̂, without regularization.
    alpha : float or None
        The control weight α.
    regularization : Regularization or None
        ε_n and ε_x of the synthesis.
    iterations : int
        Number of fixed-γ syntheses tried.
    gamma_lower : float or None
        Largest γ found infeasible (the optimum lies in [gamma_lower, gamma]).
    info : dict, optional
        Anything else the synthesis reports.
    """

    kind = "module"

    def __init__(
        self,
        lti: LTI,
        method: str,
        gamma: float | None = None,
        j_alpha: float | None = None,
        alpha: float | None = None,
        regularization: Regularization | None = None,
        iterations: int = 0,
        gamma_lower: float | None = None,
        info: dict | None = None,
    ) -> None:
        fields = dict(
            lti=lti, method=method, gamma=gamma, j_alpha=j_alpha, alpha=alpha, regularization=regularization,
            iterations=iterations, gamma_lower=gamma_lower, info=dict(info or {}),
        )
        super().__init__(lti, fields)

    method = _field("method", "How K̂ was obtained: ``hinf``, ``h2``, ``file``, ``matrices`` or ``given``.")
    gamma = _field("gamma", "H∞: the certified closed-loop norm of the regularized plant (≤ the accepted γ); else None.")
    j_alpha = _field("j_alpha", "J_α of eq. (Jalp) for G⁺ closed with K̂, without regularization (or None).")
    alpha = _field("alpha", "The control weight α (or None).")
    regularization = _field("regularization", "ε_n and ε_x of the synthesis (:class:`Regularization`, or None).")
    iterations = _field("iterations", "Number of fixed-γ syntheses tried.")
    gamma_lower = _field("gamma_lower", "Largest γ found infeasible (the optimum lies in [gamma_lower, gamma]).")
    info = _field("info", "Anything else the synthesis reports (dict).")

    def _repr_facts(self) -> list[str]:
        out = [f"method {self.method}"]
        if self.gamma is not None:
            out.append(f"γ = {self.gamma:.4g}")
        return out

    @property
    def gamma_optimal(self) -> float | None:
        """H∞: the smallest closed-loop norm of the γ iteration, within its gap of the optimum (certified when
        designed at the optimum; with a γ margin, the gain attained near the best loop's peak that was backed
        off from, :func:`~retrofit_control.synthesis.hinf.design_hinf`).  :attr:`gamma` for other methods."""
        return self.info.get("gamma_optimal", self.gamma)

    @property
    def conditioning(self) -> dict[str, float]:
        """How well-conditioned K̂'s realization is (:func:`controller_conditioning`), with the design loop's
        eigenvector condition numbers when the synthesis recorded them (``loop_*`` keys)."""
        out = dict(self.info.get("controller_conditioning") or controller_conditioning(self.lti.A))
        out.update(self.info.get("loop_conditioning", {}))
        return out

    @property
    def a_k_norm(self) -> float:
        """‖A_K‖₁ of K̂'s realization (0 for a static K̂)."""
        return self.conditioning["a_k_norm1"]

    @property
    def eigenvector_condition(self) -> float:
        """2-norm condition number of A_K's eigenvector basis (unit columns; ``inf`` when defective)."""
        return self.conditioning["a_k_eigenvector_condition"]


def hat_names(subsystem: Subsystem) -> tuple[str, ...]:
    """Names of the rectified signals (ŷ, ŵ), the inputs of K̂: ``theta2`` → ``theta2_hat``, ``y[0]`` → ``yhat[0]``.

    Parameters
    ----------
    subsystem : Subsystem
        G (or G⁺, which has G's names).

    Returns
    -------
    tuple of str
        dim y + dim w names, ŷ first.
    """
    out = []
    for group in ("y", "w"):
        for name in subsystem.labels[group]:
            m = re.fullmatch(rf"{group}\[(\d+)\]", name)
            out.append(f"{group}hat[{m.group(1)}]" if m else f"{name}_hat")
    return tuple(out)


def as_module_controller(
    module_controller: object, subsystem: Subsystem, *, argument: str = "module_controller"
) -> ModuleController:
    """K̂ as a :class:`ModuleController`, converted once; a bare system gets G's names and ``method="given"``.

    Parameters
    ----------
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u, inputs ordered (ŷ, ŵ) by position.
    subsystem : Subsystem
        G: the sizes (checked) and the signal names.
    argument : str
        The argument's name, used in error messages.

    Returns
    -------
    ModuleController

    Raises
    ------
    SystemTypeError
        Anything else (a retrofit controller, which takes (y, w, v), included).
    ShapeError
        The sizes do not fit G.
    """
    if isinstance(module_controller, ModuleController):
        subsystem.check_module_controller(module_controller.lti, source=argument)
        return module_controller
    if isinstance(module_controller, ControllerSystem):
        raise SystemTypeError(
            f"{argument}: got a {type(module_controller).__name__}; expected the module controller K̂ : (ŷ, ŵ) → u "
            "(a ModuleController, LTI or control.StateSpace), e.g. the result of design_hinf"
        )
    K = as_controller(module_controller, argument=argument, allow_none=False)
    subsystem.check_module_controller(K, source=argument)
    K = controller_from_matrices(K.A, K.B, K.C, K.D, K.n_inputs, subsystem)
    return ModuleController(lti=K, method="given")


# --------------------------------------------------------------------------------- plants
def design_model(subsystem: Subsystem, model: Environment | None) -> Subsystem:
    """The design model G⁺ of eq. (defGpls): G closed with Ḡ_apx (G itself for ``model=None``).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx (w → v); ``None`` means Ḡ_apx = 0 (Proposition 2.2).

    Returns
    -------
    Subsystem
        G⁺ with the ports and signal names of G.
    """
    subsystem = as_subsystem(subsystem)
    model = as_environment(model, argument="model", allow_none=True)
    if model is None:
        model = Environment.zero(subsystem.dims.v, subsystem.dims.w)
    return plus_subsystem(subsystem, model)


def balanced_design_model(plus: Subsystem) -> Subsystem:
    """G⁺ with a well-scaled state (:meth:`~retrofit_control.model.systems.Subsystem.balanced`), or G⁺ itself.

    The syntheses run on this realization: the design model's transfer functions are unchanged, so K̂ is a
    controller of G⁺ either way, and SLICOT never sees a realization whose entries span hundreds of orders
    of magnitude.  The state penalty ε_x·x⁺ of the regularization then applies to the balanced state.

    Parameters
    ----------
    plus : Subsystem
        G⁺ (eq. defGpls).

    Returns
    -------
    Subsystem
    """
    return plus.balanced()


def generalized_plant(plus: Subsystem, alpha, reg: Regularization, weights=None) -> tuple[LTI, dict[str, int]]:
    """The regularized generalized plant for G⁺ (eq. Jalp), optionally weighted.

    Inputs ``(d, n, u)`` with measurement noise n of size dim ŷ + dim ŵ; outputs
    ``(z, ε_x x⁺, α u, ŷ + ε_n n_y, ŵ + ε_n n_w)``; with ``weights``
    (:class:`~retrofit_control.synthesis.weights.Weights`) the performance outputs are ``(W_z z, ε_x x⁺, W_u u)``
    and the state is (x⁺, the filters' states).

    Parameters
    ----------
    plus : Subsystem
        The design model G⁺ (:func:`design_model`).
    alpha : float or sequence of float
        The control weight α of eq. (Jalp), or one per u channel.
    reg : Regularization
        ε_n and ε_x.
    weights : Weights, optional
        Per-channel and first-order frequency weights on z and u.

    Returns
    -------
    plant : LTI
        The generalized plant.
    sizes : dict
        ``{"nw": exogenous inputs, "nu": controls, "nz": performance outputs, "ny": measurements}``.
    """
    from retrofit_control.synthesis.weights import weighted_performance

    G = plus
    d = G.dims
    n, mu, md = G.n, d.u, d.d
    ny = d.y + d.w
    Aw, Bx, Bu, Cx, Cw, Du = weighted_performance(G.S, mu, alpha, weights)
    nw = Aw.shape[0]
    A = np.block([[G.A, np.zeros((n, nw))], [Bx, Aw]])
    Cx_z, Cx_u, Cw_z, Cw_u = Cx[: d.z], Cx[d.z:], Cw[: d.z], Cw[d.z:]
    C1 = np.block([[Cx_z, Cw_z], [reg.eps_x * np.eye(n), np.zeros((n, nw))], [Cx_u, Cw_u]])
    C2 = np.hstack([np.vstack([G.C, G.Gamma]), np.zeros((ny, nw))])
    B1 = np.vstack([np.hstack([G.W, np.zeros((n, ny))]), np.zeros((nw, md + ny))])
    B2 = np.vstack([G.B, Bu])
    D12 = np.vstack([Du[: d.z], np.zeros((n, mu)), Du[d.z:]])
    D21 = np.hstack([np.zeros((ny, md)), reg.eps_n * np.eye(ny)])
    B = np.hstack([B1, B2])
    C = np.vstack([C1, C2])
    D = np.block([[np.zeros((C1.shape[0], B1.shape[1])), D12], [D21, np.zeros((ny, mu))]])
    sizes = {"nw": B1.shape[1], "nu": mu, "nz": C1.shape[0], "ny": ny}
    return LTI(A, B, C, D), sizes


def weighted_j(plus: Subsystem, K: LTI, alpha, weights=None) -> float:
    """The weighted J_α: the H∞ norm of d → (W_z z, W_u u) for G⁺ closed with K̂ (no regularization).

    With no weights and a scalar α this is :func:`j_alpha` (eq. Jalp).

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂.
    alpha : float or sequence of float
        α, scalar or per u channel.
    weights : Weights, optional

    Returns
    -------
    float
        ``inf`` when the loop is unstable.
    """
    plant, sizes = generalized_plant(plus, alpha, Regularization(), weights)
    cl = lft_closed_loop(plant, sizes, K)
    d = plus.dims
    rows = [*range(d.z), *range(d.z + plus.n, d.z + plus.n + d.u)]
    sel = LTI(cl.A, cl.B[:, : d.d], cl.C[rows], cl.D[np.ix_(rows, range(d.d))])
    return hinf_norm(sel)


def lft_closed_loop(plant: LTI, sizes: dict[str, int], K: LTI) -> LTI:
    """Lower LFT of a generalized plant (with D22 = 0) and a controller, state (plant, K).

    Parameters
    ----------
    plant : LTI
        From :func:`generalized_plant`.
    sizes : dict
        Its sizes, as returned with it.
    K : LTI
        The controller (measurements → controls), acting as u = +K y.

    Returns
    -------
    LTI
        Exogenous inputs → performance outputs.
    """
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
    """G⁺ closed with K̂ (eq. localstab): d → (z, u, ŵ), state (x⁺, x_K).

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂ : (ŷ, ŵ) → u, acting as u = +K̂(ŷ, ŵ).

    Returns
    -------
    LTI
    """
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
    """J_α of eq. (Jalp): the H∞ norm of d → (z, αu) for G⁺ closed with K̂ (no regularization).

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂.
    alpha : float
        The control weight α.

    Returns
    -------
    float
        ``inf`` when the loop is unstable.
    """
    loop = design_loop(plus, K)
    pz, pu = plus.dims.z, plus.dims.u
    sel = loop.select(outputs=list(range(pz + pu)))
    C = sel.C.copy()
    C[pz:] *= alpha
    return hinf_norm(LTI(sel.A, sel.B, C, sel.D))


def design_key(subsystem: Subsystem, model: Environment | None) -> str:
    """A fingerprint of (G, Ḡ_apx) as given: the design model G⁺ a stabilization proof belongs to.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    model : Environment or None
        Ḡ_apx (``None``: Ḡ_apx = 0, the same key as a static zero model of G's sizes).

    Returns
    -------
    str
        A BLAKE2b digest (hex) of every matrix of G and Ḡ_apx, with their shapes.
    """
    import hashlib

    d = subsystem.dims
    M = model if model is not None else Environment.zero(d.v, d.w)
    h = hashlib.blake2b(digest_size=16)
    for a in (subsystem.A, subsystem.B, subsystem.L, subsystem.W, subsystem.Gamma, subsystem.S, subsystem.C,
              M.A, M.B, M.C, M.D):
        a = np.ascontiguousarray(a, dtype=float)
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


# ------------------------------------------------------------------------- synthesis helpers
def controller_from_matrices(Ak, Bk, Ck, Dk, nmeas: int, subsystem: Subsystem) -> LTI:
    """K̂ : (ŷ, ŵ) → u as an :class:`LTI` with labelled signals, from a synthesis's (possibly flat) arrays.

    Parameters
    ----------
    Ak, Bk, Ck, Dk : array_like
        The controller's matrices (SLICOT returns them with collapsed shapes for a static controller).
    nmeas : int
        Number of measured inputs, dim ŷ + dim ŵ.
    subsystem : Subsystem
        G or G⁺: the sizes and the signal names.

    Returns
    -------
    LTI
        Inputs named by :func:`hat_names`, outputs by G's u names.
    """
    d = subsystem.dims
    return LTI(
        np.atleast_2d(Ak),
        np.asarray(Bk).reshape(-1, nmeas),
        np.asarray(Ck).reshape(d.u, -1),
        np.asarray(Dk).reshape(d.u, nmeas),
        inputs=hat_names(subsystem),
        outputs=subsystem.labels["u"],
    )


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

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    A, B, C, D : array_like
        K̂'s realization; it acts as u = +K̂(ŷ, ŵ).
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx, for the stabilization check.
    require_stabilizing : bool
        Refuse a K̂ that does not stabilize G⁺.
    method : str
        Recorded as :attr:`ModuleController.method`.

    Returns
    -------
    ModuleController

    Raises
    ------
    ShapeError
        The sizes do not fit the subsystem (inputs dim y + dim w, outputs dim u).
    UnstabilizableError
        ``require_stabilizing`` and K̂ is not proven to stabilize G⁺ (Theorem 3.3 needs it to;
        :func:`prove_stabilizing`).
    """
    subsystem = as_subsystem(subsystem)
    K = LTI(A, B, C, D)
    subsystem.check_module_controller(K)
    K = controller_from_matrices(K.A, K.B, K.C, K.D, K.n_inputs, subsystem)
    info = {}
    if require_stabilizing:
        from retrofit_control.synthesis.stabilization import StabilizationProof, prove_stabilizing  # imports this module

        model = as_environment(model, argument="model", allow_none=True)
        info["stabilization"] = StabilizationProof(design_key(subsystem, model), prove_stabilizing(subsystem, K, model))
    return ModuleController(lti=K, method=method, alpha=None, info=info)


#: Names that moved to :mod:`retrofit_control.synthesis.stabilization`, still importable from here (imported on first use:
#: that module imports this one).
_MOVED = {name: "retrofit_control.synthesis.stabilization" for name in (
    "NOT_STABILIZING",
    "StabilizationProof",
    "prove_stabilizing",
    "stabilization_verdict",
    "stabilizes",
)}


__getattr__ = moved_names(__name__, _MOVED)  # PEP 562: the names first defined here
