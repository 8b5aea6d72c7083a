"""The identification table's goals, checked on its rows: met or not met, with the numbers.

1. never worse than no control (within :data:`NO_HARM_RTOL`) in every row;
2. within :data:`BT_RTOL` of balanced truncation of the same order at generator 9 and at k_c = 10 with 1000 s;
3. ‖Ḡ − Ḡ_apx‖∞ non-increasing with the record length;
4. the predicted interval covers the true ‖T_zd‖∞ in at least :data:`COVERAGE_GOAL` of the rows, reported with
   how wide the intervals are and how many say nothing of a lower bound (lower end 0), so that coverage bought
   by width shows.

The rows are those of :func:`~retrofit_control.workflows.identification_table.table_row`; importable from
:mod:`~retrofit_control.workflows.identification_table` too.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.checks import finite_or_none

#: Goal tolerances: never worse than no control by more than 1 %; within 10 % of balanced truncation; the
#: predicted interval covers the true ‖T_zd‖∞ in at least 90 % of the rows.
NO_HARM_RTOL, BT_RTOL, COVERAGE_GOAL = 0.01, 0.10, 0.90


def _num(cell: dict) -> float:
    """The cell's number, or inf where the verdict is not "stable" (worse than any number)."""
    return cell["value"] if cell.get("value") is not None else float("inf")


def _goal(name: str, met: bool | None, **numbers) -> dict:
    return {"goal": name, "met": met, **numbers}


def check_goals(rows: list[dict], column: str = "chosen") -> list[dict]:
    """The table's goals for one column (``"chosen"``, or a method), each met / not met with its numbers.

    1. never worse than no control: ‖T_zd‖∞ ≤ (1 + :data:`NO_HARM_RTOL`) × the no-control norm in every row;
    2. within :data:`BT_RTOL` of balanced truncation of the same order at generator 9 and at k_c = 10 with 1000 s;
    3. ‖Ḡ − Ḡ_apx‖∞ non-increasing with the record length (same network, SNR, loop and seed);
    4. the predicted interval covers the true ‖T_zd‖∞ in at least :data:`COVERAGE_GOAL` of the rows (``chosen`` only).

    A verdict in place of a number counts as infinitely large (an unstable or undecided value never meets a goal).

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`table_row`.
    column : str
        ``"chosen"`` or a method name.

    Returns
    -------
    list of dict
        ``{"goal", "met", ...numbers}``; ``met`` is None when the column is in no row.
    """
    def cells(r):
        return r.get("chosen") if column == "chosen" else r["methods"].get(column)

    have = [r for r in rows if cells(r) is not None]
    out = []
    if not have:
        return [_goal(g, None, reason=f"no {column!r} column in the table") for g in
                ("no worse than no control", "near balanced truncation", "error non-increasing", "interval coverage")]
    ratios = [_num(cells(r)["tzd"]) / _num(r["no_control"]) for r in have]
    worst = int(np.argmax(ratios))
    bad = [r for r, q in zip(have, ratios) if not q <= 1 + NO_HARM_RTOL]
    out.append(_goal("no worse than no control", not bad, rows=len(have), violations=len(bad),
                     worst_ratio=finite_or_none(ratios[worst]), worst_row=_label(have[worst])))
    near = [r for r in have if (r["network"] == "ieee68" and r["where"] == 9.0)
            or (r["network"] == "paper" and r["where"] == 10.0 and r["length"] == 1000.0)]
    q = [_num(cells(r)["tzd"]) / _num(r["balanced_truncation"]["tzd"]) for r in near]
    out.append(_goal("near balanced truncation", (all(x <= 1 + BT_RTOL for x in q) if near else None), rows=len(near),
                     ratios={_label(r): finite_or_none(x) for r, x in zip(near, q)}))
    groups: dict = {}
    for r in have:
        groups.setdefault((r["network"], r["where"], r["loop"], r["snr_db"], r["seed"]), []).append(r)
    pairs, ups, skipped = 0, [], 0
    for g in groups.values():
        g = sorted(g, key=lambda r: r["length"])
        for a, b in zip(g, g[1:]):
            if "no model" in (cells(a)["error"]["status"], cells(b)["error"]["status"]):
                skipped += 1  # "none" chosen: no model, no modeling error to compare
                continue
            pairs += 1
            ea, eb = _num(cells(a)["error"]), _num(cells(b)["error"])
            if eb > ea:
                ups.append({"from": _label(a), "to": _label(b), "errors": [finite_or_none(ea), finite_or_none(eb)]})
    out.append(_goal("error non-increasing", (not ups) if pairs else None, pairs=pairs, increases=ups,
                     skipped_no_model=skipped))
    if column == "chosen":
        cov = [bool(cells(r).get("covered")) for r in have]
        iv = [w for r in have if (w := _interval_stats(cells(r))) is not None]
        share = float(np.mean(cov))
        out.append(_goal("interval coverage", share >= COVERAGE_GOAL, rows=len(cov), covered=int(sum(cov)), share=share,
                         covered_percentile=int(sum(c for _, _, c in iv)),  # the stand-in's percentile interval alone
                         lower_end_zero=int(sum(lo == 0 for lo, _, _ in iv)),  # intervals saying nothing of a lower bound
                         median_relative_width=finite_or_none(np.median([w for _, w, _ in iv])) if iv else None))
    return out


def _interval_stats(cell: dict) -> tuple | None:
    """(low, (high − low) / true, whether the percentile interval alone covers) of a chosen cell, or None."""
    (lo, hi), t = cell.get("interval") or (None, None), cell["tzd"]["value"]
    plo, phi = cell.get("percentile_interval") or (None, None)
    return None if None in (lo, hi, t) else (lo, (hi - lo) / t, None not in (plo, phi) and plo <= t <= phi)


def _label(r: dict) -> str:
    where = {"ieee68": f"generator {r['where']:g}", "paper": f"k_c = {r['where']:g}",
             "operators": f"G1, {r['loop']} loop"}[r["network"]]
    return f"{r['network']} {where}, {r['length']:g} s, {r['snr_db']:g} dB"


__all__ = ["BT_RTOL", "COVERAGE_GOAL", "NO_HARM_RTOL", "check_goals"]
