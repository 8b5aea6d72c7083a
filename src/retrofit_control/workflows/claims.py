"""Moved to :mod:`retrofit_control.workflows.reproduce.claims`; these names stay importable from here for the
studies that judge the same claims (the topology study).

No ``__all__``: the API reference documents the names where they are defined.
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce.claims import (  # noqa: F401 - re-exported (the names moved)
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
