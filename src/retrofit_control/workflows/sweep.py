"""Moved to :mod:`retrofit_control.workflows.reproduce` (the reproduction as a study); these names stay importable
from here for the studies built on it (the topology study).

:func:`~retrofit_control.workflows.reproduce.run_experiments` and
:func:`~retrofit_control.workflows.reproduce.results.dc_check`.
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce import run_experiments
from retrofit_control.workflows.reproduce.results import dc_check

__all__ = ["dc_check", "run_experiments"]
