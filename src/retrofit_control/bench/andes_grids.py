"""The ``andes_grids`` case of ``retrofit bench``: each step of the pipeline on the grids shipped with ANDES, per size.

Per case (Kundur's two-area system, IEEE 14, IEEE 39, NPCC 140, WECC 179, as ANDES ships them; ``quick``: Kundur
and IEEE 14), in one process, BLAS on one thread, the seconds of:

* ``load``: ANDES's reading, power flow and initialization, our Jacobians, folding and index reduction
  (:func:`~retrofit_control.model.power.andes_case.load_andes_grid`);
* ``split``: at the case's generator (:func:`~retrofit_control.model.power.andes_case.split_andes_generator`);
* ``checks``: the closure identity and B and W against the nonlinear finite difference;
* ``verdict``: the pre-existing grid's three-valued verdict
  (:func:`~retrofit_control.model.power.andes_case.refuse_unstable`, through
  :func:`~retrofit_control.model.interconnect.check_admissible`; the verdict cache cleared first);
* ``export`` and ``design``: ``retrofit grid export`` → ``retrofit design`` as functions
  (:func:`~retrofit_control.workflows.grid.andes.export_andes_case`, then
  :func:`~retrofit_control.workflows.design.design_case` of the written case), only for an admitted grid;
* ``contingency``: the grid re-loaded with one branch out of service, split and judged again
  (:func:`~retrofit_control.model.power.andes_case.load_andes_contingency`, the first branch whose outage leaves a
  power flow and an admissible load is timed: an islanding outage is refused by the load), when that function
  exists;
* ``outage``: one task of the N−1 sweep, ``retrofit grid contingencies`` at the case's generator with the design's
  controllers (:func:`~retrofit_control.workflows.grid.contingencies.judge.judge_contingency`: the case re-loaded
  without the branch, split again, the held and the standard pre-existing grids and their retrofit, simple and
  uncontrolled loops judged, six certified ‖T_zd‖∞), for the first outage, in case order, whose held loops are judged
  (the set-aside ones tried before it are timed in ``outage["tried"]``); only with a design.

The floor, measured in the same run at the same sizes: ``numpy.linalg.eig`` of the grid's state matrix (median of
three), and of the design's retrofit loop (G, Ḡ and K); every step is reported as a ratio to the floor of its size
(``ratios``: the grid's eig for the grid steps, the loop's for the design).  Skipped with the reason when the
``andes`` extra is not installed.
"""

from __future__ import annotations

import importlib.util
import statistics
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from retrofit_control.errors import InadmissibleEnvironmentError, RetrofitError
from retrofit_control.linalg import verdicts
from retrofit_control.linalg.blas import single_blas_thread

#: The shipped cases: (ANDES file, its ``.dyr`` or None, the generator of the split and the design: bus number or
#: None for the first machine with an exciter).
ANDES_CASES = {
    "kundur": ("kundur/kundur_full.xlsx", None, 1),
    "ieee14": ("ieee14/ieee14.raw", "ieee14/ieee14.dyr", 1),
    "ieee39": ("ieee39/ieee39_full.xlsx", None, 30),
    "npcc": ("npcc/npcc.raw", "npcc/npcc_full.dyr", None),
    "wecc": ("wecc/wecc.raw", "wecc/wecc_full.dyr", 3),
}
#: The cases of ``quick``.
QUICK_CASES = ("kundur", "ieee14")
#: Branches tried, in case order, for the contingency step (the first whose outage has a power flow is timed).
CONTINGENCY_TRIES = 5
#: The grid steps, in order (the design's ratio is to the loop's eig).
GRID_STEPS = ("load", "split", "checks", "verdict", "export", "contingency", "outage")


def shipped_case(name: str) -> str:
    """The path of a file shipped with ANDES (``andes.get_case``, found without importing ANDES).

    Parameters
    ----------
    name : str
        Relative to ANDES's ``cases`` folder, e.g. ``"wecc/wecc.raw"``.

    Returns
    -------
    str
    """
    spec = importlib.util.find_spec("andes")
    return str(Path(spec.origin).parent / "cases" / name)


def _eig_floor(A: np.ndarray, reps: int = 3) -> float:
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        np.linalg.eig(A)
        ts.append(time.perf_counter() - t0)
    return float(statistics.median(ts))


def _contingency(case, grid, generator, out: dict) -> None:
    """The contingency step into ``out`` (see the module docstring), or the reason it was not run."""
    from retrofit_control.model.power import andes_case as ac

    load = getattr(ac, "load_andes_contingency", None)
    lines = getattr(ac, "andes_lines", None)
    if load is None or lines is None:
        out["contingency"] = {"run": False, "reason": "load_andes_contingency is not available"}
        return
    tried = []
    for idx, _, _ in lines(grid)[:CONTINGENCY_TRIES]:
        t0 = time.perf_counter()
        try:
            post = load(case, outage=idx)
        except RetrofitError as exc:
            tried.append(f"{idx}: {type(exc).__name__}: {str(exc)[:120]}")
            continue
        split = ac.split_andes_generator(post, generator)
        try:
            ac.refuse_unstable(split)
            status = "stable"
        except InadmissibleEnvironmentError:
            status = "refused"
        out["seconds"]["contingency"] = time.perf_counter() - t0
        out["contingency"] = {"run": True, "outage": str(idx), "states": post.n_states, "verdict": status,
                              "failed_outages": tried}  # fmt: skip
        return
    out["contingency"] = {"run": False, "reason": f"no outage of the first {CONTINGENCY_TRIES} branches loaded",
                          "failed_outages": tried}  # fmt: skip


def _outage(case, split, controllers, out: dict) -> None:
    """The ``outage`` step into ``out`` (see the module docstring): one task of the N−1 sweep, timed."""
    from retrofit_control.workflows.grid.contingencies import andes_contingency_tasks, judge_contingency

    tasks = [t for t in andes_contingency_tasks(split, case, controllers, load_step=0) if t.kind == "outage"]
    tried = []
    for task in tasks[:CONTINGENCY_TRIES]:
        t0 = time.perf_counter()
        row = judge_contingency(task)
        sec = time.perf_counter() - t0
        if row.admissible:
            out["seconds"]["outage"] = sec
            out["outage"] = {"run": True, "outage": str(task.branch[0]), "retrofit": row.retrofit.status,
                             "standard": row.standard.reason or "judged", "tried": tried}  # fmt: skip
            return
        tried.append({"outage": str(task.branch[0]), "reason": row.reason, "seconds": sec})
    out["outage"] = {"run": False, "reason": f"no admissible outage among the first {CONTINGENCY_TRIES} branches",
                     "tried": tried}  # fmt: skip


def bench_andes_case(name: str, *, design: bool = True, contingency: bool = True, outage: bool = True) -> dict:
    """The steps of one shipped case, timed, with its floors (module docstring).

    Parameters
    ----------
    name : str
        A key of :data:`ANDES_CASES`.
    design : bool
        Export and design at the generator (an admitted grid only).
    contingency : bool
        Time the contingency step.
    outage : bool
        Time one task of the N−1 sweep (with a design only).

    Returns
    -------
    dict
        ``case``, ``states``, ``machine``, ``G_states``, ``environment_states``, ``closure``, ``input_u``,
        ``input_d``, ``W_norm``, ``verdict`` (status) and ``verdict_reason``, ``seconds`` per step, ``floor_s``
        (the grid's eig), ``ratios`` (each step over its floor), and with a design ``design`` (controller states,
        ‖T_zd‖∞ with and without control, the retrofit loop's verdict and whether it was certified, its states and
        ``loop_floor_s``; ``module_controller_states`` of K̂, ``controller_states`` of K) and ``outage`` (the sweep's
        task timed, or why not).
    """
    from retrofit_control.analysis.closed_loop import closed_loop
    from retrofit_control.files.case import load_case
    from retrofit_control.model.power import andes_case as ac
    from retrofit_control.workflows.design import design_case
    from retrofit_control.workflows.grid.andes import export_andes_case

    rel, rel_dyr, bus = ANDES_CASES[name]
    case = ac.AndesCase(shipped_case(rel), shipped_case(rel_dyr) if rel_dyr else None)
    row: dict = {"case": name, "seconds": {}}
    sec = row["seconds"]
    t0 = time.perf_counter()
    grid = ac.load_andes_grid(case)
    sec["load"] = time.perf_counter() - t0
    machines = [m for m in grid.machines if m.exciter is not None]
    mach = next((m for m in machines if bus is not None and str(m.bus) == str(bus)), machines[0])
    generator = f"idx:{mach.idx}"
    t0 = time.perf_counter()
    split = ac.split_andes_generator(grid, generator)
    sec["split"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    closure, input_u = ac.closure_error(split), ac.input_check(split, "u")
    input_d = ac.input_check(split, "d") if split.inputs["d"] is not None else None
    sec["checks"] = time.perf_counter() - t0
    verdicts.clear_cache()
    t0 = time.perf_counter()
    try:
        ac.refuse_unstable(split)
        status, reason = "stable", ""
    except InadmissibleEnvironmentError as exc:
        status, reason = "refused", str(exc)
    sec["verdict"] = time.perf_counter() - t0
    row.update(states=grid.n_states, machine=f"{mach.model} {mach.idx} (bus {mach.bus})", G_states=split.subsystem.n,
               environment_states=split.environment.n_states, closure=closure, input_u=input_u, input_d=input_d,
               W_norm=float(np.max(np.abs(split.subsystem.W))) if split.subsystem.W.size else 0.0,
               verdict=status, verdict_reason=reason)  # fmt: skip
    row["floor_s"] = _eig_floor(grid.A)
    if design and status == "stable":
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            export_andes_case(grid, generator, Path(tmp) / "case")
            sec["export"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            result = design_case(load_case(Path(tmp) / "case" / "case.toml"))
            sec["design"] = time.perf_counter() - t0
        ev = result.evaluation
        loop = closed_loop(result.case.subsystem, result.case.environment, result.controller)
        row["design"] = {"module_controller_states": int(result.module_controller.lti.n_states),
                         "controller_states": int(result.controller.lti.n_states), "loop_states": int(loop.A.shape[0]),
                         "retrofit_hinf": float(ev.retrofit.hinf), "no_control_hinf": float(ev.no_control_hinf),
                         "retrofit_verdict": ev.retrofit.verdict.status if ev.retrofit.verdict is not None else None,
                         "retrofit_certified": bool(ev.retrofit.verdict is not None and ev.retrofit.verdict.certified),
                         "bounds_hold": bool(ev.retrofit.bounds_hold), "loop_floor_s": _eig_floor(loop.A)}  # fmt: skip
    if contingency:
        _contingency(case, grid, generator, row)
    if outage and "design" in row:
        _outage(case, split, (result.controller.lti, result.simple.lti), row)
    row["ratios"] = {k: sec[k] / row["floor_s"] for k in GRID_STEPS if k in sec}
    if "design" in sec:
        row["ratios"]["design"] = sec["design"] / row["design"]["loop_floor_s"]
    return row


def bench_andes_grids(*, quick: bool = False, cases=None, design: bool = True, contingency: bool = True,
                      outage: bool = True) -> dict:  # fmt: skip
    """The ``andes_grids`` case: :func:`bench_andes_case` per shipped grid (module docstring).

    Parameters
    ----------
    quick : bool
        Only :data:`QUICK_CASES`.
    cases : sequence of str, optional
        The cases to run (keys of :data:`ANDES_CASES`; default all, or the quick ones).
    design : bool
        Export and design at each admitted grid's generator.
    contingency : bool
        Time the contingency step.
    outage : bool
        Time one task of the N−1 sweep at each designed case.

    Returns
    -------
    dict
        The common fields (``ours_s``: every step of the largest case run; ``baseline_s``: its eig floor;
        ``speedup``: None, a floor is no competitor; ``floor_ratio``: ``ours_s / baseline_s``), ``andes_import_s``
        (ANDES's import, once, before the first case), ``rows`` (one per case), ``markdown``
        (:func:`markdown_table`) and ``skipped`` (the reason, without ANDES).
    """
    from retrofit_control.model.power.andes_case import andes_available

    if not andes_available():
        return {"name": "andes_grids", "ours_s": None, "baseline": "numpy.linalg.eig of the grid's state matrix",
                "baseline_s": None, "speedup": None, "verified": False, "rows": [],
                "markdown": "", "skipped": "ANDES is not installed: pip install 'retrofit-control[andes]'"}  # fmt: skip
    from retrofit_control.model.power.andes_case import import_andes as _import_andes

    names = list(cases) if cases is not None else list(QUICK_CASES if quick else ANDES_CASES)
    rows = []
    with single_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        _import_andes()  # once per process: not part of the first case's load
        t_import = time.perf_counter() - t0
        for name in names:
            rows.append(bench_andes_case(name, design=design, contingency=contingency, outage=outage))
    big = max(rows, key=lambda r: r["states"])
    total = float(sum(big["seconds"].values()))
    ok = all(r["closure"] <= 1e-9 and r["input_u"] <= 1e-6 for r in rows) and all(
        r["design"]["retrofit_verdict"] == "stable" for r in rows if "design" in r)  # fmt: skip
    out = {
        "name": "andes_grids",
        "ours_s": total,
        "baseline": f"numpy.linalg.eig of the grid's state matrix ({big['case']}, {big['states']} states)",
        "baseline_s": big["floor_s"],
        "speedup": None,
        "floor_ratio": total / big["floor_s"] if big["floor_s"] > 0 else None,
        "andes_import_s": t_import,
        "verified": bool(ok),
        "rows": rows,
        "note": "ours_s: every step of the largest case; floor_ratio: that over its numpy eig (a floor, not a "
        "competitor: no speedup); per row: seconds of each step and its ratio to numpy eig at the same size (the "
        "design's to the retrofit loop's eig); ANDES's import (andes_import_s) timed apart; verified: closure ≤ 1e-9, "
        "B ≤ 1e-6 and every designed retrofit loop stable",
    }
    out["markdown"] = markdown_table(out)
    return out


def markdown_table(result: dict) -> str:
    """The rows of :func:`bench_andes_grids` as the Markdown table of docs/power-systems.md ("Your own grid").

    Parameters
    ----------
    result : dict
        From :func:`bench_andes_grids`.

    Returns
    -------
    str
    """
    head = ("| case | states | machine | G / Ḡ | closure | B | pre-existing grid | design: K̂ / K states, ‖T_zd‖∞ retrofit "
            "(none), loop "
            "| load / split / checks / verdict / export / design / contingency / outage, s | the same over numpy eig |")
    lines = [head, "|" + "---|" * 10]
    for r in result["rows"]:
        s, q = r["seconds"], r["ratios"]
        d = r.get("design")
        des = (f"{d['module_controller_states']} / {d['controller_states']}, {d['retrofit_hinf']:.3g} "
               f"({d['no_control_hinf']:.3g}), "
               f"{d['retrofit_verdict']}{' (certified)' if d['retrofit_certified'] else ''}"
               f"{'; W = 0: d does not reach G' if r['W_norm'] == 0 else ''}" if d else "—")
        keys = ("load", "split", "checks", "verdict", "export", "design", "contingency", "outage")
        secs = " / ".join(f"{s[k]:.2f}" if k in s else "—" for k in keys)
        rats = " / ".join(f"{q[k]:.3g}" if k in q else "—" for k in keys)
        lines.append(f"| {r['case']} | {r['states']} | {r['machine']} | {r['G_states']} / {r['environment_states']} | "
                     f"{r['closure']:.1e} | {r['input_u']:.1e} | {r['verdict']} | {des} | {secs} | {rats} |")
    return "\n".join(lines)


__all__ = ["ANDES_CASES", "QUICK_CASES", "bench_andes_case", "bench_andes_grids", "markdown_table", "shipped_case"]
