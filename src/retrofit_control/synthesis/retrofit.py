"""Retrofit controllers: the extended output rectifier XR and u = K(y, w, v) (Theorem 3.3).

State-space realization (eq. ssK, exrecti), generalized to a dynamic module controller K̂ and a
dynamic approximate model Ḡ_apx (x_a its state):

    x̂'  = A x̂ + L (v − v̂),        v̂ = Ḡ_apx (w − Γ x̂)
    ŷ   = y − C x̂,  ŵ = w − Γ x̂,   u = K̂(ŷ, ŵ)

With Ḡ_apx = 0 it is the output rectifier of Proposition 2.2.  Inputs are always ordered (y, w, v).

Every controller here *is* a labelled :class:`control.StateSpace` (:class:`~retrofit_control.model.convert.ControllerSystem`)
named by G's signals, and acts as **u = +K(y, w, v)**: positive feedback in python-control's terms
(``control.feedback(plant, K, sign=1)``).
"""

from __future__ import annotations

import numpy as np

from retrofit_control.errors import SystemTypeError
from retrofit_control.linalg.lti import LTI, series
from retrofit_control.model.convert import ControllerSystem, as_controller, as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    as_module_controller,
    hat_names,
    prove_stabilizing,
)


def extended_rectifier(subsystem: Subsystem, model: Environment | None = None) -> LTI:
    """The extended output rectifier XR : (y, w, v) → (ŷ, ŵ) (eq. exrecti), state (x̂, x_a).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    model : Environment, LTI or control.StateSpace, optional
        Ḡ_apx (``None`` or zero: the output rectifier R of eq. outrec).

    Returns
    -------
    LTI
        Inputs named by G's y, w, v signals, outputs by the (ŷ, ŵ) names of
        :func:`~retrofit_control.synthesis.module_controller.hat_names`.
    """
    G = as_subsystem(subsystem)
    d = G.dims
    M = as_environment(model, argument="model", allow_none=True)
    M = M if M is not None else Environment.zero(d.v, d.w)
    G.check_environment(M)
    n, na = G.n, M.n_states
    # v̂ = C_a x_a + D_a (w − Γ x̂)
    A = np.block([[G.A + G.L @ M.D @ G.Gamma, -G.L @ M.C], [-M.B @ G.Gamma, M.A]])
    B = np.block(
        [
            [np.zeros((n, d.y)), -G.L @ M.D, G.L],
            [np.zeros((na, d.y)), M.B, np.zeros((na, d.v))],
        ]
    )
    C = np.block([[-G.C, np.zeros((d.y, na))], [-G.Gamma, np.zeros((d.w, na))]])
    D = np.block(
        [
            [np.eye(d.y), np.zeros((d.y, d.w + d.v))],
            [np.zeros((d.w, d.y)), np.eye(d.w), np.zeros((d.w, d.v))],
        ]
    )
    return LTI(A, B, C, D, inputs=G.names("y", "w", "v"), outputs=hat_names(G))


class RetrofitController(ControllerSystem):
    """A retrofit controller u = K(y, w, v) = K̂ XR (Theorem 3.1 / 3.3, eq. ssK).

    A labelled :class:`control.StateSpace`: inputs G's y, w, v signals (in that order), outputs its u
    signals; it acts as u = +K(y, w, v).  ``control.bode(K)``, ``control.forced_response(K, …)`` and
    ``control.interconnect([plant, K], …)`` take it as it is.

    Parameters
    ----------
    lti : LTI
        Realization with inputs (y, w, v) and outputs u; state (x̂, x_a, x_K).
    module_controller : ModuleController
        K̂.
    model : Environment
        Ḡ_apx used in the rectifier.
    stabilization : StabilityVerdict, optional
        The proven verdict that K̂ stabilizes G⁺ (eq. localstab).
    """

    kind = "retrofit"

    def __init__(self, lti: LTI, module_controller: ModuleController, model: Environment,
                 stabilization: object | None = None) -> None:
        super().__init__(lti, {"lti": lti, "module_controller": module_controller, "model": model,
                               "stabilization": stabilization})

    def _repr_facts(self) -> list[str]:
        M, v = self.model, self.stabilization
        out = ["Ḡ_apx " + ("static" if M.is_static else f"of order {M.n_states}")]
        if v is not None:
            out.append("K̂ stabilizes G⁺: " + ("proven" if v.status == "stable" else v.status))
        return out

    @property
    def stabilization(self):
        """The proven verdict that K̂ stabilizes G⁺ (a :class:`~retrofit_control.linalg.verdicts.StabilityVerdict`),
        ``None`` when assembled with ``require_stabilizing=False``."""
        return self._fields.get("stabilization")

    @property
    def module_controller(self) -> ModuleController:
        """K̂ : (ŷ, ŵ) → u."""
        return self._fields["module_controller"]

    @property
    def model(self) -> Environment:
        """Ḡ_apx used in the rectifier."""
        return self._fields["model"]


class SimpleController(ControllerSystem):
    """The simple controller u = K̂(y, w) of eq. (worec): K̂ without the rectifier, for comparison.

    Not a retrofit controller: it can destabilize the network (Section 2.3).  Its realization takes
    (y, w, v) like a retrofit controller's, with a zero column block for v, so both close the same loop;
    a labelled :class:`control.StateSpace` acting as u = +K(y, w, v).

    Parameters
    ----------
    lti : LTI
        Realization with inputs (y, w, v) and outputs u; the state of K̂.
    module_controller : ModuleController
        K̂.
    """

    kind = "simple"

    def __init__(self, lti: LTI, module_controller: ModuleController) -> None:
        super().__init__(lti, {"lti": lti, "module_controller": module_controller})

    def _repr_facts(self) -> list[str]:
        return ["not a retrofit controller (for comparison)"]

    @property
    def module_controller(self) -> ModuleController:
        """K̂ : (ŷ, ŵ) → u."""
        return self._fields["module_controller"]


def retrofit_controller(
    subsystem: Subsystem, module_controller: ModuleController, model: Environment | None = None, *,
    require_stabilizing: bool = True,
) -> RetrofitController:
    """Assemble K = K̂ ∘ XR (Theorem 3.3, eq. ssK), from a K̂ proven to stabilize G⁺.

    For any Ḡ_apx and any K̂ that stabilizes G⁺ (eq. localstab), the result keeps the network stable
    under every admissible environment (Theorem 3.3).  K̂ is therefore accepted only when the proven verdict
    on the design loop (:func:`~retrofit_control.synthesis.module_controller.stabilization_verdict`) is
    "stable": the package's own designs (``design_hinf``, ``design_h2``, ``module_controller_from_matrices``,
    ``reduce_module_controller``) carry that proof for their (G, Ḡ_apx), so it is not recomputed; any other
    K̂, or another model, costs one eigendecomposition of the design loop (6 ms on the paper's network).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u designed for G⁺ (e.g. :func:`~retrofit_control.synthesis.hinf.design_hinf`);
        a bare system's inputs are taken in the order (ŷ, ŵ).
    model : Environment, LTI or control.StateSpace, optional
        The Ḡ_apx that K̂ was designed with (``None``: Ḡ_apx = 0).
    require_stabilizing : bool
        Refuse a K̂ not proven to stabilize G⁺ (default).  ``False`` only to decompose a loop that is no
        retrofit control (e.g. K̂ = 0 for the network without control): Theorem 3.3 does not hold for it.

    Returns
    -------
    RetrofitController
        u = +K(y, w, v), inputs and outputs named by G's signals; ``stabilization`` is the verdict (``None``
        with ``require_stabilizing=False``).

    Raises
    ------
    SystemTypeError
        An argument of the wrong type.
    ShapeError
        Sizes that do not fit G.
    UnstabilizableError
        K̂ is proven not to stabilize G⁺ (the message of ``retrofit design`` for such a K̂ file), or that it
        does cannot be decided (:func:`~retrofit_control.synthesis.module_controller.prove_stabilizing`).
    """
    G = as_subsystem(subsystem)
    d = G.dims
    khat = as_module_controller(module_controller, G)
    M = as_environment(model, argument="model", allow_none=True)
    M = M if M is not None else Environment.zero(d.v, d.w)
    verdict = None
    if require_stabilizing:
        G.check_environment(M)
        verdict = prove_stabilizing(G, khat, M)
    K = series(extended_rectifier(G, M), khat.lti)
    lti = LTI(K.A, K.B, K.C, K.D, inputs=K.inputs, outputs=G.labels["u"])
    return RetrofitController(lti=lti, module_controller=khat, model=M, stabilization=verdict)


def simple_controller(subsystem: Subsystem, module_controller: ModuleController) -> SimpleController:
    """The "simple controller" u = K̂(y, w) of eq. (worec), with a zero column block for v.

    Not a retrofit controller: it can destabilize the network (Section 2.3).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u, applied to (y, w) directly.

    Returns
    -------
    SimpleController
        u = +K(y, w, v) with zero v columns, named by G's signals.
    """
    G = as_subsystem(subsystem)
    d = G.dims
    khat = as_module_controller(module_controller, G)
    K = khat.lti
    B = np.hstack([K.B, np.zeros((K.n_states, d.v))])
    D = np.hstack([K.D, np.zeros((d.u, d.v))])
    lti = LTI(K.A, B, K.C, D, inputs=G.names("y", "w", "v"), outputs=G.labels["u"])
    return SimpleController(lti=lti, module_controller=khat)


def as_retrofit_controller(
    controller: object, *, argument: str = "controller", caller: str = "this function"
) -> RetrofitController:
    """``controller`` itself if it is a :class:`RetrofitController`, else :class:`~retrofit_control.errors.SystemTypeError`.

    The cascade of Theorem 3.3 and the numbers γ̂⁺, γ̌⁺ of Theorem 3.2 need K̂ and Ḡ_apx, which only a
    :class:`RetrofitController` carries; a bare state-space controller is refused with a pointer to
    :func:`retrofit_control.analysis.evaluation.evaluate_loop`, which takes any controller.

    Parameters
    ----------
    controller : RetrofitController
        The controller.
    argument : str
        The argument's name, used in error messages.
    caller : str
        The function that needs it, used in error messages.

    Returns
    -------
    RetrofitController

    Raises
    ------
    SystemTypeError
        Anything else.
    """
    if isinstance(controller, RetrofitController):
        return controller
    raise SystemTypeError(
        f"{argument}: {caller} needs the RetrofitController returned by retrofit_controller (its K̂ and Ḡ_apx give "
        f"the cascade of Theorem 3.3), got {type(controller).__name__}; for any other controller "
        "(a SimpleController, an LTI, a control.StateSpace) use evaluate_loop or closed_loop"
    )


def controller_lti(controller: RetrofitController | SimpleController | LTI | None) -> LTI | None:
    """The realization of a controller u = +K(y, w, v) (``None`` stays): see
    :func:`retrofit_control.model.convert.as_controller`.

    Parameters
    ----------
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        A controller u = +K(y, w, v), or ``None`` for no control.

    Returns
    -------
    LTI or None
        Its state-space realization, inputs ordered (y, w, v).

    Raises
    ------
    SystemTypeError
        Anything else.
    """
    return as_controller(controller)
