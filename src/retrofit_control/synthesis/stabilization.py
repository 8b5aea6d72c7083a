"""Does a module controller K̂ stabilize the design model G⁺? A proven verdict (eq. localstab, Theorem 3.3).

Theorem 3.3 needs K̂ to stabilize G⁺_(y,w)u: :func:`stabilization_verdict` judges the state matrix of the
design loop (:func:`~retrofit_control.synthesis.module_controller.design_loop`) with the three-valued
:func:`retrofit_control.linalg.verdicts.judge` (memoized per design model and K̂),
:func:`prove_stabilizing` refuses a K̂ that is not proven stabilizing with
:class:`~retrofit_control.errors.UnstabilizableError` naming the verdict, and :func:`stabilizes` is the
yes/no answer.  The names are also importable from :mod:`retrofit_control.synthesis.module_controller`,
where they were first.
"""

from __future__ import annotations

from dataclasses import dataclass

from retrofit_control.errors import UnstabilizableError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    as_module_controller,
    design_key,
    design_loop,
    design_model,
)


@dataclass(frozen=True)
class StabilizationProof:
    """A proven verdict that K̂ stabilizes G⁺ (eq. localstab), tied to the G⁺ it was proven for.

    Attributes
    ----------
    key : str
        :func:`design_key` of the (G, Ḡ_apx) the verdict is about.
    verdict : StabilityVerdict
        :func:`retrofit_control.linalg.verdicts.judge` of the design loop's state matrix.
    """

    key: str
    verdict: object


#: The message of :class:`~retrofit_control.errors.UnstabilizableError` for a K̂ proven not to stabilize G⁺
#: (``retrofit design`` with a ``[module_controller] file``, ``retrofit_controller``).
NOT_STABILIZING = (
    "the given module controller does not stabilize the design model G⁺ (eq. localstab is unstable); "
    "Theorem 3.3 needs a stabilizing K̂: redesign it for G closed with the approximate model"
)


def stabilization_verdict(subsystem: Subsystem, module_controller: ModuleController | LTI,
                          model: Environment | None = None):
    """The proven three-valued verdict on the design loop of eq. (localstab): does K̂ stabilize G⁺?

    :func:`retrofit_control.linalg.verdicts.judge` of the state matrix of :func:`design_loop` (no mode set
    aside: Theorem 3.3 needs the loop G⁺–K̂ asymptotically stable).  A proof recorded with K̂ for the same
    (G, Ḡ_apx) (:func:`design_key`: by the package's own syntheses, or by an earlier call) is reused
    instead of a second eigendecomposition.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx (``None``: no model).

    Returns
    -------
    StabilityVerdict
        ``"stable"``, ``"unstable"`` or ``"undecided"``, with the reason.
    """
    from retrofit_control.linalg.verdicts import judge

    subsystem = as_subsystem(subsystem)
    model = as_environment(model, argument="model", allow_none=True)
    khat = as_module_controller(module_controller, subsystem)
    key = design_key(subsystem, model)
    proof = khat.info.get("stabilization")
    if isinstance(proof, StabilizationProof) and proof.key == key:
        return proof.verdict
    memo = khat.__dict__.setdefault("_stabilization_proofs", {})
    if key not in memo:
        plus = design_model(subsystem, model)
        memo[key] = judge(design_loop(plus, khat.lti).A)
    return memo[key]


def prove_stabilizing(subsystem: Subsystem, module_controller: ModuleController | LTI,
                        model: Environment | None = None):
    """The proven verdict that K̂ stabilizes G⁺ (:func:`stabilization_verdict`), or the error that it does not.

    The one rule of every constructor of a retrofit controller (Theorem 3.3 holds for a K̂ that stabilizes
    G⁺, eq. localstab, and only for such a K̂).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx.

    Returns
    -------
    StabilityVerdict
        Status ``"stable"``.

    Raises
    ------
    UnstabilizableError
        The design loop is proven unstable (:data:`NOT_STABILIZING`), or its stability cannot be decided.
    """
    v = stabilization_verdict(subsystem, module_controller, model)
    if v.status == "unstable":
        raise UnstabilizableError(NOT_STABILIZING)
    if v.status != "stable":
        raise UnstabilizableError(
            "whether the given module controller stabilizes the design model G⁺ could not be decided "
            f"(eq. localstab: {v.reason}); Theorem 3.3 needs a K̂ proven to stabilize it: redesign it for G "
            "closed with the approximate model (e.g. with a larger regularization eps_n, eps_x)"
        )
    return v


def stabilizes(subsystem: Subsystem, module_controller: ModuleController | LTI, model: Environment | None = None) -> bool:
    """Does K̂ stabilize G⁺ (the matrix of eq. (localstab) is stable, generalized to dynamic K̂, Ḡ_apx)?

    True when the proven verdict (:func:`stabilization_verdict`) is ``"stable"``; False when it is
    ``"unstable"`` or ``"undecided"``.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx (``None``: no model).

    Returns
    -------
    bool
    """
    return stabilization_verdict(subsystem, module_controller, model).stable
