"""``retrofit grid export --model dc_matched | grounded`` (workflows/grid/export.py) and the grounded designs on
the IEEE 68-bus grid (docs/power-systems.md, "The rotation mode")."""

from __future__ import annotations

import json
import tomllib

import numpy as np
import pytest

from retrofit_control.cli import main
from retrofit_control.envmodels.reduction import GROUNDED_MARGIN
from retrofit_control.errors import ConfigError
from retrofit_control.workflows.grid.export import GRID_MODEL, MODEL_CHOICES, export_case


def test_default_model_is_still_balanced_truncation():
    assert GRID_MODEL == "balanced_truncation"
    assert {"dc_matched", "grounded"} <= set(MODEL_CHOICES)


def test_unknown_model_lists_the_new_kinds(tmp_path):
    with pytest.raises(ConfigError, match="dc_matched, grounded"):
        export_case("ieee68", 9, tmp_path / "c", model="truncated")


def test_export_dc_matched_writes_its_order(tmp_path):
    assert main(["grid", "export", "ieee68", "--generator", "9", "--out", str(tmp_path / "c"),
                 "--model", "dc_matched", "--order", "6"]) == 0  # fmt: skip
    model = tomllib.loads((tmp_path / "c" / "case.toml").read_text())["model"]
    assert model == {"kind": "dc_matched", "order": 6}
    with pytest.raises(ConfigError, match="--order 0"):
        export_case("ieee68", 9, tmp_path / "d", model="grounded", order=0)


def test_export_grounded_and_design_generator_9(tmp_path):
    """The grounded case designs as it is: G⁺ proven Hurwitz at −σ (report.json), the retrofit loop stable and
    better than BT 8's 0.00143 at this generator (0.00129 measured)."""
    case = tmp_path / "case"
    assert main(["grid", "export", "ieee68", "--generator", "9", "--out", str(case), "--model", "grounded"]) == 0
    model = tomllib.loads((case / "case.toml").read_text())["model"]
    assert model == {"kind": "grounded", "order": 8, "margin": GROUNDED_MARGIN}
    assert main(["design", str(case / "case.toml"), "--out", str(tmp_path / "d"), "--no-figures"]) == 0
    rep = json.loads((tmp_path / "d" / "report.json").read_text())
    slow = rep["design_model_slowest_mode"]
    assert slow["verdict"]["verdict"] == "stable"
    assert slow["eigenvalue"][0] == pytest.approx(-GROUNDED_MARGIN, rel=1e-5)
    g = rep["model"]["grounded"]
    assert g["margin"] == GROUNDED_MARGIN and np.linalg.matrix_rank(np.array(g["correction"]), tol=1e-12) == 1
    r = rep["evaluation"]["retrofit"]
    assert r["verdict"] == "stable" and r["bounds_hold"]
    assert r["hinf"] == pytest.approx(0.001288, rel=0.02) and r["hinf"] < 0.00143


#: ‖T_zd‖∞ of the H∞ retrofit designs (α = 0.05) with BT 8, DC 8 and the grounded model (σ = 0.01), measured.
MEASURED = {9: (0.001427, 0.001402, 0.001288), 13: (7.179e-05, 7.159e-05, 7.219e-05), 15: (5.698e-05, 1.234e-04, 4.668e-04)}


@pytest.mark.slow
@pytest.mark.parametrize("bus", sorted(MEASURED))
def test_grid_designs_by_model(bus):
    import warnings

    from retrofit_control.analysis.evaluation import evaluate_retrofit
    from retrofit_control.envmodels.reduction import balanced_truncation, dc_matched_reduction, grounded_reduction
    from retrofit_control.synthesis.hinf import design_hinf
    from retrofit_control.synthesis.retrofit import retrofit_controller
    from retrofit_control.workflows.grid.export import grid_split

    sp = grid_split("ieee68", bus)
    G, E = sp.subsystem, sp.environment
    models = (balanced_truncation(E, 8), dc_matched_reduction(E, 8), grounded_reduction(E, 8, G, margin=0.01))
    for rm, expected in zip(models, MEASURED[bus]):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            khat = design_hinf(G, rm.model, alpha=0.05)
        perf = evaluate_retrofit(G, E, retrofit_controller(G, khat, rm.model))
        assert perf.status == "stable", (rm.kind, perf.reason)  # Theorem 3.3, whatever the model
        assert perf.hinf == pytest.approx(expected, rel=0.03), rm.kind
