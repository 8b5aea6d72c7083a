"""``retrofit grid study``: retrofit control at every generator of a grid, N−1 tables and a fault.

For every generator k (the grid split at k, :mod:`retrofit_control.model.power.linearize`):

* ‖Ḡ‖∞ and the modeling errors ‖Ḡ − Ḡ_apx‖∞ of the static model and of balanced truncations of order
  2, 4, 8, 16 (Section 4);
* H∞ retrofit designs (α = :data:`~retrofit_control.workflows.grid_export.GRID_ALPHA`) with the models of
  :data:`DESIGN_MODELS`: ‖T_zd‖∞ of the retrofit loop, of the simple controller of the same K̂ (eq. worec)
  and without control, z = Δω_k, d = ΔP_m,k;
* the damping ratios of the least damped inter-area modes (0.1–1 Hz) without control, with the retrofit
  controller (the same modes: the retrofit loop is a cascade whose downstream block is the pre-existing
  grid, eq. sstzd, so it keeps every pre-existing eigenvalue; what changes is how much d excites them,
  measured by the peak abs(T_zd) over the band) and with the simple controller (which moves them).

The generators with the largest benefit (no-control norm / retrofit norm, model :data:`HEADLINE_MODEL`)
get the N−1 sweep (:mod:`retrofit_control.workflows.grid_contingencies`), the first of them the nonlinear
fault simulation (:mod:`retrofit_control.analysis.grid_simulation`) with and without its controllers and,
without ``quick``, a scan of fault durations until synchronism is lost; then, at that generator, the
machine's own ΔP_m events and the faults with the retrofit variants behind a limit
(:mod:`retrofit_control.workflows.grid_events`, results key ``"events"``; quick: :data:`QUICK_EVENTS`).
"""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Callable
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
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import linearize, split_at_generator
from retrofit_control.model.power.network import compensation_bus
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.version import __version__
from retrofit_control.workflows.grid_contingencies import judge_contingencies
from retrofit_control.workflows.grid_events import EVENTS, VARIANTS, first_synchronous_fault, run_events
from retrofit_control.workflows.grid_export import GRID_ALPHA, nominal_system
from retrofit_control.workflows.parallel import StudyRunner, run_tasks
from retrofit_control.workflows.results import to_jsonable

#: Models whose modeling error is reported for every generator.
ERROR_MODELS = ("static", "bt2", "bt4", "bt8", "bt16")
#: Models of the retrofit designs (full study, quick study).
DESIGN_MODELS = ("none", "static", "bt4", "bt8", "bt16")
QUICK_DESIGN_MODELS = ("static", "bt8")
#: The model of the headline numbers, the N−1 sweeps and the fault simulation.
HEADLINE_MODEL = "bt8"
#: The inter-area band (Hz) and how many of its least damped modes are reported.
INTER_AREA_BAND = (0.1, 1.0)
N_MODES = 3
#: Generators with an N−1 sweep (full study, quick study).
N1_GENERATORS, QUICK_N1_GENERATORS = 4, 2
#: Limit on abs(u_avr) of the controllers in the nonlinear runs (a PSS-like output limiter, per unit): the linear
#: designs ask for far more than the exciter gives during a fault (unlimited, the runs stall in ever smaller steps).
FAULT_U_LIMIT = 0.1
#: Tolerances of the study's fault runs (the reported metrics agree with rtol = 1e-6 to 4 digits, 1.6× faster).
FAULT_RTOL, FAULT_ATOL = 1e-5, 1e-7
#: The quick study's subset of :func:`~retrofit_control.workflows.grid_events.run_events` at the fault's generator
#: (the full study runs every event, variant and limit there).
QUICK_EVENTS = {
    "events": ("pm_step", "fault"),
    "variants": tuple(v for v in VARIANTS if v.name in ("bt8_polar_rt", "grounded_mr_polar_rt")),
    "limits": (0.1,),
}
#: Fault durations (s) of the synchronism scan (full study only).
FAULT_DURATIONS = (0.07, 0.15, 0.2, 0.25, 0.3, 0.35)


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
class _GenTask:
    system: PowerSystem
    generator: int
    design_models: tuple
    alpha: float


def _generator(task: _GenTask) -> dict:
    """Everything the study computes at one generator (picklable result: numbers and the headline controllers)."""
    split = split_at_generator(task.system, task.generator)
    G, E = split.subsystem, split.environment
    out: dict = {"bus": split.bus_number, "index": task.generator}
    out["gbar_hinf"] = hinf_norm(E.as_lti())
    out["modeling_errors"] = {m: modeling_error_hinf(E, environment_model(E, m)) for m in ERROR_MODELS}
    none = closed_loop(G, E, None)
    out["no_control_hinf"] = evaluate_controller(G, E, None)[1]
    eig0 = np.linalg.eigvals(none.A)
    out["modes_none"] = inter_area_modes(eig0)
    out["band_peak_none"] = band_peak(t_zd(none, G))
    designs = {}
    for m in task.design_models:
        M = environment_model(E, m)
        row: dict = {"model": m}
        try:
            Kh = design_hinf(G, M, alpha=task.alpha)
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
        if m == task.design_models[-1] or m == HEADLINE_MODEL:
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


def _fault_metrics(r, k: int, t_clear: float) -> dict:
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


def _fault_run(task: tuple):
    """One nonlinear fault run (picklable for :func:`run_tasks`): the response, or the failure message."""
    ps, sc, ctrl, k = task
    try:
        return simulate_fault(ps, sc, controller=ctrl, generator=k, u_limit=FAULT_U_LIMIT, rtol=FAULT_RTOL, atol=FAULT_ATOL)
    except NumericalError as exc:
        return str(exc)


def run_study(
    source: str | os.PathLike | Grid = "ieee68",
    *,
    quick: bool = False,
    jobs: int = 2,
    alpha: float = GRID_ALPHA,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run the study (module docstring) and return its results (``results.json`` plus arrays for the figures).

    Parameters
    ----------
    source : str, path-like or Grid
        The grid.
    quick : bool
        Design models :data:`QUICK_DESIGN_MODELS`, :data:`QUICK_N1_GENERATORS` N−1 sweeps, no duration scan.
    jobs : int
        Worker processes.
    alpha : float
        Control weight α of the designs.
    progress : callable, optional
        Called with 1 per finished task (generator, contingency, simulation).
    total : callable, optional
        Called with the number of tasks once known.
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready except the key ``"_arrays"`` (fault trajectories, written to ``fault.npz``).
    """
    runner = runner or StudyRunner(jobs=jobs, progress=progress)
    runner_start = runner.timing()
    tick = runner.progress
    t_start = time.perf_counter()
    timing = {}
    t0 = time.perf_counter()
    ps = nominal_system(source)
    lin = linearize(ps)
    timing["linearization_s"] = time.perf_counter() - t0
    grid = ps.grid
    ng = grid.n_generators
    n_n1 = QUICK_N1_GENERATORS if quick else N1_GENERATORS
    n_sims = 3 + (0 if quick else 3 * len(FAULT_DURATIONS)) + (len(QUICK_EVENTS["events"]) if quick else len(EVENTS))
    if total:
        total(ng + n_n1 * (grid.n_branches + 2) + n_sims)
    design_models = QUICK_DESIGN_MODELS if quick else DESIGN_MODELS
    t0 = time.perf_counter()
    gens = run_tasks(_generator, [_GenTask(ps, k, design_models, alpha) for k in range(ng)], runner=runner)
    timing["generators_s"] = time.perf_counter() - t0
    ranked = sorted(range(ng), key=lambda k: -gens[k]["benefit"])
    top = [k for k in ranked if gens[k]["benefit"] > 0][:n_n1]
    n1 = {}
    t0 = time.perf_counter()
    for k in top:
        split = split_at_generator(ps, k)
        K, S = gens[k]["_controllers"]
        rows = judge_contingencies(split, K, S, runner=runner)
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
    timing["n1_s"] = time.perf_counter() - t0
    # the fault at the first top generator that has a suitable line to trip
    fault: dict | None = None
    arrays: dict = {}
    t0 = time.perf_counter()
    for k in top:
        K, S = gens[k]["_controllers"]
        sc, r0, rejected = first_synchronous_fault(grid, fault_scenarios(grid, k, n1[k]),
                                                   lambda s, k=k: _fault_run((ps, s, None, k)))  # fmt: skip
        if sc is None:
            continue
        tick(1)
        rest = run_tasks(_fault_run, [(ps, sc, K, k), (ps, sc, S, k)], runner=runner)
        runs = {}
        for name, r in zip(("none", "retrofit", "simple"), (r0, *rest)):
            if isinstance(r, str):
                runs[name] = {"failed": r}
                continue
            runs[name] = _fault_metrics(r, k, sc.t_clear)
            arrays[f"omega_{name}"] = r.omega
            arrays[f"u_{name}"] = r.u
            arrays["t"] = r.t
        fault = {"generator_bus": gens[k]["bus"], "generator_index": k, "fault_bus": int(grid.bus_numbers[sc.bus]),
                 "tripped": grid.branch_label(sc.trip), "t_fault": sc.t_fault, "t_clear": sc.t_clear, "t_end": sc.t_end,
                 "u_limit": FAULT_U_LIMIT, "rejected_trips": rejected, "runs": runs}  # fmt: skip
        if not quick:
            fault["duration_scan"] = _duration_scan(ps, grid, k, sc, K, S, tick)
        break
    timing["fault_s"] = time.perf_counter() - t0
    # the honest split at the fault's generator: its own ΔP_m (should help) and the faults (must do no harm), with
    # the limits, ride-through and anti-windup (quick: a subset; every generator: ``retrofit grid events``)
    events = None
    if fault is not None:
        t0 = time.perf_counter()
        sub = dict(QUICK_EVENTS) if quick else {}
        events = run_events(ps, generators=[fault["generator_bus"]], arrays_for=[fault["generator_bus"]], runner=runner,
                            **sub)  # fmt: skip
        for key, val in events.pop("_arrays").items():
            arrays[f"events__{key}"] = val
        timing["events_s"] = time.perf_counter() - t0
    timing["total_seconds"] = time.perf_counter() - t_start
    timing.update(runner.timing(since=runner_start))
    eig = np.linalg.eigvals(lin.A)
    results = {
        "retrofit_control_version": __version__,
        "grid": grid.name,
        "quick": bool(quick),
        "alpha": alpha,
        "design_models": list(design_models),
        "error_models": list(ERROR_MODELS),
        "headline_model": HEADLINE_MODEL,
        "inter_area_band_hz": list(INTER_AREA_BAND),
        "preexisting_modes": inter_area_modes(eig, n=5),
        "generators": [{k: v for k, v in g.items() if not k.startswith("_")} for g in gens],
        "ranking": [gens[k]["bus"] for k in ranked],
        "n1": {str(gens[k]["bus"]): [r.as_json() for r in rows] for k, rows in n1.items()},
        "fault": fault,
        "events": events,
        "timing": timing,
        "_arrays": arrays,
    }
    return _json_safe(results)


def _duration_scan(ps, grid, k, sc, K, S, tick) -> dict:
    """Loss of synchronism versus fault duration (5 s runs): the first duration each controller does not survive."""
    out = {}
    for name, ctrl in (("none", None), ("retrofit", K), ("simple", S)):
        first_loss = None
        for dur in FAULT_DURATIONS:
            s2 = FaultScenario(bus=sc.bus, trip=sc.trip, t_fault=1.0, t_clear=1.0 + dur, t_end=5.0)
            try:
                r = simulate_fault(ps, s2, controller=ctrl, generator=k, u_limit=FAULT_U_LIMIT, dt=0.05, rtol=FAULT_RTOL,
                                   atol=FAULT_ATOL)  # fmt: skip
                lost = _fault_metrics(r, k, s2.t_clear)["max_angle_deviation"] > np.pi
            except NumericalError:
                lost = True
            tick(1)
            if lost and first_loss is None:
                first_loss = dur
        out[name] = {"first_unstable_duration": first_loss, "durations": list(FAULT_DURATIONS)}
    return out


def _json_safe(results: dict) -> dict:
    """:func:`~retrofit_control.workflows.results.to_jsonable` of everything but the top-level ``"_arrays"``."""
    out = to_jsonable({k: v for k, v in results.items() if k != "_arrays"})
    out["_arrays"] = results["_arrays"]
    return out


__all__ = [
    "DESIGN_MODELS",
    "ERROR_MODELS",
    "HEADLINE_MODEL",
    "INTER_AREA_BAND",
    "band_peak",
    "environment_model",
    "fault_scenarios",
    "inter_area_modes",
    "run_study",
]
