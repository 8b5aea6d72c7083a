"""The sample-time table (workflows.sampled_study): its edges against sampled_verdict, its formatting of undecided
verdicts."""

from __future__ import annotations

import math

import pytest

from chain_network import environment_ss, subsystem
from retrofit_control.analysis.sampled import sampled_verdict
from retrofit_control.errors import ParameterError
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis.sampled import discretize_controller
from retrofit_control.workflows.sampled_study import (
    SampleTimeCase,
    format_edge,
    format_sample_time_table,
    random_summary,
    sample_time_table,
    study_case,
    study_controller,
)


@pytest.fixture(scope="module")
def quick_table():
    G, E = subsystem(), environment_ss()
    rows = sample_time_table([SampleTimeCase("chain", G, E)], methods=("tustin", "foh"), environments=1, quick=True)
    return G, E, rows


def _check_edge(G, E, K, method, edge):
    lo, hi, verdict = edge["largest_stable"], edge["first_not_stable"], edge["first_not_stable_verdict"]
    if lo is not None:
        assert sampled_verdict(G, E, discretize_controller(K, lo, method)).status == "stable"
    if edge["bounded"]:
        assert lo is None or hi > lo
        v = sampled_verdict(G, E, discretize_controller(K, hi, method)).status
        assert v != "stable" and v == verdict


def test_quick_table_edges_are_the_verdicts_at_those_sample_times(quick_table):
    G, E, rows = quick_table
    K = study_controller(G, E)
    envs = [r.environment for r in random_environments(G, 1, seed=0, reference=E)]
    assert [r["method"] for r in rows] == ["tustin", "foh"]
    assert any(r["true"]["largest_stable"] is not None for r in rows)  # not vacuous
    for r in rows:
        assert r["environments"] == len(r["random"]) == 1 and r["controller_states"] == K.lti.A.shape[0]
        _check_edge(G, E, K, r["method"], r["true"])
        for env, edge in zip(envs, r["random"], strict=True):
            _check_edge(G, env, K, r["method"], edge)


def test_table_prints_each_stable_edge_rounded_down(quick_table):
    _, _, rows = quick_table
    table = format_sample_time_table(rows).splitlines()
    assert len(table) == 2 + len(rows)
    for line, r in zip(table[2:], rows, strict=True):
        cell = line.split("|")[3].strip()
        lo = r["true"]["largest_stable"]
        if lo is not None and r["true"]["first_not_stable_verdict"] == "unstable":
            value, unit = cell.split()
            x = float(value) * (1e-3 if unit == "ms" else 1.0)
            assert x <= lo * (1 + 1e-12) and x > lo * (1 - 1e-2)


def _edge(lo, hi, verdict):
    return {"method": "zoh", "largest_stable": lo, "first_not_stable": hi, "first_not_stable_verdict": verdict,
            "bounded": hi is not None, "evaluations": 1}


@pytest.mark.parametrize("lo", [1e-4, 0.0123456, 0.9999, 1.0, 2.8571, 123.456])
def test_an_undecided_edge_is_never_printed_as_a_number(lo):
    hi = lo * 1.01
    assert format_edge(_edge(lo, hi, "undecided")).startswith("≥ ") and "undecided at" in format_edge(
        _edge(lo, hi, "undecided"))
    text = format_edge(_edge(lo, hi, "unstable"))
    value, unit = text.split()
    assert float(value) * (1e-3 if unit == "ms" else 1.0) <= lo * (1 + 1e-12)
    assert format_edge(_edge(lo, None, "")).endswith("(stable to the scan's end)")


def test_random_minimum_is_a_number_only_when_the_verdicts_decide_it():
    R = 2.0 ** (1 / 64)
    row = {"random": [_edge(1.0, 1.005, "unstable"), _edge(2.0, 2.01, "unstable")], "random_scan": [1, 6]}
    assert random_summary(row)["min"] == "1 s" and random_summary(row)["undecided"] == 0
    row["random"][0] = _edge(1.0, 1.005, "undecided")  # the smallest lower end is only a lower bound now
    s = random_summary(row)
    assert s["min"].startswith("≥ 1 s (undecided at") and s["undecided"] == 1
    row["random"] = [_edge(1.0, 1.005, "undecided")] + [_edge(2.0, 2.0 * R, "unstable")] * 2
    assert random_summary(row)["median"] == "2 s"
    row["random"] = [_edge(1.0, 1.005, "undecided")] * 2 + [_edge(2.0, 2.0 * R, "unstable")]
    assert random_summary(row)["median"].startswith("≥ 1 s (2 of 3 undecided)")
    assert math.isclose(R, 2.0 ** (1 / 64))


def test_unknown_case_and_bad_environment_count_are_refused():
    with pytest.raises(ParameterError, match="generator bus"):
        study_case("ieee14")
    with pytest.raises(ParameterError, match="environments"):
        sample_time_table([], environments=-1)
