"""Markdown and files of the multi-operator work.

* :func:`write_multi_design` — ``retrofit design`` on a case with ``[[operator]]`` tables: one controller
  file per operator, ``report.json`` and ``report.md``, atomically;
* :func:`render_operators_report` — ``report.md`` of ``retrofit operators`` (the study), pure text from
  the results of :func:`~retrofit_control.workflows.operators.results.run_operators_study`;
* :func:`write_operators_report` — the study's writer: the figures, ``results.json`` and ``report.md`` into
  a (staging) folder.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from retrofit_control.files.atomic import staged_directory
from retrofit_control.files.matrices import controller_arrays, mat_bytes, npz_bytes
from retrofit_control.workflows.operators.case import MultiDesignResult

#: Every file ``retrofit operators`` may write (patterns with ``*``): an existing ``--out`` may hold only these.
OPERATORS_FILES = ("results.json", "report.md", "operators_*.png", "operators_*.pdf")


def _v(x, fmt: str = "{:.4g}") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return fmt.format(x)


def _cell(s) -> str:
    return str(s).replace("|", "\\|")


# ------------------------------------------------------------------------------- design files
def multi_design_files(names) -> tuple[str, ...]:
    """The files :func:`write_multi_design` writes for the operators ``names`` (an existing folder may hold only these).

    Parameters
    ----------
    names : iterable of str
        The operator names (checked by the case reader: letters, digits, ``_``, ``-``, ``.``).

    Returns
    -------
    tuple of str
    """
    files = [f"{stem}_{n}.{ext}" for n in names for stem, ext in
             (("controller", "npz"), ("controller", "mat"), ("simple_controller", "npz"))]
    return (*files, "report.json", "report.md")


def write_multi_design(
    result: MultiDesignResult, out_dir: str | os.PathLike, *, label: str | None = None
) -> Path:
    """Write every operator's controllers and the report into ``out_dir`` atomically.

    Files: ``controller_<name>.npz`` / ``.mat`` (u_i = K_i(y_i, w_i, v_i), the format of ``retrofit design``),
    ``simple_controller_<name>.npz``, ``report.json`` (:meth:`MultiDesignResult.report`) and ``report.md``.

    Parameters
    ----------
    result : MultiDesignResult
    out_dir : path-like
        Replaced whole; an existing one may hold only :func:`multi_design_files` of these operators.
    label : str, optional
        How to name the folder in messages (e.g. ``"--out DIR"``).

    Returns
    -------
    pathlib.Path
    """
    out = Path(out_dir)
    report = result.report()
    text = json.dumps(report, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    with staged_directory(out, owned=multi_design_files(result.case.names), label=label) as stage:
        for r in result.operators:
            arrays = controller_arrays(r.controller)
            (stage / f"controller_{r.name}.npz").write_bytes(npz_bytes(arrays))
            (stage / f"controller_{r.name}.mat").write_bytes(mat_bytes(arrays))
            (stage / f"simple_controller_{r.name}.npz").write_bytes(npz_bytes(controller_arrays(r.simple)))
        (stage / "report.json").write_text(text, encoding="utf-8")
        (stage / "report.md").write_text(multi_design_markdown(report), encoding="utf-8")
    return out


def multi_design_markdown(report: dict) -> str:
    """``report.md`` of a multi-operator design, from ``report.json``.

    Parameters
    ----------
    report : dict
        The content of ``report.json`` (:meth:`~retrofit_control.workflows.operators.case.MultiDesignResult.report`).

    Returns
    -------
    str
    """
    lines = [f"# Retrofit controllers of {len(report['operators'])} operators", "", f"Case: `{report['case']}`", "",
             "| operator | subsystem | model | order | module controller | states | J_α | controller file |",
             "|---|---|---|---|---|---|---|---|"]
    for o in report["operators"]:
        mc = o["module_controller"]
        lines.append(f"| {o['name']} | {_cell(o['subsystem']['file'])} | {o['model']['kind']} | {o['model']['order']} | "
                     f"{mc['method']} | {o['controller']['states']} | {_v(mc['j_alpha'])} | `{o['controller']['file']}` |")
    ev = report["evaluation"]
    lines.append("")
    if ev is None:
        lines += ["No `[rest]` table: the combination is not evaluated. Check the controllers together with",
                  "`retrofit check CASE.toml --controllers controller_*.npz --subsets`."]
    else:
        names = [o["name"] for o in report["operators"]]
        lines += ["## Every subset of the controllers (the case's rest of the network)", "",
                  "| controllers | retrofit stable | retrofit ‖T_zd‖∞ | simple stable | simple ‖T_zd‖∞ |",
                  "|---|---|---|---|---|"]
        for r, s in zip(ev["retrofit"], ev["simple"]):
            lines.append(f"| {'+'.join(r['controllers']) or 'none'} | {_v(r['stable'])} | {_v(r['hinf'])} | "
                         f"{_v(s['stable'])} | {_v(s['hinf'])} |")
        full = ev["retrofit"][-1]
        if full["norms"] is not None:
            lines += ["", "‖T_{z_i d_j}‖∞ with every retrofit controller (rows z_i, columns d_j):", "",
                      "| | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
            for name, row in zip(names, full["norms"]):
                lines.append(f"| {name} | " + " | ".join(_v(x) for x in row) + " |")
    for w in report["warnings"]:
        lines.append(f"\n**warning:** {w}")
    return "\n".join(lines) + "\n"


# -------------------------------------------------------------------------------- the study
def _verdict(h) -> str:
    return "**holds**" if h is True else ("**does not hold**" if h is False else "not judged")


def claims_table(claims: list[dict]) -> str:
    """Markdown table of the study's claims: statement, cascade prediction, rule, verdict, evidence.

    Parameters
    ----------
    claims : list of dict
        Rows of :func:`~retrofit_control.workflows.operators.claims.judge`.

    Returns
    -------
    str
    """
    lines = ["| id | statement | cascade predicts | rule | verdict | evidence |", "|---|---|---|---|---|---|"]
    for c in claims:
        lines.append(f"| {c['id']} | {_cell(c['claim'])} | {'holds' if c['expected'] else 'fails'} | {_cell(c['rule'])} | "
                     f"{_verdict(c['holds'])} | {_cell(c['evidence'])} |")
    return "\n".join(lines)


def _points_table(points: list[dict]) -> list[str]:
    lines = ["| N | k_c | α | model | retrofit subsets stable | ‖T_zd‖∞ none → all | simple alone stable | "
             "simple combos (each stable alone) unstable | max ΔḠ_i (retrofit) | max ΔT (claim C) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for p in points:
        t = p["task"]
        head = f"| {t['n_operators']} | {t['kc']:g} | {t['alpha']:g} | {t['model']} |"
        if p.get("error"):
            lines.append(head + f" design failed: {_cell(p['error'])} | | | | | |")
            continue
        r = p["retrofit"]
        sc = p["simple_counts"]
        cc = p["claim_c"]
        lines.append(
            head + f" {sum(c['stable'] for c in r)}/{len(r)} | {_v(r[0]['hinf'])} → {_v(r[-1]['hinf'])} | "
            f"{sum(sc['alone'])}/{len(sc['alone'])} | {sc['unstable']}/{sc['eligible']} | "
            f"{p['claim_b']['retrofit_env_change']:.1e} | {max(cc['own_change'], cc['cross_change']):.1e} |")
    return lines


def _operator_table(point: dict) -> list[str]:
    lines = ["| operator | model error ‖Ḡ_i − Ḡ_apx,i‖∞ | ‖T_{z_i d_i}‖∞ none / alone / together | γ̂⁺ / γ̌⁺ alone | "
             "γ̂⁺ / γ̌⁺ together | ‖T_{z_i d}‖∞ none / alone / together |", "|---|---|---|---|---|---|"]
    for d, o in zip(point["designs"], point["claim_c"]["own"]):
        lines.append(
            f"| {d['name']} | {_v(d['modeling_error'])} | {_v(o['no_control'])} / {_v(o['alone'])} / {_v(o['together'])} | "
            f"{_v(o['gamma_hat_alone'])} / {_v(o['gamma_check_alone'])} | {_v(o['gamma_hat_together'])} / "
            f"{_v(o['gamma_check_together'])} | {_v(o['row_no_control'])} / {_v(o['row_alone'])} / "
            f"{_v(o['row_together'])} |")
    return lines


def _norm_matrix(point: dict, members_index: int, title: str) -> list[str]:
    names = point["operators"]
    c = point["retrofit"][members_index]
    if c["norms"] is None:
        return []
    lines = [f"{title} (rows z_i, columns d_j):", "", "| | " + " | ".join(f"d {n}" for n in names) + " |",
             "|---" * (len(names) + 1) + "|"]
    for name, row in zip(names, c["norms"]):
        lines.append(f"| z {name} | " + " | ".join(_v(x) for x in row) + " |")
    return lines + [""]


def representative_point(points: list[dict]) -> dict | None:
    """The point the tables and figures show: N = 4, k_c = 4, α = 0.2, bt8 if present, else the largest network.

    Parameters
    ----------
    points : list of dict
        The study points (failed ones are skipped).

    Returns
    -------
    dict or None
        ``None`` when every point failed.
    """
    ok = [p for p in points if not p.get("error")]
    for p in ok:
        t = p["task"]
        if t["n_operators"] == 4 and t["kc"] == 4.0 and t["alpha"] == 0.2 and t["model"] == "bt8":
            return p
    return max(ok, key=lambda p: p["task"]["n_operators"], default=None)


def render_operators_report(results: dict, figures: dict[str, str], command: str) -> str:
    """``report.md`` of ``retrofit operators``.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.operators.results.run_operators_study`.
    figures : dict
        Figure key → file name (:func:`retrofit_control.reporting.operators_figures.operators_figures`).
    command : str
        The command that produced the results.

    Returns
    -------
    str
    """
    s = results["settings"]
    pts = results["points"]
    lines = [
        "# Several operators, several retrofit controllers", "",
        f"Produced by `{command}` in {results['timing']['total_seconds']:.0f} s. Network: 2–4 copies of the paper's "
        f"subsystem on different sides of a {s['rows']} × {s['cols']} oscillator grid (`operators_network`), each "
        "operator designing its H∞ module controller from its own subsystem and its own model of its environment "
        "only. Identities are measured on "
        f"{s['omega'][2]} frequencies from {s['omega'][0]:g} to {s['omega'][1]:g} rad/s (relative to the peak).", "",
        "## Claims", "", claims_table(results["claims"]), "",
        "`cascade predicts` is the verdict the cascade argument of Theorem 3.3 gives (docs/operators.md); every "
        "hypothesis it calls false is refuted by the counterexample in its evidence.", "",
        "## Points", "", *_points_table(pts), "",
    ]
    rep = representative_point(pts)
    if rep is not None:
        t = rep["task"]
        lines += [f"## Each operator alone and together (N = {t['n_operators']}, k_c = {t['kc']:g}, α = {t['alpha']:g}, "
                  f"{t['model']})", "", *_operator_table(rep), "",
                  *_norm_matrix(rep, 0, "‖T_{z_i d_j}‖∞ without control"),
                  *_norm_matrix(rep, -1, "‖T_{z_i d_j}‖∞ with every retrofit controller")]
    ex = results.get("exact") or {}
    if ex:
        own = ex["own"]
        lines += ["## Exact model (Δ = 0): the own gap vanishes, the cross terms do not", "",
                  f"Operator {ex['operator']} designs with its exact environment ({ex['model_order']} states): "
                  f"‖T_{{z_i d_i}}‖∞ = {_v(own['hinf'])}, γ̂⁺ = {_v(own['gamma_hat'])}, "
                  f"γ̌⁺ = {_v(own['gamma_check'], '{:.2g}')}.", "",
                  "| to | ‖T_{z_j d_i}‖∞ | without control | Δ-free part γ̂_ji | relative difference |",
                  "|---|---|---|---|---|"]
        for r in ex["cross_terms"]:
            lines.append(f"| {r['to']} | {_v(r['total'])} | {_v(r['no_control'])} | {_v(r['hat'])} | "
                         f"{r['hat_difference']:.1e} |")
        lines.append("")
    ident = results.get("identification") or {}
    if ident:
        lines += [f"## Claim B with data: operator {ident['operator']} identifies its environment before and after", "",
                  f"ERA, order {ident['order']}, {ident['snr_db']:g} dB SNR, feedthrough known; the others "
                  f"({ident['n_operators'] - 1}) use {ident['model']} models at α = {ident['alpha']:g}. "
                  "Changes are relative, on the frequency grid; fits are NRMSE on a noise-free 100 s validation record.", "",
                  "| record (s) | others' noise σ | after | true Ḡ_i change | record change | model change | seed spread | "
                  "before-model error: before / after | fit of before-model: before / after |",
                  "|---|---|---|---|---|---|---|---|---|"]
        for r in ident["rows"]:
            lines.append(f"| {r['duration']:g} | {r['ambient']:g} | {r['after']} ({'+'.join(r['others'])}) | "
                         f"{r['true_change']:.2g} | {r['record_change']:.2g} | {r['model_change']:.2g} | "
                         f"{r['seed_spread']:.2g} | {r['error_before']:.2g} / {r['error_after']:.2g} | "
                         f"{r['fit_before_model_before']:.3f} / {r['fit_before_model_after']:.3f} |")
        lines.append("")
    if figures:
        lines += ["## Figures", ""]
        for key, name in figures.items():
            lines += [f"![{key}]({name})", ""]
    return "\n".join(lines) + "\n"


def write_operators_report(results: dict, folder: str | os.PathLike, command: str) -> dict[str, str]:
    """Write the output of ``retrofit operators`` into ``folder``: the figures, ``results.json``, ``report.md``.

    ``folder`` is the staging folder of :func:`~retrofit_control.files.atomic.staged_directory` (the CLI replaces
    ``--out`` with it whole).

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.operators.results.run_operators_study`.
    folder : path-like
        Where to write (exists).
    command : str
        The command line, quoted in ``report.md``.

    Returns
    -------
    dict
        Figure key → file name.
    """
    from retrofit_control.files.atomic import atomic_write_text
    from retrofit_control.reporting.operators_figures import operators_figures

    folder = Path(folder)
    names = operators_figures(results, folder)
    atomic_write_text(folder / "results.json", json.dumps(results, indent=1, allow_nan=False, ensure_ascii=False) + "\n")
    atomic_write_text(folder / "report.md", render_operators_report(results, names, command))
    return names


__all__ = ["OPERATORS_FILES", "claims_table", "multi_design_files", "multi_design_markdown", "render_operators_report",
           "representative_point", "write_multi_design", "write_operators_report"]
