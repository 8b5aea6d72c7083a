"""The judge of the reproduction (workflows/reproduce/judge.py): model names, failed designs."""

from __future__ import annotations

import pytest

from retrofit_control.workflows.reproduce.judge import compute_point, model_order


def test_model_names():
    assert [model_order(m) for m in ("none", "static", "bt2", "bt8", "dc8")] == [0, 0, 2, 8, 8]
    with pytest.raises(ValueError):
        model_order("pod3")


def test_failed_design_is_reported_not_raised():
    rows = compute_point({"kind": "sensitivity", "eps": 1e-4, "alpha": 0.2, "kcs": [1.0]})
    assert len(rows) == 1
    r = rows[0]
    if r.get("error"):  # the core's H∞ iteration rejects ε = 1e-4 (see report)
        assert r["simple_stable"] is None
    else:
        assert isinstance(r["simple_stable"], bool)
