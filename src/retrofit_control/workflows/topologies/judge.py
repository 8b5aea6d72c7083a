"""The judge of the topology study: what one task computes (a first pass, full claims, an environment's claims).

:func:`compute_topology_task` is the study's module-level judge (the only code that runs on the workers);
it never writes a file.  The **first pass** of a graph (claim 3, Fig. 4 of the paper) computes only what its
verdict needs:

* the no-model design K̂ (eq. Jalp with Ḡ_apx = 0, α = 0.2), once per graph — its γ iteration (SB10FD) and
  the certified norm that chooses the returned controller and is the graph's ``design_gamma``; not its
  J_α, its stabilization proof nor its conditioning diagnostics, which no verdict of the pass reads
  (``design_hinf(..., performance=False, certificates=False)``);
* per environment family and k_c = 1, 4, 10, the simple loop u = K̂(y, w) (eq. worec): one eigendecomposition
  and the three-valued verdict (:func:`~retrofit_control.analysis.closed_loop.loop_verdict`), not its
  ‖T_zd‖∞ (what ``evaluate_loop(..., norm=False)`` computes, the claim reads only the verdict; with G's and the
  simple controller's balanced realizations made once per graph);
* the pre-existing network's null mode (the common angle θ = 1, θ̇ = 0) from the structure: the null mode
  proven once per family on topology A's network (:func:`~retrofit_control.model.interconnect.preexisting_verdict`)
  is the same vector for every subsystem graph (the states and the ports do not depend on the internal
  edges), and it is proven again on each graph's network by
  :func:`~retrofit_control.linalg.null_modes.verify_null_mode` (rigorous residuals), instead of an
  eigendecomposition and a verdict of the 72-state pre-existing network that the loop's verdict does not use.
  Where that proof fails, the pre-existing network is judged as before.
"""

from __future__ import annotations

import functools
import time
import warnings

import numpy as np

from retrofit_control.analysis.closed_loop import closed_loop, loop_verdict
from retrofit_control.defaults import EPS_N
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg import modal as _modal
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.null_modes import verify_null_mode
from retrofit_control.model.convert import as_controller
from retrofit_control.model.interconnect import loop_matrices, preexisting_verdict
from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES, paper_network
from retrofit_control.model.topologies import edges_string, validate_subsystem_edges
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import Regularization
from retrofit_control.synthesis.retrofit import simple_controller
from retrofit_control.workflows.reproduce import run_experiments
from retrofit_control.workflows.reproduce.claims import COMPARABLE_RTOL, judge_claim, judge_claims
from retrofit_control.workflows.reproduce.config import (
    ERROR_MODELS,
    FIG4_KC,
    PAPER_MODELS,
    QUICK_KC,
    RESPONSE_ALPHA,
    SweepConfig,
)
from retrofit_control.workflows.results import to_jsonable
from retrofit_control.workflows.topologies.config import ENVIRONMENT_CLAIMS, STUDY_CLAIMS


def _reg(eps: float) -> Regularization:
    return Regularization(eps_n=float(eps), eps_x=float(eps))


@functools.lru_cache(maxsize=64)
def _environment(kc: float, environment: str):
    """Ḡ of a family at k_c: it does not depend on the subsystem's internal edges (Section 2.3), so one
    object serves every graph of the study."""
    return paper_network(kc, environment=environment).environment


@functools.lru_cache(maxsize=64)
def _balanced_environment(kc: float, environment: str):
    """:func:`_environment`'s well-scaled realization (the one the loops are built from), once per family."""
    return _environment(kc, environment).balanced()


@functools.lru_cache(maxsize=64)
def _reference_null_modes(kc: float, environment: str) -> tuple:
    """The proven null modes of topology A's pre-existing network in a family at k_c (eq. timepre; by
    :func:`~retrofit_control.model.interconnect.preexisting_verdict`, on the realizations the loops use)."""
    G = paper_network(1.0, subsystem_edges=PAPER_SUBSYSTEM_EDGES).subsystem.balanced()
    return preexisting_verdict(G, _balanced_environment(kc, environment))[1]


def structural_null_modes(subsystem, environment, reference: tuple) -> tuple | None:
    """The pre-existing network's null mode proven from another network of the same structure, or ``None``.

    The common angle θ = 1, θ̇ = 0 is the same vector for every subsystem graph with the same ports and
    environment; ``reference`` (one mode, from :func:`~retrofit_control.model.interconnect.preexisting_verdict`
    of such a network) is proven again on this network's state matrix and z by
    :func:`~retrofit_control.linalg.null_modes.verify_null_mode` (rigorous row-relative residuals).

    Parameters
    ----------
    subsystem : Subsystem
        G (the realization the loop is built from).
    environment : Environment
        Ḡ (likewise).
    reference : tuple of NullMode
        The proven null modes of a network of the same structure.

    Returns
    -------
    tuple of NullMode or None
        The mode proven on this network; ``None`` when ``reference`` is not exactly one mode or the proof fails
        (the caller then judges the pre-existing network itself).
    """
    if len(reference) != 1:
        return None
    A0 = loop_matrices(subsystem, environment)
    Cz = np.hstack([subsystem.S, np.zeros((subsystem.dims.z, environment.n_states))])
    m = reference[0]
    if m.vector.size != A0.shape[0]:
        return None
    mode = verify_null_mode(A0, Cz, m.vector, m.eigenvalue, index=m.index)
    return None if mode is None else (mode,)


def _simple_verdict(Gb, Kb, kc: float, env: str):
    """The simple loop's verdict (no norm), the pre-existing null mode from the structure where proven.

    ``evaluate_loop(G, Ḡ, S, norm=False, null_modes=modes)``'s verdict and ``max_real``, step by step on the
    realizations it builds the loop from (``Gb = G.balanced()``, ``Kb``: the simple controller's, balanced once per
    graph instead of once per loop; Ḡ's once per family): the same closed loop, modal form and verdict."""
    Eb = _balanced_environment(kc, env)
    modes = structural_null_modes(Gb, Eb, _reference_null_modes(kc, env))
    loop = closed_loop(Gb, Eb, Kb)
    v = loop_verdict(Gb, Eb, Kb, loop, _modal.modal_form(loop.A), null_modes=modes)
    return v.stable, v.max_real


def first_pass(edges, environments, eps: float = EPS_N) -> dict:
    """Claim 3 (Fig. 4) for one subsystem graph: the no-model design and the simple loop at k_c = 1, 4, 10.

    The design (eq. Jalp with Ḡ_apx = 0, α = 0.2) does not depend on the environment nor on k_c; the
    simple controller u = K̂(y, w) (eq. worec) is judged in each environment family (its three-valued verdict
    and largest real part; no J_α, no ‖T_zd‖∞, the pre-existing null mode from the structure: module
    docstring), and claim 3 is judged by :func:`~retrofit_control.workflows.reproduce.claims.judge_claim`, the rule of
    ``retrofit reproduce``.  The same verdicts, ``max_real`` and ``design_gamma`` as the full path
    (:func:`retrofit_control.bench.topologies.first_pass_reference`, tested).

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
        K = design_hinf(G, None, alpha=RESPONSE_ALPHA, regularization=_reg(eps), performance=False,
                        certificates=False)
    except RetrofitError as exc:  # a failed design is a result (claim 3 not judged)
        return _design_failed(out, environments, exc)
    out["design_gamma"] = finite_or_none(K.gamma)
    S = simple_controller(G, K)
    Gb = G.balanced()
    Kb = as_controller(S, subsystem=G).balanced()
    for env in environments:
        rows = []
        for kc in FIG4_KC:
            stable, mr = _simple_verdict(Gb, Kb, float(kc), env)
            rows.append(_simple_row(kc, stable, mr, None))  # claim 3 reads the verdict only
        out["environments"][env] = _claim3_environment(rows)
    return out


def _design_failed(out: dict, environments, exc: RetrofitError) -> dict:
    """A first-pass row whose design failed: the error, and claim 3 not judged in any family."""
    out["error"] = str(exc)
    for env in environments:
        out["environments"][env] = {"stable": [], "max_real": [], "holds": None}
    return out


def _simple_row(kc, stable, max_real, hinf) -> dict:
    """The performance row of the simple loop at ``kc`` (no model, α of the responses) that claim 3 judges."""
    return {
        "kc": float(kc),
        "alpha": float(RESPONSE_ALPHA),
        "model": "none",
        "simple": {"stable": bool(stable), "hinf": hinf},
        "max_real": finite_or_none(max_real),
    }


def _claim3_environment(rows: list[dict]) -> dict:
    """One family's entry of a first-pass row: the simple loops' verdicts and claim 3 judged on them."""
    verdict = judge_claim("simple_unstable_fig4", {"performance": rows})
    return {
        "stable": [r["simple"]["stable"] for r in rows],
        "max_real": [r["max_real"] for r in rows],
        "holds": verdict["holds"],
    }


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
    have the retrofit and the simple ‖T_zd‖∞ within :data:`~retrofit_control.workflows.reproduce.claims.COMPARABLE_RTOL`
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


__all__ = [
    "compute_topology_task",
    "environment_claims",
    "first_pass",
    "full_claims",
    "model_point_counts",
    "structural_null_modes",
]
