"""The topology study behind ``retrofit topologies``: which subsystem graphs make the paper's claims true.

The paper's figure of its 36-node network (Fig. 3) is missing, so the subsystem's internal edges are a
guess (topology A, :data:`~retrofit_control.model.oscillators.PAPER_SUBSYSTEM_EDGES`).  The claims that
depend on them (3–7 and 11 of :data:`~retrofit_control.workflows.claims.PAPER_CLAIMS`,
:data:`STUDY_CLAIMS`) are judged over every connected labelled graph on nodes 1..6 (26,704;
:func:`~retrofit_control.model.topologies.connected_subsystem_graphs`) with the paper's ports, in several
environment families (the grid, seeded random geometric graphs), with the same rules as
``retrofit reproduce`` (:func:`~retrofit_control.workflows.claims.judge_claim`).

The study is staged so that the enumeration fits a budget:

1. **first pass** (every graph): the no-model design (eq. Jalp with Ḡ_apx = 0, α = 0.2) — one per graph,
   shared by every environment, since G does not depend on the environment — and the simple loop
   u = K̂(y, w) (eq. worec) at k_c = 1, 4, 10 in each environment family: claim 3 (Fig. 4);
2. **full claims** (the graphs that pass claim 3 in an environment, topology A, and a seeded sample of
   those that fail, so that the claims' shares are also estimated over all graphs): the quick grid of
   ``retrofit reproduce --quick`` (k_c ∈ {1, 4, 10}, both α, models none / static / bt2 / bt8) judged by
   :func:`~retrofit_control.workflows.claims.judge_claims`; the environment-only claims 8–10 (Fig. 7) come
   from one modeling-error run per environment (Ḡ does not depend on the subsystem's internal edges);
3. **robustness**: the first pass again at ε = 1e-4 and 1e-2 (:data:`ROBUST_EPS`) for every survivor, and
   the full claims at those ε for the best candidates — the simple loop's margin can be the
   regularization's (on topology A, Re λ ≈ −0.77 ε).

The **candidate** is the graph that satisfies the most study claims, by the rule of :func:`candidate_key`.
"""

from __future__ import annotations

import functools
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_controller
from retrofit_control.defaults import EPS_N
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES, paper_network
from retrofit_control.model.topologies import (
    connected_subsystem_graphs,
    edges_string,
    parse_environment,
    random_subsystem_sample,
    validate_subsystem_edges,
)
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import Regularization
from retrofit_control.synthesis.retrofit import simple_controller
from retrofit_control.workflows.claims import COMPARABLE_RTOL, PAPER_CLAIM_IDS, judge_claim, judge_claims
from retrofit_control.workflows.parallel import StudyRunner, run_tasks
from retrofit_control.workflows.results import to_jsonable
from retrofit_control.workflows.sweep import run_experiments
from retrofit_control.workflows.sweep_config import (
    ERROR_MODELS,
    FIG4_KC,
    PAPER_MODELS,
    QUICK_KC,
    RESPONSE_ALPHA,
    SweepConfig,
)

#: The topology-dependent claims (3–7 and 11 of the claims table).
STUDY_CLAIMS = (
    "simple_unstable_fig4",
    "simple_unstable_most",
    "bt2_comparable_below_4",
    "bt8_comparable_all",
    "retrofit_better_than_none",
    "zcheck_grows_with_kc",
)
#: Claims that depend on the environment only (8–10, Fig. 7) and the theorems' claims (1, 2).
ENVIRONMENT_CLAIMS = ("bt8_error_30pct", "error_decreases_with_order", "error_increases_with_kc")
THEOREM_CLAIMS = ("retrofit_stable", "bounds")
#: The regularizations ε_n = ε_x of the robustness check.
ROBUST_EPS = (1e-4, 1e-2)
#: The environment families of the full study (the first is the primary one) and of ``--quick``.
ENVIRONMENTS = ("grid", "geometric-0")
QUICK_ENVIRONMENTS = ("grid", "geometric-0", "geometric-1")
#: Topology A, the reconstruction's guess.
TOPOLOGY_A = edges_string(validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES))


def claim_number(claim_id: str) -> int:
    """The number of a claim in the claims table (1-based, as in ``retrofit reproduce``'s report).

    Parameters
    ----------
    claim_id : str
        One of :data:`~retrofit_control.workflows.claims.PAPER_CLAIM_IDS`.
    """
    return PAPER_CLAIM_IDS.index(claim_id) + 1


@dataclass(frozen=True)
class TopologiesConfig:
    """What :func:`run_topology_study` computes.

    Attributes
    ----------
    sample : int or None
        ``None``: every connected graph on 1..6; otherwise a seeded sample of this many (topology A is
        always added).
    seed : int
        Seed of the graph sample and of the sample of first-pass failures.
    environments : tuple of str
        Environment families (:func:`~retrofit_control.model.topologies.parse_environment`); the first is
        the primary one (the candidate is chosen on it).
    eps : float
        Regularization ε_n = ε_x of the study (that of ``retrofit reproduce``).
    robust_eps : tuple of float
        The other regularizations of the robustness check.
    unconditional : int
        Per environment, graphs that fail the first pass but get the full claims anyway (seeded), to
        estimate each claim's share over all graphs.
    robust_top : int
        The best candidates whose full claims are re-judged at each of ``robust_eps``.
    max_secondary : int or None
        In every environment but the primary one, at most this many first-pass survivors (a seeded sample,
        plus the primary's best candidates) get the full claims; ``None``: all.
    chunk : int
        Graphs per first-pass task (fewer, larger tasks for the worker processes).
    """

    sample: int | None = None
    seed: int = 0
    environments: tuple = ENVIRONMENTS
    eps: float = EPS_N
    robust_eps: tuple = ROBUST_EPS
    unconditional: int = 40
    robust_top: int = 10
    max_secondary: int | None = 100
    chunk: int = 40

    def __post_init__(self) -> None:
        for env in self.environments:
            parse_environment(env)
        if not self.environments:
            raise ValueError("environments is empty; give at least one environment family (e.g. grid)")

    @classmethod
    def quick(cls) -> TopologiesConfig:
        """``--quick``: a seeded sample of 150 graphs, the grid and two geometric environments."""
        return cls(
            sample=150, environments=QUICK_ENVIRONMENTS, unconditional=8, robust_top=3, max_secondary=None, chunk=10
        )


def _reg(eps: float) -> Regularization:
    return Regularization(eps_n=float(eps), eps_x=float(eps))


@functools.lru_cache(maxsize=64)
def _environment(kc: float, environment: str):
    """Ḡ of a family at k_c: it does not depend on the subsystem's internal edges (Section 2.3), so one
    object serves every graph of the study."""
    return paper_network(kc, environment=environment).environment


def first_pass(edges, environments, eps: float = EPS_N) -> dict:
    """Claim 3 (Fig. 4) for one subsystem graph: the no-model design and the simple loop at k_c = 1, 4, 10.

    The design (eq. Jalp with Ḡ_apx = 0, α = 0.2) does not depend on the environment nor on k_c; the
    simple controller u = K̂(y, w) (eq. worec) is evaluated in each environment family, and claim 3 is
    judged by :func:`~retrofit_control.workflows.claims.judge_claim`, the rule of ``retrofit reproduce``.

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
        ``edges`` (the edge string), ``eps``, ``design_gamma``, ``error`` (a failed design) and
        ``environments``: per family ``{"stable": [...], "max_real": [...], "holds": bool or None}`` over
        k_c = 1, 4, 10.
    """
    edges = validate_subsystem_edges(edges)
    out = {"edges": edges_string(edges), "eps": float(eps), "design_gamma": None, "error": None, "environments": {}}
    try:
        G = paper_network(1.0, subsystem_edges=edges).subsystem
        K = design_hinf(G, None, alpha=RESPONSE_ALPHA, regularization=_reg(eps))
    except RetrofitError as exc:  # a failed design is a result (claim 3 not judged)
        out["error"] = str(exc)
        for env in environments:
            out["environments"][env] = {"stable": [], "max_real": [], "holds": None}
        return out
    out["design_gamma"] = finite_or_none(K.gamma)
    S = simple_controller(G, K)
    for env in environments:
        rows = []
        for kc in FIG4_KC:
            stable, hinf, mr = evaluate_controller(G, _environment(float(kc), env), S)
            rows.append(
                {
                    "kc": float(kc),
                    "alpha": float(RESPONSE_ALPHA),
                    "model": "none",
                    "simple": {"stable": bool(stable), "hinf": finite_or_none(hinf) if stable else None},
                    "max_real": finite_or_none(mr),
                }
            )
        verdict = judge_claim("simple_unstable_fig4", {"performance": rows})
        out["environments"][env] = {
            "stable": [r["simple"]["stable"] for r in rows],
            "max_real": [r["max_real"] for r in rows],
            "holds": verdict["holds"],
        }
    return out


def _stage_config(edges, environment: str, eps: float) -> SweepConfig:
    """The quick grid of ``retrofit reproduce --quick`` for the performance claims only."""
    return SweepConfig(
        kcs=QUICK_KC,
        models=PAPER_MODELS,
        error_models=(),
        eps=float(eps),
        sensitivity_eps=(),
        dc_models=(),
        responses=False,
        identification=None,
        subsystem_edges=tuple(edges),
        environment=environment,
    )


def environment_claims(environment: str) -> dict:
    """The environment-only claims 8–10 (Fig. 7) for one family: the modeling errors on the quick grid.

    Parameters
    ----------
    environment : str
        The environment family.

    Returns
    -------
    dict
        ``environment``, ``modeling_error`` (rows as in ``retrofit reproduce``) and ``claims`` (id → holds)
        and ``evidence`` (id → text).
    """
    cfg = SweepConfig(
        kcs=QUICK_KC,
        models=(),
        error_models=ERROR_MODELS,
        sensitivity_eps=(),
        dc_models=(),
        responses=False,
        identification=None,
        environment=environment,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_experiments(cfg)
    rows = [judge_claim(c, res) for c in ENVIRONMENT_CLAIMS]
    return {
        "environment": environment,
        "modeling_error": to_jsonable(res["modeling_error"]),
        "claims": {r["id"]: r["holds"] for r in rows},
        "evidence": {r["id"]: r["evidence"] for r in rows},
    }


def full_claims(edges, environment: str, eps: float = EPS_N, modeling_error: list | None = None) -> dict:
    """Every claim for one (subsystem graph, environment, ε) on the quick grid, by :func:`judge_claims`.

    Parameters
    ----------
    edges : iterable of pairs of int
        The subsystem graph.
    environment : str
        The environment family.
    eps : float
        Regularization ε_n = ε_x.
    modeling_error : list of dict, optional
        The family's modeling-error rows (:func:`environment_claims`), for claims 8–10; without them those
        claims are ``None``.

    Returns
    -------
    dict
        ``edges``, ``environment``, ``eps``, ``claims`` (id → holds, all eleven), ``claims_by_alpha`` (α →
        the study claims judged by the same rules on that α's points alone), ``evidence`` (id → text),
        ``performance`` (the quick grid's rows), ``seconds``.
    """
    edges = validate_subsystem_edges(edges)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_experiments(_stage_config(edges, environment, eps))
    res["modeling_error"] = list(modeling_error or [])
    rows = judge_claims(res)
    # the same rules on one α at a time: which half of a claim fails (claims 4–7 and 11 judge both α)
    by_alpha = {}
    for a in sorted({r["alpha"] for r in res["performance"]}, reverse=True):
        part = {"performance": [r for r in res["performance"] if r["alpha"] == a], "modeling_error": []}
        by_alpha[f"{a:g}"] = {c: judge_claim(c, part)["holds"] for c in STUDY_CLAIMS}
    perf = [
        {
            "kc": r["kc"],
            "alpha": r["alpha"],
            "model": r["model"],
            "error": r.get("error"),
            "no_control_hinf": r["no_control_hinf"],
            "retrofit": {k: r["retrofit"].get(k) for k in ("stable", "hinf", "gamma_hat", "gamma_check")},
            "simple": dict(r["simple"]),
        }
        for r in res["performance"]
    ]
    return {
        "edges": edges_string(edges),
        "environment": environment,
        "eps": float(eps),
        "claims": {r["id"]: r["holds"] for r in rows},
        "claims_by_alpha": by_alpha,
        "model_points": model_point_counts(perf),
        "evidence": {r["id"]: r["evidence"] for r in rows},
        "performance": perf,
        "seconds": time.perf_counter() - t0,
    }


def model_point_counts(performance: list[dict]) -> dict:
    """Why claims 5 and 6 fail: per α, the bt2 / bt8 points, how many have an unstable simple loop, and how many
    have the retrofit and the simple ‖T_zd‖∞ within :data:`~retrofit_control.workflows.claims.COMPARABLE_RTOL`
    of γ̂⁺ (the two halves of the claims' rule, counted apart).

    Parameters
    ----------
    performance : list of dict
        Performance rows of one run.

    Returns
    -------
    dict
        α → ``{"points", "simple_unstable", "retrofit_comparable", "simple_comparable"}``.
    """

    def near(x, ref):
        return x is not None and ref is not None and abs(x - ref) <= COMPARABLE_RTOL * ref

    out = {}
    for a in sorted({r["alpha"] for r in performance}, reverse=True):
        rows = [r for r in performance if r["alpha"] == a and r["model"] in ("bt2", "bt8") and not r.get("error")]
        out[f"{a:g}"] = {
            "points": len(rows),
            "simple_unstable": sum(not r["simple"]["stable"] for r in rows),
            "retrofit_comparable": sum(near(r["retrofit"]["hinf"], r["retrofit"]["gamma_hat"]) for r in rows),
            "simple_comparable": sum(near(r["simple"]["hinf"], r["retrofit"]["gamma_hat"]) for r in rows),
        }
    return out


def compute_topology_task(task: dict):
    """One task of the study; module-level so that it pickles.

    Parameters
    ----------
    task : dict
        ``{"kind": "first_pass", "graphs": [...], "environments": [...], "eps": ε}`` (a list of
        :func:`first_pass` rows), ``{"kind": "full", "edges", "environment", "eps", "modeling_error"}``
        (:func:`full_claims`) or ``{"kind": "environment", "environment"}`` (:func:`environment_claims`).
    """
    if task["kind"] == "first_pass":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return [first_pass(g, task["environments"], task["eps"]) for g in task["graphs"]]
    if task["kind"] == "full":
        return full_claims(task["edges"], task["environment"], task["eps"], task.get("modeling_error"))
    if task["kind"] == "environment":
        return environment_claims(task["environment"])
    raise ValueError(f"unknown task kind {task['kind']!r}")


def held(claims: dict, ids=STUDY_CLAIMS) -> int:
    """How many of the claims ``ids`` hold (``True``) in a ``{id: holds}`` map.

    Parameters
    ----------
    claims : dict
        Claim id → holds (``True``, ``False`` or ``None``).
    ids : sequence of str
        The claims counted (default :data:`STUDY_CLAIMS`).
    """
    return sum(1 for c in ids if claims.get(c) is True)


def candidate_key(entry: dict, environments, robust_eps=()) -> tuple:
    """The ranking of a graph as candidate: the smallest key wins.

    The rule, in order: (1) most study claims held in the primary environment at the study's ε;
    (2) most held at the other ε of ``robust_eps`` in the primary environment (summed; only for graphs
    re-judged there); (3) most held in the other environment families (summed); (4) fewest edges;
    (5) the enumeration order (the edge string, lexicographically).

    Parameters
    ----------
    entry : dict
        A graph's entry of the study (``edges``, ``full``: environment → ε → claims).
    environments : sequence of str
        The environment families; the first is the primary one.
    robust_eps : sequence of float
        The robustness ε.
    """
    full = entry.get("full", {})
    prim = full.get(environments[0], {})
    main = prim.get("main")
    if main is None:
        return (1, 0, 0, 0, entry["edges"].count(","), entry["edges"])
    rob = sum(held(prim.get(f"{e:g}") or {}) for e in robust_eps)
    other = sum(held((full.get(env) or {}).get("main") or {}) for env in environments[1:])
    return (0, -held(main), -rob, -other, entry["edges"].count(","), entry["edges"])


def run_topology_study(
    config: TopologiesConfig | None = None,
    *,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    scheduler: str | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Judge the topology-dependent claims over subsystem graphs and environment families (module docstring).

    Parameters
    ----------
    config : TopologiesConfig, optional
        Default: every connected graph, :data:`ENVIRONMENTS`.
    jobs : int
        Worker processes (:func:`~retrofit_control.workflows.parallel.run_tasks`).
    progress : callable, optional
        Called with the number of finished tasks.
    total : callable, optional
        Called with the number of tasks known so far, each time a stage adds tasks.
    scheduler, cache : optional
        A Dask scheduler and a task cache folder (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        ``config``, ``graphs`` (one entry per graph: ``edges``, ``n_edges``, ``first_pass`` (ε → the
        :func:`first_pass` environments), ``full`` (environment → ``"main"`` / ε → claims id → holds)),
        ``environments`` (family → claims 8–10 and modeling errors), ``shares``, ``joint``, ``candidate``,
        ``topology_a``, ``conflicts``, ``timing``.
    """
    cfg = config or TopologiesConfig()
    t0 = time.perf_counter()
    envs = tuple(cfg.environments)
    if cfg.sample is None:
        graphs = connected_subsystem_graphs()
    else:
        graphs = random_subsystem_sample(cfg.sample, cfg.seed)
    names = [edges_string(g) for g in graphs]
    if TOPOLOGY_A not in names:
        graphs.append(validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES))
        names.append(TOPOLOGY_A)
    by_name = dict(zip(names, graphs))
    n_total = 0

    def grow(n: int) -> None:
        nonlocal n_total
        n_total += n
        if total:
            total(n_total)

    runner = runner or StudyRunner(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress)
    kw = {"runner": runner}
    runner_start = runner.timing()
    # stage 1: the environments' own claims and the first pass over every graph
    env_tasks = [{"kind": "environment", "environment": e} for e in envs]
    fp_tasks = [
        {"kind": "first_pass", "graphs": graphs[i : i + cfg.chunk], "environments": list(envs), "eps": cfg.eps}
        for i in range(0, len(graphs), cfg.chunk)
    ]
    grow(len(env_tasks) + len(fp_tasks))
    t1 = time.perf_counter()
    out1 = run_tasks(compute_topology_task, env_tasks + fp_tasks, **kw)
    t_first = time.perf_counter() - t1
    env_info = {e: r for e, r in zip(envs, out1[: len(env_tasks)])}
    fp_rows = [row for chunk in out1[len(env_tasks) :] for row in chunk]
    entries = {
        r["edges"]: {
            "edges": r["edges"],
            "n_edges": r["edges"].count(",") + 1,
            "design_gamma": r["design_gamma"],
            "design_error": r["error"],
            "first_pass": {"main": r["environments"]},
            "full": {},
        }
        for r in fp_rows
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
                "modeling_error": env_info[e]["modeling_error"]}

    full_tasks = [full_task(n, e, cfg.eps) for e in envs for n in full_set[e]]
    rfp_tasks = [
        {"kind": "first_pass", "graphs": robust_graphs[i : i + cfg.chunk], "environments": list(envs), "eps": e}
        for e in cfg.robust_eps
        for i in range(0, len(robust_graphs), cfg.chunk)
    ]
    grow(len(full_tasks) + len(rfp_tasks))
    t2 = time.perf_counter()
    out2 = run_tasks(compute_topology_task, full_tasks + rfp_tasks, **kw)
    t_full = time.perf_counter() - t2
    for r in out2[: len(full_tasks)]:
        entries[r["edges"]]["full"].setdefault(r["environment"], {})["main"] = r["claims"]
        entries[r["edges"]].setdefault("by_alpha", {})[r["environment"]] = r["claims_by_alpha"]
        entries[r["edges"]].setdefault("evidence", {})[r["environment"]] = r["evidence"]
        entries[r["edges"]].setdefault("model_points", {})[r["environment"]] = r["model_points"]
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
    grow(len(rob_tasks))
    t3 = time.perf_counter()
    out3 = run_tasks(compute_topology_task, rob_tasks, **kw)
    t_rob = time.perf_counter() - t3
    for task, r in zip(rob_tasks, out3):
        key = "main" if task["eps"] == cfg.eps else f"{r['eps']:g}"
        entries[r["edges"]]["full"].setdefault(r["environment"], {})[key] = r["claims"]
        if key == "main":
            entries[r["edges"]].setdefault("by_alpha", {})[r["environment"]] = r["claims_by_alpha"]
            entries[r["edges"]].setdefault("evidence", {})[r["environment"]] = r["evidence"]
            entries[r["edges"]].setdefault("model_points", {})[r["environment"]] = r["model_points"]
            entries[r["edges"]].setdefault("sampled_failure", {})[r["environment"]] = False
            entries[r["edges"]].setdefault("capped_extra", []).append(r["environment"])
    ranked = sorted((entries[n] for n in full_set[envs[0]]), key=lambda x: candidate_key(x, envs, cfg.robust_eps))
    candidate = ranked[0]["edges"]
    graphs_out = [entries[n] for n in names]
    result = {
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "claims": {
            "study": list(STUDY_CLAIMS),
            "environment": list(ENVIRONMENT_CLAIMS),
            "theorem": list(THEOREM_CLAIMS),
            "numbers": {c: claim_number(c) for c in PAPER_CLAIM_IDS},
        },
        "n_graphs": len(names),
        "survivors": {e: len(survivors[e]) for e in envs},
        "judged": {e: len(full_set[e]) for e in envs},
        "environments": env_info,
        "graphs": graphs_out,
        "topology_a": TOPOLOGY_A,
        "candidate": candidate,
        "ranking": [x["edges"] for x in ranked[:20]],
        "timing": {
            "first_pass_seconds": t_first,
            "first_pass_graphs": len(names),
            "full_seconds": t_full,
            "full_runs": len(full_tasks),
            "robust_seconds": t_rob,
            "robust_runs": len(rob_tasks) + len(rfp_tasks),
            "total_seconds": time.perf_counter() - t0,
            **runner.timing(since=runner_start),
        },
    }
    result.update(summarize(result))
    return result


def _share(n: int, d: int) -> dict:
    return {"holds": n, "of": d, "share": (n / d) if d else None}


def summarize(study: dict) -> dict:
    """The shares of each claim, the joint set, the all-eleven answer and the claims that never hold together.

    Per environment family and claim: ``first_pass`` claim 3 over every graph; ``survivors`` each study
    claim among the judged graphs that pass claim 3 (all of them, or a seeded sample where
    ``max_secondary`` capped them); ``failures_sample`` among the seeded sample of first-pass failures;
    ``estimated_share`` the two combined, weighted by their counts, over all graphs.  The **joint set** is
    the judged graphs where all six study claims hold: a subset of the survivors, so exact when every
    survivor was judged (``exact``).

    Parameters
    ----------
    study : dict
        From :func:`run_topology_study` (``graphs``, ``environments``, ``config``).

    Returns
    -------
    dict
        ``shares``, ``joint``, ``all_eleven``, ``conflicts`` (per environment: pairs of study claims that each
        hold somewhere but never together, every pair's counts, the most claims held, and ``by_alpha``: per α,
        on how many judged graphs each claim holds by its rule on that α's points alone).
    """
    envs = study["config"]["environments"]
    graphs = study["graphs"]
    shares, joint, all_eleven, conflicts = {}, {}, {}, {}
    for e in envs:
        fp = [g["first_pass"]["main"][e]["holds"] for g in graphs]
        n_pass = sum(x is True for x in fp)
        n_judged = sum(x is not None for x in fp)
        judged = [g for g in graphs if (g["full"].get(e) or {}).get("main")]
        surv_all = [g for g in judged if g["first_pass"]["main"][e]["holds"] is True]
        surv = [g for g in surv_all if e not in (g.get("capped_extra") or [])]  # the unbiased sample
        fails = [g for g in judged if (g.get("sampled_failure") or {}).get(e)]
        n_fail = n_judged - n_pass
        per = {}
        for c in STUDY_CLAIMS:
            s_hold = sum(g["full"][e]["main"].get(c) is True for g in surv)
            f_hold = sum(g["full"][e]["main"].get(c) is True for g in fails)
            est = None
            if n_judged and (surv or n_pass == 0) and (fails or n_fail == 0):
                est = ((s_hold / len(surv) * n_pass if surv else 0.0) + (f_hold / len(fails) * n_fail if fails else 0.0))
                est /= n_judged
            per[c] = {
                "survivors": _share(s_hold, len(surv)),
                "failures_sample": _share(f_hold, len(fails)),
                "estimated_share": est,
            }
        per["simple_unstable_fig4"]["first_pass"] = _share(n_pass, n_judged)
        # the robustness of claim 3: survivors at the main ε that keep it at every other ε
        robust_keys = [f"{x:g}" for x in study["config"]["robust_eps"]]
        keep = [
            g["edges"]
            for g in graphs
            if g["first_pass"]["main"][e]["holds"] is True
            and all((g["first_pass"].get(k) or {}).get(e, {}).get("holds") is True for k in robust_keys)
        ]
        per["simple_unstable_fig4"]["robust"] = {"eps": robust_keys, "holds_at_every_eps": len(keep), "of": n_pass}
        shares[e] = per
        jset = [g["edges"] for g in surv_all if all(g["full"][e]["main"].get(c) is True for c in STUDY_CLAIMS)]
        joint[e] = {"graphs": jset, "count": len(jset), "exact": len(surv) == n_pass, "survivors_judged": len(surv)}
        env_ok = all(study["environments"][e]["claims"].get(c) is True for c in ENVIRONMENT_CLAIMS)
        eleven = [
            g
            for g in jset
            if all(next(x for x in graphs if x["edges"] == g)["full"][e]["main"].get(c) is True for c in THEOREM_CLAIMS)
        ]
        all_eleven[e] = {
            "graphs": eleven if env_ok else [],
            "environment_claims_hold": env_ok,
            "environment_claims": study["environments"][e]["claims"],
        }
        # which pairs of study claims never hold together among the judged graphs
        pairs = []
        for i, a in enumerate(STUDY_CLAIMS):
            for b in STUDY_CLAIMS[i + 1 :]:
                both = sum(g["full"][e]["main"].get(a) is True and g["full"][e]["main"].get(b) is True for g in judged)
                na = sum(g["full"][e]["main"].get(a) is True for g in judged)
                nb = sum(g["full"][e]["main"].get(b) is True for g in judged)
                pairs.append({"a": a, "b": b, "both": both, "a_holds": na, "b_holds": nb, "judged": len(judged)})
        best = max((sum(g["full"][e]["main"].get(c) is True for c in STUDY_CLAIMS) for g in judged), default=0)
        alphas = sorted({a for g in judged for a in ((g.get("by_alpha") or {}).get(e) or {})}, key=float, reverse=True)
        per_alpha = {
            a: {
                c: sum(((g.get("by_alpha") or {}).get(e) or {}).get(a, {}).get(c) is True for g in judged)
                for c in STUDY_CLAIMS
            }
            for a in alphas
        }
        model_points = {}
        for label, group in (("pass_claim_3", surv_all), ("fail_claim_3", [g for g in judged if g not in surv_all])):
            agg: dict = {}
            for g in group:
                for a, cnt in ((g.get("model_points") or {}).get(e) or {}).items():
                    slot = agg.setdefault(a, dict.fromkeys(cnt, 0) | {"graphs": 0})
                    for k, v in cnt.items():
                        slot[k] += v
                    slot["graphs"] += 1
            model_points[label] = agg
        conflicts[e] = {
            "model_points": model_points,
            "never_together": [p for p in pairs if p["both"] == 0 and p["a_holds"] and p["b_holds"]],
            "pairs": pairs,
            "max_study_claims_held": best,
            "judged": len(judged),
            "by_alpha": per_alpha,
        }
    return {"shares": shares, "joint": joint, "all_eleven": all_eleven, "conflicts": conflicts}


__all__ = [
    "ENVIRONMENTS",
    "ENVIRONMENT_CLAIMS",
    "ROBUST_EPS",
    "STUDY_CLAIMS",
    "THEOREM_CLAIMS",
    "TOPOLOGY_A",
    "TopologiesConfig",
    "candidate_key",
    "claim_number",
    "compute_topology_task",
    "environment_claims",
    "first_pass",
    "full_claims",
    "held",
    "run_topology_study",
    "summarize",
]
