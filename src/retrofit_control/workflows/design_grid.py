"""Fault traces of a design at a generator: what ``retrofit design`` adds for a case with ``[grid]``.

A case exported by ``retrofit grid export`` names the grid it was split from (``[grid] source``, ``generator``;
:mod:`retrofit_control.files.grid_table`).  :func:`fault_traces` then runs the nonlinear grid
(:func:`~retrofit_control.analysis.grid_simulation.simulate_fault`) through the fault of ``retrofit grid study``
and ``retrofit grid events`` at that generator: a three-phase fault at its strongest neighbour bus, cleared after
0.07 s by tripping the first admissible adjacent branch after which the uncontrolled grid keeps synchronism
(:func:`~retrofit_control.workflows.grid.events.first_synchronous_fault`), 20 s, with

* no control;
* the retrofit controller K of the design (Theorem 3.3, eq. ssK): with ``[actuator]`` the design's saturated
  controller (its limit, anti-windup and ride-through,
  :func:`~retrofit_control.synthesis.antiwindup.saturated_controller`), else the linear K clipped at the study's
  limit abs(u) ≤ :data:`~retrofit_control.workflows.grid.study.FAULT_U_LIMIT` (its state running on, as ``grid study``: the
  unlimited designs ask for far more than an exciter gives during a fault);
* the simple controller u = K̂(y, w) of eq. (worec) behind the same limit (clipped; it has no anti-windup form);

the interface of ``[interface] v`` (rectangular without one).  The numbers per run are those of the events
judge (:func:`~retrofit_control.workflows.grid.events.event_metrics`: peak abs(Δω) of every machine, final offset,
drift of δ_k, time saturated or held, "no harm" against no control within
:data:`~retrofit_control.workflows.grid.events.NO_HARM`) plus ∫Δω_k² dt over the run, whether the limit was hit
(``limit_hit``: the command clipped while not held by the ride-through; ``time_clipped``), and the settling time
(the last time abs(Δω_k − Δω_k(end)) exceeds :data:`SETTLED` of its peak, as the impulse figure measures it).
A case read by ANDES runs the fault of ``retrofit grid events`` on ANDES's own simulation instead
(:mod:`retrofit_control.model.power.andes_cosim`: the strongest neighbour bus, then the next and the machine's
own, cleared after 0.1 s without a trip; K and the simple controller discretized by Tustin at 10 ms and clipped
at the limit, the ``[actuator]``'s anti-windup and ride-through not run; minutes, so ``retrofit design`` runs it
only with ``--fault``; without it the report points to ``retrofit grid events``).  Nothing is written here
(:func:`retrofit_control.reporting.design_report.write_design` writes ``fault.npz`` and ``fault.png``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.grid_simulation import FaultResponse, FaultScenario, simulate_fault
from retrofit_control.errors import ConfigError, NumericalError
from retrofit_control.files.case import Case
from retrofit_control.model.power.linearize import GridSplit, split_at_generator
from retrofit_control.synthesis.antiwindup import SaturatedRetrofitController
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController
from retrofit_control.workflows.grid.events.config import ATOL, MAX_EVALUATIONS, NO_HARM, RTOL
from retrofit_control.workflows.grid.events.judge import event_metrics, fault_candidates, first_synchronous_fault
from retrofit_control.workflows.grid.export import generator_index, nominal_system
from retrofit_control.workflows.grid.study.config import FAULT_U_LIMIT

#: The runs, in order: no control, the retrofit controller, the simple controller.
FAULT_RUNS = ("none", "retrofit", "simple")
#: The settling time is the last time abs(Δω_k − Δω_k(end)) exceeds this fraction of its peak (the impulse
#: figure's rule, :data:`retrofit_control.reporting.design_figures.SETTLED`).
SETTLED = 0.02
#: Largest relative difference between the case's G and the split of ``[grid]`` (the same export gives ~1e-15).
SPLIT_TOL = 1e-8
#: What a case read by ANDES gets in ``report.json``'s ``fault`` without ``--fault``.
ANDES_NOTE = ("fault traces of cases read by ANDES come from retrofit grid events, or from retrofit design --fault "
              "(ANDES's own simulation with the controller every 10 ms: minutes)")  # fmt: skip

#: What a GUILDA ``[grid]`` case designed without the simulation gets.
NOT_SIMULATED = ("not simulated: retrofit design simulates the fault unless --no-figures (without --fault) or "
                 "--no-fault; design_case(case, fault=True)")  # fmt: skip


@dataclass(frozen=True, eq=False)
class FaultTraces:
    """What :func:`fault_traces` computed.

    Attributes
    ----------
    report : dict
        ``report.json``'s ``fault`` (JSON-ready).
    runs : dict
        ``{"none" | "retrofit" | "simple": FaultResponse}`` of the runs that finished (empty for an ANDES case or
        when no fault scenario keeps the uncontrolled grid in synchronism).
    generator : int
        Machine index k (``-1``: not simulated).
    bus : int or str
        Its bus number.
    limit : float
        The limit abs(u) ≤ ū of the controlled runs (``inf``: none).
    window : float
        End of the figure's time window (s): 1.5 × the latest settling time after the fault, at least 1 s after
        clearing, at most the run's end.
    """

    report: dict
    runs: dict = field(default_factory=dict)
    generator: int = -1
    bus: int | str = ""
    limit: float = float("inf")
    window: float = 0.0

    def arrays(self) -> dict:
        """``fault.npz``: ``t`` and, per run, ``omega_<run>`` (Δω_k), ``u_raw_<run>``, ``u_applied_<run>``,
        ``efd_<run>`` (E_fd,k) and ``vabs_<run>`` (abs(V_k)), all in per unit, and ``omega_all_<run>`` (Δω of
        every machine)."""
        out: dict = {}
        k = self.generator
        for name, r in self.runs.items():
            out["t"] = r.t
            out[f"omega_{name}"] = r.omega[:, k]
            out[f"u_raw_{name}"] = r.u_raw if r.u_raw is not None else r.u
            out[f"u_applied_{name}"] = r.u
            out[f"efd_{name}"] = r.efd[:, k]
            out[f"vabs_{name}"] = r.vabs[:, k]
            out[f"omega_all_{name}"] = r.omega
        return out


def check_split(case: Case, split: GridSplit) -> None:
    """Refuse a ``[grid]`` that does not name the grid the case's subsystem was split from.

    Parameters
    ----------
    case : Case
        The case (its G and ``[grid]``).
    split : GridSplit
        The split of ``[grid]``'s grid at its generator.

    Raises
    ------
    ConfigError
        G's sizes or matrices A, B, L, W, Gamma, C differ from the split's (relative :data:`SPLIT_TOL`).
    """
    G, H = case.subsystem, split.subsystem
    where = case.where("grid")
    g = case.grid
    what = f"source = {g.source!r}, generator = {g.generator}"
    if G.dims.as_dict() != H.dims.as_dict():
        raise ConfigError(f"{where} ({what}): the subsystem's sizes {G.dims.as_dict()} are not those of that split "
                          f"{H.dims.as_dict()}; give the grid and generator the case was exported from, or delete "
                          "[grid]")  # fmt: skip
    for name in ("A", "B", "L", "W", "Gamma", "C"):
        a, b = getattr(G, name), getattr(H, name)
        err = float(np.max(np.abs(a - b))) / max(1.0, float(np.max(np.abs(b)))) if a.size else 0.0
        if not err <= SPLIT_TOL:
            raise ConfigError(f"{where} ({what}): the subsystem's {name} differs from that split's by {err:.2e} "
                              "(relative); give the grid and generator the case was exported from (retrofit grid "
                              "export writes them), or delete [grid]")  # fmt: skip


def settling_time(r: FaultResponse, k: int, t_from: float) -> float:
    """The last time after ``t_from`` at which abs(Δω_k − Δω_k(end)) exceeds :data:`SETTLED` of its peak.

    Parameters
    ----------
    r : FaultResponse
        A run.
    k : int
        Machine index.
    t_from : float
        Start of the search (s), e.g. the fault.
    """
    dev = np.abs(r.omega[:, k] - r.omega[-1, k])
    after = r.t >= t_from
    peak = float(np.max(dev[after])) if np.any(after) else 0.0
    if peak <= 0:
        return float(t_from)
    above = np.flatnonzero(after & (dev > SETTLED * peak))
    return float(r.t[above[-1]]) if above.size else float(t_from)


def _run_metrics(r: FaultResponse, k: int, none: dict | None, limit: float, t_fault: float, names) -> dict:
    m = event_metrics(r, k, none)
    if "worst_machine" in m:
        m["worst_machine_bus"] = names[m["worst_machine"]]
    dt = float(r.t[1] - r.t[0])
    m["energy_omega_k"] = float(np.sum(r.omega[:, k] ** 2) * dt)
    m["settling_time"] = settling_time(r, k, t_fault)
    if none is not None:  # clipped at the limit (not held by the ride-through, which sets u = 0)
        raw = r.u_raw if r.u_raw is not None else r.u
        held = r.held if r.held is not None else np.zeros(r.t.size, dtype=bool)
        clipped = (np.abs(raw) > limit) & ~held
        m["limit_hit"] = bool(np.any(clipped))
        m["time_clipped"] = float(np.sum(clipped) * dt)
    return m


def fault_traces(
    case: Case,
    controller: RetrofitController,
    simple: SimpleController,
    saturated: SaturatedRetrofitController | None = None,
) -> FaultTraces:
    """The grid study's fault at the case's generator, with no control, K and the simple controller (module
    docstring).

    Parameters
    ----------
    case : Case
        A case with ``[grid]`` (:class:`~retrofit_control.files.grid_table.GridSpec`).
    controller : RetrofitController
        The design's K (inputs y, w, v).
    simple : SimpleController
        The design's simple controller of the same K̂.
    saturated : SaturatedRetrofitController, optional
        K behind ``[actuator]`` (the design's ``saturated``); ``None``: K clipped at the study's limit.

    Returns
    -------
    FaultTraces

    Raises
    ------
    ConfigError
        The case has no ``[grid]``, or its subsystem is not the split of ``[grid]`` (:func:`check_split`).
    """
    spec = case.grid
    if spec is None:
        raise ConfigError(f"{case.where('grid')}: the case has no [grid] table; fault traces need the grid the case "
                          "was split from (retrofit grid export writes it)")  # fmt: skip
    base = {"grid": spec.source, "generator_bus": spec.generator}
    if spec.kind == "andes":
        return _andes_traces(case, controller, simple, saturated, base)
    ps = nominal_system(spec.source)
    grid = ps.grid
    k = generator_index(grid, int(spec.generator))
    split = split_at_generator(ps, k, y=spec.y)
    check_split(case, split)
    sc, r0, rejected = first_synchronous_fault(grid, fault_candidates(ps, split), lambda s: _simulate(ps, s))
    if sc is None:
        return FaultTraces(report={**base, "simulated": False, "rejected_trips": rejected,
                                   "note": "no trip after which the uncontrolled grid keeps synchronism"},
                           generator=k, bus=spec.generator)  # fmt: skip
    interface = case.interface.v if case.interface is not None else "rectangular"
    if saturated is not None:
        limit, limit_from = float(saturated.limit[0]), "[actuator] limit"
        ctrl, kw = saturated, {}
    else:
        limit, limit_from = FAULT_U_LIMIT, "the grid study's limit (no [actuator])"
        ctrl, kw = controller.lti, {"u_limit": FAULT_U_LIMIT}
    buses = [grid.generator_bus_number(j) for j in range(grid.n_generators)]
    runs: dict = {"none": r0}
    metrics: dict = {"none": _run_metrics(r0, k, None, limit, sc.t_fault, buses)}
    for name, c, extra in (("retrofit", ctrl, kw), ("simple", simple.lti, {"u_limit": limit})):
        r = _simulate(ps, sc, controller=c, generator=k, y_states=split.y_states, interface=interface, **extra)
        if isinstance(r, str):
            metrics[name] = {"failed": r}
            continue
        runs[name] = r
        metrics[name] = _run_metrics(r, k, metrics["none"], limit, sc.t_fault, buses)
    report = {**base, "simulated": True, "fault_bus": int(grid.bus_numbers[sc.bus]), "tripped": grid.branch_label(sc.trip),
              "rejected_trips": rejected, "t_fault": sc.t_fault, "t_clear": sc.t_clear, "t_end": sc.t_end}  # fmt: skip
    rt = saturated.ride_through if saturated is not None else None
    return _traces(report, runs, metrics, k, spec.generator, limit,
                   saturated.anti_windup if saturated is not None else "none",
                   {"voltage": rt.voltage, "hold": rt.hold} if rt is not None else None, interface, sc, limit_from)


def _traces(report: dict, runs: dict, metrics: dict, k: int, bus, limit: float, anti_windup: str, ride_through,
            interface: str, sc, limit_from: str) -> FaultTraces:  # fmt: skip
    """The :class:`FaultTraces` of finished runs: the report's settings, the verdict and the figure's window."""
    last = max(m["settling_time"] for m in metrics.values() if "settling_time" in m)
    window = float(min(sc.t_end, max(sc.t_fault + 1.5 * (last - sc.t_fault), sc.t_clear + 1.0)))
    report = {
        **report,
        "limit": limit,
        "limit_from": limit_from,
        "anti_windup": anti_windup,
        "ride_through": ride_through,
        "interface": interface,
        "no_harm_tolerances": dict(NO_HARM),
        "no_harm": bool(metrics["retrofit"].get("no_harm", False)),
        "window": window,
        "file": "fault.npz",
        "runs": metrics,
    }
    return FaultTraces(report=report, runs=runs, generator=k, bus=bus, limit=limit, window=window)


#: End of the co-simulations of a case read by ANDES (s; the events' run length).
ANDES_FAULT_T_END = 20.0


def _andes_traces(case: Case, controller, simple, saturated, base: dict) -> FaultTraces:
    """The fault of ``retrofit grid events`` on a case read by ANDES (its strongest neighbour bus, then the next and
    the machine's own, cleared after 0.1 s), ANDES's own simulation with K and the simple controller discretized
    by Tustin at 10 ms behind the limit: with ``[actuator]`` K runs as the design's saturated controller (its
    anti-windup form by :func:`~retrofit_control.model.power.saturated_form.tustin_form`, its ride-through latched
    at the samples), else K and the simple controller are clipped."""
    from retrofit_control.model.power.andes_cosim import AndesFault, andes_stepper, cosimulate_form, measurement_map
    from retrofit_control.model.power.andes_reduction import AndesCase
    from retrofit_control.model.power.saturated_form import DiscreteForm, running_form
    from retrofit_control.synthesis.sampled import discretize_controller
    from retrofit_control.workflows.grid.andes import andes_split
    from retrofit_control.workflows.grid.events.andes import FAULT_DURATION, SAMPLE_TIME, fault_response, neighbour_buses
    from retrofit_control.workflows.grid.events.config import T_EVENT

    spec = case.grid
    source = AndesCase(spec.source, spec.dyr)
    split, _ = andes_split(source, spec.generator)
    check_split(case, split)
    cmap = measurement_map(split)
    k = cmap.controlled
    n_m = cmap.matrix.shape[0]
    limit = float(saturated.limit[0]) if saturated is not None else FAULT_U_LIMIT
    mats = {name: discretize_controller(c, SAMPLE_TIME).lti for name, c in (("retrofit", controller), ("simple", simple))}
    forms = {name: DiscreteForm.linear(L.A, L.B, L.C, L.D, limit=limit) for name, L in mats.items()}
    if saturated is not None:  # K as designed behind [actuator]: its anti-windup form and ride-through
        L = mats["retrofit"]
        forms["retrofit"] = running_form(saturated, (L.A, L.B, L.C, L.D), SAMPLE_TIME)
    rt = saturated.ride_through if saturated is not None else None
    zero = DiscreteForm.linear(np.zeros((0, 0)), np.zeros((0, n_m)), np.zeros((1, 0)), np.zeros((1, n_m)))

    def run(stepper, form, lim):
        stepper.restart()
        r = cosimulate_form(stepper, cmap, zero if form is None else form, h=SAMPLE_TIME, t_end=ANDES_FAULT_T_END)
        return r.failed if r.failed else fault_response(r, lim)

    bus = split.machine.bus
    rejected, stepper, r0, sc = [], None, None, None
    for fb in (*neighbour_buses(split.grid, bus), str(bus)):
        sc = FaultScenario(bus=-1, trip=-1, t_fault=T_EVENT, t_clear=T_EVENT + FAULT_DURATION, t_end=ANDES_FAULT_T_END)
        stepper = andes_stepper(source, faults=[AndesFault(fb, sc.t_fault, sc.t_clear)], tstep=SAMPLE_TIME)
        r0 = run(stepper, None, np.inf)
        if not isinstance(r0, str):
            break
        rejected.append({"bus": fb, "reason": r0})
    if isinstance(r0, str):
        return FaultTraces(report={**base, "simulated": False, "rejected_fault_buses": rejected,
                                   "note": "no fault bus after which the uncontrolled run reaches the end"},
                           generator=k, bus=spec.generator)  # fmt: skip
    names = [f"{m[0]} {m[1]}" for m in cmap.machines]
    runs: dict = {"none": r0}
    metrics: dict = {"none": _run_metrics(r0, k, None, limit, sc.t_fault, names)}
    for name in ("retrofit", "simple"):
        r = run(stepper, forms[name], limit)
        if isinstance(r, str):
            metrics[name] = {"failed": r}
            continue
        runs[name] = r
        metrics[name] = _run_metrics(r, k, metrics["none"], limit, sc.t_fault, names)
    report = {**base, "simulated": True, "engine": "ANDES (co-simulation every 10 ms, Tustin)", "fault_bus": fb,
              "tripped": None, "rejected_fault_buses": rejected,
              "t_fault": sc.t_fault, "t_clear": sc.t_clear, "t_end": sc.t_end}  # fmt: skip
    return _traces(report, runs, metrics, k, spec.generator, limit,
                   saturated.anti_windup if saturated is not None else "none",
                   {"voltage": rt.voltage, "hold": rt.hold} if rt is not None else None, "polar", sc,
                   "[actuator] limit" if saturated is not None else "the grid study's limit (no [actuator])")


def not_simulated(case: Case) -> FaultTraces:
    """``report.json``'s ``fault`` of a ``[grid]`` case designed without the simulation.

    Parameters
    ----------
    case : Case
        A case with ``[grid]``.
    """
    g = case.grid
    note = ANDES_NOTE if g.kind == "andes" else NOT_SIMULATED
    if g.missing:
        note = f"not simulated: {g.missing} (the grid the case was split from is not on this machine; fix the path)"
    return FaultTraces(report={"grid": g.source, "generator_bus": g.generator, "simulated": False, "note": note},
                       bus=g.generator)  # fmt: skip


def _simulate(ps, sc: FaultScenario, **kw):
    """One run with the events' tolerances and budget; the failure message instead of a NumericalError."""
    try:
        return simulate_fault(ps, sc, rtol=RTOL, atol=ATOL, max_evaluations=MAX_EVALUATIONS, **kw)
    except NumericalError as exc:
        return str(exc)


__all__ = ["ANDES_NOTE", "FAULT_RUNS", "NOT_SIMULATED", "SETTLED", "SPLIT_TOL", "FaultTraces", "check_split",
           "fault_traces", "not_simulated", "settling_time"]  # fmt: skip
