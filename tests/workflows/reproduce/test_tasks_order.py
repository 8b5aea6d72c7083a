"""The reproduction's staged tasks (workflows/reproduce/tasks.py): two stages, the second longest first, every
result back in its place."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.workflows.reproduce import STUDY, SweepConfig
from retrofit_control.workflows.reproduce.tasks import GROUPS, longest_first, plan, stage_tasks, task_cost
from retrofit_control.workflows.study import run_stages

KINDS = ("performance", "modeling_error", "sensitivity", "dc", "response", "design")


def _task(kind: str, i: int) -> dict:
    task = {"kind": kind, "i": i}
    if kind == "sensitivity":
        task["kcs"] = [1.0] * (1 + i % 3)
    return task


@given(st.lists(st.tuples(st.sampled_from(KINDS), st.integers(0, 5)), max_size=30))
@settings(max_examples=60, deadline=None)
def test_longest_first_is_a_permutation_by_falling_cost(drawn):
    tasks = [_task(k, i) for k, i in drawn]
    queue, order = longest_first(tasks)
    assert sorted(order) == list(range(len(tasks)))
    assert all(queue[j] is tasks[i] for j, i in enumerate(order))
    costs = [task_cost(t) for t in queue]
    assert all(a >= b for a, b in zip(costs, costs[1:]))


def test_identification_rows_go_before_the_points_of_fig8():
    _, groups = stage_tasks(SweepConfig.quick())
    queue, _ = longest_first([t for g in GROUPS for t in groups[g]])
    kinds = [t["kind"] for t in queue]
    assert kinds.index("performance") > max(i for i, k in enumerate(kinds) if k == "identification")
    assert [t["length"] for t in queue if t.get("part") == "order"] == sorted(
        (t["length"] for t in queue if t.get("part") == "order"), reverse=True
    )


class _Recorder:
    """A runner that answers each task with its own identity, recording the stages."""

    def __init__(self):
        self.stages = []

    def map(self, func, tasks):
        self.stages.append(list(tasks))
        return [("done", id(t)) for t in tasks]


def test_every_result_comes_back_to_its_task():
    cfg = SweepConfig.quick(identification=None)
    rec = _Recorder()
    value = run_stages(STUDY, cfg, rec)
    assert [t["kind"] for t in rec.stages[0]] == ["design", "design"]
    assert all(t["kind"] != "design" for t in rec.stages[1])
    for g in GROUPS:
        assert value.outputs[g] == [("done", id(t)) for t in value.tasks[g]]
    # the designs of stage 1 are handed to the no-model points of stage 2
    none = [t for t in value.tasks["performance"] if t["model"] == "none"]
    assert none and all(t["design"] == ("done", id(rec.stages[0][cfg.alphas.index(t["alpha"])])) for t in none)
    assert value.seconds["total_seconds"] >= value.seconds["sweep_seconds"] >= 0.0
    assert plan is STUDY.tasks
