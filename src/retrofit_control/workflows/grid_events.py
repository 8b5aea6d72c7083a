"""The grid study split honestly: the machine's own disturbance, where a retrofit controller should help,
and grid-side faults, where it must do no harm — with actuator limits, ride-through and anti-windup.

By the theory a retrofit controller answers d = ΔP_m,k, the disturbance at its own machine (‖T_zd‖∞ of
Theorem 3.3's cascade); a grid-side fault has d = 0, so everything it commands there answers the
linearization error.  Per generator k where a design exists (:func:`generator_events`):

* **events**: a ΔP_m,k step and a ramp of :data:`PM_FRACTION` of the machine's P_m (the ramp over
  :data:`PM_RAMP_SECONDS`), and a three-phase fault at the strongest neighbour bus cleared by tripping an
  adjacent branch (the study's :func:`~retrofit_control.workflows.grid_study.fault_scenarios`: the first
  admissible trip after which the uncontrolled grid keeps synchronism);
* **controllers**: none; the unlimited linear retrofit controllers (references of the ΔP_m benefit); and
  every variant of :data:`VARIANTS` at every limit of :data:`LIMITS` (built by
  :func:`~retrofit_control.synthesis.antiwindup.saturated_controller`): BT 8 behind the limit as before
  (rectangular interface, no anti-windup), BT 8 with the polar interface, BT 8 polar with ride-through,
  and the certified variant — the grounded model (σ = 0.01, G⁺ proven Hurwitz) with model-recovery
  anti-windup and the polar interface, with and without ride-through (holds of 1 s, 0.3 s and 2 s);
* **metrics** (:func:`event_metrics`): peak abs(Δω) of k and the worst ratio over all machines against no
  control, the final frequency offset, the drift of δ_k, the time saturated or held; for the ΔP_m events
  the benefit (no-control peak / controlled peak) and the share of the unlimited linear benefit it keeps;
  for faults the "no harm" verdict (:data:`NO_HARM`).

:func:`run_events` runs it over generators (``retrofit grid events``), in parallel per (generator, event).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.grid_simulation import (
    FaultResponse,
    FaultScenario,
    MechanicalPowerScenario,
    simulate_disturbance,
    simulate_fault,
)
from retrofit_control.envmodels.reduction import GROUNDED_MARGIN, balanced_truncation, grounded_reduction
from retrofit_control.errors import ConfigError, NumericalError, RetrofitError
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.model.power.network import compensation_bus
from retrofit_control.synthesis.antiwindup import RideThrough, saturated_controller
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.version import __version__
from retrofit_control.workflows.grid_contingencies import islanded
from retrofit_control.workflows.grid_export import GRID_ALPHA, nominal_system
from retrofit_control.workflows.parallel import StudyRunner, run_tasks
from retrofit_control.workflows.results import to_jsonable


@dataclass(frozen=True)
class Variant:
    """A retrofit controller as it would be put on the machine.

    Attributes
    ----------
    name : str
        Key in the results.
    model : str
        ``"bt8"`` (balanced truncation of order 8) or ``"grounded"`` (grounded reduction of order 8, σ =
        :data:`~retrofit_control.envmodels.reduction.GROUNDED_MARGIN`).
    interface : str
        ``"polar"`` or ``"rectangular"`` (:mod:`retrofit_control.analysis.grid_simulation`).
    anti_windup : str
        ``"model_recovery"`` or ``"none"``.
    hold : float or None
        Ride-through: u = 0 while abs(V_k) < :data:`RIDE_THROUGH_VOLTAGE` and ``hold`` seconds after it
        recovers (``None``: no ride-through).
    label : str
        For tables and figures.
    """

    name: str
    model: str
    interface: str
    anti_windup: str
    hold: float | None
    label: str

    @property
    def ride_through(self) -> RideThrough | None:
        """The :class:`~retrofit_control.synthesis.antiwindup.RideThrough` of the variant (or ``None``)."""
        return None if self.hold is None else RideThrough(voltage=RIDE_THROUGH_VOLTAGE, hold=self.hold)


#: Ride-through threshold on abs(V_k) (per unit) and the holds after recovery (s) of the ride-through variants.
#: The command released after the hold enlarges the first inter-area swing of the other machines: by 12.5 % at
#: generator 15 with 0.3 s, up to 1.4 % at three generators with 1 s, at none beyond 1 % with 2 s (measured,
#: docs/power-systems.md).
RIDE_THROUGH_VOLTAGE, RIDE_THROUGH_HOLD, SHORT_HOLD, LONG_HOLD = 0.8, 1.0, 0.3, 2.0
#: The retrofit variants compared with no control (module docstring).
VARIANTS = (
    Variant("bt8_rectangular", "bt8", "rectangular", "none", None, "BT 8, rectangular (as before)"),
    Variant("bt8_polar", "bt8", "polar", "none", None, "BT 8, polar"),
    Variant("bt8_polar_rt", "bt8", "polar", "none", RIDE_THROUGH_HOLD, "BT 8, polar + ride-through"),
    Variant("grounded_mr_polar", "grounded", "polar", "model_recovery", None, "grounded + MR, polar"),
    Variant("grounded_mr_polar_rt", "grounded", "polar", "model_recovery", RIDE_THROUGH_HOLD,
            "grounded + MR, polar + ride-through"),
    Variant("grounded_mr_polar_rt_short", "grounded", "polar", "model_recovery", SHORT_HOLD,
            "grounded + MR, polar + ride-through (0.3 s hold)"),
    Variant("grounded_mr_polar_rt_2s", "grounded", "polar", "model_recovery", LONG_HOLD,
            "grounded + MR, polar + ride-through (2 s hold)"),
)  # fmt: skip
#: The models of the designs (H∞, α = GRID_ALPHA), order 8.
MODELS = ("bt8", "grounded")
#: Limits abs(u_avr) ≤ ū (per unit) of every variant.
LIMITS = (0.1, 0.05)
#: Size of the ΔP_m step and ramp, as a fraction of the machine's P_m; the ramp's duration (s).
PM_FRACTION, PM_RAMP_SECONDS = 0.1, 5.0
#: Start of every event and end of every run (s).
T_EVENT, T_END = 1.0, 20.0
#: The ΔP_m events and the fault, in order.
EVENTS = ("pm_step", "pm_ramp", "fault")
#: "No harm" against a fault: peak abs(Δω) of every machine within 1 % of no control, and the final
#: frequency offset of k and the drift of δ_k not beyond the uncontrolled run's by more than 1 % (plus
#: 1e-6 p.u. and 0.01 rad absolute).
NO_HARM = {"peak_ratio": 1.01, "relative": 1.01, "offset_abs": 1e-6, "drift_abs": 0.01}
#: Tolerances of the runs (the study's fault runs use the same).
RTOL, ATOL = 1e-5, 1e-7
#: Right-hand-side evaluations after which a run gives up (a 20 s run takes 1,500–3,000; a loop driven far out of
#: its linear range takes ever smaller steps instead of failing).
MAX_EVALUATIONS = 40_000
#: Largest spread of the machines' Δω at the end of an uncontrolled fault run that counts as "in synchronism".
SYNC_TOL = 1e-4


def event_metrics(r: FaultResponse, k: int, none: dict | None = None, linear: dict | None = None) -> dict:
    """The table's numbers of one run, and its comparison with the uncontrolled (and the linear) run.

    Parameters
    ----------
    r : FaultResponse
        The run (:func:`~retrofit_control.analysis.grid_simulation.simulate_fault` or
        :func:`~retrofit_control.analysis.grid_simulation.simulate_disturbance`).
    k : int
        The controlled machine.
    none : dict, optional
        This function's result for the uncontrolled run of the same event: adds ``peak_ratio_k``,
        ``worst_peak_ratio`` (max over machines of peak abs(Δω_j) / the uncontrolled one),
        ``worst_machine_bus`` (index), ``benefit`` (uncontrolled peak / this peak, machine k) and the
        "no harm" flags of :data:`NO_HARM`.
    linear : dict, optional
        The result for the unlimited linear controller of the same design: adds ``linear_benefit`` and, where
        it is ≥ 1 (the unlimited design helps), ``benefit_kept`` (benefit / linear benefit); else
        ``linear_reference`` says why not (``"failed"``: the unlimited run lost synchronism or gave up,
        ``"no benefit"``).

    Returns
    -------
    dict
        ``peak_omega_k``, ``peak_omega`` (per machine), ``final_omega_k``, ``delta_k_drift``,
        ``time_saturated``, ``time_held``, ``max_u_raw``, ``max_u``, ``min_vabs_k``, ``efd_k_range``, plus the
        comparisons above.
    """
    dt = float(r.t[1] - r.t[0])
    peaks = np.max(np.abs(r.omega), axis=0)
    out = {
        "peak_omega_k": float(peaks[k]),
        "peak_omega": [float(p) for p in peaks],
        "final_omega_k": float(r.omega[-1, k]),
        "delta_k_drift": float(r.delta[-1, k] - r.delta[0, k]),
        "time_saturated": r.time_saturated,
        "time_held": float(np.sum(r.held) * dt) if r.held is not None else 0.0,
        "max_u_raw": float(np.max(np.abs(r.u_raw))) if r.u_raw is not None else 0.0,
        "max_u": float(np.max(np.abs(r.u))),
        "min_vabs_k": float(np.min(r.vabs[:, k])),
        "efd_k_range": [float(np.min(r.efd[:, k])), float(np.max(r.efd[:, k]))],
        "evaluations": int(r.evaluations),
    }
    if none is not None and "failed" not in none:
        base = np.asarray(none["peak_omega"])
        ratio = peaks / np.maximum(base, 1e-300)
        j = int(np.argmax(ratio))
        out["peak_ratio_k"] = float(ratio[k])
        out["worst_peak_ratio"] = float(ratio[j])
        out["worst_machine"] = j
        out["benefit"] = float(base[k] / peaks[k]) if peaks[k] > 0 else float("inf")
        tol = NO_HARM
        out["peak_ok"] = bool(ratio[j] <= tol["peak_ratio"])
        out["offset_ok"] = bool(
            abs(out["final_omega_k"]) <= tol["relative"] * abs(none["final_omega_k"]) + tol["offset_abs"]
        )
        out["drift_ok"] = bool(abs(out["delta_k_drift"]) <= tol["relative"] * abs(none["delta_k_drift"]) + tol["drift_abs"])
        out["no_harm"] = out["peak_ok"] and out["offset_ok"] and out["drift_ok"]
    if linear is not None and none is not None and "failed" not in none:
        if "failed" in linear:
            out["linear_reference"] = "failed"
        else:
            lb = none["peak_omega"][k] / linear["peak_omega_k"] if linear["peak_omega_k"] > 0 else float("inf")
            out["linear_benefit"] = float(lb)
            if lb >= 1:  # "kept" only where the unlimited design helps
                out["benefit_kept"] = float(out["benefit"] / lb)
            else:
                out["linear_reference"] = "no benefit"
    return out


@dataclass(frozen=True)
class _EventTask:
    system: PowerSystem
    generator: int
    event: str
    variants: tuple
    limits: tuple
    alpha: float
    keep_arrays: bool


def _designs(G, E, alpha: float) -> dict:
    """The linear retrofit controllers of :data:`MODELS` (or the refusal message)."""
    out = {}
    for m in MODELS:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                M = balanced_truncation(E, 8).model if m == "bt8" else grounded_reduction(E, 8, G).model
            out[m] = retrofit_controller(G, design_hinf(G, M, alpha=alpha), M)
        except RetrofitError as exc:
            out[m] = str(exc)
    return out


@dataclass(frozen=True)
class _Outage:
    name: str
    admissible: bool


def _outage_admissible(split, branch: int) -> bool:
    """Definition 2.1 for one outage, as :mod:`~retrofit_control.workflows.grid_contingencies` judges it (connected,
    a power flow with the generator's operating point held, a stable pre-existing grid), without the loop norms."""
    ps = split.system
    grid = ps.grid.without_branches([branch])
    if islanded(grid):
        return False
    try:
        post = operating_point(grid, hold_generator=split.generator, reference=ps)
    except NumericalError:
        return False
    E = split_at_generator(post, split.generator, scale=split.state_scale).environment
    return bool(check_admissible(split.subsystem, E, raise_error=False).admissible)


def _fault_candidates(system: PowerSystem, split) -> list[FaultScenario]:
    """The study's fault scenarios (strongest neighbour bus, adjacent admissible trips), admissibility judged only
    for the branches that could be tripped."""
    from retrofit_control.workflows.grid_study import fault_scenarios

    grid = system.grid
    b = int(grid.generators.bus[split.generator])
    f = compensation_bus(grid, b)
    rows = []
    for i in range(grid.n_branches):
        ends = (int(grid.branch_from[i]), int(grid.branch_to[i]))
        if f in ends and b not in ends:
            rows.append(_Outage(f"outage {grid.branch_label(i)}", _outage_admissible(split, i)))
    return fault_scenarios(grid, split.generator, rows, t_end=T_END)


def first_synchronous_fault(grid: Grid, scenarios, run: Callable) -> tuple:
    """The first of ``scenarios`` after whose uncontrolled run (``run(scenario)``: a FaultResponse or the failure
    message) the machines keep synchronism (spread of Δω at the end below :data:`SYNC_TOL`).

    Parameters
    ----------
    grid : Grid
        The grid (names the tripped branches).
    scenarios : sequence of FaultScenario
        Candidates, in the order tried.
    run : callable
        ``run(scenario)`` → the uncontrolled FaultResponse, or the failure message (str).

    Returns
    -------
    tuple
        ``(scenario, run, rejected)``: the scenario and its run (``None, None`` when none keeps synchronism) and the
        labels of the branches whose trips were rejected before it.
    """
    rejected = []
    for sc in scenarios:
        r0 = run(sc)
        if not isinstance(r0, str) and np.ptp(r0.omega[-1]) < SYNC_TOL:
            return sc, r0, rejected
        rejected.append(grid.branch_label(sc.trip))
    return None, None, rejected


def _run(func, *args, **kw):
    try:
        return func(*args, rtol=RTOL, atol=ATOL, max_evaluations=MAX_EVALUATIONS, **kw)
    except NumericalError as exc:
        return str(exc)


def _event_task(task: _EventTask) -> dict:
    """One event at one generator: no control, the linear references and every variant at every limit."""
    t_start = time.perf_counter()
    ps, k = task.system, task.generator
    grid = ps.grid
    split = split_at_generator(ps, k)
    G, E = split.subsystem, split.environment
    designs = _designs(G, E, task.alpha)
    out: dict = {"bus": split.bus_number, "index": k, "event": task.event}
    out["designs"] = {m: ({"designed": True, "states": K.n_states} if not isinstance(K, str)
                          else {"designed": False, "error": K}) for m, K in designs.items()}  # fmt: skip
    arrays: dict = {}
    if task.event == "fault":
        if all(isinstance(K, str) for K in designs.values()):
            out["skipped"] = "no design"
            return out
        sc, r0, rejected = first_synchronous_fault(grid, _fault_candidates(ps, split), lambda s: _run(simulate_fault, ps, s))
        if sc is None:
            out["skipped"] = "no trip after which the uncontrolled grid keeps synchronism"
            out["rejected_trips"] = rejected
            return out
        out.update(fault_bus=int(grid.bus_numbers[sc.bus]), tripped=grid.branch_label(sc.trip), t_fault=sc.t_fault,
                   t_clear=sc.t_clear, rejected_trips=rejected)  # fmt: skip

        def simulate(**kw):
            return _run(simulate_fault, ps, sc, **kw)
    else:
        size = PM_FRACTION * float(ps.Pm[k])
        ramp = PM_RAMP_SECONDS if task.event == "pm_ramp" else 0.0
        sc = MechanicalPowerScenario(generator=k, size=size, t_start=T_EVENT, ramp=ramp, t_end=T_END)
        out.update(size=size, fraction=PM_FRACTION, ramp=ramp, pm=float(ps.Pm[k]))

        def simulate(**kw):
            return _run(simulate_disturbance, ps, sc, **kw)

        r0 = simulate()
    out["t_end"] = T_END
    if isinstance(r0, str):
        out["runs"] = {"none": {"failed": r0}}
        return out
    none = event_metrics(r0, k)
    runs: dict = {"none": none, "linear": {}, "variants": {}}
    if task.keep_arrays:
        arrays["none"] = r0
    linear_runs: dict = {}
    if task.event != "fault":  # the unlimited linear benefit (faults: unlimited designs ask for far beyond any exciter)
        for m, K in designs.items():
            if isinstance(K, str):
                continue
            r = simulate(controller=K.lti, generator=k)
            runs["linear"][m] = {"failed": r} if isinstance(r, str) else event_metrics(r, k, none)
            if not isinstance(r, str):
                linear_runs[m] = r
                if task.keep_arrays:
                    arrays[f"linear_{m}"] = r
    certificates: dict = {}
    # a run that never clipped nor held is the linear controller's, whatever the limit, hold or anti-windup
    # (x_aw stays 0): reused for every variant of the same model and interface whose limit and hold it never met
    plain: dict = {(m, "polar"): r for m, r in linear_runs.items()}
    for v in task.variants:
        K = designs.get(v.model)
        if K is None or isinstance(K, str):
            runs["variants"][v.name] = {"skipped": f"no {v.model} design"}
            continue
        per: dict = {}
        for lim in task.limits:
            try:
                S = saturated_controller(G, K, limit=lim, anti_windup=v.anti_windup, ride_through=v.ride_through)
            except RetrofitError as exc:
                per[str(lim)] = {"skipped": str(exc)}
                continue
            certificates[v.name] = S.certificate.as_json()
            lin = runs["linear"].get(v.model)
            old = plain.get((v.model, v.interface))
            rt = v.ride_through
            if old is not None and np.max(np.abs(old.u_raw)) <= lim and (rt is None or np.min(old.vabs[:, k]) >= rt.voltage):
                per[str(lim)] = {**event_metrics(old, k, none, lin), "same_as_unclipped_run": True}
                continue
            r = simulate(controller=S, generator=k, interface=v.interface)
            if isinstance(r, str):
                per[str(lim)] = {"failed": r}
                continue
            per[str(lim)] = event_metrics(r, k, none, lin)
            if r.time_saturated == 0 and (v.model, v.interface) not in plain:
                plain[(v.model, v.interface)] = r
            if task.keep_arrays:
                arrays[f"{v.name}@{lim}"] = r
        runs["variants"][v.name] = per
    out["runs"] = runs
    out["certificates"] = certificates
    out["seconds"] = time.perf_counter() - t_start
    if arrays:
        out["_arrays"] = {name: _trajectory(r, k) for name, r in arrays.items()}
    return out


def _trajectory(r: FaultResponse, k: int) -> dict:
    """What the figures draw, in physical units: t, Δω (all), u and u raw, E_fd_k, abs(V_k), the hold."""
    return {"t": r.t, "omega": r.omega, "u": r.u, "u_raw": r.u_raw, "efd_k": r.efd[:, k], "vabs_k": r.vabs[:, k],
            "held": r.held.astype(np.int8), "delta_k": r.delta[:, k]}  # fmt: skip


def summarize(generators: list[dict], variants: Sequence[Variant] = VARIANTS, limits: Sequence[float] = LIMITS) -> dict:
    """Per variant and limit: how many faults it passes "no harm" at, and the ΔP_m benefit it keeps.

    Parameters
    ----------
    generators : list of dict
        ``results["generators"]`` of :func:`run_events`.
    variants : sequence of Variant
        The variants run.
    limits : sequence of float
        The limits run.

    Returns
    -------
    dict
        ``{variant: {limit: {"faults": n, "no_harm": n, "failing": [bus, ...], "worst_peak_ratio": x,
        "pm_step_kept_min": x, "pm_step_kept_geomean": x, "pm_ramp_kept_min": x, ...}}}``.
    """
    out: dict = {}
    for v in variants:
        per: dict = {}
        for lim in limits:
            key = str(lim)
            faults, passed, failing, worst = 0, 0, [], 0.0
            kept: dict = {"pm_step": [], "pm_ramp": []}
            for g in generators:
                for ev, rec in g["events"].items():
                    m = rec.get("runs", {}).get("variants", {}).get(v.name, {}).get(key)
                    if not m or "skipped" in m:
                        continue
                    if ev == "fault":
                        faults += 1
                        ok = "failed" not in m and m.get("no_harm", False)
                        passed += int(ok)
                        if not ok:
                            failing.append(g["bus"])
                        if "worst_peak_ratio" in m:
                            worst = max(worst, m["worst_peak_ratio"])
                    elif "failed" in m:
                        kept[ev].append(0.0)  # the limited run itself failed: nothing kept
                    elif "benefit_kept" in m:
                        kept[ev].append(m["benefit_kept"])
            row = {"faults": faults, "no_harm": passed, "failing": failing, "worst_peak_ratio": worst}
            for ev, vals in kept.items():
                a = np.asarray(vals, dtype=float)
                row[f"{ev}_kept_n"] = int(a.size)
                row[f"{ev}_kept_min"] = float(np.min(a)) if a.size else None
                row[f"{ev}_kept_geomean"] = float(np.exp(np.mean(np.log(np.maximum(a, 1e-300))))) if a.size else None
            per[key] = row
        out[v.name] = per
    return out


def run_events(
    source: str | os.PathLike | Grid | PowerSystem = "ieee68",
    *,
    generators: Sequence[int] | None = None,
    events: Sequence[str] = EVENTS,
    variants: Sequence[Variant] = VARIANTS,
    limits: Sequence[float] = LIMITS,
    arrays_for: Sequence[int] = (),
    alpha: float = GRID_ALPHA,
    jobs: int = 2,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """ΔP_m events and grid-side faults at every generator with every variant (module docstring).

    Parameters
    ----------
    source : str, path-like, Grid or PowerSystem
        The grid (``"ieee68"``) or its operating point.
    generators : sequence of int, optional
        Bus numbers of the generators (default all).
    events : sequence of str
        Of :data:`EVENTS`.
    variants : sequence of Variant
        Of :data:`VARIANTS` (or others).
    limits : sequence of float
        Limits abs(u) ≤ ū (per unit).
    arrays_for : sequence of int
        Bus numbers whose trajectories are kept (``"_arrays"``, for figures and ``events.npz``).
    alpha : float
        Control weight of the H∞ designs.
    jobs : int
        Worker processes (one task per generator and event).
    progress : callable, optional
        Called with 1 per finished task.
    total : callable, optional
        Called with the number of tasks once known.
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready except ``"_arrays"``: ``generators`` (per generator ``bus``, ``index``, ``designs``,
        ``certificates`` and ``events`` → per event its scenario and ``runs``: ``none``, ``linear`` (per
        model) and ``variants`` (per variant and limit) of :func:`event_metrics`), ``summary``
        (:func:`summarize`), the settings and the timing.
    """
    t0 = time.perf_counter()
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    grid = ps.grid
    buses = [grid.generator_bus_number(k) for k in range(grid.n_generators)]
    chosen = list(buses) if generators is None else [int(b) for b in generators]
    unknown = [b for b in chosen if b not in buses]
    if unknown:
        raise ConfigError(f"no generator at bus(es) {unknown}; generators are at buses {', '.join(map(str, buses))}")
    bad = [e for e in events if e not in EVENTS]
    if bad:
        raise ConfigError(f"unknown event(s) {bad}; use {', '.join(EVENTS)}")
    tasks = [_EventTask(ps, buses.index(b), e, tuple(variants), tuple(float(x) for x in limits), alpha,
                        b in set(arrays_for)) for b in chosen for e in events]  # fmt: skip
    if total:
        total(len(tasks))
    runner = runner or StudyRunner(jobs=jobs, progress=progress)
    runner_start = runner.timing()
    done = run_tasks(_event_task, tasks, runner=runner)
    gens: dict = {}
    arrays: dict = {}
    for rec in done:
        g = gens.setdefault(rec["bus"], {"bus": rec["bus"], "index": rec["index"], "designs": rec["designs"],
                                         "certificates": {}, "events": {}})  # fmt: skip
        g["certificates"].update(rec.pop("certificates", {}))
        arr = rec.pop("_arrays", None)
        if arr:
            for name, tr in arr.items():
                for key, val in tr.items():
                    arrays[f"{rec['bus']}__{rec['event']}__{name}__{key}"] = val
        g["events"][rec["event"]] = {k: v for k, v in rec.items() if k not in ("bus", "index", "designs")}
    glist = [gens[b] for b in chosen]
    out = {
        "retrofit_control_version": __version__,
        "grid": grid.name,
        "alpha": alpha,
        "events": list(events),
        "limits": [float(x) for x in limits],
        "variants": [
            {
                "name": v.name,
                "label": v.label,
                "model": v.model,
                "interface": v.interface,
                "anti_windup": v.anti_windup,
                "ride_through_hold": v.hold,
            }
            for v in variants
        ],
        "ride_through_voltage": RIDE_THROUGH_VOLTAGE,
        "grounded_margin": GROUNDED_MARGIN,
        "pm_fraction": PM_FRACTION,
        "pm_ramp_seconds": PM_RAMP_SECONDS,
        "t_event": T_EVENT,
        "t_end": T_END,
        "no_harm": dict(NO_HARM),
        "generators": glist,
        "summary": summarize(glist, variants, limits),
        "timing": {"total_seconds": time.perf_counter() - t0, **runner.timing(since=runner_start)},
    }
    out = to_jsonable(out)
    out["_arrays"] = arrays
    return out


__all__ = [
    "EVENTS",
    "LIMITS",
    "MODELS",
    "NO_HARM",
    "PM_FRACTION",
    "PM_RAMP_SECONDS",
    "RIDE_THROUGH_HOLD",
    "RIDE_THROUGH_VOLTAGE",
    "VARIANTS",
    "Variant",
    "event_metrics",
    "first_synchronous_fault",
    "run_events",
    "summarize",
]
