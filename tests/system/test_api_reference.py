"""The user's API reference (docs/api/top-level.rst): every curated name of ``rc`` has exactly one row with a
one-line summary, under one of the groups a user thinks in, linked to the module that defines it."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import retrofit_control as rc

PAGE = Path(__file__).resolve().parents[2] / "docs" / "api" / "top-level.rst"
GROUPS = ("Build a network", "Model the environment", "Design", "Evaluate", "Check", "Files", "Grids")
ROW = re.compile(r"^   \* - :(class|func):`~([\w.]+)`\n     - (.+)$", re.M)


def reference_rows(text: str) -> dict[str, tuple[str, str, str, str]]:
    """``name -> (role, target, summary, group)`` of every row of the page's tables."""
    headings = [(m.start(), m.group(1)) for m in re.finditer(r"^(.+)\n-{3,}\n", text, re.M)]
    rows: dict[str, tuple[str, str, str, str]] = {}
    for m in ROW.finditer(text):
        group = max(((pos, h) for pos, h in headings if pos < m.start()), default=(0, ""))[1]
        name = m.group(2).rsplit(".", 1)[1]
        assert name not in rows, f"{name} has two rows"
        rows[name] = (m.group(1), m.group(2), m.group(3).strip(), group)
    return rows


def test_every_curated_name_has_a_one_line_summary_in_its_group():
    text = PAGE.read_text(encoding="utf-8")
    rows = reference_rows(text)
    missing = sorted(set(rc._API) - set(rows))
    stale = sorted(set(rows) - set(rc._API))
    assert not missing and not stale, f"without a row: {missing}; rows for names not in rc: {stale}"
    for name, (role, target, summary, group) in rows.items():
        obj = getattr(rc, name)
        assert target == f"{rc._API[name]}.{name}", (name, target)
        assert role == ("class" if inspect.isclass(obj) else "func"), name
        assert group in GROUPS, (name, group)
        assert len(summary.split()) >= 4 and summary[-1] in ".?)", (name, summary)
    assert [g for g in GROUPS if any(r[3] == g for r in rows.values())] == list(GROUPS)
    for module in rc._MODULES:  # rc.errors, rc.defaults
        assert f"``rc.{module}`` (:mod:`retrofit_control.{module}`" in text
    print(f"{len(rows)} public names with a summary line, of {len(rc._API)} in rc._API")


def test_the_row_parser_sees_a_missing_summary():
    """The check can fail: a row without its summary line is not a row, a name in two rows is refused."""
    text = "Design\n------\n\n   * - :func:`~a.b.f`\n     - Does f.\n   * - :func:`~a.b.g`\n"
    assert reference_rows(text) == {"f": ("func", "a.b.f", "Does f.", "Design")}
    try:
        reference_rows(text + "   * - :func:`~a.c.f`\n     - Again.\n")
    except AssertionError as e:
        assert "two rows" in str(e)
    else:
        raise AssertionError("a duplicate row was not refused")
