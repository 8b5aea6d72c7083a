"""Design from a case file: the computation behind ``retrofit design``.

:func:`design_case` — Ḡ_apx (Section 3) → K̂ for G⁺ (eq. Jalp) → u = K(y, w, v) (Theorem 3.3,
eq. ssK), and, when the true environment is known, the numbers of Theorem 3.2 (eq. Tul2).
:meth:`DesignResult.report` is the content of ``report.json``.  Nothing is written here: the files,
Markdown and figures are made by :func:`retrofit_control.reporting.design_report.write_design`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.cascade import Cascade, cascade
from retrofit_control.analysis.evaluation import Performance, evaluate_loop, evaluate_retrofit, no_control_hinf
from retrofit_control.analysis.sampled import sampled_verdict, stable_sample_time
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import IllConditionedDesignWarning, ParameterError, RetrofitError, prefixed
from retrofit_control.files.case import Case
from retrofit_control.files.matrices import CONTROLLER_ARRAYS, load_matrices
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import expect_type, finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.stability import spectral_abscissa
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.convert import FEEDBACK_SIGN
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.antiwindup import SaturatedRetrofitController, saturated_controller
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    conditioning_warning,
    design_model,
    module_controller_from_matrices,
)
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController, retrofit_controller, simple_controller
from retrofit_control.synthesis.sampled import DEFAULT_METHOD, SampledController, check_sample_time, discretize_controller
from retrofit_control.version import __version__


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Numbers of the design under the true environment Ḡ (Theorem 3.2, eq. Tul2).

    Attributes
    ----------
    preexisting_stable : bool
        The network without control is stable (Definition 2.1); always true for a loaded case.
    no_control_hinf : float
        ‖T_zd‖∞ without control.
    retrofit : Performance
        Stability, ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bound check of eq. (Tul2) for the retrofit controller.
    simple_stable : bool
        Stability of the simple controller u = K̂(y, w) (eq. worec) of the same K̂.
    simple_hinf : float
        Its ‖T_zd‖∞ (inf when unstable).
    modeling_error_hinf : float
        ‖Ḡ − Ḡ_apx‖∞ (eq. modeler; inf when the difference is unstable).
    cascade : Cascade
        ẑ and ž of eq. (sstzd), for the figures.
    simple_verdict : str
        The simple controller's three-valued verdict (``"stable"``, ``"unstable"``, ``"undecided"``).
    simple_reason : str
        How it was reached.
    """

    preexisting_stable: bool
    no_control_hinf: float
    retrofit: Performance
    simple_stable: bool
    simple_hinf: float
    modeling_error_hinf: float
    cascade: Cascade
    simple_verdict: str = ""
    simple_reason: str = ""


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Everything :func:`design_case` computed.

    Attributes
    ----------
    case : Case
    module_controller : ModuleController
        K̂ : (ŷ, ŵ) → u.
    controller : RetrofitController
        u = +K(y, w, v) = K̂ ∘ XR (Theorem 3.3, eq. ssK), inputs ordered (y, w, v).
    simple : SimpleController
        The simple controller u = K̂(y, w) of eq. (worec) with zero v columns (not a retrofit controller).
    evaluation : Evaluation or None
        ``None`` when the case has no ``[environment]``.
    zhat : LTI
        d → ẑ (G⁺ closed with K̂), available with or without an environment.
    warnings : list of str
        Warnings of the design (model kind, an ill-conditioned module controller, evaluation).
    design_model_slowest_mode : dict
        G⁺'s rightmost eigenvalue ``[re, im]`` and the three-valued verdict of its state matrix A⁺
        (``report.json``'s ``design_model_slowest_mode``); empty when not computed.
    saturated : SaturatedRetrofitController or None
        K behind the case's ``[actuator]`` limit, with its anti-windup and certificate (``None`` without
        ``[actuator]``).
    sampled_controller : SampledController or None
        K discretized at the requested sample time (``controller_discrete.npz``; ``None`` without one).
    sampled : dict or None
        ``report.json``'s ``sampled``: dt, method, the sampled-data verdict at dt under the case's environment,
        the largest sample time found stable per method.
    fault : FaultTraces or None
        With ``[grid]``: the grid study's fault simulated with no control, K and the simple controller
        (:func:`~retrofit_control.workflows.design_grid.fault_traces`), or why not (``report.json``'s ``fault``);
        ``None`` without ``[grid]``.
    """

    case: Case
    module_controller: ModuleController
    controller: RetrofitController
    simple: SimpleController
    evaluation: Evaluation | None
    zhat: LTI
    warnings: list[str] = field(default_factory=list)
    design_model_slowest_mode: dict = field(default_factory=dict)
    saturated: SaturatedRetrofitController | None = None
    sampled_controller: SampledController | None = None
    sampled: dict | None = None
    fault: object | None = None

    def actuator_report(self) -> dict | None:
        """``report.json``'s ``actuator``: the limit, anti-windup, ride-through, interface and the certificate."""
        sat, case = self.saturated, self.case
        if sat is None:
            return None
        rt = sat.ride_through
        iface = case.interface
        return {
            "limit": [finite_or_none(x) for x in sat.limit],
            "anti_windup": sat.anti_windup,
            "ride_through": {"voltage": rt.voltage, "hold": rt.hold} if rt else None,
            "interface": iface.v if iface else "rectangular",
            "states": sat.n_states,
            "certificate": sat.certificate.as_json(),
        }

    def report(self) -> dict:
        """The content of ``report.json`` (JSON-safe: non-finite numbers become ``null``)."""
        from retrofit_control.workflows.installable import installable_report  # its import is heavy (grid studies)

        case, mc, ev = self.case, self.module_controller, self.evaluation
        reg = mc.regularization
        d = case.subsystem.dims
        model = {
            "kind": case.model_kind,
            "order": case.model.order,
            "modeling_error_hinf": finite_or_none(ev.modeling_error_hinf) if ev else None,
            "modeling_error_finite": bool(math.isfinite(ev.modeling_error_hinf)) if ev else None,
            "file": case.model.file,
            "stable": spectral_abscissa(case.model.model.A) < 0,  # -inf for a static model
            "warnings": list(case.model.warnings),
            **case.model.info,
        }
        module = {
            "method": mc.method,
            "states": mc.n_states,
            "gamma": finite_or_none(mc.gamma) if mc.method == "hinf" else None,
            "gamma_lower": finite_or_none(mc.gamma_lower) if mc.method == "hinf" else None,
            "j_alpha": finite_or_none(mc.j_alpha),
            "alpha": [float(a) for a in mc.alpha] if isinstance(mc.alpha, tuple) else finite_or_none(mc.alpha),
            "eps_n": reg.eps_n if reg else None,
            "eps_x": reg.eps_x if reg else None,
            "gap": case.module_controller.gap,
            "iterations": mc.iterations if mc.method == "hinf" else None,
            "gamma_optimal": finite_or_none(mc.gamma_optimal) if mc.method == "hinf" else None,
            "gamma_margin": mc.info.get("gamma_margin") if mc.method == "hinf" else None,
            "gamma_margin_applied": mc.info.get("gamma_margin_applied") if mc.method == "hinf" else None,
            "conditioning": {k: finite_or_none(v) for k, v in mc.conditioning.items()},
            "file": display_path(case.module_controller.file) if case.module_controller.file else None,
            **installable_report(mc, case),  # fastest_pole, reduction, bandwidth, weights
        }
        evaluation = None
        if ev is not None:
            r = ev.retrofit
            evaluation = {
                "preexisting_stable": ev.preexisting_stable,
                "no_control_hinf": finite_or_none(ev.no_control_hinf),
                "retrofit": {
                    "stable": r.stable,
                    "hinf": finite_or_none(r.hinf) if r.stable else None,
                    "gamma_hat": finite_or_none(r.gamma_hat),
                    "gamma_check": finite_or_none(r.gamma_check),
                    "bounds_hold": r.bounds_hold,
                    "max_real": finite_or_none(r.max_real),
                    "verdict": r.status,
                    "reason": r.reason,
                    "certified": bool(r.verdict.certified) if r.verdict is not None else False,
                },
                "simple": {"stable": ev.simple_stable, "hinf": finite_or_none(ev.simple_hinf) if ev.simple_stable else None,
                           "verdict": ev.simple_verdict or ("stable" if ev.simple_stable else "unstable"),
                           "reason": ev.simple_reason},
            }
        out = {
            "retrofit_control_version": __version__,
            "case": str(case.path),
            "subsystem": {"file": case.files["subsystem"], **d.as_dict()},
            "environment": (
                {"file": case.files["environment"], "states": case.environment.n_states} if case.environment else None
            ),
            "model": model,
            "module_controller": module,
            "controller": {
                "states": self.controller.n_states,
                "inputs": list(self.controller.lti.inputs),
                "outputs": list(self.controller.lti.outputs),
                "feedback_sign": FEEDBACK_SIGN,
                "files": ["controller.npz", "controller.mat"],
                "simple_controller_file": "simple_controller.npz",
            },
            "evaluation": evaluation,
            "design_model_slowest_mode": self.design_model_slowest_mode or None,
            "actuator": self.actuator_report(),
            "sampled": self.sampled,
            "warnings": list(self.warnings),
        }
        if self.fault is not None:  # only with [grid]: the report of every other case is unchanged
            out["fault"] = self.fault.report
        return out


def _slowest_mode(subsystem: Subsystem, model: Environment) -> dict:
    """G⁺'s slowest mode: its rightmost eigenvalue and the verdict of A⁺ (G closed with Ḡ_apx, eq. defGpls).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    model : Environment
        Ḡ_apx.

    Returns
    -------
    dict
        ``{"eigenvalue": [re, im], "verdict": ...}``, the verdict of
        :func:`retrofit_control.linalg.verdicts.judge` on A⁺ as its ``as_json()``, the matrix as given with no
        mode set aside (a DC-matched model's common-angle mode, 0 up to rounding, falls either side).
        ``eigenvalue`` is ``None`` for a G⁺ without states.
    """
    A = design_model(subsystem, model).A
    v = judge(A)
    if A.size == 0:
        return {"eigenvalue": None, "verdict": v.as_json()}
    z = v.worst  # the rightmost eigenvalue of judge's own eigendecomposition
    if np.isnan(z):  # that eigendecomposition failed: ask LAPACK directly
        lam = np.linalg.eigvals(A)
        z = lam[np.argmax(lam.real)]
    return {"eigenvalue": [float(z.real), abs(float(z.imag))], "verdict": v.as_json()}


def _module_controller(case: Case) -> ModuleController:
    spec = case.module_controller
    G, model = case.subsystem, case.model.model
    where = case.where("module_controller", "method") + f" = {spec.method!r}"
    inst = spec.installable  # per-channel α and weights (files.installable)
    alpha = inst.alpha if inst is not None and inst.alpha is not None else spec.alpha
    weights = inst.weights if inst is not None else None
    try:
        if spec.method == "hinf":
            with warnings.catch_warnings():  # reported in report.json's warnings (design_case)
                warnings.simplefilter("ignore", IllConditionedDesignWarning)
                return design_hinf(
                    G, model, alpha=alpha, regularization=Regularization(spec.eps_n, spec.eps_x), gap=spec.gap,
                    **({} if spec.gamma_margin is None else {"gamma_margin": spec.gamma_margin}), weights=weights,
                )
        if spec.method == "h2":
            return design_h2(G, model, alpha=alpha, regularization=Regularization(spec.eps_n, spec.eps_x),
                             weights=weights)
    except RetrofitError as exc:
        raise prefixed(where, exc) from exc
    shown = display_path(spec.file)
    mats = load_matrices(spec.file, CONTROLLER_ARRAYS)
    try:
        return module_controller_from_matrices(G, mats["A"], mats["B"], mats["C"], mats["D"], model=model, method="file")
    except RetrofitError as exc:
        raise prefixed(f"{case.where('module_controller', 'file')} = {shown}", exc) from exc


#: Methods scanned for the largest stable sample time in ``report.json``'s ``sampled``.
SAMPLED_METHODS = ("tustin", "zoh", "foh")
#: A sample time above this fraction of the largest one found stable is reported as near it.
NEAR_EDGE = 0.5


def sampled_design(subsystem: Subsystem, environment: Environment | None, controller: RetrofitController,
                   sample_time: float, method: str = DEFAULT_METHOD) -> tuple[SampledController, dict, list[str]]:
    """K at a sample time, the sampled-data verdict under the environment and the largest stable Ts per method.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment or None
        The case's true environment (``None``: nothing is judged; ``retrofit check`` judges random ones).
    controller : RetrofitController
        The continuous-time K.
    sample_time : float
        Ts (s).
    method : str
        One of :data:`SAMPLED_METHODS`.

    Returns
    -------
    (SampledController, dict, list of str)
        K_d, ``report.json``'s ``sampled`` and the warnings (not stable at Ts; Ts above
        :data:`NEAR_EDGE` times the largest stable one).
    """
    if method not in SAMPLED_METHODS:
        raise ParameterError(f"sample method must be one of {', '.join(SAMPLED_METHODS)}, got {method!r}")
    Ts = check_sample_time(sample_time)
    Kd = discretize_controller(controller, Ts, method)
    rep: dict = {"dt": Ts, "method": method, "file": "controller_discrete.npz", "states": Kd.n_states,
                 "verdict": None, "largest_stable": None}
    warns: list[str] = []
    if environment is None:
        rep["note"] = ("no [environment]: the sampled-data loop is judged by retrofit check --controller "
                       "controller_discrete.npz")
        return Kd, rep, warns
    v = sampled_verdict(subsystem, environment, Kd)
    rep["verdict"] = v.as_json()
    rep["largest_stable"] = {m: stable_sample_time(subsystem, environment, controller, m).as_json()
                             for m in SAMPLED_METHODS}
    edge = rep["largest_stable"][method]["largest_stable"]
    if v.status != "stable":
        warns.append(f"the sampled-data loop at Ts = {Ts:g} s ({method}) under the given environment is {v.status}: "
                     f"{v.reason}" + (f"; the largest Ts found stable is {edge:.4g} s" if edge else ""))
    elif edge is not None and Ts > NEAR_EDGE * edge:
        warns.append(f"Ts = {Ts:g} s ({method}) is near the largest sample time found stable under the given "
                     f"environment, {edge:.4g} s: little margin for other environments (retrofit check)")
    return Kd, rep, warns


def design_case(case: Case, *, sample_time: float | None = None, sample_method: str = DEFAULT_METHOD,
                fault: bool = False) -> DesignResult:  # fmt: skip
    """Design the retrofit controller of a case (Theorem 3.3) and evaluate it (Theorem 3.2).

    Steps: K̂ for G⁺ = G closed with Ḡ_apx (eq. Jalp; H∞, H2 or read from a file and checked to
    stabilize G⁺, eq. localstab) → K = K̂ ∘ XR, a state-space realization of eq. (ssK) with inputs
    (y, w, v) → with ``[environment]``: ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of eq. (Tul2), the simple
    controller of eq. (worec) for comparison, and ‖Ḡ − Ḡ_apx‖∞ (eq. modeler).

    Parameters
    ----------
    case : Case
        From :func:`retrofit_control.files.case.load_case`.
    sample_time : float, optional
        Also discretize K at this sample time (s; :func:`sampled_design`): ``controller_discrete.npz`` and
        ``report.json``'s ``sampled``.
    sample_method : str
        The discretization (one of :data:`SAMPLED_METHODS`; default ``"tustin"``).
    fault : bool
        With ``[grid]`` on a GUILDA grid: simulate the grid study's fault with no control, K and the simple
        controller (:func:`~retrofit_control.workflows.design_grid.fault_traces`, about 15 s of CPU; ``retrofit design``
        does unless ``--no-figures`` or ``--no-fault``); a case read by ANDES: ANDES's own simulation with the
        controller in its loop (minutes; ``retrofit design`` only with ``--fault``).  False: ``report.json``'s
        ``fault`` says how to get it.

    Returns
    -------
    DesignResult

    Raises
    ------
    UnstabilizableError
        G⁺ cannot be stabilized (message names ``[module_controller]``), or a K̂ from a file does not
        stabilize it.
    SynthesisError
        The synthesis failed.
    ParameterError
        ``[actuator] anti_windup = "model_recovery"`` with a G⁺ that is not proven Hurwitz (the message names
        the slowest mode and the fix).
    ConfigError
        ``fault`` with a ``[grid]`` whose split is not the case's subsystem.
    ShapeError, NonFiniteError, InputFileError
        A module-controller file is unreadable or its sizes do not fit.
    ArgumentError
        ``case`` is not a :class:`~retrofit_control.files.case.Case`.
    """
    expect_type(case, Case, "case", owner="design_case")
    if sample_time is not None:  # refused before the design
        sample_time = check_sample_time(sample_time)
        if sample_method not in SAMPLED_METHODS:
            raise ParameterError(f"sample method must be one of {', '.join(SAMPLED_METHODS)}, got {sample_method!r}")
    G, model = case.subsystem, case.model.model
    from retrofit_control.workflows.installable import installable_module_controller

    khat = installable_module_controller(case, _module_controller(case))  # bandwidth, order
    K = retrofit_controller(G, khat, model)
    S = simple_controller(G, khat)
    warns = list(case.model.warnings)
    ill = conditioning_warning(khat.conditioning)
    if ill is not None:
        warns.append(ill)
    evaluation = None
    if case.environment is not None:
        E = case.environment
        cas = cascade(G, E, K)
        perf = evaluate_retrofit(G, E, K, cas)
        sv = evaluate_loop(G, E, S)
        evaluation = Evaluation(
            preexisting_stable=True,
            no_control_hinf=no_control_hinf(G, E),
            retrofit=perf,
            simple_stable=sv.stable,
            simple_hinf=sv.hinf,
            modeling_error_hinf=modeling_error_hinf(E, model),
            cascade=cas,
            simple_verdict=sv.status,
            simple_reason=sv.reason,
        )
        # Theorem 3.3 says the retrofit loop is stable; the verdict is proven, so say loudly when it is not
        if perf.status == "unstable":
            warns.append("the retrofit closed loop was proven unstable under the given environment, which Theorem 3.3 "
                         f"excludes: {perf.reason}")
        elif perf.status == "undecided":
            warns.append(f"the stability of the retrofit closed loop under the given environment could not be decided: "
                         f"{perf.reason}")
        zhat = evaluation.cascade.zhat
    else:
        zhat = cascade(G, model, K).zhat  # ẑ does not depend on the environment
    saturated = None
    if case.actuator is not None:
        a = case.actuator
        try:
            saturated = saturated_controller(G, K, limit=a.limit, anti_windup=a.anti_windup, ride_through=a.ride_through)
        except RetrofitError as exc:
            raise prefixed(case.where("actuator"), exc) from exc
        if saturated.certificate.kind != "global":
            warns.append(f"the saturated controller's certificate is {saturated.certificate.kind!r}: "
                         f"{saturated.certificate.reason}")  # fmt: skip
    Kd = sampled = None
    if sample_time is not None:
        Kd, sampled, sw = sampled_design(G, case.environment, K, sample_time, sample_method)
        warns += sw
    traces = None
    if case.grid is not None:
        from retrofit_control.workflows.design_grid import fault_traces, not_simulated  # heavy: the grid studies

        traces = fault_traces(case, K, S, saturated) if fault and not case.grid.missing else not_simulated(case)
        if case.grid.missing and fault:
            warns.append(f"no fault traces: {case.grid.missing}; the case's [grid] names a grid that is not here")
    return DesignResult(case, khat, K, S, evaluation, zhat, warns, _slowest_mode(G, model), saturated, Kd, sampled,
                        traces)  # fmt: skip


__all__ = ["NEAR_EDGE", "SAMPLED_METHODS", "DesignResult", "Evaluation", "design_case", "sampled_design"]
