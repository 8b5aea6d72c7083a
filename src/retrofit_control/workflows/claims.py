"""Moved to :mod:`retrofit_control.workflows.reproduce.claims`; these names stay importable from here for the
studies that judge the same claims (the topology study).
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce.claims import (
    COMPARABLE_RTOL,
    GENERALLY_FRACTION,
    IDENTIFICATION_CLAIMS,
    MOST_FRACTION,
    PAPER_CLAIM_IDS,
    PAPER_CLAIMS,
    identification_claims,
    judge_claim,
    judge_claims,
)

__all__ = [
    "COMPARABLE_RTOL",
    "GENERALLY_FRACTION",
    "IDENTIFICATION_CLAIMS",
    "MOST_FRACTION",
    "PAPER_CLAIMS",
    "PAPER_CLAIM_IDS",
    "identification_claims",
    "judge_claim",
    "judge_claims",
]
