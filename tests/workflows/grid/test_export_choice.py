"""``retrofit grid export --model identified --choose`` (workflows/grid/export.py): the case uses the model the
prediction-based choice implies; refusals before any work.  The choice itself is replaced by fixed results
here (its own tests: tests/workflows/test_identification_choice.py), so that each kind is written."""

from __future__ import annotations

import json
import tomllib
from types import SimpleNamespace

import numpy as np
import pytest

from retrofit_control.cli import main
from retrofit_control.errors import ConfigError
from retrofit_control.model.systems import Environment
from retrofit_control.workflows.grid import export as grid_export
from retrofit_control.workflows.grid.export import export_case


def test_choose_needs_the_identified_model(tmp_path, capsys):
    for extra in (["--choose"], ["--draws", "5"]):
        assert main(["grid", "export", "ieee68", "--generator", "9", "--out", str(tmp_path / "c"), *extra]) == 2
        assert "--model identified" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
    with pytest.raises(ConfigError, match="--model identified"):
        export_case("ieee68", 9, tmp_path / "d", model="static", choose=True)


CHOICES = {
    "none": ({"chosen": "none", "reason": "no candidate is predicted to help", "kind": "static"}, None,
             {"kind": "static"}),
    "static": ({"chosen": "static", "reason": "smallest bound", "kind": "static"}, None, {"kind": "static"}),
    "era 8": ({"chosen": "era 8", "reason": "smallest bound", "kind": "identified", "method": "era", "order": 8,
               "dc_constraint": None}, None,
              {"kind": "identified", "file": "data.npz", "method": "era", "order": 8}),
    "kernel 8": ({"chosen": "kernel 8", "reason": "smallest bound", "kind": "file", "method": "kernel", "order": 8},
                 "model", {"kind": "file", "file": "model.npz"}),
}  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("label", list(CHOICES))
def test_the_case_uses_the_chosen_model(tmp_path, monkeypatch, label):
    choice, model, expected = CHOICES[label]
    env = Environment(-np.eye(2), np.ones((2, 2)), np.ones((2, 2)), np.zeros((2, 2)), name="chosen")
    monkeypatch.setattr(grid_export, "_choose", lambda *a, **k: (choice, env if model else None))
    ex = export_case("ieee68", 9, tmp_path / "c", model="identified", choose=True)
    text = (tmp_path / "c" / "case.toml").read_text()
    assert tomllib.loads(text)["model"] == expected
    assert f"prediction-based choice (retrofit grid export --choose, choice.json): {label!r}" in text
    assert ("ADVISES NO CONTROLLER" in text) == (label == "none")
    assert json.loads((tmp_path / "c" / "choice.json").read_text())["chosen"] == label
    assert ("model.npz" in ex.files) == (model is not None) and ex.choice == choice
    if model:
        np.testing.assert_array_equal(np.load(tmp_path / "c" / "model.npz")["A"], env.A)


def test_a_model_under_a_constraint_the_case_cannot_redo_is_written_as_a_file(monkeypatch):
    """era under the null-mode constraint (``dc_constraint="auto-null"``): ``[model] kind = "identified"`` accepts
    only ``dc_constraint = "momentum"``, so the chosen model itself goes to model.npz (kind ``"file"``); under
    momentum the case redoes it from data.npz."""
    from retrofit_control.workflows import identification_choice as ic

    env = Environment(-np.eye(2), np.ones((2, 2)), np.ones((2, 2)), np.zeros((2, 2)), name="chosen")

    def fake(dcc):
        def choice(*a, **k):
            return {"choice": {"chosen": "era 8", "reason": "smallest bound"}, "posterior": {"dc_constraint": dcc},
                    "notes": [], "settings": {}, "_candidates": {"era 8": env}}  # fmt: skip
        return choice

    split = grid_export.grid_split("ieee68", 9)
    for dcc, kind in (("null mode", "file"), ("momentum", "identified"), (None, "identified")):
        monkeypatch.setattr(ic, "identification_choice", fake(dcc))
        record = SimpleNamespace(w=None, v=None, dt=0.05, excitation=None)  # read by the (replaced) choice only
        doc, model = grid_export._choose(split, record, 8, "hinf", 0.05, 0, 5)
        assert doc["kind"] == kind and (model is env) == (kind == "file")


def test_without_a_basis_choice_json_carries_the_no_control_prediction(monkeypatch):
    """The choice raised NoBasisError: ``"none"``, kind ``"static"``, and its ``no_control`` (the stand-in's
    interval of the pre-existing network) in choice.json; ``null`` when nothing could be predicted."""
    from retrofit_control.analysis.ensemble_table import PerformancePrediction, verdict_counts
    from retrofit_control.errors import NoBasisError
    from retrofit_control.workflows import identification_choice as ic

    draws = np.array([1.0, 2.0, 3.0, 4.0])
    p = PerformancePrediction(label="none", level=0.5, samples=np.zeros(0), no_control=np.zeros(0),
                              draws=np.zeros(0, dtype=int), preexisting=verdict_counts([]), loop=verdict_counts([]),
                              stand_in=draws, stand_in_no_control=draws)  # fmt: skip
    split = grid_export.grid_split("ieee68", 9)
    record = SimpleNamespace(w=None, v=None, dt=0.05, excitation=None)
    for nc, expected in ((p, {"low": 1.75, "high": 3.25}), (None, None)):
        def choice(*a, _nc=nc, **k):
            raise NoBasisError("no basis order gives a stable and admissible posterior mean (test)", no_control=_nc)

        monkeypatch.setattr(ic, "identification_choice", choice)
        doc, model = grid_export._choose(split, record, 8, "hinf", 0.05, 0, 5)
        assert doc["chosen"] == "none" and doc["kind"] == "static" and model is None
        if expected is None:
            assert doc["no_control"] is None
        else:
            assert doc["no_control"]["n_draws"] == 4 and doc["no_control"]["level"] == 0.5
            assert {k: doc["no_control"]["hinf"][k] for k in ("low", "high")} == pytest.approx(expected)
