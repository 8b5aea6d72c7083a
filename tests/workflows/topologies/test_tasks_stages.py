"""The topology study's plan (workflows.topologies.tasks) driven by hand with made-up task results: which graphs
each stage sends where, and the study run on the study runner equals its stages run as a plain loop."""

from __future__ import annotations

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.model.topologies import edges_string
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.reproduce.claims import PAPER_CLAIM_IDS
from retrofit_control.workflows.study import run_stages
from retrofit_control.workflows.topologies import (
    STUDY,
    TOPOLOGY_A,
    TopologiesConfig,
    study_graphs,
    topology_results,
    topology_tasks,
)

CFG = TopologiesConfig(sample=12, seed=5, environments=("grid", "geometric-0"), unconditional=2, robust_top=1,
                       max_secondary=1, chunk=5)  # fmt: skip


def _passes(name: str, env: str) -> bool:
    """A made-up claim-3 verdict: a deterministic function of the graph and the family."""
    return (sum(map(ord, name + env)) % 3) == 0


def fake_judge(task: dict):
    """Stands for compute_topology_task: made-up numbers, the same shape."""
    if task["kind"] == "environment":
        return {"environment": task["environment"], "modeling_error": [], "claims": {}, "evidence": {}}
    if task["kind"] == "first_pass":
        return [{"edges": edges_string(g), "eps": task["eps"], "design_gamma": 1.0, "error": None,
                 "environments": {e: {"stable": [], "max_real": [], "holds": _passes(edges_string(g), e)}
                                  for e in task["environments"]}} for g in task["graphs"]]  # fmt: skip
    name = edges_string(task["edges"])
    claims = {c: _passes(name + c, task["environment"]) for c in PAPER_CLAIM_IDS}
    return {"edges": name, "environment": task["environment"], "eps": task["eps"], "claims": claims,
            "claims_by_alpha": {}, "evidence": {}, "model_points": {}}  # fmt: skip


def _drive(cfg):
    plan = topology_tasks(cfg)
    stages = []
    try:
        stage = next(plan)
        while True:
            stages.append(list(stage))
            stage = plan.send([fake_judge(t) for t in stage])
    except StopIteration as stop:
        return stages, stop.value


def test_stages_send_the_survivors_topology_a_and_sampled_failures_on():
    stages, value = _drive(CFG)
    names = study_graphs(CFG)[1]
    assert TOPOLOGY_A in names and len(names) == len(set(names))
    first = stages[0]
    assert [t["kind"] for t in first[:2]] == ["environment", "environment"]
    assert [edges_string(g) for t in first[2:] for g in t["graphs"]] == names  # every graph, in order, chunked
    assert max(len(t["graphs"]) for t in first[2:]) == CFG.chunk
    full = [t for t in stages[1] if t["kind"] == "full"]
    for env in CFG.environments:
        sent = {edges_string(t["edges"]) for t in full if t["environment"] == env}
        surv = {n for n in names if _passes(n, env)}
        fails = {n for n in names if not _passes(n, env)} - {TOPOLOGY_A}
        assert TOPOLOGY_A in sent
        if env == CFG.environments[0]:
            assert surv <= sent  # every primary survivor gets its full claims
        else:
            n = len(sent & surv)  # capped to a seeded sample, plus topology A when it survives
            assert min(len(surv), CFG.max_secondary) <= n <= CFG.max_secondary + (TOPOLOGY_A in surv)
        assert len(sent & fails) == min(CFG.unconditional, len(fails))
    robust = [t for t in stages[1] if t["kind"] == "first_pass"]
    assert {t["eps"] for t in robust} == set(CFG.robust_eps)
    assert value["ranked"][0] in value["full_set"][CFG.environments[0]]


def test_results_count_what_the_stages_decided():
    _, value = _drive(CFG)
    res = topology_results(CFG, value)
    assert res["n_graphs"] == len(study_graphs(CFG)[1])
    for env in CFG.environments:
        assert res["survivors"][env] == sum(_passes(n, env) for n in study_graphs(CFG)[1])
    assert res["candidate"] == res["ranking"][0]


def test_run_stages_on_the_runner_equals_the_plain_loop():
    """The study's runner gives what driving the plan by hand gives (task order kept)."""
    import dataclasses

    study = dataclasses.replace(STUDY, judge=fake_judge)
    with StudyRunner() as runner:
        value = run_stages(study, CFG, runner)
    assert value["entries"] == _drive(CFG)[1]["entries"]
    with pytest.raises(ConfigError):
        run_stages(study, "not a config", StudyRunner())
