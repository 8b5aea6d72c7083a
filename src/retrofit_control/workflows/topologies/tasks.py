"""The staged tasks of the topology study: a first pass over every graph, full claims on the survivors, robustness.

:func:`topology_tasks` is the study's plan (:data:`~retrofit_control.workflows.study.Plan`): it yields each
stage's independent tasks (run by :func:`~retrofit_control.workflows.topologies.judge.compute_topology_task`),
receives their results in task order and decides the next stage from them:

1. **first pass** (every graph): the environments' own claims 8–10 and, per chunk of graphs, claim 3 (Fig. 4)
   by :func:`~retrofit_control.workflows.topologies.judge.first_pass`;
2. **full claims** on the graphs that pass claim 3 in a family, topology A and a seeded sample of those that
   fail (:func:`~retrofit_control.workflows.topologies.judge.full_claims`), and the first pass again at the
   robustness ε for the survivors;
3. **robustness**: the best candidates' full claims at the other ε (primary family), and in the other
   families where the cap left them out.

It returns the graphs' entries and the counts that
:func:`~retrofit_control.workflows.topologies.results.topology_results` turns into the study's results.
"""

from __future__ import annotations

import time

import numpy as np

from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES
from retrofit_control.model.topologies import (
    connected_subsystem_graphs,
    edges_string,
    random_subsystem_sample,
    validate_subsystem_edges,
)
from retrofit_control.workflows.study import Plan
from retrofit_control.workflows.topologies.config import TOPOLOGY_A, TopologiesConfig
from retrofit_control.workflows.topologies.results import candidate_key


def study_graphs(cfg: TopologiesConfig) -> tuple[list, list[str]]:
    """The graphs of a study (all connected graphs on 1..6, or the seeded sample) with topology A, and their names.

    Parameters
    ----------
    cfg : TopologiesConfig
        The study's configuration (``sample``, ``seed``).

    Returns
    -------
    (list, list of str)
        The edge lists and their edge strings, in enumeration order (topology A last when it was added).
    """
    graphs = connected_subsystem_graphs() if cfg.sample is None else random_subsystem_sample(cfg.sample, cfg.seed)
    names = [edges_string(g) for g in graphs]
    if TOPOLOGY_A not in names:
        graphs.append(validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES))
        names.append(TOPOLOGY_A)
    return graphs, names


def _first_pass_tasks(graphs: list, envs: tuple, eps: float, chunk: int) -> list[dict]:
    return [{"kind": "first_pass", "graphs": graphs[i : i + chunk], "environments": list(envs), "eps": eps}
            for i in range(0, len(graphs), chunk)]  # fmt: skip


def _record_full(entry: dict, r: dict) -> None:
    """A full-claims result at the study's ε into the graph's entry: its claims and what explains them."""
    entry["full"].setdefault(r["environment"], {})["main"] = r["claims"]
    entry.setdefault("by_alpha", {})[r["environment"]] = r["claims_by_alpha"]
    entry.setdefault("evidence", {})[r["environment"]] = r["evidence"]
    entry.setdefault("model_points", {})[r["environment"]] = r["model_points"]


def topology_tasks(cfg: TopologiesConfig) -> Plan:
    """The study's plan: three stages of tasks (module docstring); returns what the results need.

    Parameters
    ----------
    cfg : TopologiesConfig
        The study's configuration.

    Returns
    -------
    generator
        Yields each stage's tasks, receives their results; its return value is a dict with ``names``,
        ``entries`` (edge string → the graph's entry), ``env_info``, ``survivors``, ``full_set``, ``ranked``
        and ``timing`` (the stages' seconds and counts).
    """
    t0 = time.perf_counter()
    envs = tuple(cfg.environments)
    graphs, names = study_graphs(cfg)
    by_name = dict(zip(names, graphs))
    # stage 1: the environments' own claims and the first pass over every graph
    env_tasks = [{"kind": "environment", "environment": e} for e in envs]
    fp_tasks = _first_pass_tasks(graphs, envs, cfg.eps, cfg.chunk)
    t1 = time.perf_counter()
    out1 = yield env_tasks + fp_tasks
    t_first = time.perf_counter() - t1
    env_info = {e: r for e, r in zip(envs, out1[: len(env_tasks)])}
    entries = {
        r["edges"]: {
            "edges": r["edges"],
            "n_edges": r["edges"].count(",") + 1,
            "design_gamma": r["design_gamma"],
            "design_error": r["error"],
            "first_pass": {"main": r["environments"]},
            "full": {},
        }
        for chunk in out1[len(env_tasks) :]
        for r in chunk
    }
    # stage 2: full claims on the survivors, topology A and a seeded sample of failures; first pass at other ε
    rng = np.random.default_rng(cfg.seed + 1)
    full_set: dict[str, list[str]] = {}
    survivors: dict[str, list[str]] = {}
    survivors_any = set()
    for e in envs:
        surv = [n for n in names if entries[n]["first_pass"]["main"][e]["holds"] is True]
        survivors[e] = surv
        survivors_any.update(surv)
        fails = [n for n in names if entries[n]["first_pass"]["main"][e]["holds"] is False and n != TOPOLOGY_A]
        pick = {fails[i] for i in rng.choice(len(fails), size=min(cfg.unconditional, len(fails)), replace=False)}
        if e != envs[0] and cfg.max_secondary is not None and len(surv) > cfg.max_secondary:
            surv = [surv[i] for i in sorted(rng.choice(len(surv), size=cfg.max_secondary, replace=False).tolist())]
        full_set[e] = sorted(set(surv) | {TOPOLOGY_A} | pick, key=names.index)
        for n in full_set[e]:
            entries[n].setdefault("sampled_failure", {})[e] = n in pick
    robust_graphs = [by_name[n] for n in names if n in survivors_any or n == TOPOLOGY_A]

    def full_task(n: str, e: str, eps: float) -> dict:
        return {"kind": "full", "edges": by_name[n], "environment": e, "eps": eps,
                "modeling_error": env_info[e]["modeling_error"]}  # fmt: skip

    full_tasks = [full_task(n, e, cfg.eps) for e in envs for n in full_set[e]]
    rfp_tasks = [t for e in cfg.robust_eps for t in _first_pass_tasks(robust_graphs, envs, e, cfg.chunk)]
    t2 = time.perf_counter()
    out2 = yield full_tasks + rfp_tasks
    t_full = time.perf_counter() - t2
    for r in out2[: len(full_tasks)]:
        _record_full(entries[r["edges"]], r)
    for task, chunk in zip(rfp_tasks, out2[len(full_tasks) :]):
        for r in chunk:
            entries[r["edges"]]["first_pass"][f"{task['eps']:g}"] = r["environments"]
    # stage 3: the best candidates' full claims at the other ε (primary environment), and in the other
    # environments where the cap left them out
    ranked = sorted((entries[n] for n in full_set[envs[0]]), key=lambda x: candidate_key(x, envs))
    top = [x["edges"] for x in ranked[: cfg.robust_top]]
    if TOPOLOGY_A not in top:
        top.append(TOPOLOGY_A)
    rob_tasks = [full_task(n, envs[0], e) for e in cfg.robust_eps for n in top]
    rob_tasks += [full_task(n, e, cfg.eps) for e in envs[1:] for n in top if n not in full_set[e]]
    t3 = time.perf_counter()
    out3 = yield rob_tasks
    t_rob = time.perf_counter() - t3
    for task, r in zip(rob_tasks, out3):
        if task["eps"] != cfg.eps:
            entries[r["edges"]]["full"].setdefault(r["environment"], {})[f"{r['eps']:g}"] = r["claims"]
            continue
        _record_full(entries[r["edges"]], r)
        entries[r["edges"]].setdefault("sampled_failure", {})[r["environment"]] = False
        entries[r["edges"]].setdefault("capped_extra", []).append(r["environment"])
    ranked = sorted((entries[n] for n in full_set[envs[0]]), key=lambda x: candidate_key(x, envs, cfg.robust_eps))
    return {
        "names": names,
        "entries": entries,
        "env_info": env_info,
        "survivors": survivors,
        "full_set": full_set,
        "ranked": [x["edges"] for x in ranked],
        "timing": {
            "first_pass_seconds": t_first,
            "first_pass_graphs": len(names),
            "full_seconds": t_full,
            "full_runs": len(full_tasks),
            "robust_seconds": t_rob,
            "robust_runs": len(rob_tasks) + len(rfp_tasks),
            "total_seconds": time.perf_counter() - t0,
        },
    }


__all__ = ["study_graphs", "topology_tasks"]
