"""Moved to :mod:`retrofit_control.workflows.reproduce.judge` (the reproduction's judge of one point); these
names stay importable from here for the benchmark suite.

No ``__all__``: the API reference documents the names where they are defined.
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce.judge import build_model, compute_point, model_order, network_for  # noqa: F401 - re-exported (the names moved)
