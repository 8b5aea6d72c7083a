"""The judge of ``retrofit grid events``: one event at one generator (:func:`event_task`), its fault scenarios
(:func:`fault_scenarios`, :func:`first_synchronous_fault`) and the numbers of one run (:func:`event_metrics`)."""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.grid_simulation import (
    FaultResponse,
    FaultScenario,
    MechanicalPowerScenario,
    simulate_disturbance,
    simulate_fault,
)
from retrofit_control.envmodels.reduction import balanced_truncation, grounded_reduction
from retrofit_control.errors import NumericalError, RetrofitError
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.model.power.network import compensation_bus
from retrofit_control.synthesis.antiwindup import saturated_controller
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.grid.contingencies.judge import islanded
from retrofit_control.workflows.grid.events.config import (
    ATOL,
    MAX_EVALUATIONS,
    MODELS,
    NO_HARM,
    PM_FRACTION,
    PM_RAMP_SECONDS,
    RTOL,
    SYNC_TOL,
    T_END,
    T_EVENT,
)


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


def fault_scenarios(
    grid: Grid, generator: int, n1_rows: list, t_end: float = 20.0, duration: float = 0.07
) -> list[FaultScenario]:
    """Faults at the generator's strongest neighbour bus, each cleared by tripping an adjacent branch (not the
    generator's own) whose outage is admissible in ``n1_rows``, in branch order.

    Parameters
    ----------
    grid : Grid
        The grid.
    generator : int
        Machine index (0-based) of the retrofitted generator.
    n1_rows : list of ContingencyRow
        The generator's N−1 rows (outages named ``"outage 17-36"``).
    t_end : float
        End of the simulation (s).
    duration : float
        Time from the fault to its clearing (s).
    """
    b = int(grid.generators.bus[generator])
    f = compensation_bus(grid, b)
    admissible = {r.name for r in n1_rows if r.admissible}
    out = []
    for i in range(grid.n_branches):
        ends = (int(grid.branch_from[i]), int(grid.branch_to[i]))
        if f in ends and b not in ends and f"outage {grid.branch_label(i)}" in admissible:
            out.append(FaultScenario(bus=f, trip=i, t_fault=1.0, t_clear=1.0 + duration, t_end=t_end))
    return out


@dataclass(frozen=True)
class EventTask:
    """One event at one generator (:func:`event_task`).

    Attributes
    ----------
    system : PowerSystem
        The grid at its operating point.
    generator : int
        Machine index.
    event : str
        Of :data:`~retrofit_control.workflows.grid.events.config.EVENTS`.
    variants : tuple of Variant
        The retrofit variants run.
    limits : tuple of float
        Limits abs(u) ≤ ū (per unit).
    alpha : float
        Control weight of the H∞ designs.
    keep_arrays : bool
        Keep the trajectories (``"_arrays"``).
    """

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
    """Definition 2.1 for one outage, as :mod:`~retrofit_control.workflows.grid.contingencies` judges it (connected,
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


def fault_candidates(system: PowerSystem, split) -> list[FaultScenario]:
    """The study's fault scenarios at a generator of a GUILDA grid: a fault at the strongest neighbour bus, cleared
    alone or with each adjacent branch tripped (admissibility, Definition 2.1, judged only for the branches that
    could be tripped).

    Parameters
    ----------
    system : PowerSystem
        The grid at its operating point.
    split : GeneratorSplit
        The split at the generator (its ``generator`` and, for the trips' admissibility, its G).

    Returns
    -------
    list of FaultScenario
        In the order :func:`first_synchronous_fault` tries them.
    """
    grid = system.grid
    b = int(grid.generators.bus[split.generator])
    f = compensation_bus(grid, b)
    rows = []
    for i in range(grid.n_branches):
        ends = (int(grid.branch_from[i]), int(grid.branch_to[i]))
        if f in ends and b not in ends:
            rows.append(_Outage(f"outage {grid.branch_label(i)}", _outage_admissible(split, i)))
    return fault_scenarios(grid, split.generator, rows, t_end=T_END)


def keeps_synchronism(run) -> bool:
    """An uncontrolled fault run after which the machines keep synchronism: it did not fail and the spread of their
    Δω at the end is below :data:`~retrofit_control.workflows.grid.events.config.SYNC_TOL`.

    Parameters
    ----------
    run : FaultResponse or str
        The run, or its failure message.
    """
    return not isinstance(run, str) and bool(np.ptp(run.omega[-1]) < SYNC_TOL)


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
        if keeps_synchronism(r0):
            return sc, r0, rejected
        rejected.append(grid.branch_label(sc.trip))
    return None, None, rejected


def _run(func, *args, **kw):
    try:
        return func(*args, rtol=RTOL, atol=ATOL, max_evaluations=MAX_EVALUATIONS, **kw)
    except NumericalError as exc:
        return str(exc)


def event_task(task: EventTask) -> dict:
    """The judge of ``retrofit grid events``: one event at one generator, with no control, the linear references and
    every variant at every limit.

    Parameters
    ----------
    task : EventTask
        The event and generator.

    Returns
    -------
    dict
        The generator's record of the event: its scenario, ``designs``, ``runs`` (``none``, ``linear`` per model,
        ``variants`` per variant and limit, of :func:`event_metrics`), ``certificates`` and, when kept, ``_arrays``.
        A task of a case read by ANDES is judged by :func:`~retrofit_control.workflows.grid.events.andes.andes_event_task`.
    """
    if not isinstance(task, EventTask):
        from retrofit_control.workflows.grid.events.andes import andes_event_task

        return andes_event_task(task)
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
        sc, r0, rejected = first_synchronous_fault(grid, fault_candidates(ps, split), lambda s: _run(simulate_fault, ps, s))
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


__all__ = [
    "EventTask",
    "event_metrics",
    "event_task",
    "fault_candidates",
    "fault_scenarios",
    "first_synchronous_fault",
    "keeps_synchronism",
]
