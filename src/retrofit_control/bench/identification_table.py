"""The ``identification_table`` case of ``retrofit bench``: the whole identification table, timed.

``retrofit bench --cases identification_table [--quick] [--jobs N] [--json FILE]`` runs
:func:`~retrofit_control.workflows.identification_table.run_identification_table` (the full table, or its quick
variant) on ``N`` worker processes (joblib, one task per network: its true environment, no-control norm and
balanced truncation computed once), prints the Markdown table
(:func:`~retrofit_control.reporting.identification_table_report.identification_table_markdown`) with the goals
checked, and reports:

* ``ours_s``: the wall time of the table on ``jobs`` workers;
* ``baseline_s``: the serial time of the same rows as measured inside the workers (the sum of the per-row
  times, without the once-per-network work), so ``speedup`` is how much the workers overlapped;
* ``verified``: no retrofit loop whose K̂ exists is judged "unstable" or "undecided" with the true
  environment (Theorem 3.3: K̂ stabilizes G⁺, so the loop is stable whatever the model).

It is not one of the default cases (it is a study, minutes long): name it with ``--cases``.
"""

from __future__ import annotations

from retrofit_control.reporting.identification_table_report import identification_table_markdown
from retrofit_control.workflows.identification_table import run_identification_table


def _loops_stable(rows: list[dict]) -> bool:
    """Every designed retrofit loop proven stable (a failed design or identification has no loop)."""
    for r in rows:
        cells = [*r["methods"].values(), r["balanced_truncation"]] + ([r["chosen"]] if "chosen" in r else [])
        for c in cells:
            status = c["tzd"]["status"] if isinstance(c.get("tzd"), dict) else None
            if status in ("unstable", "undecided"):
                return False
    return True


def bench_identification_table(*, quick: bool = False, jobs: int = 2) -> dict:
    """Run and time the identification table (module docstring).

    Parameters
    ----------
    quick : bool
        The quick variant (a few rows).
    jobs : int
        Worker processes.

    Returns
    -------
    dict
        The bench fields (``name``, ``ours_s``, ``baseline``, ``baseline_s``, ``speedup``, ``verified``) and
        ``rows``, ``goals``, ``columns``, ``settings``, ``markdown``.
    """
    table = run_identification_table(quick=quick, jobs=jobs)
    rows = table["rows"]
    serial = float(sum(r["seconds"] for r in rows))
    return {
        "name": "identification_table",
        "ours_s": float(table["seconds"]),
        "baseline": f"the same rows one after another (sum of the per-row times, {len(rows)} rows)",
        "baseline_s": serial,
        "speedup": serial / table["seconds"] if table["seconds"] > 0 else None,
        "verified": _loops_stable(rows),
        "rows": rows,
        "goals": table["goals"],
        "columns": table["columns"],
        "settings": table["settings"],
        "markdown": identification_table_markdown(table),
    }


__all__ = ["bench_identification_table"]
