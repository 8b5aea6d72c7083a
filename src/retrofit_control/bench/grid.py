"""The ``grid`` case of ``retrofit bench``: the IEEE 68-bus pipeline against its speed targets.

Measured in one process, BLAS on one thread except where the step itself runs workers (``jobs``):

* linearization (power flow, equilibrium, analytic Jacobians, network eliminated) — target < 1 s; the
  baseline is the same A by central finite differences of the DAE (what one writes without the analytic
  Jacobians); verified against GUILDA's ``get_sys_IEEE68bus.mat`` (1e-9 relative) when it is found, and
  by the closure identity (G closed with Ḡ gives back the eigenvalues, 1e-9 relative) at every generator;
* export + design at one generator (``export_case`` → ``load_case`` → ``design_case``) — target < 3 s;
* the contingency sweep of one generator (83 outages and a load step) — target < 20 s; verified: every
  admissible retrofit loop stable; the simple controller's failures are counted;
* the 20 s nonlinear fault simulation with the retrofit controller — target < 15 s;
* (not with ``quick``) the whole ``retrofit grid study --quick`` — target < 60 s on 2 cores.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from retrofit_control.analysis.grid_simulation import FaultScenario, simulate_fault
from retrofit_control.files.case import load_case
from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.model.interconnect import loop_matrices
from retrofit_control.model.power.dynamics import operating_point
from retrofit_control.model.power.grid import load_grid
from retrofit_control.model.power.linearize import linearize, split_at_generator
from retrofit_control.model.power.reference import load_reference
from retrofit_control.workflows.design import design_case
from retrofit_control.workflows.grid.contingencies import judge_contingencies
from retrofit_control.workflows.grid.export import export_case, generator_index
from retrofit_control.workflows.grid.study import FAULT_U_LIMIT, fault_scenarios

#: The speed targets of the power-system pipeline (seconds).
TARGETS = {"linearization_s": 1.0, "export_design_s": 3.0, "contingencies_s": 20.0, "fault_simulation_s": 15.0,
           "study_quick_s": 60.0}  # fmt: skip
#: The generator of the export, design, sweep and fault steps (bus number).
BENCH_GENERATOR = 9


def _fd_linearization(ps, h: float = 1e-6) -> np.ndarray:
    """A by central differences: the state derivative with the network solved, x ± h e_i."""
    n = ps.x0.size
    A = np.empty((n, n))
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        fp = ps.rhs(ps.x0 + e, ps.network_voltages(ps.x0 + e))
        fm = ps.rhs(ps.x0 - e, ps.network_voltages(ps.x0 - e))
        A[:, i] = (fp - fm) / (2 * h)
    return A


def _matched(a: np.ndarray, b: np.ndarray) -> float:
    from scipy.optimize import linear_sum_assignment

    D = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(D)
    return float(np.max(D[r, c] / np.maximum(1.0, np.abs(b[c]))))


def bench_grid(*, reps: int = 5, jobs: int = 2, quick: bool = False) -> dict:
    """Time the grid pipeline against the targets of :data:`TARGETS` (module docstring).

    Parameters
    ----------
    reps : int
        Repetitions of the linearization (median).
    jobs : int
        Workers of the contingency sweep and the study.
    quick : bool
        Skip the whole-study timing.

    Returns
    -------
    dict
        The common fields (``ours_s`` = linearization, baseline = finite differences), each step's time,
        ``targets``, ``within_targets`` and the verification numbers.
    """
    out: dict = {"name": "grid", "targets": dict(TARGETS)}
    with single_blas_thread():
        grid = load_grid("ieee68")
        times, fd_times = [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            ps = operating_point(grid)
            lin = linearize(ps)
            times.append(time.perf_counter() - t0)
        for _ in range(max(1, reps // 2)):
            t0 = time.perf_counter()
            A_fd = _fd_linearization(ps)
            fd_times.append(time.perf_counter() - t0)
        ref = load_reference()
        out["reference_relative_error"] = (
            float(np.linalg.norm(lin.A - ref["A_past"]) / np.linalg.norm(ref["A_past"])) if ref is not None else None
        )
        out["finite_difference_relative_error"] = float(np.linalg.norm(lin.A - A_fd) / np.linalg.norm(lin.A))
        ev = np.linalg.eigvals(lin.A)
        closure = 0.0
        for k in range(grid.n_generators):
            s = split_at_generator(ps, k)
            closure = max(closure, _matched(np.linalg.eigvals(loop_matrices(s.subsystem, s.environment)), ev))
        out["closure_max_relative_error"] = closure
        # export + design at one generator
        k = generator_index(grid, BENCH_GENERATOR)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            export_case(ps, BENCH_GENERATOR, Path(tmp) / "case")
            result = design_case(load_case(Path(tmp) / "case" / "case.toml"))
            out["export_design_s"] = time.perf_counter() - t0
        ev_d = result.evaluation
        out["design_retrofit_hinf"] = float(ev_d.retrofit.hinf)
        out["design_no_control_hinf"] = float(ev_d.no_control_hinf)
    # contingencies (workers)
    split = split_at_generator(ps, k)
    K, S = result.controller.lti, result.simple.lti
    t0 = time.perf_counter()
    rows = judge_contingencies(split, K, S, jobs=jobs)
    out["contingencies_s"] = time.perf_counter() - t0
    adm = [r for r in rows if r.admissible]
    out["contingencies"] = {"cases": len(rows), "admissible": len(adm),
                            "retrofit_stable": sum(r.retrofit.stable for r in adm),
                            "simple_failures": sum(not r.simple.stable for r in adm)}  # fmt: skip
    # the 20 s fault simulation
    sc = (fault_scenarios(grid, k, rows) or [FaultScenario(bus=0, trip=0)])[0]
    t0 = time.perf_counter()
    resp = simulate_fault(ps, sc, controller=K, generator=k, u_limit=FAULT_U_LIMIT)
    out["fault_simulation_s"] = time.perf_counter() - t0
    out["fault"] = {"fault_bus": int(grid.bus_numbers[sc.bus]), "tripped": grid.branch_label(sc.trip), "t_end": sc.t_end,
                    "evaluations": resp.evaluations}  # fmt: skip
    if not quick:
        from retrofit_control.workflows.grid.study import run_study

        t0 = time.perf_counter()
        run_study(grid, quick=True, jobs=jobs)
        out["study_quick_s"] = time.perf_counter() - t0
    ours, base = statistics.median(times), statistics.median(fd_times)
    out.update(
        ours_s=ours,
        linearization_s=ours,
        baseline="A by central finite differences of the DAE (network solved per evaluation)",
        baseline_s=base,
        speedup=base / ours if ours > 0 else None,
    )
    out["within_targets"] = {key: bool(out[key] <= limit) for key, limit in TARGETS.items() if key in out}
    ref_ok = out["reference_relative_error"] is None or out["reference_relative_error"] < 1e-9
    out["verified"] = bool(
        ref_ok
        and out["finite_difference_relative_error"] < 1e-6
        and closure < 1e-9
        and out["contingencies"]["retrofit_stable"] == out["contingencies"]["admissible"]
        and ev_d.retrofit.stable
    )
    out["note"] = ("targets (s): " + ", ".join(f"{k} < {v:g}" for k, v in TARGETS.items())
                   + ("; the reference .mat was not found" if out["reference_relative_error"] is None else ""))  # fmt: skip
    return out


__all__ = ["BENCH_GENERATOR", "TARGETS", "bench_grid"]
