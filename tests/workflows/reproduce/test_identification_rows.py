"""The identification study as independent rows (workflows/reproduce/identification.py): any order, any
process, the same tables."""

from __future__ import annotations

import random

import pytest

from retrofit_control.workflows.reproduce import identification as ident

#: A grid of a few short records, small orders (a few seconds: slow).
TINY = {
    "record_length": {"kcs": (1.0,), "lengths": (30,), "order": 2},
    "order": {"kcs": (1.0,), "orders": (2,), "length": 30.0},
    "stress": {"kcs": (10.0,), "cases": (ident.STRESS_CASES[0],), "seeds": (1,)},
    "grounding": {"kcs": (1.0,), "order": 2, "length": 30.0},
}


#: Two rows (a balanced-truncation reference and a 10 s record): the fast check.
TWO = {
    "record_length": {"kcs": (1.0,), "lengths": (10,), "order": 2},
    "order": {"kcs": (), "orders": (), "length": 10.0},
    "stress": {"kcs": (), "cases": (), "seeds": ()},
    "grounding": {"kcs": (), "order": 2, "length": 10.0},
}


@pytest.fixture
def tiny(monkeypatch):
    monkeypatch.setitem(ident.GRIDS, "tiny", TINY)
    return ident.identification_tasks("tiny")


def _same_in_any_order(mode: str, tasks: list[dict]) -> dict:
    ident._CACHE.clear()
    shared = [ident.identification_point(t) for t in tasks]
    order = list(range(len(tasks)))
    random.Random(3).shuffle(order)
    alone: list = [None] * len(tasks)
    for i in reversed(order):
        ident._CACHE.clear()
        alone[i] = ident.identification_point(tasks[i])
    a = _strip(ident.assemble_identification(mode, tasks, shared))
    assert a == _strip(ident.assemble_identification(mode, tasks, alone))
    return a


def test_two_rows_alone_give_the_table_of_one_process(monkeypatch):
    monkeypatch.setitem(ident.GRIDS, "two", TWO)
    tasks = ident.identification_tasks("two")
    assert [t["part"] for t in tasks] == ["record_length_reference", "record_length"]
    a = _same_in_any_order("two", tasks)
    assert a["order"]["rows"] == [] and a["stress"]["n_designed"] == 0
    assert a["record_length"]["rows"][0]["length"] == 10.0


def _strip(study: dict) -> dict:
    return {k: v for k, v in study.items() if k != "seconds"}


@pytest.mark.slow
def test_rows_in_any_order_on_cold_caches_give_the_same_tables(tiny):
    """Each row alone in a fresh process (cache emptied before it), in a shuffled order, against all rows in
    order in one process sharing its cache: equal tables (the split changes no number)."""
    a = _same_in_any_order("tiny", tiny)
    assert [r["length"] for r in a["record_length"]["rows"]] == [30.0]
    assert list(a["record_length"]["balanced_truncation"]) == ["1.0"]
    assert [r["model"] for r in a["grounding"]["rows"]] == [v[0] for v in ident.GROUNDING_VARIANTS]
    assert a["stress"]["n_designed"] == sum(r["design_ok"] for r in a["stress"]["rows"])


def test_every_row_has_a_task_and_its_table(tiny):
    parts = {t["part"] for t in tiny}
    assert parts == set(ident._PARTS)
    full = ident.identification_tasks("full")
    g = ident.GRIDS["full"]
    assert sum(t["part"] == "record_length" for t in full) == len(g["record_length"]["kcs"]) * len(
        g["record_length"]["lengths"]
    )
    assert sum(t["part"] == "stress" for t in full) == len(g["stress"]["kcs"]) * len(g["stress"]["cases"]) * len(
        g["stress"]["seeds"]
    )
    assert all(t["network"] == {} for t in full)
