"""``retrofit grid events`` on a case read by ANDES: ANDES's own nonlinear simulation (GENROU machines, exciters
with their ceilings, governors) with the retrofit controller in the loop at a sample time
(:func:`~retrofit_control.model.power.andes_cosim.cosimulate`).

Per machine (``--generators BUS ...``; default the first machine with an exciter):

* **the designs**: the split of :func:`~retrofit_control.workflows.grid.andes.andes_split` (checked), H∞ with α
  (0.05) on balanced truncation of order 8 (as ``retrofit grid export`` writes the case) and on the grounded model of
  order 8 (as the GUILDA events); the two retrofit controllers and the simple controller of the BT 8 K̂, discretized
  at :data:`SAMPLE_TIME` by Tustin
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
* **runs**: no control, each design unlimited (``pm_step``: the reference of the benefit) and every variant of
  the configuration (:func:`andes_variants`: the GUILDA events' polar variants, with their anti-windup and
  ride-through, and the simple controller) behind every limit abs(u) ≤ ū, each built by
  :func:`~retrofit_control.synthesis.antiwindup.saturated_controller` (its certificate recorded) and run in
  discrete time (:class:`~retrofit_control.model.power.saturated_form.DiscreteForm`: Tustin of the saturated form
  with model recovery; without anti-windup the linear discrete controller, its state running on unclipped); the
  metrics and the "no harm" verdict are those of the GUILDA events
  (:func:`~retrofit_control.workflows.grid.events.judge.event_metrics`, :data:`~.config.NO_HARM`).  A run that never
  clipped nor held is reused for every variant of the same design whose limit and hold it never met, and a
  ride-through variant whose run without hold never saw abs(V_k) below the threshold is that run.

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
from retrofit_control.envmodels.reduction import balanced_truncation, grounded_reduction
from retrofit_control.errors import ConfigError, RetrofitError
from retrofit_control.model.power.andes_case import AndesGrid, load_andes_grid
from retrofit_control.model.power.andes_cosim import (
    AndesFault,
    AndesStepper,
    SetpointStep,
    andes_stepper,
    cosimulate_form,
    linear_samples,
    measurement_map,
)
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.model.power.saturated_form import DiscreteForm, running_form
from retrofit_control.synthesis.antiwindup import saturated_controller
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.synthesis.sampled import discretize_controller
from retrofit_control.workflows.grid.andes import andes_split
from retrofit_control.workflows.grid.events.config import EVENTS, PM_FRACTION, T_END, T_EVENT, VARIANTS, Variant
from retrofit_control.workflows.grid.events.judge import event_metrics

#: The controller's sample time (s; ANDES integrates with the same step).
SAMPLE_TIME = 0.01
#: Fault duration (s) and the end of every run (s; the GUILDA events' T_END).
FAULT_DURATION, ANDES_T_END = 0.1, T_END
#: ``arrays_for`` entry meaning every machine run.
ALL_MACHINES = -1
#: The simple controller of the BT 8 K̂ (not retrofit), run besides the retrofit variants (its design: ``"simple"``).
SIMPLE = Variant("simple", "simple", "polar", "none", None, "simple controller of the BT 8 K̂ (not retrofit)")
#: The designs of a case read by ANDES: the retrofit controllers of the two models and the simple controller.
ANDES_DESIGNS = ("bt8", "grounded", "simple")


def andes_variants(variants=VARIANTS) -> tuple:
    """The variants run on a case read by ANDES: ``variants`` with the polar interface (ANDES's v is polar: the
    terminal bus's angle and magnitude), then :data:`SIMPLE`.

    Parameters
    ----------
    variants : sequence of Variant
        The configuration's (default the GUILDA events' :data:`~.config.VARIANTS`).
    """
    return (*[v for v in variants if v.interface == "polar" and v.name != SIMPLE.name], SIMPLE)


#: The controllers run on a case read by ANDES by default.
ANDES_VARIANTS = andes_variants()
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
        ``{design: (Ad, Bd, Cd, Dd)}`` of :data:`ANDES_DESIGNS`, the unlimited linear controllers (missing where the
        design failed).
    forms : dict
        ``{(variant, limit): DiscreteForm or the reason it was not built}`` of the variants run.
    variants : tuple of Variant
        The variants run (:func:`andes_variants`).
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
    forms: dict
    variants: tuple
    size: float
    fault_buses: tuple
    limits: tuple
    keep_arrays: bool


def neighbour_buses(grid, bus) -> list:
    """The buses next to ``bus`` of a grid read by ANDES, strongest first: abs(∂P_bus/∂θ_j) of its Jacobian
    (B_kj V_k V_j), where the fault scenarios put the fault.

    Parameters
    ----------
    grid : AndesGrid
        The loaded grid (its ``y_names`` and ``gy``).
    bus : object
        ANDES's bus idx.

    Returns
    -------
    list of str
        The neighbours' bus idx as text, strongest first.
    """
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


def _designs(split, alpha: float, d_step: float) -> tuple[dict, dict, dict]:
    """The continuous designs of :data:`ANDES_DESIGNS`, their Tustin matrices and their records (the sampled-data
    verdict, the linear loop under the ``pm_step``), or the refusal."""
    G, E = split.subsystem, split.environment
    continuous, controllers, designs = {}, {}, {}
    for m in ("bt8", "grounded"):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                M = balanced_truncation(E, 8).model if m == "bt8" else grounded_reduction(E, 8, G).model
                khat = design_hinf(G, M, alpha=alpha)
            continuous[m] = retrofit_controller(G, khat, M)
            if m == "bt8":
                continuous["simple"] = simple_controller(G, khat)
        except RetrofitError as exc:
            designs[m] = {"designed": False, "error": str(exc)}
            if m == "bt8":
                designs["simple"] = {"designed": False, "error": str(exc)}
    n_v = split.subsystem.dims.v
    for name in ANDES_DESIGNS:
        if name not in continuous:
            continue
        Kd = discretize_controller(continuous[name], SAMPLE_TIME)
        L = Kd.lti
        mats = tuple(np.asarray(X, dtype=float) for X in (L.A, L.B, L.C, L.D))
        controllers[name] = mats
        # the linear loop of the same design at the same sample time: its verdict and its pm_step peak
        lin = linear_samples(split, *mats, h=SAMPLE_TIME, t_end=ANDES_T_END, d_step=d_step, t_step=T_EVENT)
        designs[name] = {"designed": True, "states": int(L.A.shape[0]), "sampled_verdict": sampled_verdict(G, E, Kd).status,
                         "linear_pm_step_peak_omega_k": float(np.max(np.abs(lin["z"]))),
                         "linear_pm_step_max_u": float(np.max(np.abs(lin["u"]))),
                         "linear_pm_step_final_v": [float(x) for x in lin["m"][-1, -n_v:]]}  # fmt: skip
    return continuous, controllers, designs


def _forms(G, continuous: dict, controllers: dict, variants, limits) -> tuple[dict, dict]:
    """Per variant and limit the discrete controller as it runs (:class:`DiscreteForm`) or why not, and the
    certificates of :func:`~retrofit_control.synthesis.antiwindup.saturated_controller` (per variant, the last limit's,
    as the GUILDA events record them)."""
    forms, certificates = {}, {}
    for v in variants:
        for lim in (float(x) for x in limits):
            key = (v.name, str(lim))
            if v.model not in controllers:
                forms[key] = f"no {v.model} design"
                continue
            rt = v.ride_through
            volt, hold = (rt.voltage, rt.hold) if rt is not None else (None, None)
            if v.model == "simple":  # not a retrofit controller: no certificate, no anti-windup
                forms[key] = DiscreteForm.linear(*controllers["simple"], limit=lim, voltage=volt, hold=hold)
                continue
            try:
                S = saturated_controller(G, continuous[v.model], limit=lim, anti_windup=v.anti_windup, ride_through=rt)
            except RetrofitError as exc:
                forms[key] = str(exc)
                continue
            certificates[v.name] = S.certificate.as_json()
            forms[key] = running_form(S, controllers[v.model], SAMPLE_TIME)
    return forms, certificates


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
        G = split.subsystem
        cmap = measurement_map(split)
        pm = reader.parameter(k_mach.model, k_mach.idx, "tm0")
        continuous, controllers, designs = _designs(split, config.alpha, PM_FRACTION * pm)
        variants = andes_variants(config.variants)
        forms, certificates = _forms(G, continuous, controllers, variants, config.limits)
        size = PM_FRACTION * pm
        faults = tuple(neighbour_buses(grid, b)) + (str(b),)
        gens.append({"bus": b, "machine": f"{k_mach.model} {k_mach.idx}", "index": cmap.controlled, "designs": designs,
                     "certificates": certificates, "split_checks": {k: v for k, v in info.items() if k != "seconds"},
                     "pm": pm, "size": size})  # fmt: skip
        arrays = str(b) in keep or str(ALL_MACHINES) in keep
        for ev in config.events:
            if ev in ANDES_EVENTS:
                tasks.append(AndesEventTask(case, b, ev, cmap, controllers, forms, variants, size, faults,
                                            tuple(float(x) for x in config.limits), arrays))  # fmt: skip
    done = yield tasks
    return "andes", gens, done, t0


def fault_response(r, limit: float) -> FaultResponse:
    """A co-simulation as the GUILDA runs' :class:`~retrofit_control.analysis.grid_scenarios.FaultResponse`, so that
    :func:`~retrofit_control.workflows.grid.events.judge.event_metrics` scores both alike.

    Parameters
    ----------
    r : CoSimulation
        The co-simulation (:func:`~retrofit_control.model.power.andes_cosim.cosimulate_form`).
    limit : float
        The actuator limit abs(u) ≤ limit it ran with (``inf`` for none).

    Returns
    -------
    FaultResponse
    """
    held = r.held if r.held is not None else np.zeros(r.t.size, bool)
    return FaultResponse(t=r.t, omega=r.omega, delta=r.delta, vabs=r.vabs, u=r.u, controlled=r.controlled,
                         evaluations=int(r.t.size), u_raw=r.u_raw, held=held, efd=r.efd, limit=limit)  # fmt: skip


def _run(stepper, task: AndesEventTask, form):
    """One co-simulation (restarted at t = 0) with a :class:`DiscreteForm`, a linear controller's matrices (unlimited)
    or none; the failure message where ANDES stops early."""
    stepper.restart()
    n_m = task.cmap.matrix.shape[0]
    if not isinstance(form, DiscreteForm):
        mats = form if form is not None else (np.zeros((0, 0)), np.zeros((0, n_m)), np.zeros((1, 0)), np.zeros((1, n_m)))
        form = DiscreteForm.linear(*mats)
    r = cosimulate_form(stepper, task.cmap, form, h=SAMPLE_TIME, t_end=ANDES_T_END)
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
            r0 = _run(stepper, task, None)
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
        r0 = _run(stepper, task, None)
        simulated += ANDES_T_END
    out["t_end"] = ANDES_T_END
    if isinstance(r0, str):
        out["runs"] = {"none": {"failed": r0}}
        return out
    none = event_metrics(fault_response(r0, np.inf), k)
    runs: dict = {"none": none, "linear": {}, "variants": {}}
    if task.keep_arrays:
        arrays["none"] = r0
    unlimited: dict = {}
    if task.event != "fault":
        for name, mats in task.controllers.items():
            r = _run(stepper, task, mats)
            simulated += ANDES_T_END
            runs["linear"][name] = {"failed": r} if isinstance(r, str) else event_metrics(fault_response(r, np.inf), k, none)
            if not isinstance(r, str):
                unlimited[name] = r
                if task.keep_arrays:
                    arrays[f"linear_{name}"] = r
    done: dict = {}  # (design, anti-windup, limit) without hold → (variant, its run) for the ride-through variants
    for v in task.variants:
        per: dict = {}
        for lim in task.limits:
            form = task.forms.get((v.name, str(lim)), "not built")
            if isinstance(form, str):
                per[str(lim)] = {"skipped": form}
                continue
            lin = runs["linear"].get(v.model)
            old = unlimited.get(v.model)
            rt = v.ride_through
            twin = done.get((v.model, v.anti_windup, lim)) if rt is not None else None
            if old is not None and np.max(np.abs(old.u_raw)) <= lim and (rt is None or np.min(old.vabs[:, k]) >= rt.voltage):
                per[str(lim)] = {**event_metrics(fault_response(old, lim), k, none, lin), "same_as_unclipped_run": True}
                r = old
            elif twin is not None and np.min(twin[1].vabs[:, k]) >= rt.voltage:  # the hold never triggers
                per[str(lim)] = {**event_metrics(fault_response(twin[1], lim), k, none, lin), "same_as_run_of": twin[0]}
                r = twin[1]
            else:
                r = _run(stepper, task, form)
                simulated += ANDES_T_END
                if isinstance(r, str):
                    per[str(lim)] = {"failed": r}
                    continue
                per[str(lim)] = event_metrics(fault_response(r, lim), k, none, lin)
                if task.keep_arrays:
                    arrays[f"{v.name}@{lim}"] = r
            if rt is None:
                done[(v.model, v.anti_windup, lim)] = (v.name, r)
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
    held = r.held if r.held is not None else np.zeros(r.t.size, bool)
    return {"t": r.t, "omega": r.omega, "u": r.u, "u_raw": r.u_raw, "efd_k": r.efd[:, k], "vabs_k": r.vabs[:, k],
            "held": held.astype(np.int8), "delta_k": r.delta[:, k]}  # fmt: skip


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
    by_bus = {str(g["bus"]): {**g, "certificates": g.get("certificates", {}), "events": {}} for g in gens}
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
    variants = andes_variants(config.variants)
    out = {
        "retrofit_control_version": __version__, "grid": config.source.name, "engine": "ANDES", "alpha": config.alpha,
        "events": [e for e in config.events if e in EVENTS], "limits": list(limits),
        "variants": [{"name": v.name, "label": v.label, "model": v.model, "interface": v.interface,
                      "anti_windup": v.anti_windup, "ride_through_hold": v.hold} for v in variants],
        "variants_not_run": {v.name: "the rectangular interface: v of a case read by ANDES is polar"
                             for v in config.variants if v.interface != "polar"},
        "ride_through_voltage": RIDE_THROUGH_VOLTAGE, "pm_fraction": PM_FRACTION, "pm_ramp_seconds": PM_RAMP_SECONDS,
        "t_event": T_EVENT, "t_end": ANDES_T_END, "sample_time": SAMPLE_TIME, "fault_duration": FAULT_DURATION,
        "no_harm": dict(NO_HARM), "generators": glist, "summary": summarize(glist, variants, limits),
        "timing": {"total_seconds": time.perf_counter() - t0, "task_seconds": seconds, "simulated_seconds": simulated,
                   "wall_per_simulated_second": seconds / simulated if simulated else None},
    }  # fmt: skip
    out = to_jsonable(out)
    out["_arrays"] = arrays
    return out


__all__ = [
    "ALL_MACHINES",
    "ANDES_DESIGNS",
    "ANDES_EVENTS",
    "ANDES_T_END",
    "ANDES_VARIANTS",
    "FAULT_DURATION",
    "SAMPLE_TIME",
    "SIMPLE",
    "AndesEventTask",
    "andes_event_task",
    "andes_results",
    "andes_tasks",
    "fault_response",
    "neighbour_buses",
    "andes_variants",
]
