"""The judge of ``retrofit grid study``: one task of any of its stages (:func:`judge_task`) — a generator
(:func:`generator_task`), a contingency, a fault run, a run of the duration scan, an event — and the numbers of a
loop (:func:`inter_area_modes`, :func:`band_peak`, :func:`fault_metrics`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.closed_loop import closed_loop, t_zd
from retrofit_control.analysis.evaluation import evaluate_controller, evaluate_retrofit
from retrofit_control.analysis.grid_simulation import FaultScenario, simulate_fault
from retrofit_control.analysis.small_signal import kept_eigenvalues
from retrofit_control.envmodels.reduction import balanced_truncation, modeling_error_hinf, static_model
from retrofit_control.errors import NumericalError, RetrofitError
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.grid.contingencies.judge import (
    AndesContingencyTask,
    ContingencyTask,
    judge_andes_contingency,
    judge_contingency,
)
from retrofit_control.workflows.grid.events.andes import AndesEventTask, andes_event_task
from retrofit_control.workflows.grid.events.judge import EventTask, event_task
from retrofit_control.workflows.grid.study.config import (
    ERROR_MODELS,
    FAULT_ATOL,
    FAULT_RTOL,
    FAULT_U_LIMIT,
    HEADLINE_MODEL,
    INTER_AREA_BAND,
    N_MODES,
)


def environment_model(E: Environment, name: str) -> Environment | None:
    """``"none"`` → None, ``"static"`` → the feedthrough, ``"btN"`` → balanced truncation of order N.

    Parameters
    ----------
    E : Environment
        The environment Ḡ of the split.
    name : str
        ``"none"``, ``"static"`` or ``"btN"`` (N the order).
    """
    if name == "none":
        return None
    if name == "static":
        return static_model(E).model
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return balanced_truncation(E, int(name[2:])).model


def inter_area_modes(eig: np.ndarray, band: tuple[float, float] = INTER_AREA_BAND, n: int = N_MODES) -> list[dict]:
    """The ``n`` least damped oscillatory eigenvalues with frequency in ``band`` (Hz): frequency, damping ratio.

    Parameters
    ----------
    eig : numpy.ndarray
        Eigenvalues (complex) of a loop or of the grid.
    band : tuple of float
        (low, high) frequency band in Hz (default the inter-area band).
    n : int
        Number of modes returned.
    """
    lam = eig[(eig.imag > 2 * np.pi * band[0]) & (eig.imag < 2 * np.pi * band[1])]
    zeta = -lam.real / np.abs(lam)
    order = np.argsort(zeta)[:n]
    return [{"frequency_hz": float(lam[i].imag / (2 * np.pi)), "damping": float(zeta[i]),
             "eigenvalue": [float(lam[i].real), float(lam[i].imag)]} for i in order]  # fmt: skip


def band_peak(T: LTI, band: tuple[float, float] = INTER_AREA_BAND, points: int = 200) -> float:
    """max abs(T(jω)) over the band (Hz) on a grid of ``points`` frequencies (the first output and input).

    Parameters
    ----------
    T : LTI
        The transfer (e.g. T_zd, d = ΔP_m → z = Δω).
    band : tuple of float
        (low, high) frequency band in Hz (default the inter-area band).
    points : int
        Number of evenly spaced frequencies.
    """
    w = 2 * np.pi * np.linspace(band[0], band[1], points)
    return float(np.max(np.abs(T.freqresp(w)[:, 0, 0])))


@dataclass(frozen=True)
class GeneratorTask:
    """The first stage's task: one generator of the grid (:func:`generator_task`).

    Attributes
    ----------
    system : PowerSystem
        The grid at its operating point.
    generator : int
        Machine index.
    design_models : tuple of str
        The models of the retrofit designs.
    alpha : float
        Control weight α.
    """

    system: PowerSystem
    generator: int
    design_models: tuple
    alpha: float


@dataclass(frozen=True)
class SplitTask:
    """The first stage's task on a grid whose split was made in the plan (a case read by ANDES: its ``System`` does
    not travel to workers, G and Ḡ do): :func:`generator_record` of one machine.

    Attributes
    ----------
    subsystem : Subsystem
        G of the machine.
    environment : Environment
        Its Ḡ.
    bus : int or str
        The machine's bus.
    index : int
        Its position among the study's machines.
    design_models : tuple of str
        The models of the retrofit designs.
    alpha : float
        Control weight α.
    machine : str
        How the machine is named (e.g. ``"GENROU 1"``).
    """

    subsystem: object
    environment: Environment
    bus: object
    index: int
    design_models: tuple
    alpha: float
    machine: str = ""


def generator_task(task: GeneratorTask) -> dict:
    """Everything the study computes at one generator (module docstring).

    Parameters
    ----------
    task : GeneratorTask
        The grid and the generator.

    Returns
    -------
    dict
        Numbers and, under ``"_controllers"``, the headline model's retrofit and simple controllers (picklable).
    """
    split = split_at_generator(task.system, task.generator)
    return generator_record(split.subsystem, split.environment, split.bus_number, task.generator,
                            task.design_models, task.alpha)  # fmt: skip


def split_task(task: SplitTask) -> dict:
    """:func:`generator_record` of a split made in the plan (a case read by ANDES), with the machine's name.

    Parameters
    ----------
    task : SplitTask
        G, Ḡ and the options.

    Returns
    -------
    dict
        As :func:`generator_task`, plus ``"machine"``.
    """
    out = generator_record(task.subsystem, task.environment, task.bus, task.index, task.design_models, task.alpha)
    return {"machine": task.machine, **out}


def generator_record(G, E: Environment, bus, index: int, design_models: tuple, alpha: float) -> dict:
    """Everything the study computes at one generator (module docstring), from its G and Ḡ: the grid's engine
    (GUILDA or ANDES) does not matter here.

    Parameters
    ----------
    G : Subsystem
        The generator's subsystem (eq. timesys).
    E : Environment
        Its environment Ḡ (eq. envsys).
    bus : int or str
        The generator's bus (reported).
    index : int
        Its index among the grid's machines (reported).
    design_models : tuple of str
        The models of the retrofit designs (:func:`environment_model` names).
    alpha : float
        Control weight α of eq. (Jalp).

    Returns
    -------
    dict
        Numbers and, under ``"_controllers"``, the headline model's retrofit and simple controllers (picklable).
    """
    out: dict = {"bus": bus, "index": index, "states": {"subsystem": int(G.n), "environment": int(E.n_states)}}
    out["gbar_hinf"] = hinf_norm(E.as_lti())
    out["modeling_errors"] = {m: modeling_error_hinf(E, environment_model(E, m)) for m in ERROR_MODELS}
    none = closed_loop(G, E, None)
    out["no_control_hinf"] = evaluate_controller(G, E, None)[1]
    eig0 = np.linalg.eigvals(none.A)
    out["modes_none"] = inter_area_modes(eig0)
    out["band_peak_none"] = band_peak(t_zd(none, G))
    designs = {}
    for m in design_models:
        M = environment_model(E, m)
        row: dict = {"model": m}
        try:
            Kh = design_hinf(G, M, alpha=alpha)
        except RetrofitError as exc:
            row.update(designed=False, error=str(exc))
            designs[m] = row
            continue
        K = retrofit_controller(G, Kh, M)
        S = simple_controller(G, Kh)
        perf = evaluate_retrofit(G, E, K)
        s_stable, s_hinf, _ = evaluate_controller(G, E, S)
        row.update(designed=True, gamma=Kh.gamma, states=K.n_states, retrofit_stable=perf.stable, retrofit_hinf=perf.hinf,
                   gamma_hat=perf.gamma_hat, gamma_check=perf.gamma_check, bounds_hold=perf.bounds_hold,
                   simple_stable=s_stable, simple_hinf=s_hinf)  # fmt: skip
        if m == design_models[-1] or m == HEADLINE_MODEL:
            loop_r, loop_s = closed_loop(G, E, K), closed_loop(G, E, S)
            eig_r, eig_s = np.linalg.eigvals(loop_r.A), np.linalg.eigvals(loop_s.A)
            # the retrofit loop keeps every pre-existing eigenvalue (cascade): distance of each to the loop's
            row.update(modes_retrofit=inter_area_modes(eig_r), modes_simple=inter_area_modes(eig_s) if s_stable else [],
                       preexisting_eigs_kept=kept_eigenvalues(eig0, eig_r), band_peak_retrofit=band_peak(t_zd(loop_r, G)),
                       band_peak_simple=band_peak(t_zd(loop_s, G)) if s_stable else None)  # fmt: skip
        if m == HEADLINE_MODEL:
            out["_controllers"] = (K.lti, S.lti)
        designs[m] = row
    out["designs"] = designs
    head = designs.get(HEADLINE_MODEL, {})
    r = head.get("retrofit_hinf") if head.get("designed") else None
    out["benefit"] = float(out["no_control_hinf"] / r) if r and np.isfinite(r) and r > 0 else 0.0
    return out


def fault_metrics(r, k: int, t_clear: float) -> dict:
    """The numbers of one fault run: peak and energy of Δω after clearing, final Δω_k, drift of δ_k, largest abs(u)
    and angle deviation.

    Parameters
    ----------
    r : FaultResponse
        The run.
    k : int
        Machine index of the retrofitted generator.
    t_clear : float
        Clearing time (s).
    """
    post = r.t >= t_clear
    wk = r.omega[:, k]
    others = np.delete(r.omega, k, axis=1)
    dt = float(r.t[1] - r.t[0])
    spread = r.delta - r.delta[:1]
    spread = spread - spread.mean(axis=1, keepdims=True)
    return {
        "peak_omega_k": float(np.max(np.abs(wk[post]))),
        "energy_omega_k": float(np.sum((wk[post] - wk[-1]) ** 2) * dt),
        "energy_omega_others": float(np.sum((others[post] - others[-1]) ** 2) * dt),
        "final_omega_k": float(wk[-1]),
        "delta_k_drift": float(r.delta[-1, k] - r.delta[0, k]),
        "max_u": float(np.max(np.abs(r.u))),
        "max_angle_deviation": float(np.max(np.abs(spread))),
        "evaluations": int(r.evaluations),
    }


@dataclass(frozen=True)
class FaultTask:
    """One nonlinear fault run (:func:`fault_run`): the grid, the scenario, the controller (``None``: no control)
    and the machine it acts on.

    Attributes
    ----------
    system : PowerSystem
    scenario : FaultScenario
    controller : LTI or None
    generator : int
    """

    system: PowerSystem
    scenario: FaultScenario
    controller: LTI | None
    generator: int


def fault_run(task: FaultTask):
    """One fault run of the study (20 s, behind :data:`~retrofit_control.workflows.grid.study.config.FAULT_U_LIMIT`).

    Parameters
    ----------
    task : FaultTask
        The run.

    Returns
    -------
    FaultResponse or str
        The response, or the failure message.
    """
    try:
        return simulate_fault(task.system, task.scenario, controller=task.controller, generator=task.generator,
                              u_limit=FAULT_U_LIMIT, rtol=FAULT_RTOL, atol=FAULT_ATOL)  # fmt: skip
    except NumericalError as exc:
        return str(exc)


@dataclass(frozen=True)
class DurationTask:
    """One run of the synchronism scan (:func:`duration_run`): a fault of ``scenario``'s bus and trip lasting
    ``duration`` seconds, 5 s long.

    Attributes
    ----------
    system : PowerSystem
    scenario : FaultScenario
    controller : LTI or None
    generator : int
    duration : float
    """

    system: PowerSystem
    scenario: FaultScenario
    controller: LTI | None
    generator: int
    duration: float


def duration_run(task: DurationTask) -> bool:
    """Whether synchronism is lost (largest angle deviation above π, or the run fails) after a fault of the task's
    duration.

    Parameters
    ----------
    task : DurationTask
        The run.
    """
    sc = task.scenario
    s2 = FaultScenario(bus=sc.bus, trip=sc.trip, t_fault=1.0, t_clear=1.0 + task.duration, t_end=5.0)
    try:
        r = simulate_fault(task.system, s2, controller=task.controller, generator=task.generator,
                           u_limit=FAULT_U_LIMIT, dt=0.05, rtol=FAULT_RTOL, atol=FAULT_ATOL)  # fmt: skip
    except NumericalError:
        return True
    return bool(fault_metrics(r, task.generator, s2.t_clear)["max_angle_deviation"] > np.pi)


_JUDGES = {GeneratorTask: generator_task, SplitTask: split_task, ContingencyTask: judge_contingency,
           AndesContingencyTask: judge_andes_contingency, FaultTask: fault_run, DurationTask: duration_run,
           EventTask: event_task, AndesEventTask: andes_event_task}  # fmt: skip


def judge_task(task):
    """The judge of the study: the function of the task's stage (:data:`_JUDGES` by the task's type).

    Parameters
    ----------
    task : GeneratorTask, SplitTask, ContingencyTask, AndesContingencyTask, FaultTask, DurationTask, EventTask or
        AndesEventTask
        One task of :func:`~retrofit_control.workflows.grid.study.tasks.tasks`.

    Returns
    -------
    object
        What that stage's function returns.
    """
    return _JUDGES[type(task)](task)


__all__ = [
    "DurationTask",
    "FaultTask",
    "GeneratorTask",
    "SplitTask",
    "band_peak",
    "duration_run",
    "environment_model",
    "fault_metrics",
    "fault_run",
    "generator_record",
    "generator_task",
    "inter_area_modes",
    "judge_task",
    "split_task",
]
