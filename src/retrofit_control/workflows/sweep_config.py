"""Moved to :mod:`retrofit_control.workflows.reproduce.config`; these names stay importable from here for the
studies built on the reproduction (the topology study).

No ``__all__``: the API reference documents the names where they are defined.
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce.config import (  # noqa: F401 - re-exported (the names moved)
    ALPHAS,
    DC_ALPHA,
    DC_KC,
    DC_MODELS,
    ERROR_MODELS,
    EXTRA_MODELS,
    FIG4_KC,
    FIG9_MODELS,
    FULL_KC,
    IDENTIFICATION_MODES,
    PAPER_MODELS,
    QUICK_KC,
    RESPONSE_ALPHA,
    RESPONSE_T,
    SENSITIVITY_EPS,
    SENSITIVITY_KC,
    SweepConfig,
)
