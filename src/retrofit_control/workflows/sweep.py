"""Moved to :mod:`retrofit_control.workflows.reproduce` (the reproduction as a study); these names stay importable
from here for the studies built on it (the topology study).

:func:`~retrofit_control.workflows.reproduce.run_experiments` and
:func:`~retrofit_control.workflows.reproduce.results.dc_check`.

No ``__all__``: the API reference documents the names where they are defined.
"""

from __future__ import annotations

from retrofit_control.workflows.reproduce import run_experiments  # noqa: F401 - re-exported (the names moved)
from retrofit_control.workflows.reproduce.results import dc_check  # noqa: F401 - re-exported (the names moved)
