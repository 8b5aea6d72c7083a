"""Moved to :mod:`retrofit_control.workflows.reproduce.config`; these names stay importable from here for the
studies built on the reproduction (the topology study).
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce.config import (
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

__all__ = [
    "ALPHAS",
    "DC_ALPHA",
    "DC_KC",
    "DC_MODELS",
    "ERROR_MODELS",
    "EXTRA_MODELS",
    "FIG4_KC",
    "FIG9_MODELS",
    "FULL_KC",
    "IDENTIFICATION_MODES",
    "PAPER_MODELS",
    "QUICK_KC",
    "RESPONSE_ALPHA",
    "RESPONSE_T",
    "SENSITIVITY_EPS",
    "SENSITIVITY_KC",
    "SweepConfig",
]
