"""The ``topologies`` case of ``retrofit bench``: the topology study's first pass against its floor, and the
whole enumeration projected.

Measured in one process, BLAS on one thread, CPU time (``time.process_time``), every graph timed three ways
in turn so that the machine's load falls on all three alike:

* **ours**: :func:`~retrofit_control.workflows.topologies.first_pass` per subsystem graph (the no-model design
  once per graph, the simple loop's verdict at k_c = 1, 4, 10 in each environment family, Ḡ shared);
* **before**: :func:`first_pass_reference`, the first pass as it was computed before the study computed only
  what its verdict needs (J_α, stabilization proof and conditioning diagnostics of the design, the simple loop's
  ‖T_zd‖∞, and the verdict of the 72-state pre-existing network with its own eigendecomposition, of which the
  loop's verdict used the null mode);
* **floor**: the unit costs the verdict cannot avoid, replayed on the same inputs (:func:`first_pass_units`):
  every SLICOT SB10FD call of the design's γ iteration (the H∞ synthesis at a fixed γ, feasible or not) and the
  double-precision eigendecomposition (``numpy.linalg.eig`` and the inverse of its eigenvector matrix: the
  ``(λ, V, V⁻¹)`` of a modal form, which the verified radii of the verdict need) of every state matrix whose modal
  form the verdict path computes (each closed loop of the γ iteration, and the simple loop per family and k_c);
* ``verified``: ours and before give the same ``design_gamma``, ``stable``, ``max_real`` (exactly) and claim-3
  verdict on every sampled graph and family;
* the projection of the whole study on 2 cores: 26,704 graphs × the first pass, the robustness first passes
  of the survivors, the full claims (:func:`~retrofit_control.workflows.topologies.full_claims`, timed on one
  graph) on the expected survivors (the pass rate of a seeded sample), as :func:`projected_enumeration_s`.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_controller
from retrofit_control.defaults import EPS_N
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg import slicot
from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.topologies import edges_string, random_subsystem_sample, validate_subsystem_edges
from retrofit_control.synthesis import hinf
from retrofit_control.synthesis.module_controller import Regularization
from retrofit_control.synthesis.retrofit import simple_controller
from retrofit_control.workflows.reproduce.config import FIG4_KC, RESPONSE_ALPHA
from retrofit_control.workflows.topologies import (
    ENVIRONMENTS,
    TopologiesConfig,
    environment_claims,
    first_pass,
    full_claims,
)
from retrofit_control.workflows.topologies import judge as topology_judge
from retrofit_control.workflows.topologies.judge import _claim3_environment, _design_failed, _environment, _simple_row

#: Target of the whole enumeration on 2 cores (seconds).
TARGET_S = 900.0
#: Connected labelled graphs on six nodes.
N_GRAPHS = 26704
#: Share of graphs passing claim 3 on the grid in the measured whole enumeration (432 of 26,704;
#: docs/guide/topologies.md), the projection's pass rate when no sample is drawn.
ENUMERATION_PASS_RATE = 432 / 26704


def first_pass_reference(edges, environments, eps: float = EPS_N) -> dict:
    """The first pass as it was computed before (the same verdict, more work): for the benchmark's baseline.

    The design with J_α, its stabilization proof and diagnostics, and each simple loop by
    :func:`~retrofit_control.analysis.evaluation.evaluate_controller` (the verdict with the pre-existing network
    judged for its null mode, and ‖T_zd‖∞).

    Parameters
    ----------
    edges : iterable of pairs of int
        The subsystem graph.
    environments : sequence of str
        Environment families.
    eps : float
        Regularization ε_n = ε_x.

    Returns
    -------
    dict
        As :func:`~retrofit_control.workflows.topologies.first_pass`.
    """
    edges = validate_subsystem_edges(edges)
    out = {"edges": edges_string(edges), "eps": float(eps), "design_gamma": None, "error": None, "environments": {}}
    try:
        G = paper_network(1.0, subsystem_edges=edges).subsystem
        K = hinf.design_hinf(G, None, alpha=RESPONSE_ALPHA, regularization=Regularization(eps_n=eps, eps_x=eps))
    except RetrofitError as exc:
        return _design_failed(out, environments, exc)
    out["design_gamma"] = finite_or_none(K.gamma)
    S = simple_controller(G, K)
    for env in environments:
        rows = []
        for kc in FIG4_KC:
            stable, h, mr = evaluate_controller(G, _environment(float(kc), env), S)
            rows.append(_simple_row(kc, stable, mr, finite_or_none(h) if stable else None))
        out["environments"][env] = _claim3_environment(rows)
    return out


class _Recorder:
    """Stands for :mod:`retrofit_control.linalg.modal` inside the design: records the matrices it decomposes."""

    def __init__(self, module, matrices: list) -> None:
        self._module, self._matrices = module, matrices

    def modal_form(self, A, *args, **kwargs):
        self._matrices.append(np.array(A, dtype=float))
        return self._module.modal_form(A, *args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._module, name)


def first_pass_units(edges, environments, eps: float = EPS_N) -> dict:
    """The unit calls one first pass cannot avoid, recorded while it runs: ``{"sb10fd": [...], "eig": [...]}``.

    ``sb10fd``: the arguments of every SB10FD call of the design's γ iteration; ``eig``: every state matrix
    whose modal form is computed on the verdict's path (each closed loop of the iteration, each simple loop).

    Parameters
    ----------
    edges : iterable of pairs of int
        The subsystem graph.
    environments : sequence of str
        Environment families.
    eps : float
        Regularization ε_n = ε_x.

    Returns
    -------
    dict
        ``sb10fd`` (list of ``(args, kwargs)``) and ``eig`` (list of matrices).
    """
    calls: list = []
    mats: list = []
    real_sb, real_modal, real_judge_modal = slicot.sb10fd_hinf_controller, hinf.modal, topology_judge._modal

    def sb(*args, **kwargs):
        calls.append((args, kwargs))
        return real_sb(*args, **kwargs)

    slicot.sb10fd_hinf_controller, hinf.modal = sb, _Recorder(real_modal, mats)
    topology_judge._modal = _Recorder(real_judge_modal, mats)  # the simple loops' modal forms
    try:
        first_pass(edges, environments, eps)
    finally:
        slicot.sb10fd_hinf_controller, hinf.modal, topology_judge._modal = real_sb, real_modal, real_judge_modal
    return {"sb10fd": calls, "eig": mats}


def _replay(units: dict) -> tuple[float, float]:
    """CPU seconds of the recorded SB10FD calls and of the eigendecompositions, replayed."""
    t0 = time.process_time()
    for args, kwargs in units["sb10fd"]:
        try:
            slicot.sb10fd_hinf_controller(*args, **kwargs)
        except Exception:  # noqa: BLE001 - an infeasible γ is a unit cost too (slycot raises)
            pass
    t1 = time.process_time()
    for A in units["eig"]:
        np.linalg.inv(np.linalg.eig(A)[1])  # (λ, V, V⁻¹): what a verified verdict's radii need
    return t1 - t0, time.process_time() - t1


def _same(a: dict, b: dict, envs) -> bool:
    if a["design_gamma"] != b["design_gamma"] or (a["error"] is None) != (b["error"] is None):
        return False
    return all(a["environments"][e] == b["environments"][e] for e in envs)


def bench_first_pass_floor(n_graphs: int = 40, *, environments=ENVIRONMENTS, seed: int = 11) -> dict:
    """First pass per graph (ours) against the same verdict as computed before and against its floor.

    Parameters
    ----------
    n_graphs : int
        Sampled subsystem graphs (seeded).
    environments : sequence of str
        Environment families of the first pass (default: the full study's).
    seed : int
        Seed of the sample.

    Returns
    -------
    dict
        ``graphs``; CPU ms per graph: ``ours_ms``, ``before_ms``, ``floor_ms`` (``sb10fd_ms`` + ``eig_ms``);
        ``ratio`` (ours / floor), ``before_ratio``; the floor's unit costs (``sb10fd_calls``, ``sb10fd_unit_ms``,
        ``eig_calls``, ``eig_unit_ms``, per graph); ``verified``.
    """
    graphs = random_subsystem_sample(n_graphs, seed)
    envs = list(environments)
    t_ours = t_before = t_sb = t_eig = 0.0
    n_sb = n_eig = 0
    same = True
    with warnings.catch_warnings(), single_blas_thread():
        warnings.simplefilter("ignore")
        first_pass(graphs[0], envs)  # warm-up: the environments and the reference null modes built and cached
        first_pass_reference(graphs[0], envs)
        for g in graphs:
            t0 = time.process_time()
            row = first_pass(g, envs)
            t1 = time.process_time()
            ref = first_pass_reference(g, envs)
            t2 = time.process_time()
            units = first_pass_units(g, envs)
            sb, eig = _replay(units)
            t_ours += t1 - t0
            t_before += t2 - t1
            t_sb += sb
            t_eig += eig
            n_sb += len(units["sb10fd"])
            n_eig += len(units["eig"])
            same &= _same(row, ref, envs)
    n = len(graphs)
    floor = (t_sb + t_eig) / n
    return {
        "graphs": n,
        "environments": envs,
        "ours_ms": 1e3 * t_ours / n,
        "before_ms": 1e3 * t_before / n,
        "floor_ms": 1e3 * floor,
        "sb10fd_ms": 1e3 * t_sb / n,
        "eig_ms": 1e3 * t_eig / n,
        "ratio": t_ours / n / floor if floor > 0 else None,
        "before_ratio": t_before / n / floor if floor > 0 else None,
        "sb10fd_calls": n_sb / n,
        "sb10fd_unit_ms": 1e3 * t_sb / max(1, n_sb),
        "eig_calls": n_eig / n,
        "eig_unit_ms": 1e3 * t_eig / max(1, n_eig),
        "verified": bool(same),
    }


def projected_enumeration_s(first_pass_s: float, full_claims_s: float, pass_rate: float, *, n_environments: int = 2,
                            cores: int = 2) -> float:  # fmt: skip
    """Seconds of the whole enumeration on ``cores`` cores from the per-task CPU costs (perfect parallelism).

    26,704 first passes; the full claims on the expected survivors (``pass_rate`` of the graphs; at most
    ``max_secondary`` in each other family) and the sampled failures; the robustness first passes of the
    survivors at each other ε and the full claims of the best candidates there (:class:`TopologiesConfig`'s
    defaults).

    Parameters
    ----------
    first_pass_s : float
        CPU seconds of one first pass (all families).
    full_claims_s : float
        CPU seconds of one full-claims run (one graph, one family).
    pass_rate : float
        Share of graphs that pass claim 3 in the primary family.
    n_environments : int
        Environment families.
    cores : int
        Cores.

    Returns
    -------
    float
    """
    cfg = TopologiesConfig()
    survivors = pass_rate * N_GRAPHS
    secondary = min(cfg.max_secondary or N_GRAPHS, survivors) * (n_environments - 1)
    full_runs = survivors + secondary + cfg.unconditional * n_environments
    robust_fp = survivors * len(cfg.robust_eps)  # survivors of any family ≈ the primary's (they mostly coincide)
    robust_full = (cfg.robust_top + 1) * len(cfg.robust_eps)
    return ((N_GRAPHS + robust_fp) * first_pass_s + (full_runs + robust_full) * full_claims_s) / cores


def bench_topologies(n_graphs: int = 24, *, rate_graphs: int = 200, environments=ENVIRONMENTS, seed: int = 11,
                     cores: int = 2) -> dict:  # fmt: skip
    """The ``topologies`` bench case: the first pass against its floor (:func:`bench_first_pass_floor`) and the
    whole enumeration projected (:func:`projected_enumeration_s`).

    Parameters
    ----------
    n_graphs : int
        Sampled subsystem graphs (seeded) timed against the floor.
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
        ``name``, ``ours_s`` (first pass per graph, CPU), ``baseline`` / ``baseline_s`` (the floor), ``speedup``
        (floor / ours, ≤ 1), the fields of :func:`bench_first_pass_floor`, ``pass_rate``, ``rate_graphs``,
        ``full_claims_s``, ``projected_study_s``, ``projection``, ``target_s``, ``within_target``.
    """
    fl = bench_first_pass_floor(n_graphs, environments=environments, seed=seed)
    envs = list(environments)
    with warnings.catch_warnings(), single_blas_thread():
        warnings.simplefilter("ignore")
        rate_sample = random_subsystem_sample(rate_graphs, seed + 1) if rate_graphs else []
        passed = sum(first_pass(g, envs[:1])["environments"][envs[0]]["holds"] is True for g in rate_sample)
        env_rows = environment_claims(envs[0])
        g = random_subsystem_sample(1, seed)[0]
        t0 = time.process_time()
        full_claims(g, envs[0], modeling_error=env_rows["modeling_error"])
        t_full = time.process_time() - t0
    ours = fl["ours_ms"] / 1e3
    rate = passed / len(rate_sample) if rate_sample else ENUMERATION_PASS_RATE
    projected = projected_enumeration_s(ours, t_full, rate, n_environments=len(envs), cores=cores)
    return {
        "name": "topologies",
        "ours_s": ours,
        "baseline": "floor: the design's SB10FD calls and the verdicts' eigendecompositions, replayed",
        "baseline_s": fl["floor_ms"] / 1e3,
        "speedup": (fl["floor_ms"] / fl["ours_ms"]) if fl["ours_ms"] > 0 else None,
        **fl,
        "pass_rate": rate,
        "rate_graphs": len(rate_sample),
        "full_claims_s": t_full,
        "projected_study_s": projected,
        "projection": f"{N_GRAPHS} graphs × first pass + the survivors' full claims and robustness, on {cores} cores",
        "target_s": TARGET_S,
        "within_target": bool(projected < TARGET_S),
    }


__all__ = [
    "ENUMERATION_PASS_RATE",
    "N_GRAPHS",
    "TARGET_S",
    "bench_first_pass_floor",
    "bench_topologies",
    "first_pass_reference",
    "first_pass_units",
    "projected_enumeration_s",
]
