"""Retrofit controllers: the extended output rectifier XR and u = K(y, w, v) (Theorem 3.3).

State-space realization (eq. ssK, exrecti), generalized to a dynamic module controller K̂ and a
dynamic approximate model Ḡ_apx (x_a its state):

    x̂'  = A x̂ + L (v − v̂),        v̂ = Ḡ_apx (w − Γ x̂)
    ŷ   = y − C x̂,  ŵ = w − Γ x̂,   u = K̂(ŷ, ŵ)

With Ḡ_apx = 0 it is the output rectifier of Proposition 2.2.  Inputs are always ordered (y, w, v).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.linalg.checks import expect_type
from retrofit_control.linalg.lti import LTI, series
from retrofit_control.model.systems import (
    Environment,
    Subsystem,
    require_environment,
    require_subsystem,
    signal_names,
)
from retrofit_control.synthesis.module_controller import ModuleController


def extended_rectifier(subsystem: Subsystem, model: Environment | None = None) -> LTI:
    """The extended output rectifier XR : (y, w, v) → (ŷ, ŵ) (eq. exrecti), state (x̂, x_a).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    model : Environment, optional
        Ḡ_apx (``None`` or zero: the output rectifier R of eq. outrec).
    """
    G = require_subsystem(subsystem, "extended_rectifier")
    require_environment(model, "extended_rectifier", "model", optional=True)
    d = G.dims
    M = model if model is not None else Environment.zero(d.v, d.w)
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
    return LTI(
        A,
        B,
        C,
        D,
        inputs=signal_names("y", d.y) + signal_names("w", d.w) + signal_names("v", d.v),
        outputs=signal_names("yhat", d.y) + signal_names("what", d.w),
    )


@dataclass(frozen=True, eq=False)
class RetrofitController:
    """A retrofit controller u = K(y, w, v) = K̂ XR (Theorem 3.1 / 3.3, eq. ssK).

    Attributes
    ----------
    lti : LTI
        Realization with inputs (y, w, v) and outputs u; state (x̂, x_a, x_K).
    module_controller : ModuleController
        K̂.
    model : Environment
        Ḡ_apx used in the rectifier.
    """

    lti: LTI
    module_controller: ModuleController
    model: Environment

    #: What the controller is, as written in reports and controller files.
    kind = "retrofit"

    @property
    def n_states(self) -> int:
        """Controller order."""
        return self.lti.n_states

    def to_statespace(self):
        """As :class:`control.StateSpace` with named signals y[i], w[i], v[i] → u[i]."""
        return self.lti.to_statespace()


@dataclass(frozen=True, eq=False)
class SimpleController:
    """The simple controller u = K̂(y, w) of eq. (worec): K̂ without the rectifier, for comparison.

    Not a retrofit controller: it can destabilize the network (Section 2.3).  Its realization takes
    (y, w, v) like a retrofit controller's, with a zero column block for v, so both close the same loop.

    Attributes
    ----------
    lti : LTI
        Realization with inputs (y, w, v) and outputs u; the state of K̂.
    module_controller : ModuleController
        K̂.
    """

    lti: LTI
    module_controller: ModuleController

    #: What the controller is, as written in reports and controller files.
    kind = "simple"

    @property
    def n_states(self) -> int:
        """Controller order."""
        return self.lti.n_states

    def to_statespace(self):
        """As :class:`control.StateSpace` with named signals y[i], w[i], v[i] → u[i]."""
        return self.lti.to_statespace()


def retrofit_controller(
    subsystem: Subsystem, module_controller: ModuleController, model: Environment | None = None
) -> RetrofitController:
    """Assemble K = K̂ ∘ XR (Theorem 3.3, eq. ssK).

    For any Ḡ_apx and any K̂ that stabilizes G⁺ (eq. localstab), the result keeps the network stable
    under every admissible environment (Theorem 3.3).
    """
    require_subsystem(subsystem, "retrofit_controller")
    expect_type(module_controller, ModuleController, "module_controller", owner="retrofit_controller")
    require_environment(model, "retrofit_controller", "model", optional=True)
    d = subsystem.dims
    subsystem.check_module_controller(module_controller.lti)
    M = model if model is not None else Environment.zero(d.v, d.w)
    K = series(extended_rectifier(subsystem, M), module_controller.lti)
    lti = LTI(K.A, K.B, K.C, K.D, inputs=K.inputs, outputs=signal_names("u", d.u))
    return RetrofitController(lti=lti, module_controller=module_controller, model=M)


def simple_controller(subsystem: Subsystem, module_controller: ModuleController) -> SimpleController:
    """The "simple controller" u = K̂(y, w) of eq. (worec), with a zero column block for v.

    Not a retrofit controller: it can destabilize the network (Section 2.3).
    """
    require_subsystem(subsystem, "simple_controller")
    expect_type(module_controller, ModuleController, "module_controller", owner="simple_controller")
    d = subsystem.dims
    subsystem.check_module_controller(module_controller.lti)
    K = module_controller.lti
    B = np.hstack([K.B, np.zeros((K.n_states, d.v))])
    D = np.hstack([K.D, np.zeros((d.u, d.v))])
    lti = LTI(
        K.A,
        B,
        K.C,
        D,
        inputs=signal_names("y", d.y) + signal_names("w", d.w) + signal_names("v", d.v),
        outputs=signal_names("u", d.u),
    )
    return SimpleController(lti=lti, module_controller=module_controller)


def controller_lti(controller: RetrofitController | SimpleController | LTI | None) -> LTI | None:
    """The realization of a controller given as a :class:`RetrofitController`, a :class:`SimpleController` or an
    :class:`LTI` (``None`` stays).

    Parameters
    ----------
    controller : RetrofitController, SimpleController, LTI or None
        A controller u = K(y, w, v), or ``None`` for no control.

    Returns
    -------
    LTI or None
        Its state-space realization, inputs ordered (y, w, v).
    """
    if controller is None:
        return None
    expect_type(controller, (RetrofitController, SimpleController, LTI), "controller", owner="controller")
    return controller.lti if isinstance(controller, RetrofitController | SimpleController) else controller
