"""The old module paths of the reproduction (workflows/sweep.py, sweep_config.py, sweep_points.py, claims.py) give
the same objects as workflows.reproduce, defined there and documented there only (no ``__all__`` of their own)."""

from __future__ import annotations

import importlib
import inspect

import pytest

MOVED = {
    "retrofit_control.workflows.sweep": ("retrofit_control.workflows.reproduce", ("run_experiments",)),
    "retrofit_control.workflows.sweep_config": (
        "retrofit_control.workflows.reproduce.config", ("SweepConfig", "FIG4_KC", "PAPER_MODELS", "RESPONSE_ALPHA"),
    ),
    "retrofit_control.workflows.sweep_points": (
        "retrofit_control.workflows.reproduce.judge", ("build_model", "compute_point", "model_order", "network_for"),
    ),
    "retrofit_control.workflows.claims": (
        "retrofit_control.workflows.reproduce.claims", ("COMPARABLE_RTOL", "PAPER_CLAIM_IDS", "judge_claim", "judge_claims"),
    ),
}  # fmt: skip


@pytest.mark.parametrize("old", list(MOVED))
def test_old_paths_give_the_moved_objects(old):
    new, names = MOVED[old]
    old_module, new_module = importlib.import_module(old), importlib.import_module(new)
    assert not hasattr(old_module, "__all__")
    for name in names:
        obj = getattr(new_module, name)
        assert getattr(old_module, name) is obj, f"{old}.{name}"
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__.startswith("retrofit_control.workflows.reproduce"), obj.__module__
