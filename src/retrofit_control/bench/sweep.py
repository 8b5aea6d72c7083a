"""The ``sweep`` case of ``retrofit bench``: the reproduction grid, ours against python-control calls.

Per point of the grid (k_c × α × model; Section 5 of the paper) the design of K̂ (eq. Gplus), the retrofit
evaluation (Theorem 3.2) and the simple controller; per k_c the modeling errors and the no-control norm.  Ours
runs the whole grid, the baseline (``control.hinfsyn``, ``control.norm``, poles) a k_c subset, both through
:func:`~retrofit_control.workflows.parallel.run_tasks` with the same jobs; the speedup is measured on the same
subset.  Run by :func:`~retrofit_control.bench.suite.run_benchmarks` (``bench_sweep`` is importable from
:mod:`retrofit_control.bench.suite` too).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence

import numpy as np

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop, t_zd
from retrofit_control.analysis.evaluation import evaluate_controller, evaluate_retrofit, no_control_hinf
from retrofit_control.bench.common import _model, _network, _projected, _ratio, _regularized_plant
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import ab13dd_on_equivalent_realizations
from retrofit_control.model.interconnect import modeling_error
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.parallel import run_tasks

#: The k_c grid and the models of the reproduction sweep.
SWEEP_KC = tuple(0.5 * k for k in range(1, 21))
SWEEP_ALPHAS = (0.2, 0.01)
SWEEP_MODELS = ("none", "static", "bt2", "bt8")


def _ours_point(task: tuple) -> dict:
    """One reproduction point with this package: design, retrofit evaluation, simple controller."""
    kind = task[0]
    if kind == "kc":  # per k_c: modeling errors and the no-control norm
        kc, models = task[1], task[2]
        net = _network(kc)
        # (hinf_norm's AB13DD fallback inside)
        errs = {m: modeling_error_hinf(net.environment, _model(kc, m)) for m in models if m != "none"}
        return {"kc": kc, "errors": errs, "no_control": no_control_hinf(net.subsystem, net.environment)}
    _, kc, alpha, name = task
    net = _network(kc)
    G, E, M = net.subsystem, net.environment, _model(kc, name)
    Khat = design_hinf(G, M, alpha=alpha)
    perf = evaluate_retrofit(G, E, retrofit_controller(G, Khat, M))
    s_stable, s_hinf, _ = evaluate_controller(G, E, simple_controller(G, Khat))
    return {
        "kc": kc,
        "alpha": alpha,
        "model": name,
        "gamma": Khat.gamma,
        "stable": perf.stable,
        "hinf": perf.hinf,
        "bounds_hold": perf.bounds_hold,
        "simple_stable": s_stable,
        "simple_hinf": s_hinf,
    }


#: ``control.norm``'s default tolerance (passed on to AB13DD), for the baseline's retries.
_CONTROL_NORM_TOL = 1e-6


def _pc_norm(lti: LTI) -> tuple[bool, float]:
    """Stability and ``control.norm(·, "inf")`` of ``lti`` without its hidden marginal modes, for the baseline.

    When AB13DD inside ``control.norm`` does not converge (it happens for a few modeling errors), the same
    SLICOT call is retried on a balanced, then on an orthogonally rotated realization, by the fallback
    :func:`~retrofit_control.linalg.norms.hinf_norm` uses
    (:func:`~retrofit_control.linalg.norms.ab13dd_on_equivalent_realizations`).
    """
    import control

    p, stable = _projected(lti)
    if not stable:
        return False, float("inf")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return True, float(control.norm(control.ss(p.A, p.B, p.C, p.D), "inf"))
        except Exception as exc:  # slycot / control errors from control.norm
            # AB13DD as control.norm calls it (through linfnorm), on equivalent realizations
            return True, float(ab13dd_on_equivalent_realizations(p.A, p.B, p.C, p.D, _CONTROL_NORM_TOL, exc)[0])


def _baseline_point(task: tuple) -> dict:
    """The same point with python-control: hinfsyn for the design, poles and norm for the evaluation."""
    import control

    kind = task[0]
    if kind == "kc":
        kc, models = task[1], task[2]
        net = _network(kc)
        errs = {m: _pc_norm(modeling_error(net.environment, _model(kc, m)).as_lti())[1] for m in models if m != "none"}
        loop = closed_loop(net.subsystem, net.environment, None)
        return {"kc": kc, "errors": errs, "no_control": _pc_norm(t_zd(loop, net.subsystem))[1]}
    _, kc, alpha, name = task
    net = _network(kc)
    G, E = net.subsystem, net.environment
    M = _model(kc, name)
    M = M if M is not None else Environment.zero(G.dims.v, G.dims.w)
    _, sizes, P = _regularized_plant(G, M, alpha)
    hs = control.hinfsyn(P, sizes["ny"], sizes["nu"])
    Kb = LTI.from_statespace(hs[0])
    Khat = ModuleController(lti=Kb, method="hinfsyn")
    cas = cascade(G, E, retrofit_controller(G, Khat, M))
    _, g_hat = _pc_norm(cas.zhat)
    _, g_check = _pc_norm(cas.zcheck)
    stable, hinf = _pc_norm(cas.t_zd())
    loop_s = closed_loop(G, E, simple_controller(G, Khat))
    s_stable, s_hinf = _pc_norm(t_zd(loop_s, G))
    return {"kc": kc, "alpha": alpha, "model": name, "gamma": float(hs[2]), "stable": stable, "hinf": hinf,
            "gamma_hat": g_hat, "gamma_check": g_check, "simple_stable": s_stable, "simple_hinf": s_hinf}  # fmt: skip


def _sweep_tasks(kcs, alphas, models) -> list[tuple]:
    pts = [("point", float(kc), float(a), m) for a in alphas for m in models for kc in kcs]
    return pts + [("kc", float(kc), tuple(models)) for kc in kcs]


def bench_sweep(
    *,
    jobs: int = 2,
    kcs: Sequence[float] = SWEEP_KC,
    alphas: Sequence[float] = SWEEP_ALPHAS,
    models: Sequence[str] = SWEEP_MODELS,
    baseline_kcs: Sequence[float] | None = (1.0, 5.5, 10.0),
    scheduler=None,
) -> dict:
    """The reproduction grid, ours (full) and python-control (on a k_c subset, extrapolated), ``jobs`` workers.

    Parameters
    ----------
    jobs : int
        Local worker processes of :func:`~retrofit_control.workflows.parallel.run_tasks` for both.
    kcs, alphas, models : sequence
        The grid (default: 20 k_c × 2 α × 4 models).
    baseline_kcs : sequence, optional
        The k_c subset of the baseline (``None``: the full grid).
    scheduler : optional
        A Dask scheduler address or client, passed to ``run_tasks`` for both.
    """
    kw = {"jobs": jobs} if scheduler is None else {"scheduler": scheduler}
    tasks = _sweep_tasks(kcs, alphas, models)
    t0 = time.perf_counter()
    ours_rows = run_tasks(_ours_point, tasks, **kw)
    ours = time.perf_counter() - t0
    bkcs = tuple(kcs) if baseline_kcs is None else tuple(baseline_kcs)
    btasks = _sweep_tasks(bkcs, alphas, models)
    t0 = time.perf_counter()
    run_tasks(_baseline_point, btasks, **kw)
    base_subset = time.perf_counter() - t0
    # our time on the same subset, for a like-for-like ratio
    t0 = time.perf_counter()
    run_tasks(_ours_point, btasks, **kw)
    ours_subset = time.perf_counter() - t0
    scale = len(tasks) / len(btasks)
    pts = [r for r in ours_rows if "model" in r]
    verified = bool(pts and all(r["stable"] and r["bounds_hold"] and np.isfinite(r["gamma"]) for r in pts))
    return {
        "name": "sweep",
        "ours_s": ours,
        "baseline": "the same grid with control.hinfsyn / control.norm / poles"
        + ("" if baseline_kcs is None else f", on k_c ∈ {list(bkcs)} and extrapolated"),
        "baseline_s": base_subset * scale,
        "speedup": _ratio(base_subset, ours_subset),
        "verified": verified,
        "jobs": jobs if scheduler is None else "dask",
        "points": len(pts),
        "tasks": len(tasks),
        "baseline_tasks": len(btasks),
        "baseline_extrapolated": baseline_kcs is not None,
        "ours_subset_s": ours_subset,
        "baseline_subset_s": base_subset,
        "note": "speedup = baseline / ours on the same k_c subset; ours_s is the full grid's wall time; verified: "
        "every retrofit loop stable and within the bounds of Theorem 3.2, every γ verified",
    }


__all__ = ["SWEEP_ALPHAS", "SWEEP_KC", "SWEEP_MODELS", "bench_sweep"]
