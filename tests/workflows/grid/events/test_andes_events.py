"""``retrofit grid events`` on a case read by ANDES (workflows.grid.events.andes), end to end through the command
line on Kundur's case: ANDES's own simulation with the retrofit variants of the GUILDA events (limits, model-recovery
anti-windup, ride-through) and the simple controller in its loop. Skipped without the ``andes`` extra; slow (the runs
are shortened to 2 s here; a few minutes on 2 shared cores)."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

andes = pytest.importorskip("andes")

import retrofit_control.workflows.grid.events.andes as events_andes  # noqa: E402
from retrofit_control.cli import main  # noqa: E402

pytestmark = pytest.mark.slow


def test_events_on_kundur_end_to_end(tmp_path, monkeypatch):
    monkeypatch.setattr(events_andes, "ANDES_T_END", 2.0)
    out = tmp_path / "events"
    case = andes.get_case("kundur/kundur_full.xlsx")
    args = ["grid", "events", case, "--generators", "1", "--events", "pm_step", "fault", "pm_ramp", "--limits", "0.1",
            "0.002", "--jobs", "1", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    r = json.loads((out / "results.json").read_text())
    assert r["engine"] == "ANDES" and r["t_end"] == 2.0
    (g,) = r["generators"]
    assert g["bus"] == 1 and g["designs"]["bt8"]["designed"] and g["split_checks"]["closure"] < 1e-9
    assert g["designs"]["grounded"]["sampled_verdict"] == "stable"
    assert g["certificates"]["grounded_mr_polar_rt"]["kind"] == "global"  # G⁺ of the grounded model is Hurwitz
    names = [v["name"] for v in r["variants"]]
    assert "bt8_rectangular" not in names and "bt8_rectangular" in r["variants_not_run"] and names[-1] == "simple"
    step, fault = g["events"]["pm_step"], g["events"]["fault"]
    assert g["events"]["pm_ramp"]["skipped"]
    assert step["size"] == pytest.approx(0.1 * step["pm"])
    none = step["runs"]["none"]
    lin = step["runs"]["linear"]["bt8"]
    assert lin["peak_omega_k"] < none["peak_omega_k"]  # the design helps against its own machine's step
    for name in ("bt8_polar", "grounded_mr_polar", "simple"):
        for lim in ("0.1", "0.002"):
            m = step["runs"]["variants"][name][lim]
            assert m["max_u"] <= float(lim) + 1e-12  # the limit is never exceeded
        tight = step["runs"]["variants"][name]["0.002"]
        assert tight["time_saturated"] > 0 and tight["max_u_raw"] > 0.002
    assert fault["fault_bus"] == "5" and fault["t_clear"] - fault["t_fault"] == pytest.approx(0.1)
    fv = fault["runs"]["variants"]
    assert "no_harm" in fv["bt8_polar"]["0.1"]
    for name in ("bt8_polar_rt", "grounded_mr_polar_rt", "grounded_mr_polar_rt_2s"):  # the fault drops abs(V_1) < 0.8
        m = fv[name]["0.1"]
        assert m["time_held"] >= 0.1 and m["min_vabs_k"] < 0.8
    assert fv["grounded_mr_polar_rt_2s"]["0.1"]["time_held"] > fv["grounded_mr_polar_rt_short"]["0.1"]["time_held"]
    assert step["runs"]["variants"]["bt8_polar_rt"]["0.1"].get("same_as_run_of") == "bt8_polar" or \
        step["runs"]["variants"]["bt8_polar_rt"]["0.1"].get("same_as_unclipped_run")  # the hold never triggers there
    s = r["summary"]["bt8_polar"]["0.1"]
    assert s["faults"] == 1 and s["no_harm"] in (0, 1) and s["pm_step_kept_min"] is not None
    with np.load(out / "events.npz") as z:
        assert z["1__fault__none__omega"].shape == (201, 4)  # every machine, every 10 ms
        assert np.all(np.abs(z["1__pm_step__bt8_polar@0.002__u"]) <= 0.002)
        held = z["1__fault__grounded_mr_polar_rt_2s@0.1__held"].astype(bool)
        assert held.any() and np.all(z["1__fault__grounded_mr_polar_rt_2s@0.1__u"][held] == 0.0)  # u = 0 while held
    md = (out / "report.md").read_text()
    assert "### Summary" in md and "### Generator 1" in md
    for ev in ("pm_step", "fault"):
        assert (out / f"grid_events_1_{ev}.png").stat().st_size > 10_000


def test_the_tasks_pickle_and_carry_no_andes_object():
    """The plan's tasks carry the case's files and numbers only (a worker process loads ANDES itself)."""
    from retrofit_control.model.power.andes_reduction import AndesCase
    from retrofit_control.workflows.grid.events.config import EventsConfig

    cfg = EventsConfig(AndesCase(andes.get_case("kundur/kundur_full.xlsx")), generators=[3], events=("fault",),
                       limits=(0.1,))  # fmt: skip
    plan = events_andes.andes_tasks(cfg)
    (task,) = next(plan)
    blob = pickle.dumps(task)
    assert b"andes.system" not in blob and len(blob) < 200_000
    again = pickle.loads(blob)
    assert again.bus == 3 and again.fault_buses[0] == "9" and again.fault_buses[-1] == "3"
    assert set(again.controllers) == {"bt8", "grounded", "simple"}
    for Ad, Bd, Cd, Dd in again.controllers.values():  # (y, w, v) of the measurement map in, u out
        assert Bd.shape == (Ad.shape[0], again.cmap.matrix.shape[0]) and Cd.shape == (1, Ad.shape[0])
        assert Dd.shape == (1, again.cmap.matrix.shape[0])
    mr = again.forms[("grounded_mr_polar_rt", "0.1")]  # model recovery: the anti-windup channel and its states
    assert mr.limit == 0.1 and mr.voltage == 0.8 and mr.hold == 1.0 and np.any(mr.B_delta) and mr.D_delta > -1
    assert mr.n_states > again.controllers["grounded"][0].shape[0]
    plain = again.forms[("bt8_polar", "0.1")]  # no anti-windup: the linear discrete controller, clipped
    assert not np.any(plain.B_delta) and np.array_equal(plain.A, again.controllers["bt8"][0])
