"""The reproduction sweep of Sections 2.3 and 4: one run over independent points.

Pure computation: no plotting, no command line.  :func:`run_experiments` builds the task lists of a
:class:`~retrofit_control.workflows.sweep_config.SweepConfig`, runs them with
:func:`retrofit_control.workflows.parallel.run_tasks` (each by
:func:`~retrofit_control.workflows.sweep_points.compute_point`) and returns plain ``dict`` / ``list``
results (JSON-ready after :func:`retrofit_control.workflows.results.to_jsonable`), plus the impulse
responses the figures need.

Contents of a run:

* ``performance`` — for each (k_c, α, model): the H∞ design (eq. Jalp) for G⁺ (eq. defGpls), the
  retrofit controller of Theorem 3.3 (eq. ssK), ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of Theorem 3.2
  (eq. Tul2), the simple controller u = K̂(y, w) of eq. (worec) and the network without control
  (Fig. 8).  The design for model ``"none"`` (Ḡ_apx = 0) does not depend on k_c: it is computed once
  per α and reused.
* ``modeling_error`` — ‖Ḡ − Ḡ_apx‖∞ absolute and relative to ‖Ḡ‖∞ (eq. modeler, Fig. 7).
* ``sensitivity`` — the α = 0.2 / 0.01 no-model design for ε_n = ε_x = ε ∈ {1e-4, …, 1e-1} at
  k_c = 1, 4, 10: does the regularization decide the simple controller's stability (Fig. 4)?
* ``dc`` — ž at ω = 0 for balanced-truncation vs DC-matched models at α = 0.01, and the check of the
  formula ``‖ž(0)‖ = √6/ΣD_i · |Σd + Σu(0)|`` (:func:`dc_check`).
* ``claims`` — each observation of Sections 2.3 and 4 judged from the numbers by a stated rule
  (:func:`retrofit_control.workflows.claims.judge_claims`).
* ``identification`` — the identification study
  (:func:`retrofit_control.workflows.identification_study.run_identification_study`: Ḡ_apx identified
  from simulated (w, v) records vs record length and order, stress cases, grounding), run as one more
  point of the sweep, with its own ``claims``
  (:func:`retrofit_control.workflows.claims.identification_claims`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict

from retrofit_control.analysis.evaluation import no_control_hinf
from retrofit_control.defaults import EPS_N, EPS_X
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.oscillators import paper_network
from retrofit_control.workflows.claims import identification_claims, judge_claims
from retrofit_control.workflows.parallel import StudyRunner, run_tasks
from retrofit_control.workflows.sweep_config import (
    DC_ALPHA,
    FIG4_KC,
    FIG9_MODELS,
    RESPONSE_ALPHA,
    SweepConfig,
)
from retrofit_control.workflows.sweep_points import compute_point


def run_experiments(
    config: SweepConfig | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run every experiment of Sections 2.3 and 4 (Figs. 4, 7, 8, 9 and the extra tables).

    Parameters
    ----------
    config : SweepConfig, optional
        Defaults to the full sweep.
    jobs, scheduler : optional
        Passed to :func:`retrofit_control.workflows.parallel.run_tasks`.
    progress : callable, optional
        Called with the number of finished points.
    total : callable, optional
        Called once with the total number of points, before the first one runs.
    cache : path-like, optional
        A task cache folder (:mod:`retrofit_control.files.task_cache`): finished points are read back.
    runner : StudyRunner, optional
        Run the points on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        ``config``, ``performance``, ``modeling_error``, ``sensitivity``, ``dc``, ``dc_check``,
        ``claims``, ``warnings``, ``timing``, ``identification`` (the study's dict plus its ``claims``;
        ``None`` when ``config.identification`` is ``None``) and ``responses`` (numpy arrays; not JSON).
    """
    cfg = config or SweepConfig()
    t_start = time.perf_counter()
    eps = cfg.eps
    designs_tasks = [{"kind": "design", "alpha": a, "eps": eps} for a in cfg.alphas]
    if cfg.responses and RESPONSE_ALPHA not in cfg.alphas:
        designs_tasks.append({"kind": "design", "alpha": RESPONSE_ALPHA, "eps": eps})
    # ‖T_zd‖∞ without control depends on k_c only: computed once per k_c with the modeling errors.
    perf_tasks = [
        {"kind": "performance", "kc": kc, "alpha": a, "model": m, "eps": eps, "skip_no_control": True}
        for a in cfg.alphas
        for m in cfg.models
        for kc in cfg.kcs
    ]
    err_tasks = [{"kind": "modeling_error", "kc": kc, "models": list(cfg.error_models)} for kc in cfg.kcs]
    sens_tasks = [
        {"kind": "sensitivity", "eps": e, "alpha": a, "kcs": list(cfg.sensitivity_kc)}
        for a in cfg.alphas
        for e in cfg.sensitivity_eps
    ]
    dc_tasks = [
        {"kind": "dc", "kc": kc, "alpha": DC_ALPHA, "model": m, "eps": eps} for kc in cfg.dc_kc for m in cfg.dc_models
    ]
    resp_tasks = []
    if cfg.responses:
        resp_tasks = [
            {"kind": "response", "kc": kc, "alpha": RESPONSE_ALPHA, "model": "none", "eps": eps} for kc in FIG4_KC
        ] + [{"kind": "response", "kc": 10.0, "alpha": RESPONSE_ALPHA, "model": m, "eps": eps} for m in FIG9_MODELS]
    # the identification study is one long point: first in the queue, so that it overlaps the sweep
    ident_tasks = [{"kind": "identification", "mode": cfg.identification}] if cfg.identification else []
    groups = (ident_tasks, perf_tasks, err_tasks, sens_tasks, dc_tasks, resp_tasks)
    for task in designs_tasks + [t for g in groups for t in g]:
        task["network"] = cfg.network
    n_points = sum(len(g) for g in groups[1:])
    if total:
        total(len(designs_tasks) + len(ident_tasks) + n_points)
    runner = runner or StudyRunner(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress)
    kw = {"runner": runner}
    runner_start = runner.timing()
    designs = run_tasks(compute_point, designs_tasks, **kw)
    none_design = {t["alpha"]: k for t, k in zip(designs_tasks, designs)}
    for task in perf_tasks + resp_tasks:
        if task["model"] == "none":
            task["design"] = none_design[task["alpha"]]
    t_designs = time.perf_counter()
    results = iter(run_tasks(compute_point, [task for g in groups for task in g], **kw))
    t_end = time.perf_counter()
    ident, performance, err_rows, sens_rows, dc, responses = ([next(results) for _ in g] for g in groups)
    identification = ident[0] if ident else None
    if identification:
        identification["claims"] = identification_claims(identification)
    modeling = [row for rows in err_rows for row in rows]
    sensitivity = [row for rows in sens_rows for row in rows]
    nc = {row["kc"]: row["no_control_hinf"] for row in modeling}
    for row in performance:
        if row["no_control_hinf"] is None and not row.get("error"):
            if row["kc"] not in nc:  # no modeling-error rows (empty error_models): once per k_c here
                net = paper_network(row["kc"], **cfg.network)
                nc[row["kc"]] = finite_or_none(no_control_hinf(net.subsystem, net.environment))
            row["no_control_hinf"] = nc[row["kc"]]
    run_warnings = _collect_warnings(performance, modeling, dc)
    out = {
        "config": {
            k: ([list(e) for e in v] if k == "subsystem_edges" else list(v) if isinstance(v, tuple) else v)
            for k, v in asdict(cfg).items()
        },
        "regularization": {"eps_n": eps, "eps_x": eps, "defaults": {"eps_n": EPS_N, "eps_x": EPS_X}},
        "performance": performance,
        "modeling_error": modeling,
        "sensitivity": sensitivity,
        "dc": dc,
        "dc_check": dc_check(dc),
        "warnings": run_warnings,
        "timing": {
            "points": n_points,
            "designs_seconds": t_designs - t_start,
            "sweep_seconds": t_end - t_designs,
            "total_seconds": t_end - t_start,
            "identification_seconds": identification["seconds"] if identification else None,
            **runner.timing(since=runner_start),
        },
        "identification": identification,
        "responses": responses,
    }
    out["claims"] = judge_claims(out)
    return out


def _collect_warnings(performance, modeling, dc) -> list[dict]:
    seen: dict[tuple, dict] = {}
    for rows in (performance, modeling, dc):
        for r in rows:
            for w in r.get("warnings", []):
                key = (r["model"], w)
                if key not in seen:
                    seen[key] = {"model": r["model"], "message": w, "kc": []}
                if r["kc"] not in seen[key]["kc"]:
                    seen[key]["kc"].append(r["kc"])
    return list(seen.values())


def dc_check(dc_rows: list[dict], rtol: float = 1e-6) -> dict:
    """Check ``‖ž(0)‖ = √6/ΣD_i · |Σd + Σu(0)|`` on every (k_c, model, d channel).

    The formula says: at ω = 0 the upstream part (G⁺ with K̂) is at rest (ẑ(0) = 0), so z(0) = ž(0)
    and the whole network, which conserves momentum, drifts at the common speed
    (Σd + Σu)/ΣD_i over all nodes, seen by the √6-norm of the six speeds in z.

    Parameters
    ----------
    dc_rows : list of dict
        The ``dc`` points of the sweep (``zcheck0_norm`` and ``formula`` per d channel).
    rtol : float, optional
        Tolerance relative to max(1, ‖ž(0)‖).

    Returns
    -------
    dict
        ``holds`` (every case within ``rtol`` relative to max(1, ‖ž(0)‖)), ``max_abs_error``, ``cases``.
    """
    if not dc_rows:
        return {"holds": None, "max_abs_error": None, "cases": 0, "rtol": rtol}
    errs = []
    for r in dc_rows:
        for lhs, rhs in zip(r["zcheck0_norm"], r["formula"]):
            errs.append(abs(lhs - rhs) / max(1.0, abs(lhs)))
    return {"holds": bool(max(errs) <= rtol), "max_abs_error": float(max(errs)), "cases": len(errs), "rtol": rtol}


__all__ = ["dc_check", "run_experiments"]
