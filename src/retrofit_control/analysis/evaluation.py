"""Evaluation of a controller on a network: stability, ‖T_zd‖∞ and, for a retrofit controller, γ̂⁺, γ̌⁺ and
the bounds of Theorem 3.2 from its cascade.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.cascade import Cascade, bounds_hold, cascade, cascade_verdict
from retrofit_control.analysis.closed_loop import closed_loop, loop_verdict, t_zd
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import (
    cached_modal_form,
    modal_form,
    modal_hinf_norm,
)
from retrofit_control.linalg.norms import (
    _peak_gain,
    modal_or_ab13dd_norm,
)
from retrofit_control.linalg.verdicts import StabilityVerdict
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import RetrofitController, as_retrofit_controller
from retrofit_control.synthesis.sampled import as_sampled_controller


@dataclass(frozen=True)
class Performance:
    """Numbers of one retrofit design under one environment (Theorem 3.2).

    Attributes
    ----------
    stable : bool
        The closed loop is proven internally stable (``verdict.status == "stable"``; the proven null mode
        of the pre-existing network set aside).
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    gamma_hat : float
        γ̂⁺ = ‖T̂⁺_zd‖∞, the assumed performance level.
    gamma_check : float
        γ̌⁺ = ‖G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd‖∞, the gap.
    bounds_hold : bool
        ``|γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺`` (eq. Tul2), to a relative tolerance.
    max_real : float
        Largest real part of the closed-loop eigenvalues judged (all but the proven null mode).
    verdict : StabilityVerdict or None
        The three-valued verdict (:func:`~retrofit_control.analysis.cascade.cascade_verdict`): status,
        reason, whether certified, the modes set aside.
    """

    stable: bool
    hinf: float
    gamma_hat: float
    gamma_check: float
    bounds_hold: bool
    max_real: float
    verdict: StabilityVerdict | None = None

    @property
    def status(self) -> str:
        """``"stable"``, ``"unstable"`` or ``"undecided"``."""
        return self.verdict.status if self.verdict is not None else ("stable" if self.stable else "unstable")

    @property
    def reason(self) -> str:
        """How the verdict was reached."""
        return self.verdict.reason if self.verdict is not None else ""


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
    environment = as_environment(environment, subsystem=subsystem)
    controller = as_retrofit_controller(controller, caller="evaluate_retrofit")
    if cas is None:  # on well-scaled realizations of G, Ḡ, Ḡ_apx and K̂: the numbers do not depend on state scaling
        cas = cascade(*_balanced_retrofit(subsystem, environment, controller))
    up_mf, mf = cas.modal_forms
    verdict, hinf = _cascade_verdict_and_norm(cas)
    g_hat = modal_or_ab13dd_norm(up_mf, cas.zhat)
    g_check = modal_or_ab13dd_norm(mf, cas.zcheck)
    return Performance(
        stable=verdict.stable,
        hinf=hinf,
        gamma_hat=g_hat,
        gamma_check=g_check,
        bounds_hold=bounds_hold(hinf, g_hat, g_check),
        max_real=verdict.max_real,
        verdict=verdict,
    )


def _loop_norm(mf, T: LTI, verdict: StabilityVerdict, offset: int = 0) -> float:
    """‖T‖∞ of a loop whose verdict is known: ``inf`` unless proven stable.

    The norm's own marginal-mode rule (:func:`~retrofit_control.linalg.norms.hinf_norm`) measures modes
    against ``‖A‖₁``; where it calls a proven-stable loop unstable (a slow genuine mode next to a large
    controller), the norm is computed on the realization with the proven null mode removed
    (:func:`_without_null_modes`) by the modal branch-and-bound or AB13DD, which assume stability.
    """
    if not verdict.stable:
        return np.inf
    val = modal_or_ab13dd_norm(mf, T)
    if np.isfinite(val):
        return val
    R = _without_null_modes(T, verdict.null_modes, offset)
    rmf = modal_form(R.A)
    out = modal_hinf_norm(rmf, R.B, R.C, R.D, A=R.A) if rmf is not None and R.A.size else None
    return float(out[0]) if out is not None else float(_peak_gain(R.A, R.B, R.C, R.D)[0])


def _without_null_modes(T: LTI, modes: tuple, offset: int) -> LTI:
    """The realization without the proven null modes (states from ``offset`` on; each ``v`` extended by zeros
    above it, each mode in the coordinates left by the previous one).

    In the coordinates ``P⁻¹x`` (``P = I + (v − e_k) e_kᵀ``) the mode's state drives nothing and z reads it
    only through ``C v`` (zero to rounding), so deleting it leaves the same transfer function:
    ``(A[~k, ~k] − v[~k] A[k, ~k], B[~k] − v[~k] B[k], C[:, ~k], D)``.
    """
    A, B, C = T.A, T.B, T.C
    for mode in modes:
        n = A.shape[0]
        v = np.zeros(n)
        v[offset : offset + mode.vector.size] = mode.vector
        k = offset + mode.index
        idx = np.array([i for i in range(n) if i != k], dtype=int)
        A, B, C = A[np.ix_(idx, idx)] - np.outer(v[idx], A[k, idx]), B[idx] - np.outer(v[idx], B[k]), C[:, idx]
    return LTI(A, B, C, T.D)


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
        Proven internally stable (``verdict.status == "stable"``; only the pre-existing network's proven
        null mode set aside).
    hinf : float
        ‖T_zd‖∞ (inf unless stable).
    max_real : float
        Largest real part of the eigenvalues judged.
    worst_eigenvalue : complex
        An eigenvalue with that real part (nan when there is none).
    verdict : StabilityVerdict or None
        The three-valued verdict with its reason.
    """

    stable: bool
    hinf: float
    max_real: float
    worst_eigenvalue: complex
    verdict: StabilityVerdict | None = None

    @property
    def status(self) -> str:
        """``"stable"``, ``"unstable"`` or ``"undecided"``."""
        return self.verdict.status if self.verdict is not None else ("stable" if self.stable else "unstable")

    @property
    def reason(self) -> str:
        """How the verdict was reached."""
        return self.verdict.reason if self.verdict is not None else ""


@blas_pinned
def evaluate_loop(subsystem: Subsystem, environment: Environment, controller=None, *, norm: bool = True,
                  null_modes: tuple | None = None) -> LoopVerdict:  # fmt: skip
    """Stability, ‖T_zd‖∞ and the worst visible eigenvalue of the loop of G, Ḡ and any controller.

    One modal form of the loop's state matrix serves the verdict, the norm and the eigenvalue (the
    pre-existing system's, ``controller=None``, is cached per environment).  The verdict is three-valued
    (:func:`~retrofit_control.analysis.closed_loop.loop_verdict`: the whole loop, only the proven null mode
    set aside).  A :class:`~retrofit_control.synthesis.retrofit.RetrofitController` is judged on its
    cascade instead, exactly as :func:`evaluate_retrofit` judges it (Theorem 3.3), so the two agree.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v); ``None``: the network without control.  A discrete-time controller (a
        :class:`~retrofit_control.synthesis.sampled.SampledController`, or a :class:`control.StateSpace` with
        ``dt`` > 0) is judged on the sampled-data loop at its sample time
        (:func:`~retrofit_control.analysis.sampled.sampled_verdict`): ``max_real`` is then ``ln ρ / Ts``,
        ``worst_eigenvalue`` ``ln(μ) / Ts`` (continuous-time equivalents) and ``hinf`` nan (the sampled-data
        norm is not computed).
    norm : bool
        Compute ``hinf`` (``False``: nan, for a caller that needs only the verdict and ``max_real``; the
        verdict is the same).
    null_modes : tuple of NullMode, optional
        The pre-existing network's proven null modes, when known
        (:func:`~retrofit_control.analysis.closed_loop.loop_verdict`); a continuous-time, non-retrofit
        controller only.

    Returns
    -------
    LoopVerdict
    """
    subsystem = as_subsystem(subsystem)
    environment = as_environment(environment, subsystem=subsystem)
    if as_sampled_controller(controller) is not None:  # the sampled-data loop at the controller's Ts
        from retrofit_control.analysis.sampled import sampled_verdict

        s = sampled_verdict(subsystem, environment, controller)
        return LoopVerdict(stable=s.stable, hinf=np.nan, max_real=s.growth_rate, worst_eigenvalue=s.equivalent_eigenvalue,
                           verdict=s.verdict)
    if isinstance(controller, RetrofitController):
        v, hinf = _cascade_verdict_and_norm(cascade(*_balanced_retrofit(subsystem, environment, controller)))
        return LoopVerdict(stable=v.stable, hinf=hinf, max_real=v.max_real, worst_eigenvalue=v.worst, verdict=v)
    K = as_controller(controller, subsystem=subsystem)
    G, E = subsystem.balanced(), environment.balanced()
    Kb = None if K is None else K.balanced()
    loop = closed_loop(G, E, Kb)
    mf = cached_modal_form(loop.A) if controller is None else modal_form(loop.A)
    verdict = loop_verdict(G, E, Kb, loop, mf, null_modes=null_modes)
    mr = verdict.max_real
    hinf = _loop_norm(mf, t_zd(loop, subsystem), verdict) if norm else np.nan
    worst = verdict.worst
    if not np.isfinite(worst.real) and np.isfinite(mr):
        lam = mf.lam if mf is not None else np.linalg.eigvals(loop.A)
        worst = complex(lam[np.argmin(np.abs(lam.real - mr))]) if lam.size else complex("nan")
    return LoopVerdict(stable=verdict.stable, hinf=hinf, max_real=mr, worst_eigenvalue=worst, verdict=verdict)


def _cascade_verdict_and_norm(cas: Cascade) -> tuple[StabilityVerdict, float]:
    """The retrofit loop's verdict and ‖T_zd‖∞ from its cascade (shared by :func:`evaluate_retrofit` and
    :func:`evaluate_loop`)."""
    verdict = cascade_verdict(cas)
    return verdict, _loop_norm(cas.modal_forms[1], cas.t_zd(), verdict, cas.upstream.n_states)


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
