"""The identification table (workflows/identification_table.py) and its Markdown (reporting/identification_table_report.py).

Small systems only (the paper's network, one short record): the full table is ``retrofit bench --cases
identification_table``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.linalg.lti import LTI
from retrofit_control.reporting.identification_table_report import format_cell, identification_table_markdown
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.identification_table import (
    TABLE_METHODS,
    TABLE_ORDER,
    TableSystem,
    check_goals,
    evaluate_design,
    run_identification_table,
    table_system,
)
from strategies import cases, fr, hand_closed_loop, sweep_peak

#: One short record of the paper's network at k_c = 10 (a fraction of a second per method).
SMALL = TableSystem("paper", 10.0, "open", ((60.0, 40.0, 1),))
#: The fast methods (the kernel method and the prediction-based choice take seconds: the slow test below).
FAST = tuple(m for m in ("era", "iv") if m in TABLE_METHODS)


@pytest.fixture(scope="module")
def small_table():
    return run_identification_table(systems=[SMALL], methods=FAST, choice=False)


def test_bt_column_is_the_bt_design_evaluated_independently(small_table):
    """The BT column equals ‖T_zd‖∞ of the BT design on a loop stacked by hand, and ‖Ḡ − Ḡ_apx‖∞ at its peak."""
    row = small_table["rows"][0]
    system = table_system(SMALL)
    G, E = system.subsystem, system.environment
    bt = balanced_truncation(E, TABLE_ORDER).model
    K = retrofit_controller(G, design_hinf(G, bt, alpha=system.alpha), bt)
    loop = hand_closed_loop(G, E, K.lti)  # the direct loop, not the cascade evaluate_retrofit uses
    nz = G.S.shape[0]
    tzd = LTI(loop.A, loop.B, loop.C[:nz], loop.D[:nz])
    reference = sweep_peak(tzd, num=600)  # a lower bound of the norm, refined at the peaks
    got = row["balanced_truncation"]["tzd"]
    assert got["status"] == "stable"
    assert reference <= got["value"] * (1 + 1e-6)
    assert got["value"] == pytest.approx(reference, rel=1e-3)
    # the no-control column: the pre-existing loop by hand, same sweep
    d = G.dims
    zero = LTI(np.zeros((0, 0)), np.zeros((0, d.y + d.w + d.v)), np.zeros((d.u, 0)), np.zeros((d.u, d.y + d.w + d.v)))
    pre = hand_closed_loop(G, E, zero)
    nc = sweep_peak(LTI(pre.A, pre.B, pre.C[:nz], pre.D[:nz]), num=600)
    assert row["no_control"]["value"] == pytest.approx(nc, rel=1e-3)
    # the modeling error: σ̄(Ḡ − Ḡ_apx) at a dense sweep stays below the reported norm and reaches it
    w = np.geomspace(1e-3, 1e2, 400)
    sig = [np.linalg.norm(fr(E.A, E.B, E.C, E.D, x) - fr(bt.A, bt.B, bt.C, bt.D, x), 2) for x in w]
    err = row["balanced_truncation"]["error"]["value"]
    assert max(sig) <= err * (1 + 1e-6) and max(sig) >= 0.5 * err


def _check_rows_and_markdown(table, methods):
    assert table["methods"] == list(methods)
    for row in table["rows"]:
        assert set(row["methods"]) == set(methods)
        for cells in [*row["methods"].values()] + ([row["chosen"]] if "chosen" in row else []):
            assert set(cells) >= {"model", "error", "tzd"}
            for c in (cells["error"], cells["tzd"]):
                assert (c["value"] is not None) == (c["status"] == "stable")
    md = identification_table_markdown(table)
    for m in methods:
        assert f"| {m} err | {m} T_zd |" in md
        assert f"Goals for **{m}**" in md
    assert set(table["goals"]) == set(table["columns"])
    return md


def test_rows_for_each_method_and_the_markdown(small_table):
    """Every row has a cell triple per method; the Markdown has their columns and the goals per column."""
    assert "era" in FAST
    _check_rows_and_markdown(small_table, FAST)


@pytest.mark.slow
def test_every_method_and_the_chosen_column():
    """All of TABLE_METHODS, and the prediction-based choice where it exists: its interval and coverage agree."""
    table = run_identification_table(systems=[SMALL])
    md = _check_rows_and_markdown(table, TABLE_METHODS)
    for row in table["rows"]:
        c = row.get("chosen")
        if c is None:
            continue
        assert "| chosen | chosen T_zd | predicted | covers |" in md
        lo, hi = c["interval"] or (None, None)
        t = c["tzd"]["value"]
        assert c["covered"] == (None if None in (lo, hi, t) else lo <= t <= hi)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(cases(max_n=4))
def test_an_unstable_model_shows_its_verdict_not_a_number(case):
    """A model that is not proven stable gets its verdict in the error cell, in the row and in the Markdown."""
    assume(case is not None and case.model_kind == "unstable")
    cells = evaluate_design(case.G, case.env, case.model, 0.2)
    assert cells["model"]["status"] in ("unstable", "undecided")
    assert cells["error"]["status"] == cells["model"]["status"] and cells["error"]["value"] is None
    assert format_cell(cells["error"]) == cells["model"]["status"]
    tzd = cells["tzd"]
    assert (tzd["value"] is not None) == (tzd["status"] == "stable")
    if tzd["status"] != "stable":
        assert format_cell(tzd) == tzd["status"]


def _row(tzd, nocontrol, error, length=100.0):
    return {"network": "paper", "where": 4.0, "loop": "open", "length": length, "snr_db": 40.0, "seed": 1,
            "no_control": {"status": "stable", "value": nocontrol},
            "balanced_truncation": {"tzd": {"status": "stable", "value": 1.0}},
            "methods": {"era": {"tzd": tzd, "error": error}}}


def test_goals_count_a_verdict_as_a_violation():
    """A row whose ‖T_zd‖∞ is a verdict breaks "no worse than no control"; an error that grows with the length
    (or turns into a verdict) breaks monotonicity; 1 % above no control is allowed, 2 % is not."""
    ok = _row({"status": "stable", "value": 1.009}, 1.0, {"status": "stable", "value": 2.0})
    longer = _row({"status": "stable", "value": 0.9}, 1.0, {"status": "stable", "value": 1.0}, length=300.0)
    assert [g["met"] for g in check_goals([ok, longer], "era")] == [True, None, True]
    worse = _row({"status": "stable", "value": 1.02}, 1.0, {"status": "stable", "value": 2.0})
    assert check_goals([worse], "era")[0]["met"] is False
    unstable = _row({"status": "undecided", "value": None}, 1.0, {"status": "unstable", "value": None}, length=300.0)
    goals = check_goals([ok, unstable], "era")
    assert goals[0]["met"] is False and goals[0]["violations"] == 1
    assert goals[2]["met"] is False and goals[2]["increases"][0]["errors"] == [2.0, None]
    assert [g["met"] for g in check_goals([ok], "chosen")] == [None] * 4


def test_the_snr_reference_reaches_every_record():
    """``snr_reference`` is checked before any row runs, and each row is recorded with it: a 450 s record
    (two SNR windows) gets the windowed noise, the same noise as generate_data's with that option."""
    from retrofit_control.envmodels.identification import generate_data
    from retrofit_control.errors import ParameterError
    from retrofit_control.model.oscillators import paper_network

    with pytest.raises(ParameterError, match="snr_reference 'sensor'"):
        run_identification_table(systems=[SMALL], methods=FAST, choice=False, snr_reference="sensor")
    spec = TableSystem("paper", 10.0, "open", ((450.0, 20.0, 1),))
    table = run_identification_table(systems=[spec], methods=("era",), choice=False, snr_reference="windowed")
    assert table["settings"]["snr_reference"] == "windowed" and table["rows"][0]["snr_reference"] == "windowed"
    system = table_system(spec)
    ex = system.record(450.0, 20.0, 1, "windowed")
    ref = generate_data(paper_network(10.0), 450.0, system.dt, seed=1, snr_db=20.0, snr_reference="windowed")
    assert np.array_equal(ex.w, ref.w) and np.array_equal(ex.v, ref.v)
    assert not np.array_equal(ex.w, system.record(450.0, 20.0, 1, "detrended").w)
    assert "the SNR of a sensor (each channel's rms over 200 s windows)" in identification_table_markdown(table)
