"""The standard N−1 beside the held variant (workflows.grid.contingencies.standard_n1)."""

from __future__ import annotations

import numpy as np
import pytest

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.model.power.dynamics import operating_point
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.grid.contingencies import ContingencyRow, contingency_tasks, judge_contingency, standard_n1
from retrofit_control.workflows.grid.export import GRID_ALPHA, grid_split


@pytest.fixture(scope="module")
def tasks():
    split = grid_split("ieee68", 13)
    G, E = split.subsystem, split.environment
    model = balanced_truncation(E, 8).model
    Kh = design_hinf(G, model, alpha=GRID_ALPHA)
    K, S = retrofit_controller(G, Kh, model), simple_controller(G, Kh)
    return contingency_tasks(split, (K.lti, S.lti), load_step=0.1)


def test_nominal_standard_equals_the_held_variant(tasks):
    row = judge_contingency(tasks[0])
    std = row.standard
    assert std.solved and std.preexisting == "stable" and std.g_change < 1e-9
    assert std.retrofit.status == row.retrofit.status == "stable"
    assert std.retrofit.hinf == pytest.approx(row.retrofit.hinf, rel=1e-6)


def test_an_outage_re_linearizes_g_and_judges_the_loop_as_it_is(tasks):
    task = next(t for t in tasks if t.name == "outage 30-61")  # the held variant needs its largest compensator here
    std = standard_n1(task)
    assert std.solved and std.g_change > 1e-4  # G really changes
    # independent: solve, rotate to generator k's nominal angle, split and evaluate by hand
    from dataclasses import replace

    from retrofit_control.model.power.network import power_flow

    flow = power_flow(task.grid)
    bus = int(task.nominal.grid.generators.bus[task.generator])
    turn = np.exp(1j * (np.angle(task.nominal.flow.V[bus]) - np.angle(flow.V[bus])))
    ps = operating_point(task.grid, replace(flow, V=flow.V * turn))
    split = split_at_generator(ps, task.generator, scale=task.scale)
    v = evaluate_loop(split.subsystem, split.environment, task.controllers[0])
    assert v.status == std.retrofit.status
    if v.stable:
        assert v.hinf == pytest.approx(std.retrofit.hinf, rel=1e-9)


def test_rows_serialize_the_standard_variant(tasks):
    d = judge_contingency(tasks[-1]).as_json()  # the load step
    assert set(d["standard"]) == {"solved", "reason", "preexisting", "retrofit", "simple", "none", "g_change"}
    assert d["retrofit"]["status"] in ("stable", "unstable", "undecided")
    assert isinstance(ContingencyRow("x", "outage", False).as_json()["standard"], type(None))
