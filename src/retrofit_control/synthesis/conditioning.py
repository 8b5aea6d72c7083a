"""How well-conditioned a module controller K̂ and its design loop are (eq. localstab), and when to warn.

A design whose state matrices have ill-conditioned eigenvalues, or whose controller is much stiffer than the
design model G⁺, is computed with few correct digits: :func:`controller_conditioning` and
:func:`loop_conditioning` measure it (the eigenvalue condition numbers ‖vᵢ‖‖wᵢ‖ of
:func:`~retrofit_control.linalg.modal.modal_form`, the condition number of the eigenvector basis and the
stiffness ‖A_K‖₁ / max(1, ‖A⁺‖₁)), :func:`conditioning_warning` words the
:class:`~retrofit_control.errors.IllConditionedDesignWarning` (thresholds :data:`CONDITION_WARN`,
:data:`STIFF_RATIO`).  Reported with every design (:attr:`ModuleController.conditioning
<retrofit_control.synthesis.module_controller.ModuleController.conditioning>`); the names are also importable
from :mod:`retrofit_control.synthesis.module_controller`, where they were first.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg import modal
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.scaling import balanced
from retrofit_control.model.systems import Subsystem

#: An eigenvalue condition number (‖vᵢ‖‖wᵢ‖) of K̂'s or of the design loop's state matrix above this draws
#: :class:`~retrofit_control.errors.IllConditionedDesignWarning`: rounding ε‖A‖ moves such an eigenvalue by
#: more than 1e-8 ‖A‖, the scale of the stability tolerances (:mod:`retrofit_control.linalg.norms`).
CONDITION_WARN = 1e8
#: ‖A_K‖₁ above this multiple of max(1, ‖A⁺‖₁) (both balanced) draws the warning too: the controller's
#: fastest modes are then 1e7 times the plant's, and the loop's slow eigenvalues keep at most 9 digits.
#: Measured on 100 random α = 0.01 designs (``strategies.cases``, seed 7): ratios up to 3.5e6 at the optimum,
#: 1.7e5 with the default γ margin.
STIFF_RATIO = 1e7


def _eigen_conditions(mf: modal.ModalForm | None) -> tuple[float, float]:
    """(largest eigenvalue condition number, cond₂ of the unit-column eigenvector basis) of a modal form."""
    if mf is None:
        return np.inf, np.inf
    with np.errstate(all="ignore"):
        vcond = float(np.linalg.cond(mf.V))
    return float(mf.condition), vcond if np.isfinite(vcond) else np.inf


def stiffness(K: LTI, plus: Subsystem) -> float:
    """‖A_K‖₁ / max(1, ‖A⁺‖₁), both balanced (:func:`~retrofit_control.linalg.scaling.balanced`).

    Parameters
    ----------
    K : LTI
        K̂.
    plus : Subsystem
        G⁺.

    Returns
    -------
    float
        0 for a static K̂.
    """
    return (float(np.linalg.norm(balanced(K.A)[0], 1)) if K.A.size else 0.0) / modal.matrix_scale(plus.A)


def controller_conditioning(A: np.ndarray) -> dict[str, float]:
    """‖A‖₁, the largest eigenvalue condition number and the eigenvector basis' condition number of ``A``.

    Parameters
    ----------
    A : numpy.ndarray
        A state matrix (K̂'s, or a closed loop's).

    Returns
    -------
    dict
        ``a_k_norm1`` (‖A‖₁), ``a_k_balanced_norm1`` (‖A‖₁ after the package's balancing), ``a_k_eigenvalue_condition``
        (max ‖vᵢ‖‖wᵢ‖) and ``a_k_eigenvector_condition`` (cond₂ V with unit columns); ``inf`` when defective.
    """
    A = np.asarray(A, dtype=float)
    if not A.size:
        return {"a_k_norm1": 0.0, "a_k_balanced_norm1": 0.0, "a_k_eigenvalue_condition": 1.0,
                "a_k_eigenvector_condition": 1.0}
    econd, vcond = _eigen_conditions(modal.modal_form(A, max_condition=np.inf))
    return {
        "a_k_norm1": float(np.linalg.norm(A, 1)),
        "a_k_balanced_norm1": float(np.linalg.norm(balanced(A)[0], 1)),
        "a_k_eigenvalue_condition": econd,
        "a_k_eigenvector_condition": vcond,
    }


def loop_conditioning(plus: Subsystem, K: LTI, mf: modal.ModalForm | None = None) -> dict[str, float]:
    """Eigenvalue and eigenvector-basis condition numbers of the design loop's state matrix (eq. localstab).

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂.
    mf : ModalForm, optional
        A modal form of that state matrix already computed (the regularized loop of the synthesis has the
        same state matrix).

    Returns
    -------
    dict
        ``loop_eigenvalue_condition``, ``loop_eigenvector_condition`` and ``stiffness`` (:func:`stiffness`).
    """
    if mf is None:
        from retrofit_control.synthesis.module_controller import design_loop  # that module imports this one

        mf = modal.modal_form(design_loop(plus, K).A, max_condition=np.inf)
    econd, vcond = _eigen_conditions(mf)
    return {"loop_eigenvalue_condition": econd, "loop_eigenvector_condition": vcond, "stiffness": stiffness(K, plus)}


def conditioning_warning(conditioning: dict[str, float]) -> str | None:
    """The message of :class:`~retrofit_control.errors.IllConditionedDesignWarning` for a design, or ``None``.

    Parameters
    ----------
    conditioning : dict
        :attr:`~retrofit_control.synthesis.module_controller.ModuleController.conditioning`.

    Returns
    -------
    str or None
        Why the design is ill-conditioned (:data:`CONDITION_WARN`, :data:`STIFF_RATIO`).
    """
    why = []
    for key, label in (("a_k_eigenvalue_condition", "K̂'s"), ("loop_eigenvalue_condition", "the design loop's")):
        v = conditioning.get(key)
        if v is not None and not v <= CONDITION_WARN:
            why.append(f"{label} eigenvalue condition number is {v:.3g}")
    st = conditioning.get("stiffness")
    if st is not None and not st <= STIFF_RATIO:
        why.append(f"‖A_K‖₁ is {st:.3g} times the design model's ‖A⁺‖₁")
    if not why:
        return None
    return ("the module controller is ill-conditioned (" + "; ".join(why) + "): its loops are computed with few "
            "correct digits; redesign with a larger gamma_margin or regularization (eps_n, eps_x)")
