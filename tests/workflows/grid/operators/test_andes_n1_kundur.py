"""N−1 for a set of owners on a case read by ANDES (workflows.grid.operators.andes_n1) on Kundur's two-area system:
the plan's second stage, Theorem 3.3 on the held pairings, an islanding outage set aside, the tasks' cache keys."""

from __future__ import annotations

import pickle

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.grid.operators.andes_n1 import andes_outage_keys

LINES = (("Line_0", 5, 6), ("Line_1", 5, 6), ("Line_11", 1, 5))


def test_outages_are_named_by_idx_or_by_their_ends():
    assert andes_outage_keys(LINES, None) is None
    assert andes_outage_keys(LINES, ["Line_1", "5-1", " 1-5 "]) == ["Line_1", "Line_11", "Line_11"]
    for bad in ("Line_9", "5-7", 3):
        with pytest.raises(ConfigError, match="outages"):
            andes_outage_keys(LINES, [bad])


andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

from retrofit_control.files.task_cache import task_key  # noqa: E402
from retrofit_control.model.power.andes_case import AndesCase  # noqa: E402
from retrofit_control.workflows.grid.operators import OperatorsConfig  # noqa: E402
from retrofit_control.workflows.grid.operators.andes_n1 import AndesN1Task  # noqa: E402
from retrofit_control.workflows.grid.operators.judge import judge_operators  # noqa: E402
from retrofit_control.workflows.grid.operators.tasks import tasks  # noqa: E402

OUTAGES = ("Line_4", "1-5", "Line_0")  # a line of a double circuit, generator 1's transformer (islands bus 1), a tie


@pytest.fixture(scope="module")
def plan():
    """The study's plan run by hand: the designs, then the N−1 tasks and their rows."""
    case = AndesCase(andes.get_case("kundur/kundur_full.xlsx"))
    gen = tasks(OperatorsConfig(case, "1,2", outages=OUTAGES))
    (first,) = next(gen)
    out = judge_operators(first)
    n1 = gen.send([out])
    rows = [judge_operators(t) for t in n1]
    with pytest.raises(StopIteration) as stop:
        gen.send(rows)
    return out, n1, rows, stop.value.value


@pytest.mark.slow
def test_held_rows_stable_where_admissible_and_islanding_set_aside(plan):
    out, n1, rows, value = plan
    assert [t.kind for t in n1] == ["nominal", "outage", "outage", "outage", "load step"]
    assert all(isinstance(t, AndesN1Task) for t in n1) and value["_n1"] == rows
    by = {r.name.split(" (")[0]: r for r in rows}
    cut = by["outage Line_11"]
    assert not cut.admissible and cut.reason == "islands bus(es) 1" and cut.held is None
    adm = [r for r in rows if r.admissible]
    assert len(adm) == 4
    for r in adm:  # Theorem 3.3: every held pairing admissible here, so its loop with both controllers is stable
        assert r.held.preexisting == "stable" and r.held.verdict == "stable", r.name
        assert r.closure < 1e-12 and r.held.g_change == 0.0 and len(r.point_change) == 2
    nominal = by["nominal"]  # an independent computation: the first stage's own maps (network_point, the nominal split)
    for i, g in enumerate(out["gain"]):
        assert nominal.held.own_no_control[i] == pytest.approx(g["no_control"], rel=1e-6)
        assert nominal.held.own[i] == pytest.approx(g["together"], rel=1e-6)
        assert nominal.standard.own[i] == pytest.approx(g["together"], rel=1e-6)  # nominal: G_i' = G_i
        assert max(abs(v) for v in nominal.point_change[i].values()) < 1e-9
    assert nominal.standard.g_change < 1e-9
    for r in adm[1:]:  # an outage moves the machines: the held pairing is not the grid's linearization
        assert r.standard.g_change > 1e-6 and max(abs(c) for c in r.compensation) > 1e-6
    # standard: the controllers read as installed (w from y with the nominal Γ_i) keep these re-solved grids stable
    # (measured on all 13: stable with owners 1, 2 and with 1–4; fed the outage split's Γ_i'x, 6 and 1 of 13)
    for r in adm:
        assert r.standard.preexisting == "stable" and r.standard.verdict == "stable", r.name
    for row in rows:
        d = row.as_json()
        assert set(d) >= {"name", "kind", "admissible", "reason", "held", "standard", "compensation", "point_change"}


@pytest.mark.slow
def test_tasks_pickle_and_hash_the_same_after_a_round_trip(plan):
    _, n1, _, _ = plan
    for task in n1:
        again = pickle.loads(pickle.dumps(task))
        assert task_key(judge_operators, again) == task_key(judge_operators, task)
    assert len({task_key(judge_operators, t) for t in n1}) == len(n1)
