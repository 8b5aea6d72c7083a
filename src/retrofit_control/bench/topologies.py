"""The ``topologies`` case of ``retrofit bench``: the topology study's first pass, and the whole enumeration projected.

Measured in one process, BLAS on one thread:

* **ours**: :func:`~retrofit_control.workflows.topologies.first_pass` per subsystem graph (the no-model design
  once per graph, the simple loop at k_c = 1, 4, 10 in each environment family, Ḡ shared across graphs);
* **baseline**: the same verdict the way ``retrofit reproduce`` computes it for one network — a
  :func:`~retrofit_control.workflows.sweep.run_experiments` per (graph, environment) restricted to the
  no-model points of Fig. 4 (its design, the retrofit and simple loops, the no-control norm);
* ``verified``: both give the same claim-3 verdict on every sampled graph and environment;
* the projection of the whole study on 2 cores: 26,704 graphs × the first pass, plus the full claims
  (:func:`~retrofit_control.workflows.topologies.full_claims`, timed on one graph) on the expected survivors
  (the sampled pass rate) and the sampled failures, plus the robustness runs — against the target
  :data:`TARGET_S`.
"""

from __future__ import annotations

import statistics
import time
import warnings

from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.model.topologies import random_subsystem_sample
from retrofit_control.workflows.claims import judge_claim
from retrofit_control.workflows.sweep import run_experiments
from retrofit_control.workflows.sweep_config import FIG4_KC, RESPONSE_ALPHA, SweepConfig
from retrofit_control.workflows.topologies import (
    ENVIRONMENTS,
    TopologiesConfig,
    environment_claims,
    first_pass,
    full_claims,
)

#: Target of the whole enumeration on 2 cores (seconds).
TARGET_S = 1800.0
#: Connected labelled graphs on six nodes.
N_GRAPHS = 26704


def _baseline_verdict(edges, environment: str) -> bool | None:
    cfg = SweepConfig(
        kcs=FIG4_KC,
        alphas=(RESPONSE_ALPHA,),
        models=("none",),
        error_models=(),
        sensitivity_eps=(),
        dc_models=(),
        responses=False,
        identification=None,
        subsystem_edges=edges,
        environment=environment,
    )
    return judge_claim("simple_unstable_fig4", run_experiments(cfg))["holds"]


def bench_topologies(
    n_graphs: int = 24, *, rate_graphs: int = 200, environments=ENVIRONMENTS, seed: int = 3, cores: int = 2
) -> dict:
    """First pass per graph (ours) against one reproduce-style run per graph and environment (baseline).

    Parameters
    ----------
    n_graphs : int
        Sampled subsystem graphs (seeded) timed against the baseline.
    rate_graphs : int
        Sampled graphs (another seed) whose first pass estimates the pass rate of the projection.
    environments : sequence of str
        Environment families of the first pass (default: the full study's).
    seed : int
        Seed of the sample.
    cores : int
        Cores of the projection.

    Returns
    -------
    dict
        ``name``, ``ours_s`` (median first pass per graph), ``baseline``, ``baseline_s``, ``speedup``,
        ``verified``, ``projected_study_s``, ``target_s``, ``pass_rate`` (claim 3, primary environment, over
        ``rate_graphs``), ``full_claims_s``.
    """
    graphs = random_subsystem_sample(n_graphs, seed)
    envs = list(environments)
    with warnings.catch_warnings(), single_blas_thread():
        warnings.simplefilter("ignore")
        first_pass(graphs[0], envs)  # warm-up: environments built and cached
        _baseline_verdict(graphs[0], envs[0])
        t_ours, t_base, same = [], [], True
        for g in graphs:
            t0 = time.perf_counter()
            row = first_pass(g, envs)
            t1 = time.perf_counter()
            verdicts = {e: _baseline_verdict(g, e) for e in envs}
            t2 = time.perf_counter()
            t_ours.append(t1 - t0)
            t_base.append(t2 - t1)
            same &= all(row["environments"][e]["holds"] == verdicts[e] for e in envs)
        rate_sample = random_subsystem_sample(rate_graphs, seed + 1)
        passed_r = sum(
            r["environments"][envs[0]]["holds"] is True for r in (first_pass(g, envs[:1]) for g in rate_sample)
        )
        env_rows = environment_claims(envs[0])
        t0 = time.perf_counter()
        full_claims(graphs[0], envs[0], modeling_error=env_rows["modeling_error"])
        t_full = time.perf_counter() - t0
    ours = statistics.median(t_ours)
    base = statistics.median(t_base)
    cfg = TopologiesConfig()
    rate = passed_r / max(1, len(rate_sample))
    survivors_primary = rate * N_GRAPHS
    secondary = min(cfg.max_secondary or N_GRAPHS, rate * N_GRAPHS) * (len(envs) - 1)
    full_runs = survivors_primary + secondary + cfg.unconditional * len(envs)
    robust_fp = survivors_primary * len(cfg.robust_eps)  # survivors of any family ≈ the primary's (they coincide)
    robust_full = (cfg.robust_top + 1) * len(cfg.robust_eps)
    projected = (N_GRAPHS * ours + full_runs * t_full + robust_fp * ours + robust_full * t_full) / cores
    return {
        "name": "topologies",
        "ours_s": ours,
        "baseline": f"run_experiments per graph and environment (Fig. 4 points), {len(envs)} environments",
        "baseline_s": base,
        "speedup": base / ours if ours > 0 else None,
        "verified": bool(same),
        "graphs": len(graphs),
        "environments": envs,
        "pass_rate": rate,
        "rate_graphs": len(rate_sample),
        "full_claims_s": t_full,
        "projected_study_s": projected,
        "projection": f"{N_GRAPHS} graphs × first pass + {full_runs:.0f} full-claims runs + robustness, on {cores} cores",
        "target_s": TARGET_S,
        "within_target": bool(projected < TARGET_S),
    }


__all__ = ["N_GRAPHS", "TARGET_S", "bench_topologies"]
