"""``retrofit grid events`` on a case read by ANDES: ANDES's own nonlinear simulation (GENROU machines, exciters
with their ceilings, governors) with the retrofit controller in the loop at a sample time
(:func:`~retrofit_control.model.power.andes_cosim.cosimulate`).

Per machine (``--generators BUS ...``; default the first machine with an exciter):

* **the designs**: the split of :func:`~retrofit_control.workflows.grid.andes.andes_split` (checked), balanced
  truncation of order 8 and H∞ with α (0.05), as ``retrofit grid export`` writes the case; the retrofit
  controller and the simple controller of the same K̂, discretized at :data:`SAMPLE_TIME` by Tustin
  (:func:`~retrofit_control.synthesis.sampled.discretize_controller`; recorded with each design: the sampled-data
  loop's verdict, :func:`~retrofit_control.analysis.sampled.sampled_verdict`, and the linear loop under the
  ``pm_step``, :func:`~retrofit_control.model.power.andes_cosim.linear_samples`: peak Δω_k, largest abs(u), v at
  the end);
* **events**: ``pm_step``, a step of d (the governor's ``pref0``, or the machine's ``tm0``) of
  :data:`~retrofit_control.workflows.grid.events.config.PM_FRACTION` of the machine's P_m at 1 s; ``fault``, a
  three-phase fault (ANDES's ``Fault``, x_f = 1e-4) at the machine's strongest neighbour bus, cleared after
  :data:`FAULT_DURATION` s without a trip — the next neighbour, then the machine's own bus, where the
  uncontrolled run does not reach the end (ANDES's stability criterion: rotor angles more than 180° apart, or
  Newton failing); ``pm_ramp`` is not run on these cases;
* **runs**: no control, each controller unlimited (``pm_step``: the reference of the benefit) and behind every
  limit abs(u) ≤ ū; the metrics and the "no harm" verdict are those of the GUILDA events
  (:func:`~retrofit_control.workflows.grid.events.judge.event_metrics`, :data:`~.config.NO_HARM`).

The plan (:func:`andes_tasks`) loads the case once, splits and designs in the main process and hands each
task the case's files and numbers only (:class:`AndesEventTask` pickles); the judge (:func:`andes_event_task`)
loads the case with its event once and restarts ANDES's run for every controller.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.grid_scenarios import FaultResponse
from retrofit_control.analysis.sampled import sampled_verdict
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ConfigError, RetrofitError
from retrofit_control.model.power.andes_case import AndesGrid, load_andes_grid
from retrofit_control.model.power.andes_cosim import (
    AndesFault,
    AndesStepper,
    SetpointStep,
    andes_stepper,
    cosimulate,
    linear_samples,
    measurement_map,
)
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.synthesis.sampled import discretize_controller
from retrofit_control.workflows.grid.andes import andes_split
from retrofit_control.workflows.grid.events.config import EVENTS, PM_FRACTION, T_END, T_EVENT, Variant
from retrofit_control.workflows.grid.events.judge import event_metrics

#: The controller's sample time (s; ANDES integrates with the same step).
SAMPLE_TIME = 0.01
#: Fault duration (s) and the end of every run (s; the GUILDA events' T_END).
FAULT_DURATION, ANDES_T_END = 0.1, T_END
#: ``arrays_for`` entry meaning every machine run.
ALL_MACHINES = -1
#: The controllers run on a case read by ANDES.
ANDES_VARIANTS = (
    Variant("retrofit", "bt8", "polar", "none", None, "retrofit BT 8, H∞, Tustin"),
    Variant("simple", "bt8", "polar", "none", None, "simple controller of the same K̂ (not retrofit)"),
)
#: The events run on a case read by ANDES.
ANDES_EVENTS = ("pm_step", "fault")


@dataclass(frozen=True)
class AndesEventTask:
    """One event at one machine of a case read by ANDES (:func:`andes_event_task`); numbers and names only.

    Attributes
    ----------
    case : AndesCase
        The case's files.
    bus : object
        The machine's bus.
    event : str
        ``"pm_step"`` or ``"fault"``.
    cmap : CosimMap
        The measurement (:func:`~retrofit_control.model.power.andes_cosim.measurement_map`).
    controllers : dict
        ``{name: (Ad, Bd, Cd, Dd)}`` of :data:`ANDES_VARIANTS` (missing where the design failed).
    size : float
        The d step (p.u.).
    fault_buses : tuple
        Candidate fault buses, in the order tried.
    limits : tuple of float
    keep_arrays : bool
    """

    case: object
    bus: object
    event: str
    cmap: object
    controllers: dict
    size: float
    fault_buses: tuple
    limits: tuple
    keep_arrays: bool


def _neighbours(grid, bus) -> list:
    """The buses next to ``bus``, strongest first: abs(∂P_bus/∂θ_j) of the grid's Jacobian (B_kj V_k V_j)."""
    names = list(grid.y_names)
    row = names.index(f"a Bus {bus}")
    cand = []
    for j, nm in enumerate(names):
        part = nm.split(" ")
        if part[0] == "a" and len(part) == 3 and part[1] == "Bus" and part[2] != str(bus) and grid.gy[row, j] != 0:
            cand.append((-abs(grid.gy[row, j]), part[2]))
    return [b for _, b in sorted(cand)]


def _bus_key(text: str, buses: list):
    return next((b for b in buses if str(b) == text), text)


def andes_tasks(config):
    """The plan of the events on a case read by ANDES (module docstring).

    Parameters
    ----------
    config : EventsConfig
        ``source`` an AndesCase; ``generators`` bus numbers (default the first machine with an exciter).

    Returns
    -------
    generator
        One stage of :class:`AndesEventTask`; returns ``("andes", records of the designs, the tasks' records,
        the start time)``.

    Raises
    ------
    ConfigError
        No machine at a given bus, or it has no exciter.
    """
    t0 = time.perf_counter()
    source = config.source  # an AndesCase (grid_source makes one of a file name), or a loaded grid
    grid = source if isinstance(source, AndesGrid) else load_andes_grid(source)
    case = andes_case_of(source)
    with_exc = [m for m in grid.machines if m.exciter is not None]
    if config.generators is None:
        if not with_exc:
            raise ConfigError(f"{grid.name}: no machine has an exciter, so there is no input u to retrofit")
        chosen = [with_exc[0].bus]
    else:
        buses = [m.bus for m in grid.machines]
        chosen = [_bus_key(str(b), buses) for b in config.generators]
    keep = set(str(b) for b in config.arrays_for)
    gens, tasks = [], []
    reader = AndesStepper(grid.system, grid.name)
    for b in chosen:
        split, info = andes_split(grid, b)
        k_mach = split.machine
        G, E = split.subsystem, split.environment
        cmap = measurement_map(split)
        controllers, designs = {}, {}
        pm = reader.parameter(k_mach.model, k_mach.idx, "tm0")
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                M = balanced_truncation(E, 8).model
                khat = design_hinf(G, M, alpha=config.alpha)
            K = retrofit_controller(G, khat, M)
            for name, C in (("retrofit", K), ("simple", simple_controller(G, khat))):
                Kd = discretize_controller(C, SAMPLE_TIME)
                L = Kd.lti
                mats = tuple(np.asarray(X, dtype=float) for X in (L.A, L.B, L.C, L.D))
                controllers[name] = mats
                # the linear loop of the same design at the same sample time: its verdict and its pm_step peak
                lin = linear_samples(split, *mats, h=SAMPLE_TIME, t_end=ANDES_T_END, d_step=PM_FRACTION * pm,
                                     t_step=T_EVENT)  # fmt: skip
                designs[name] = {"designed": True, "states": int(L.A.shape[0]),
                                 "sampled_verdict": sampled_verdict(G, E, Kd).status,
                                 "linear_pm_step_peak_omega_k": float(np.max(np.abs(lin["z"]))),
                                 "linear_pm_step_max_u": float(np.max(np.abs(lin["u"]))),
                                 "linear_pm_step_final_v": [float(x) for x in lin["m"][-1, -cmap.dims[2]:]]}  # fmt: skip
        except RetrofitError as exc:
            designs = {n: {"designed": False, "error": str(exc)} for n in ("retrofit", "simple")}
        size = PM_FRACTION * pm
        faults = tuple(_neighbours(grid, b)) + (str(b),)
        gens.append({"bus": b, "machine": f"{k_mach.model} {k_mach.idx}", "index": cmap.controlled, "designs": designs,
                     "split_checks": {k: v for k, v in info.items() if k != "seconds"}, "pm": pm, "size": size})  # fmt: skip
        arrays = str(b) in keep or str(ALL_MACHINES) in keep
        for ev in config.events:
            if ev in ANDES_EVENTS:
                tasks.append(AndesEventTask(case, b, ev, cmap, controllers, size, faults,
                                            tuple(float(x) for x in config.limits), arrays))  # fmt: skip
    done = yield tasks
    return "andes", gens, done, t0


def _response(r, limit: float) -> FaultResponse:
    """A co-simulation as the GUILDA runs' :class:`~retrofit_control.analysis.grid_scenarios.FaultResponse`."""
    return FaultResponse(t=r.t, omega=r.omega, delta=r.delta, vabs=r.vabs, u=r.u, controlled=r.controlled,
                         evaluations=int(r.t.size), u_raw=r.u_raw, held=np.zeros(r.t.size, bool),
                         efd=r.efd, limit=limit)  # fmt: skip


def _run(stepper, task: AndesEventTask, mats, limit: float):
    """One co-simulation (restarted at t = 0); the failure message where ANDES stops early."""
    stepper.restart()
    n_m = task.cmap.matrix.shape[0]
    Ad, Bd, Cd, Dd = mats if mats is not None else (np.zeros((0, 0)), np.zeros((0, n_m)), np.zeros((1, 0)),
                                                    np.zeros((1, n_m)))  # fmt: skip
    r = cosimulate(stepper, task.cmap, Ad, Bd, Cd, Dd, h=SAMPLE_TIME, t_end=ANDES_T_END, limit=limit)
    return r.failed if r.failed else r


def andes_event_task(task: AndesEventTask) -> dict:
    """The judge of one event at one machine of a case read by ANDES (module docstring).

    Parameters
    ----------
    task : AndesEventTask

    Returns
    -------
    dict
        As :func:`~retrofit_control.workflows.grid.events.judge.event_task`: the scenario, ``runs`` (``none``,
        ``linear`` per controller for ``pm_step``, ``variants`` per controller and limit), ``seconds``,
        ``simulated_seconds`` and, when kept, ``_arrays``.
    """
    t_start = time.perf_counter()
    cm = task.cmap
    k = cm.controlled
    out: dict = {"bus": task.bus, "index": k, "event": task.event}
    arrays: dict = {}
    simulated = 0.0
    if task.event == "fault":
        rejected = []
        stepper = r0 = None
        for fb in task.fault_buses:
            sc = AndesFault(fb, T_EVENT, T_EVENT + FAULT_DURATION)
            stepper = andes_stepper(task.case, faults=[sc], tstep=SAMPLE_TIME)
            r0 = _run(stepper, task, None, np.inf)
            simulated += ANDES_T_END
            if not isinstance(r0, str):
                out.update(fault_bus=fb, t_fault=sc.t_fault, t_clear=sc.t_clear,
                           tripped="no branch (the fault is cleared alone)")
                break
            rejected.append({"bus": fb, "reason": r0})
        out["rejected_fault_buses"] = rejected
        if isinstance(r0, str):
            out["skipped"] = "no fault bus after which the uncontrolled run reaches the end"
            return out
    else:
        d = cm.d
        step = SetpointStep(d[0], d[1], d[2], task.size, T_EVENT)
        out.update(size=task.size, fraction=PM_FRACTION, ramp=0.0, pm=task.size / PM_FRACTION, setpoint=list(map(str, d)))
        stepper = andes_stepper(task.case, steps=[step], tstep=SAMPLE_TIME)
        r0 = _run(stepper, task, None, np.inf)
        simulated += ANDES_T_END
    out["t_end"] = ANDES_T_END
    if isinstance(r0, str):
        out["runs"] = {"none": {"failed": r0}}
        return out
    none = event_metrics(_response(r0, np.inf), k)
    runs: dict = {"none": none, "linear": {}, "variants": {}}
    if task.keep_arrays:
        arrays["none"] = r0
    unlimited: dict = {}
    if task.event != "fault":
        for name, mats in task.controllers.items():
            r = _run(stepper, task, mats, np.inf)
            simulated += ANDES_T_END
            runs["linear"][name] = {"failed": r} if isinstance(r, str) else event_metrics(_response(r, np.inf), k, none)
            if not isinstance(r, str):
                unlimited[name] = r
                if task.keep_arrays:
                    arrays[f"linear_{name}"] = r
    for v in ANDES_VARIANTS:
        mats = task.controllers.get(v.name)
        if mats is None:
            runs["variants"][v.name] = {"skipped": "no design"}
            continue
        per: dict = {}
        for lim in task.limits:
            lin = runs["linear"].get(v.name)
            old = unlimited.get(v.name)
            if old is not None and np.max(np.abs(old.u_raw)) <= lim:
                per[str(lim)] = {**event_metrics(_response(old, lim), k, none, lin), "same_as_unclipped_run": True}
                continue
            r = _run(stepper, task, mats, lim)
            simulated += ANDES_T_END
            if isinstance(r, str):
                per[str(lim)] = {"failed": r}
                continue
            per[str(lim)] = event_metrics(_response(r, lim), k, none, lin)
            if task.keep_arrays:
                arrays[f"{v.name}@{lim}"] = r
        runs["variants"][v.name] = per
    out["runs"] = runs
    out["certificates"] = {}
    out["seconds"] = time.perf_counter() - t_start
    out["simulated_seconds"] = simulated
    if arrays:
        out["_arrays"] = {name: _trajectory(r, k) for name, r in arrays.items()}
    return out


def _trajectory(r, k: int) -> dict:
    """What the figures draw, in physical units (as the GUILDA runs')."""
    return {"t": r.t, "omega": r.omega, "u": r.u, "u_raw": r.u_raw, "efd_k": r.efd[:, k], "vabs_k": r.vabs[:, k],
            "held": np.zeros(r.t.size, np.int8), "delta_k": r.delta[:, k]}  # fmt: skip


def andes_results(config, value: tuple) -> dict:
    """The study's results on a case read by ANDES, with the keys of the GUILDA events' results where they apply.

    Parameters
    ----------
    config : EventsConfig
    value : tuple
        What :func:`andes_tasks` returned.

    Returns
    -------
    dict
        JSON-ready except ``"_arrays"``: ``generators``, ``summary`` (``summary[variant][limit]`` of
        :func:`~retrofit_control.workflows.grid.events.results.summarize`), the settings, ``timing``.
    """
    from retrofit_control.version import __version__
    from retrofit_control.workflows.grid.events.config import NO_HARM, PM_RAMP_SECONDS, RIDE_THROUGH_VOLTAGE
    from retrofit_control.workflows.grid.events.results import summarize
    from retrofit_control.workflows.results import to_jsonable

    _, gens, done, t0 = value
    by_bus = {str(g["bus"]): {**g, "certificates": {}, "events": {}} for g in gens}
    arrays: dict = {}
    seconds = simulated = 0.0
    for rec in done:
        g = by_bus[str(rec["bus"])]
        rec.pop("certificates", None)
        for name, tr in (rec.pop("_arrays", None) or {}).items():
            for key, val in tr.items():
                arrays[f"{rec['bus']}__{rec['event']}__{name}__{key}"] = val
        seconds += rec.get("seconds", 0.0)
        simulated += rec.get("simulated_seconds", 0.0)
        g["events"][rec["event"]] = {k: v for k, v in rec.items() if k not in ("bus", "index")}
    for g in by_bus.values():
        for ev in config.events:
            if ev not in ANDES_EVENTS:
                g["events"][ev] = {"skipped": f"{ev} is not run on a case read by ANDES"}
    glist = list(by_bus.values())
    limits = tuple(float(x) for x in config.limits)
    out = {
        "retrofit_control_version": __version__, "grid": config.source.name, "engine": "ANDES", "alpha": config.alpha,
        "events": [e for e in config.events if e in EVENTS], "limits": list(limits),
        "variants": [{"name": v.name, "label": v.label, "model": v.model, "interface": v.interface,
                      "anti_windup": v.anti_windup, "ride_through_hold": v.hold} for v in ANDES_VARIANTS],
        "ride_through_voltage": RIDE_THROUGH_VOLTAGE, "pm_fraction": PM_FRACTION, "pm_ramp_seconds": PM_RAMP_SECONDS,
        "t_event": T_EVENT, "t_end": ANDES_T_END, "sample_time": SAMPLE_TIME, "fault_duration": FAULT_DURATION,
        "no_harm": dict(NO_HARM), "generators": glist, "summary": summarize(glist, ANDES_VARIANTS, limits),
        "timing": {"total_seconds": time.perf_counter() - t0, "task_seconds": seconds, "simulated_seconds": simulated,
                   "wall_per_simulated_second": seconds / simulated if simulated else None},
    }  # fmt: skip
    out = to_jsonable(out)
    out["_arrays"] = arrays
    return out


__all__ = [
    "ALL_MACHINES",
    "ANDES_EVENTS",
    "ANDES_T_END",
    "ANDES_VARIANTS",
    "FAULT_DURATION",
    "SAMPLE_TIME",
    "AndesEventTask",
    "andes_event_task",
    "andes_results",
    "andes_tasks",
]
