"""``retrofit grid events``: a subset of the honest split (slow: ~1 min on 2 cores) — the machine's own ΔP_m step and
a grid-side fault at generator 15, no control against a retrofit variant behind the limit."""

from __future__ import annotations

import json

import numpy as np
import pytest

from retrofit_control.cli import main


@pytest.mark.slow
def test_events_subset_end_to_end(tmp_path):
    out = tmp_path / "events"
    args = ["grid", "events", "ieee68", "--generators", "15", "--events", "pm_step", "fault", "--limits", "0.05",
            "--figures-for", "15", "--jobs", "2", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    r = json.loads((out / "results.json").read_text())
    (g,) = r["generators"]
    assert g["bus"] == 15 and set(g["events"]) == {"pm_step", "fault"}
    assert g["certificates"]["grounded_mr_polar_rt"]["kind"] == "global"
    step, fault = g["events"]["pm_step"], g["events"]["fault"]
    assert step["size"] == pytest.approx(0.1 * step["pm"])
    for name, per in step["runs"]["variants"].items():
        m = per["0.05"]
        assert m["benefit"] > 1.5, name  # the controller helps against its own machine's disturbance
        assert m["max_u"] <= 0.05 + 1e-12
    assert fault["tripped"] == "42-18"
    runs = fault["runs"]["variants"]
    # the rectangular interface winds up and drifts; polar with ride-through and model recovery does no harm to k
    rect, cert = runs["bt8_rectangular"]["0.05"], runs["grounded_mr_polar_rt"]["0.05"]
    assert rect["time_saturated"] > 10 and not rect["no_harm"]
    assert cert["peak_ratio_k"] <= 1.01 and cert["offset_ok"] and cert["drift_ok"]
    assert cert["max_u"] <= 0.05 + 1e-12 and cert["time_held"] > 0.07
    summary = r["summary"]["grounded_mr_polar_rt"]["0.05"]
    assert summary["faults"] == 1 and summary["pm_step_kept_min"] is not None
    with np.load(out / "events.npz") as z:
        assert z["15__fault__none__omega"].shape[1] == 16
    md = (out / "report.md").read_text()
    assert "### Summary" in md and "### Generator 15" in md
    for ev in ("pm_step", "fault"):
        assert (out / f"grid_events_15_{ev}.png").stat().st_size > 10_000
