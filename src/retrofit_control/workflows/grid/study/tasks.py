"""The plan of ``retrofit grid study``: its stages (:func:`tasks`).

1. every generator (:class:`~retrofit_control.workflows.grid.study.judge.GeneratorTask`);
2. the N−1 sweeps of the generators with the largest benefit, all in one stage;
3. the fault at the first of them with a suitable line to trip: the uncontrolled candidates one at a time until
   one keeps synchronism, then the retrofit and simple runs; without ``quick``, the duration scan in one stage;
4. the events at the fault's generator (the stage of :mod:`retrofit_control.workflows.grid.events`).
"""

from __future__ import annotations

import time

from retrofit_control.model.power.andes_case import AndesGrid, is_andes_case, load_andes_grid
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.model.power.linearize import linearize, split_at_generator
from retrofit_control.workflows.grid.contingencies.tasks import andes_contingency_tasks, contingency_tasks
from retrofit_control.workflows.grid.events.config import EventsConfig
from retrofit_control.workflows.grid.events.judge import fault_scenarios, keeps_synchronism
from retrofit_control.workflows.grid.events.results import results as events_results
from retrofit_control.workflows.grid.events.tasks import tasks as events_tasks
from retrofit_control.workflows.grid.export import nominal_system
from retrofit_control.workflows.grid.study.config import (
    FAULT_DURATIONS,
    FAULT_U_LIMIT,
    N1_GENERATORS,
    QUICK_EVENTS,
    QUICK_N1_GENERATORS,
    GridStudyConfig,
)
from retrofit_control.workflows.grid.study.judge import DurationTask, FaultTask, GeneratorTask, SplitTask, fault_metrics
from retrofit_control.workflows.study import Plan


def tasks(config: GridStudyConfig) -> Plan:
    """The stages of the study (module docstring).

    Parameters
    ----------
    config : GridStudyConfig
        The study's configuration.

    Returns
    -------
    generator
        The stages; returns the dict :func:`~retrofit_control.workflows.grid.study.results.results` takes.
    """
    if is_andes_case(config.source):
        return (yield from _andes_tasks(config))
    quick = config.quick
    t_start = time.perf_counter()
    timing = {}
    t0 = time.perf_counter()
    ps = nominal_system(config.source)
    lin = linearize(ps)
    timing["linearization_s"] = time.perf_counter() - t0
    grid = ps.grid
    ng = grid.n_generators
    n_n1 = QUICK_N1_GENERATORS if quick else N1_GENERATORS
    t0 = time.perf_counter()
    gens = yield [GeneratorTask(ps, k, config.design_models, config.alpha) for k in range(ng)]
    timing["generators_s"] = time.perf_counter() - t0
    ranked = sorted(range(ng), key=lambda k: -gens[k]["benefit"])
    top = [k for k in ranked if gens[k]["benefit"] > 0][:n_n1]
    t0 = time.perf_counter()
    per = {k: contingency_tasks(split_at_generator(ps, k), gens[k]["_controllers"]) for k in top}
    n1 = yield from _n1_stage(gens, top, per)
    timing["n1_s"] = time.perf_counter() - t0
    fault, arrays = yield from _fault(config, ps, gens, top, n1)
    timing["fault_s"] = time.perf_counter() - t0 - timing["n1_s"]
    # the honest split at the fault's generator: its own ΔP_m (should help) and the faults (must do no harm), with
    # the limits, ride-through and anti-windup (quick: a subset; every generator: ``retrofit grid events``)
    events = None
    if fault is not None:
        events = yield from _events_stage(config, ps, fault["generator_bus"], dict(QUICK_EVENTS), arrays, timing)
    timing["total_seconds"] = time.perf_counter() - t_start
    return {"grid": grid, "lin": lin, "gens": gens, "ranked": ranked, "n1": n1, "fault": fault, "events": events,
            "timing": timing, "arrays": arrays}  # fmt: skip


def _andes_tasks(config: GridStudyConfig) -> Plan:
    """The stages of the study on a case read by ANDES: the case loaded once, split and checked at every machine
    with an exciter (:func:`~retrofit_control.workflows.grid.andes.andes_split`: closure identity, B, the
    pre-existing grid's verdict), then the first stage on those splits (:class:`~.judge.SplitTask`)."""
    from retrofit_control.workflows.grid.andes import andes_split

    t_start = time.perf_counter()
    timing = {}
    source = config.source
    t0 = time.perf_counter()
    grid = source if isinstance(source, AndesGrid) else load_andes_grid(source)
    timing["load_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    splits, checks = [], []
    for m in grid.machines:
        if m.exciter is None:  # no input u: it stays in every Ḡ
            continue
        split, info = andes_split(grid, m)
        splits.append(split)
        checks.append({"machine": f"{m.model} {m.idx}", "bus": split.bus_number, "closure": info["closure"],
                       "input_u": info["input_u"], "input_d": info["input_d"]})  # fmt: skip
    timing["splits_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    gens = yield [SplitTask(sp.subsystem, sp.environment, sp.bus_number, i, config.design_models, config.alpha,
                            machine=f"{sp.machine.model} {sp.machine.idx}") for i, sp in enumerate(splits)]  # fmt: skip
    timing["generators_s"] = time.perf_counter() - t0
    ranked = sorted(range(len(gens)), key=lambda k: -gens[k]["benefit"])
    top = [k for k in ranked if gens[k]["benefit"] > 0][: QUICK_N1_GENERATORS if config.quick else N1_GENERATORS]
    t0 = time.perf_counter()
    case = andes_case_of(source)
    per = {k: andes_contingency_tasks(splits[k], case, gens[k]["_controllers"]) for k in top}
    n1 = yield from _n1_stage(gens, top, per)
    timing["n1_s"] = time.perf_counter() - t0
    # the machine's own ΔP_m step and the faults in ANDES's own simulation, with the controller in its loop
    # (workflows.grid.events.andes), at the generator of largest benefit
    events, arrays = None, {}
    if top:  # ANDES runs its own two variants: the quick subset is the events and the limit
        quick = {"events": QUICK_EVENTS["events"], "limits": QUICK_EVENTS["limits"]}
        events = yield from _events_stage(config, grid, gens[top[0]]["bus"], quick, arrays, timing)
    timing["total_seconds"] = time.perf_counter() - t_start
    return {"grid": grid, "lin": grid, "gens": gens, "ranked": ranked, "n1": n1, "fault": None, "events": events,
            "timing": timing, "arrays": arrays, "checks": checks, "engine": "ANDES"}  # fmt: skip


def _events_stage(config: GridStudyConfig, grid, bus, quick: dict, arrays: dict, timing: dict) -> Plan:
    """The events stage at the generator of bus ``bus`` (:mod:`retrofit_control.workflows.grid.events`, with the
    study's α; ``quick``: the subset of the quick study); its arrays go into ``arrays`` under ``events__…``, its time
    into ``timing``; returns the events' results."""
    t0 = time.perf_counter()
    sub = quick if config.quick else {}
    ev_config = EventsConfig(grid, generators=[bus], arrays_for=[bus], alpha=config.alpha, **sub)
    events = events_results(ev_config, (yield from events_tasks(ev_config)))
    for key, val in events.pop("_arrays").items():
        arrays[f"events__{key}"] = val
    timing["events_s"] = time.perf_counter() - t0
    return events


def _n1_stage(gens: list, top: list, per: dict) -> Plan:
    """The N−1 sweeps of the generators ``top`` (``per``: their contingency tasks) in one stage; each generator's
    record gains ``n1_summary``; returns the rows per generator."""
    flat = yield [t for k in top for t in per[k]]
    n1 = {}
    for k in top:
        rows, flat = flat[: len(per[k])], flat[len(per[k]) :]
        adm = [r for r in rows if r.admissible]
        n1[k] = rows
        gens[k]["n1_summary"] = {
            "cases": len(rows),
            "admissible": len(adm),
            "retrofit_stable": sum(r.retrofit.stable for r in adm),
            "simple_stable": sum(r.simple.stable for r in adm),
            "simple_failures": sum(not r.simple.stable for r in adm),
            "none_stable": sum(r.none.stable for r in adm),
        }
        std = [r.standard for r in rows if r.standard is not None and r.standard.retrofit is not None]
        gens[k]["n1_summary"]["standard_judged"] = len(std)  # re-solved, G re-linearized, pre-existing grid stable
        gens[k]["n1_summary"]["standard_retrofit_stable"] = sum(s.retrofit.stable for s in std)
    return n1


def _fault(config: GridStudyConfig, ps, gens: list, top: list, n1: dict) -> Plan:
    """The fault stages at the first of ``top`` with a trip after which the uncontrolled grid keeps synchronism;
    returns ``(fault record or None, arrays)``."""
    grid = ps.grid
    arrays: dict = {}
    for k in top:
        K, S = gens[k]["_controllers"]
        sc = r0 = None
        rejected = []
        for cand in fault_scenarios(grid, k, n1[k]):
            (run,) = yield [FaultTask(ps, cand, None, k)]
            if keeps_synchronism(run):
                sc, r0 = cand, run
                break
            rejected.append(grid.branch_label(cand.trip))
        if sc is None:
            continue
        rest = yield [FaultTask(ps, sc, K, k), FaultTask(ps, sc, S, k)]
        runs = {}
        for name, r in zip(("none", "retrofit", "simple"), (r0, *rest)):
            if isinstance(r, str):
                runs[name] = {"failed": r}
                continue
            runs[name] = fault_metrics(r, k, sc.t_clear)
            arrays[f"omega_{name}"] = r.omega
            arrays[f"u_{name}"] = r.u
            if r.u_raw is not None:
                arrays[f"u_raw_{name}"] = r.u_raw
            if r.efd is not None:  # generator k's field voltage and terminal voltage magnitude (p.u.)
                arrays[f"efd_{name}"] = r.efd[:, k]
            arrays[f"vabs_{name}"] = r.vabs[:, k]
            arrays["t"] = r.t
        fault = {"generator_bus": gens[k]["bus"], "generator_index": k, "fault_bus": int(grid.bus_numbers[sc.bus]),
                 "tripped": grid.branch_label(sc.trip), "t_fault": sc.t_fault, "t_clear": sc.t_clear, "t_end": sc.t_end,
                 "u_limit": FAULT_U_LIMIT, "rejected_trips": rejected, "runs": runs}  # fmt: skip
        if not config.quick:
            # loss of synchronism versus fault duration (5 s runs): the first duration each controller does not survive
            names = (("none", None), ("retrofit", K), ("simple", S))
            lost = yield [DurationTask(ps, sc, ctrl, k, dur) for _, ctrl in names for dur in FAULT_DURATIONS]
            scan = {}
            for i, (name, _) in enumerate(names):
                mine = lost[i * len(FAULT_DURATIONS) : (i + 1) * len(FAULT_DURATIONS)]
                first = next((dur for dur, x in zip(FAULT_DURATIONS, mine) if x), None)
                scan[name] = {"first_unstable_duration": first, "durations": list(FAULT_DURATIONS)}
            fault["duration_scan"] = scan
        return fault, arrays
    return None, arrays


__all__ = ["tasks"]
