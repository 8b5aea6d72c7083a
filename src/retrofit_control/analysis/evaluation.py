"""Evaluation of a controller on a network: stability, ‖T_zd‖∞ and, for a retrofit controller, γ̂⁺, γ̌⁺ and
the bounds of Theorem 3.2 from its cascade.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.cascade import Cascade, bounds_hold, cascade
from retrofit_control.analysis.closed_loop import closed_loop, loop_stability, t_zd
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.modal import (
    cached_modal_form,
    modal_form,
)
from retrofit_control.linalg.norms import (
    modal_or_ab13dd_norm,
)
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import RetrofitController, as_retrofit_controller


@dataclass(frozen=True)
class Performance:
    """Numbers of one retrofit design under one environment (Theorem 3.2).

    Attributes
    ----------
    stable : bool
        The closed loop is internally stable (marginal modes unobservable from z allowed).
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    gamma_hat : float
        γ̂⁺ = ‖T̂⁺_zd‖∞, the assumed performance level.
    gamma_check : float
        γ̌⁺ = ‖G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd‖∞, the gap.
    bounds_hold : bool
        ``|γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺`` (eq. Tul2), to a relative tolerance.
    max_real : float
        Largest real part of the closed-loop eigenvalues that z can see.
    """

    stable: bool
    hinf: float
    gamma_hat: float
    gamma_check: float
    bounds_hold: bool
    max_real: float


@blas_pinned
def evaluate_retrofit(
    subsystem: Subsystem, environment: Environment, controller: RetrofitController, cas: Cascade | None = None
) -> Performance:
    """‖T_zd‖∞, γ̂⁺, γ̌⁺ and the check of Theorem 3.2 for one retrofit loop.

    Everything is computed on the cascade realization (eq. sstzd; same transfer function and eigenvalues
    as the direct loop, whose identity is tested), from one modal form of its state matrix
    (:attr:`Cascade.modal_forms`, the pre-existing block's part cached per environment).  Where the modal
    form is unavailable, stability is judged on the Schur form and the norms by AB13DD.  ``cas``, the
    loop's :func:`cascade` when the caller already has it, is used instead of building it again.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v (the true environment, or any admissible one).
    controller : RetrofitController
        From :func:`~retrofit_control.synthesis.retrofit.retrofit_controller` (its K̂ and Ḡ_apx give the
        cascade; for any other controller use :func:`evaluate_loop`).
    cas : Cascade, optional
        The loop's cascade, when already computed.

    Returns
    -------
    Performance

    Raises
    ------
    SystemTypeError
        ``controller`` is not a RetrofitController, or another argument of the wrong type.
    """
    subsystem = as_subsystem(subsystem)
    environment = as_environment(environment)
    controller = as_retrofit_controller(controller, caller="evaluate_retrofit")
    if cas is None:  # on well-scaled realizations of G, Ḡ, Ḡ_apx and K̂: the numbers do not depend on state scaling
        cas = cascade(*_balanced_retrofit(subsystem, environment, controller))
    T = cas.t_zd()
    up_mf, mf = cas.modal_forms
    stable, mr = loop_stability(T.A, T.C, mf)
    g_hat = modal_or_ab13dd_norm(up_mf, cas.zhat)
    g_check = modal_or_ab13dd_norm(mf, cas.zcheck)
    hinf = modal_or_ab13dd_norm(mf, T) if stable else np.inf
    return Performance(
        stable=stable,
        hinf=hinf,
        gamma_hat=g_hat,
        gamma_check=g_check,
        bounds_hold=bounds_hold(hinf, g_hat, g_check),
        max_real=mr,
    )


def _balanced_retrofit(subsystem: Subsystem, environment: Environment, controller: RetrofitController):
    """G, Ḡ and the controller with well-scaled realizations (``.balanced()``: the same systems); the
    objects themselves when they are well scaled already (the common case: nothing is rebuilt)."""
    khat = controller.module_controller
    model, klti = controller.model.balanced(), khat.lti.balanced()
    if model is not controller.model or klti is not khat.lti:
        controller = RetrofitController(
            lti=controller.lti, module_controller=ModuleController(lti=klti, method=khat.method), model=model
        )
    return subsystem.balanced(), environment.balanced(), controller


@dataclass(frozen=True)
class LoopVerdict:
    """Stability and performance of one closed loop (:func:`evaluate_loop`).

    Attributes
    ----------
    stable : bool
        Internally stable up to marginal modes hidden from z.
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    max_real : float
        Largest real part of the eigenvalues that z can see.
    worst_eigenvalue : complex
        An eigenvalue with that real part (nan when there is none).
    """

    stable: bool
    hinf: float
    max_real: float
    worst_eigenvalue: complex


@blas_pinned
def evaluate_loop(subsystem: Subsystem, environment: Environment, controller=None) -> LoopVerdict:
    """Stability, ‖T_zd‖∞ and the worst visible eigenvalue of the loop of G, Ḡ and any controller.

    One modal form of the loop's state matrix serves the verdict, the norm and the eigenvalue (the
    pre-existing system's, ``controller=None``, is cached per environment); Schur form and AB13DD where it
    is unavailable.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v); ``None``: the network without control.

    Returns
    -------
    LoopVerdict
    """
    subsystem = as_subsystem(subsystem)
    environment = as_environment(environment)
    K = as_controller(controller)
    loop = closed_loop(subsystem.balanced(), environment.balanced(), None if K is None else K.balanced())
    dz = subsystem.dims.z
    mf = cached_modal_form(loop.A) if controller is None else modal_form(loop.A)
    stable, mr = loop_stability(loop.A, loop.C[:dz], mf)
    hinf = modal_or_ab13dd_norm(mf, t_zd(loop, subsystem)) if stable else np.inf
    lam = mf.lam if mf is not None else np.linalg.eigvals(loop.A)
    worst = complex(lam[np.argmin(np.abs(lam.real - mr))]) if lam.size and np.isfinite(mr) else complex("nan")
    return LoopVerdict(stable=stable, hinf=hinf, max_real=mr, worst_eigenvalue=worst)


def evaluate_controller(subsystem: Subsystem, environment: Environment, controller=None) -> tuple[bool, float, float]:
    """``(stable, ‖T_zd‖∞, max_real)`` of :func:`evaluate_loop`, for any controller (``None``: no control).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v).

    Returns
    -------
    tuple of (bool, float, float)
    """
    v = evaluate_loop(subsystem, environment, controller)
    return v.stable, v.hinf, v.max_real


def no_control_hinf(subsystem: Subsystem, environment: Environment) -> float:
    """‖T_zd‖∞ of the pre-existing network without control.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    float
    """
    return evaluate_controller(subsystem, environment, None)[1]
