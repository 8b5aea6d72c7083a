"""The identification table as Markdown: one table per network, the goals met / not met with their numbers.

Input: the dict of :func:`~retrofit_control.workflows.identification_table.run_identification_table`.  Every
cell is a number only when its verdict is "stable"; otherwise the verdict itself is printed ("unstable",
"undecided", "unbounded", "design failed", "identification failed"), never a number.  For each method the
first column is ‖Ḡ − Ḡ_apx‖∞ (eq. modeler; the model's own verdict when Ḡ_apx is not stable, so the column
also answers "stable?"), the second the retrofit ‖T_zd‖∞ with the true environment (Theorem 3.2).
"""

from __future__ import annotations

import os

from retrofit_control.files.atomic import atomic_write_text

_TITLES = {"ieee68": "IEEE 68-bus, split at a generator", "paper": "The paper's network",
           "operators": "Several operators (G1 of four)"}
_GOAL_TEXT = {
    "no worse than no control": "never worse than no control (within 1 %)",
    "near balanced truncation": ("within 10 % of balanced truncation of the same order at generator 9 and at k_c = 10, "
                                 "1000 s"),
    "error non-increasing": "‖Ḡ − Ḡ_apx‖∞ non-increasing with the record length",
    "interval coverage": "the predicted interval covers the true ‖T_zd‖∞ in ≥ 90 % of the rows",
}


def format_cell(cell: dict | None, fmt: str = ".3g") -> str:
    """A table cell: the number when the verdict is "stable", else the verdict (never a number).

    Parameters
    ----------
    cell : dict or None
        ``{"status", "value"}`` as in the table's rows; None: not in this row.
    fmt : str
        Number format.

    Returns
    -------
    str
    """
    if cell is None:
        return "—"
    if cell.get("status") == "stable" and cell.get("value") is not None:
        return format(cell["value"], fmt)
    return str(cell.get("status", "—"))


def _case(r: dict) -> str:
    where = {"ieee68": f"gen {r['where']:g}", "paper": f"k_c {r['where']:g}", "operators": f"{r['loop']} loop"}
    return f"{where[r['network']]}, {r['length']:g} s, {r['snr_db']:g} dB"


def _chosen_cells(c: dict | None) -> list[str]:
    if c is None:
        return ["—"] * 4
    lo, hi = c.get("interval", (None, None)) or (None, None)
    interval = "—" if lo is None or hi is None else f"[{lo:.3g}, {hi:.3g}]"
    covered = "—" if c.get("covered") is None else ("yes" if c["covered"] else "no")
    return [str(c.get("candidate", "—")), format_cell(c.get("tzd")), interval, covered]


def table_markdown(rows: list[dict], columns: list[str]) -> str:
    """The rows of one network as a Markdown table.

    Parameters
    ----------
    rows : list of dict
        Rows of :func:`~retrofit_control.workflows.identification_table.table_row`.
    columns : list of str
        Method names, and ``"chosen"`` for the prediction-based choice.

    Returns
    -------
    str
    """
    methods = [c for c in columns if c != "chosen"]
    head = ["case", "no control", "BT err", "BT T_zd"]
    for m in methods:
        head += [f"{m} err", f"{m} T_zd"]
    if "chosen" in columns:
        head += ["chosen", "chosen T_zd", "predicted", "covers"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        bt = r["balanced_truncation"]
        cells = [_case(r), format_cell(r["no_control"]), format_cell(bt["error"]), format_cell(bt["tzd"])]
        for m in methods:
            c = r["methods"].get(m)
            cells += [format_cell(c["error"]), format_cell(c["tzd"])] if c else ["—", "—"]
        if "chosen" in columns:
            cells += _chosen_cells(r.get("chosen"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _goal_line(g: dict) -> str:
    met = {True: "met", False: "NOT MET", None: "not evaluated"}[g["met"]]
    text = _GOAL_TEXT.get(g["goal"], g["goal"])
    if g["goal"] == "no worse than no control" and "rows" in g:
        ratio = "not a number (a verdict)" if g.get("worst_ratio") is None else f"{g['worst_ratio']:.3g}"
        detail = f"{g['violations']} of {g['rows']} rows worse; worst ratio to no control {ratio} ({g['worst_row']})"
    elif g["goal"] == "near balanced truncation" and "ratios" in g:
        parts = [f"{k}: {'not a number' if v is None else f'{v:.3g}'}" for k, v in g["ratios"].items()]
        detail = "ratio to BT " + ("; ".join(parts) if parts else "(no such row)")
    elif g["goal"] == "error non-increasing" and "pairs" in g:
        detail = f"{len(g['increases'])} increase(s) in {g['pairs']} consecutive length pairs"
        if g["increases"]:
            first = g["increases"][0]
            errs = ", ".join("not a number" if e is None else f"{e:.3g}" for e in first["errors"])
            detail += f" (e.g. {first['from']} → {first['to']}: {errs})"
    elif g["goal"] == "interval coverage" and "share" in g:
        detail = f"{g['covered']} of {g['rows']} rows ({g['share']:.0%})"
        if g.get("median_relative_width") is not None:
            detail += (f"; median width (high − low) / true {g['median_relative_width']:.3g}, lower end 0 in "
                       f"{g.get('lower_end_zero', 0)}")
    else:
        detail = g.get("reason", "")
    return f"* {text}: **{met}** — {detail}"


def identification_table_markdown(table: dict) -> str:
    """The whole table: one section per network, then the goals per column and the run's time.

    Parameters
    ----------
    table : dict
        From :func:`~retrofit_control.workflows.identification_table.run_identification_table`.

    Returns
    -------
    str
        Markdown.
    """
    s = table["settings"]
    snr = _SNR.get(s.get("snr_reference"), _SNR["detrended"])
    out = [f"Order {s['order']} for every model (identified and BT); α = {s['grid_alpha']:g} on the grid, "
           f"{s['alpha']:g} elsewhere; the known feedthrough fixed; the SNR {snr}. Cells: ‖Ḡ − Ḡ_apx‖∞ (err, the "
           "model's verdict when it is not stable) and the retrofit ‖T_zd‖∞ with the true environment; a verdict "
           "replaces every value that is not proven stable.", ""]
    for net in ("ieee68", "paper", "operators"):
        rows = [r for r in table["rows"] if r["network"] == net]
        if rows:
            out += [f"**{_TITLES[net]}**", "", table_markdown(rows, table["columns"]), ""]
    for col, goals in table["goals"].items():
        out += [f"Goals for **{col}**:", ""] + [_goal_line(g) for g in goals] + [""]
    out.append(f"{len(table['rows'])} rows, {s['systems']} systems on {s['jobs']} job(s): {table['seconds']:.1f} s.")
    return "\n".join(out) + "\n"


#: How the Markdown names each ``settings["snr_reference"]`` (a table without one had the detrended SNR).
_SNR = {"windowed": "of a sensor (each channel's rms over 200 s windows)", "detrended": "of the whole detrended record"}


def write_identification_table(table: dict, path: str | os.PathLike) -> str:
    """Write :func:`identification_table_markdown` to ``path`` atomically; returns the text.

    Parameters
    ----------
    table : dict
        From :func:`~retrofit_control.workflows.identification_table.run_identification_table`.
    path : str or path-like
        The Markdown file.

    Returns
    -------
    str
    """
    text = identification_table_markdown(table)
    atomic_write_text(path, text, label=str(path))
    return text


__all__ = ["format_cell", "identification_table_markdown", "table_markdown", "write_identification_table"]
