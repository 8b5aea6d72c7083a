"""The writer of a reproduction run (the report stage of :data:`~retrofit_control.workflows.reproduce.STUDY`):
``report.md`` (claims with verdicts, tables, figures, regularization, warnings), ``results.json``,
``results.csv`` and the figures.

:func:`render_report`, :func:`results_json` and :func:`results_csv` are pure text from the plain results of
:func:`retrofit_control.workflows.reproduce.run_experiments`; :func:`write_reproduction` writes them and the
figures (:func:`retrofit_control.reporting.figures.write_all`) into a folder.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import asdict
from pathlib import Path

from retrofit_control.workflows.reproduce.config import PAPER_MODELS, SweepConfig
from retrofit_control.workflows.results import CSV_COLUMNS, performance_table, to_jsonable

#: Short readable names of the claims (for one-line summaries); unknown ids fall back to the id in words.
CLAIM_NAMES = {
    "retrofit_stable": "retrofit always stable",
    "bounds": "Theorem 3.2 bounds hold",
    "simple_unstable_fig4": "simple controller unstable in Fig. 4",
    "simple_unstable_most": "simple controller unstable without a model",
    "bt2_comparable_below_4": "2-dim model comparable for k_c ≲ 4",
    "bt8_comparable_all": "8-dim model comparable for all k_c",
    "retrofit_better_than_none": "retrofit better than no control",
    "bt8_error_30pct": "8-dim model error > 30 % at k_c = 10",
    "error_decreases_with_order": "modeling error falls with the order",
    "error_increases_with_kc": "modeling error grows with k_c",
    "zcheck_grows_with_kc": "ž grows with k_c",
    "identified_retrofit_stable": "retrofit stable on identified models",
    "identified_approaches_bt": "identified models match balanced truncation",
    "identified_simple_unstable_stress": "simple controller unstable in stress cases",
    "identified_grounding_fixed": "momentum constraint removes grounding",
}


def claim_name(claim_id: str) -> str:
    """A short readable name of a claim, e.g. ``"retrofit always stable"`` for ``"retrofit_stable"``.

    Parameters
    ----------
    claim_id : str
        The ``id`` of a claim row.

    Returns
    -------
    str
    """
    return CLAIM_NAMES.get(claim_id, claim_id.replace("_", " "))


def verdict_word(holds) -> str:
    """``"holds"``, ``"does not hold"`` or ``"not judged"`` for a claim's ``holds`` value.

    Parameters
    ----------
    holds : bool or None
        The verdict.

    Returns
    -------
    str
    """
    return "holds" if holds is True else ("does not hold" if holds is False else "not judged")


def is_paper_grid(results: dict) -> bool:
    """Did the run use the full grids of the paper (``retrofit reproduce`` without ``--quick``)?

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.

    Returns
    -------
    bool
        False for ``--quick`` or any reduced :class:`~retrofit_control.workflows.reproduce.config.SweepConfig`:
        its claim verdicts judge that grid, not the paper's.
    """
    full = {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(SweepConfig()).items()}
    cfg = results.get("config") or {}
    topology = ("identification", "subsystem_edges", "environment")  # what the network is, not the grid
    return all(cfg.get(k) == v for k, v in full.items() if k not in topology)


def summary_line(results: dict) -> str:
    """The verdicts in one line with readable claim names, marked when the grid is not the paper's.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.

    Returns
    -------
    str
        E.g. ``"claims (quick grid, not the paper's verdicts): retrofit always stable: holds; …"``.
    """
    ident = results.get("identification") or {}
    claims = results["claims"] + ident.get("claims", [])
    head = "claims" if is_paper_grid(results) else "claims (quick grid, not the paper's verdicts)"
    return f"{head}: " + "; ".join(f"{claim_name(c['id'])}: {verdict_word(c['holds'])}" for c in claims)


#: The figures of ``retrofit reproduce`` (file stems).
_REPRODUCE_FIGURES = (
    *(f"fig4{x}" for x in "abc"),
    "fig7",
    "fig8",
    "fig8_extra",
    *(f"fig9{x}" for x in "abc"),
    "fig_dc",
    "identification_record_length",
    "identification_order",
    "identification_stress",
)
#: Every file ``retrofit reproduce`` may write into its output folder: an existing folder may hold only
#: these (it is replaced whole by :func:`retrofit_control.files.atomic.staged_directory`).  The PDFs are
#: written with ``--pdf`` only, and stay on the list so that a folder from a run with PDFs (or from an older
#: version, which always wrote them) can be replaced.
REPRODUCE_FILES = (
    "results.json",
    "results.csv",
    "report.md",
    *(f"{f}.{ext}" for f in _REPRODUCE_FIGURES for ext in ("png", "pdf")),  # PNG and its PDF (plotting.VECTOR_FORMATS)
)


def _v(x, fmt: str = "{:.4g}") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    return fmt.format(x)


def _verdict(h) -> str:
    return "**holds**" if h is True else ("**does not hold**" if h is False else "not judged (points missing)")


def _cell(s: str) -> str:
    return str(s).replace("|", "\\|")


def claims_table(claims: list[dict]) -> str:
    """Markdown table of the claims (Sections 2.3 and 4) with rule, verdict and evidence.

    Parameters
    ----------
    claims : list of dict
        Rows of :func:`~retrofit_control.workflows.reproduce.claims.judge_claims`.

    Returns
    -------
    str
    """
    lines = ["| # | claim (paper) | source | rule | verdict | evidence |", "|---|---|---|---|---|---|"]
    for i, c in enumerate(claims, 1):
        lines.append(
            f"| {i} | {_cell(c['claim'])} | {c['source']} | {_cell(c['rule'])} | {_verdict(c['holds'])} | "
            f"{_cell(c['evidence'])} |"
        )
    return "\n".join(lines)


def _sensitivity_section(rows: list[dict]) -> list[str]:
    if not rows:
        return []
    out = [
        "## Regularization sensitivity (no model)",
        "",
        "The H∞ plant of the paper is singular (noiseless measurement, an integrator that z cannot see); the",
        "design adds measurement noise ε_n·n and a state penalty ε_x·x (here ε_n = ε_x = ε). The table shows",
        "how ε changes J_α and, in particular, the stability of the simple controller u = K̂(y, w) (Fig. 4).",
        "",
        "| ε | α | k_c | J_α | retrofit ‖T_zd‖∞ | simple stable | simple ‖T_zd‖∞ | simple max Re λ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in sorted(rows, key=lambda r: (-r["alpha"], r["eps"], r["kc"])):
        if r.get("error"):
            out.append(f"| {r['eps']:g} | {r['alpha']:g} | {r['kc']:g} | design failed | — | — | — | — |")
            continue
        out.append(
            f"| {r['eps']:g} | {r['alpha']:g} | {r['kc']:g} | {_v(r['j_alpha'])} | {_v(r['retrofit_hinf'])} | "
            f"{_v(r['simple_stable'])} | {_v(r['simple_hinf'])} | {_v(r['simple_max_real'], '{:.3g}')} |"
        )
    out.append("")
    for a in sorted({r["alpha"] for r in rows}, reverse=True):
        rs = [r for r in rows if r["alpha"] == a]
        failed = sorted({r["eps"] for r in rs if r.get("error")})
        rs = [r for r in rs if not r.get("error")]
        if failed:
            out.append(
                f"* α = {a:g}: the H∞ design **failed** at ε ∈ {{{', '.join(f'{e:g}' for e in failed)}}} "
                "(no γ accepted by the verified iteration; see the `error` rows of results.json)."
            )
            for e in failed:
                dg = next(r.get("diagnosis") for r in rows if r["alpha"] == a and r["eps"] == e)
                if dg and "closed_loop_spectral_abscissa" in dg:
                    out.append(
                        f"  Diagnosis at ε = {e:g}: SB10FD at γ = {dg['gamma']:g} does return a controller, whose "
                        f"regularized closed loop has its slowest pole at Re λ = {dg['closed_loop_spectral_abscissa']:.3g}"
                        f" (the core's stability margin is {dg['stability_margin']:.3g}); every γ was rejected by the "
                        "verification (stability, then closed-loop norm ≤ γ)."
                    )
        unstable = sorted({(r["eps"], r["kc"]) for r in rs if not r["simple_stable"]})
        stable_eps = sorted({r["eps"] for r in rs if all(x["simple_stable"] for x in rs if x["eps"] == r["eps"])})
        if unstable:
            txt = ", ".join(f"ε = {e:g} at k_c = {k:g}" for e, k in unstable)
            out.append(
                f"* α = {a:g}: the simple controller is **unstable** for {txt}; stable for every k_c at ε ∈ "
                f"{{{', '.join(f'{e:g}' for e in stable_eps) or '—'}}}."
            )
        else:
            out.append(f"* α = {a:g}: the simple controller is stable at every tested ε and k_c.")
        out.append(f"  The retrofit controller is stable in every case: {all(r['retrofit_stable'] for r in rs)}.")
        ratios = [r["simple_max_real"] / r["eps"] for r in rs if r["simple_stable"] and r["simple_max_real"] is not None]
        if ratios:
            out.append(
                f"  The simple loop's slowest z-visible mode has Re λ / ε between {min(ratios):.2g} and {max(ratios):.2g}: "
                "its stability margin is created by the regularization and shrinks in proportion to ε."
            )
    out.append("")
    return out


def _dc_section(results: dict) -> list[str]:
    dc = results.get("dc") or []
    if not dc:
        return []
    chk = results["dc_check"]
    out = [
        "## Steady state: truncated models ground the environment",
        "",
        "The true environment conserves momentum (1ᵀḠ(0) = 0); balanced truncation does not keep that, so",
        'G⁺ = G closed with Ḡ_apx is "grounded", and with cheap control (α = 0.01) the H∞ controller pushes',
        "steady force into the fictitious ground. At ω = 0 the upstream part is at rest (ẑ(0) = 0) and the",
        "whole real network drifts at the common speed (Σd + Σu(0))/ΣD_i, so ž(0) = z(0) and",
        "",
        "    ‖ž(0)‖ = √6 / ΣD_i · |Σd + Σu(0)|     (ΣD_i over all 36 nodes = "
        f"{dc[0]['sum_D']:g}; unit constant d in one channel)",
        "",
        f"Formula check over {chk['cases']} (k_c, model, d-channel) cases: "
        f"{'**confirmed**' if chk['holds'] else '**refuted**'} (largest relative deviation "
        f"{chk['max_abs_error']:.2e}, tolerance {chk['rtol']:g}).",
        "The DC-matched (singular-perturbation) models keep 1ᵀḠ_apx(0) = 0, the controller then cancels the",
        "net steady force (Σd + Σu(0) ≈ 0), and the ω = 0 peak of ž disappears (figure `fig_dc.png`; with",
        "these models ž rolls off only below about 1e-3 rad/s, a slow closed-loop mode not analysed further here).",
        "",
        "| k_c | model | ‖ž(0)‖ per d channel | formula | max abs 1ᵀḠ_apx(0) | ‖ẑ(0)‖ | γ̌⁺ | ‖T_zd‖∞ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in dc:
        z0 = ", ".join(f"{x:.4g}" for x in r["zcheck0_norm"])
        fo = ", ".join(f"{x:.4g}" for x in r["formula"])
        out.append(
            f"| {r['kc']:g} | {r['model']} | {z0} | {fo} | {r['model_momentum']:.3g} | {r['zhat0_sigma_max']:.2g} | "
            f"{_v(r['gamma_check'])} | {_v(r['hinf'])} |"
        )
    out += ["", "![DC effect](fig_dc.png)", ""]
    return out


def _error_section(rows: list[dict]) -> list[str]:
    models = list(dict.fromkeys(r["model"] for r in rows))
    kcs = sorted({r["kc"] for r in rows})
    out = [
        "## Modeling errors (Fig. 7)",
        "",
        "‖Ḡ − Ḡ_apx‖∞ (relative to ‖Ḡ‖∞ in parentheses); bt = balanced truncation (SLICOT AB09AD, D kept),",
        "dc = DC-matched singular-perturbation reduction (SLICOT AB09ND).",
        "",
        "| k_c | ‖Ḡ‖∞ | " + " | ".join(models) + " |",
        "|---|---|" + "---|" * len(models),
    ]
    for kc in kcs:
        rr = {r["model"]: r for r in rows if r["kc"] == kc}
        first = next(iter(rr.values()))
        cells = [f"{rr[m]['hinf']:.4g} ({rr[m]['relative']:.0%})" for m in models]
        out.append(f"| {kc:g} | {first['environment_hinf']:.4g} | " + " | ".join(cells) + " |")
    out += ["", "![Fig. 7](fig7.png)", ""]
    return out


def _perf_section(perf: list[dict]) -> list[str]:
    out = [
        "## Performance (Fig. 8)",
        "",
        "design γ: the verified closed-loop norm of the regularized H∞ design; J_α: eq. (Jalp) without",
        "regularization; ‖T_zd‖∞, γ̂⁺, γ̌⁺: Theorem 3.2 for the retrofit controller; simple: u = K̂(y, w)",
        "(eq. worec), '—' when unstable; bounds: eq. (Tul2) holds.",
        "",
        "![Fig. 8](fig8.png)",
        "",
    ]
    if any(r["model"] not in PAPER_MODELS for r in perf):
        out += ["Extra models:", "", "![Fig. 8, extra models](fig8_extra.png)", ""]
    out += [
        "| α | model | k_c | design γ | J_α | no control | ‖T_zd‖∞ | γ̂⁺ | γ̌⁺ | bounds | simple |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in perf:
        rt = r["retrofit"]
        if r.get("error"):
            out.append(f"| {r['alpha']:g} | {r['model']} | {r['kc']:g} | failed: {_cell(r['error'])} |" + " |" * 7)
            continue
        simple = _v(r["simple"]["hinf"]) if r["simple"]["stable"] else "unstable"
        hinf = _v(rt["hinf"]) if rt["stable"] else "unstable"
        out.append(
            f"| {r['alpha']:g} | {r['model']} | {r['kc']:g} | {_v(r['design_gamma'])} | {_v(r['j_alpha'])} | "
            f"{_v(r['no_control_hinf'])} | {hinf} | {_v(rt['gamma_hat'])} | {_v(rt['gamma_check'])} | "
            f"{_v(rt['bounds_hold'])} | {simple} |"
        )
    out.append("")
    return out


def network_description(config: dict) -> list[str]:
    """The lines of the report that describe the run's network (Section 2.3; the paper's Fig. 3 is missing).

    Parameters
    ----------
    config : dict
        ``results["config"]`` of a run (``subsystem_edges`` and ``environment``; absent: topology A on the grid).

    Returns
    -------
    list of str
    """
    from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES
    from retrofit_control.model.topologies import edges_string, validate_subsystem_edges

    paper = validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES)
    edges = validate_subsystem_edges(config.get("subsystem_edges") or paper)
    env = config.get("environment") or "grid"
    which = "topology A, the reconstruction's guess" if edges == paper else "not the reconstruction's topology A"
    env_text = (
        "a 5×6 grid of nodes 7..36, links 1-7, 6-13, 5-19"
        if env == "grid"
        else f"the random geometric graph {env} (30 nodes 7..36, its three left-most nodes linked to 1, 6, 5)"
    )
    return [
        "Network (the paper's Fig. 3 is missing; reconstructed from its text): subsystem nodes 1..6 with edges",
        f"{edges_string(edges)} ({which}), environment {env_text} of weight k_c; M = 1, D = 0.2,",
        "K = 5; u at 2, 3, 4; d at 1, 2, 3; y = (θ, θ̇) at 2, 3, 4; z = θ̇ at 1..6; w = θ and v at 1, 5, 6.",
    ]


def render_report(results: dict, figures: list[str], command: str = "retrofit reproduce") -> str:
    """The Markdown report of a run (claims, tables, figures, regularization, warnings).

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.
    figures : list of str
        The figure files written beside the report: the PNGs are embedded, every file is listed (a PDF copy
        after its PNG).
    command : str
        The command line shown at the top.

    Returns
    -------
    str
    """
    pngs = [f for f in figures if f.lower().endswith(".png")]
    others = [f for f in figures if not f.lower().endswith(".png")]
    companions = {f: [g for g in others if g.rsplit(".", 1)[0] == f[:-4]] for f in pngs}
    listed = {g for gs in companions.values() for g in gs}
    files = [f for f in others if f not in listed] + [g for f in pngs for g in (f, *companions[f])]
    perf = results["performance"]
    reg = results["regularization"]
    tm = results["timing"]
    cfg = results["config"]
    lines = [
        "# Reproduction of *Retrofit Control with Approximate Environment Modeling* (Sections 2.3 and 4)",
        "",
        f"Command: `{command}`  ",
        f"Sweep: k_c ∈ {{{', '.join(f'{k:g}' for k in cfg['kcs'])}}}, α ∈ {{{', '.join(f'{a:g}' for a in cfg['alphas'])}}}, "
        f"models {', '.join(cfg['models'])}; {tm['points']} points in {tm['total_seconds']:.1f} s with {tm['jobs']} job(s).",
        "",
        *network_description(cfg),
        "",
        "## Regularization used",
        "",
        f"Every H∞ design (eq. Jalp, SLICOT SB10FD in a verified γ iteration) uses ε_n = {reg['eps_n']:g} "
        f"(measurement noise on ŷ, ŵ) and ε_x = {reg['eps_x']:g} (state penalty). J_α is reported without",
        "regularization. The sensitivity table below shows what changes with ε.",
        "",
        "## Claims",
        "",
    ]
    if not is_paper_grid(results):
        lines += [
            "> **Quick grid, not the paper's verdicts.** This run used a reduced grid "
            f"(k_c ∈ {{{', '.join(f'{k:g}' for k in cfg['kcs'])}}}); the verdicts below judge that grid and can "
            "differ from those of the full sweep (`retrofit reproduce` without `--quick`).",
            "",
        ]
    lines += [
        "Each observation of Sections 2.3 and 4 is judged from the numbers of this run by the rule stated;",
        "nothing was tuned to make a claim hold.",
        "",
        claims_table(results["claims"]),
        "",
    ]
    ident = results.get("identification")
    if ident and ident.get("claims"):
        lines += [
            "Identification study (claims of this package's study, not of the paper; section *Environment models "
            "from data* below):",
            "",
            claims_table(ident["claims"]),
            "",
        ]
    lines += _sensitivity_section(results.get("sensitivity") or [])
    lines += [
        "## Impulse responses (Figs. 4 and 9)",
        "",
        "Unit impulse at d₁ (node 1), α = 0.2. Top: z with the retrofit controller (blue), no control (red),",
        "simple controller (magenta dotted, cut off when it diverges); middle ẑ, bottom ž.",
        "",
    ]
    for f in pngs:
        if f.startswith(("fig4", "fig9")):
            lines.append(f"![{f}]({f})")
    lines.append("")
    lines += _perf_section(perf)
    lines += _error_section(results["modeling_error"])
    lines += _dc_section(results)
    if ident:
        from retrofit_control.reporting.identification_figures import identification_report_section

        lines += [identification_report_section(ident, [f for f in pngs if f.startswith("identification_")])]
    lines += ["## Warnings", ""]
    if results["warnings"]:
        lines.append(
            "Warnings recorded during the run (Hankel-singular-value ties make a truncated model sensitive to "
            "rounding at these k_c; numerical fallbacks are named):"
        )
        lines.append("")
        for w in results["warnings"]:
            lines.append(f"* {w['model']} at k_c = {', '.join(f'{k:g}' for k in w['kc'])}: {w['message']}")
    else:
        lines.append("None.")
    lines += ["", "## Files", "", "* " + "\n* ".join(["results.json", "results.csv", "report.md"] + files), ""]
    return "\n".join(lines)


def results_json(results: dict) -> str:
    """``results.json``: everything but the impulse responses, strict JSON (no NaN/Infinity).

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.

    Returns
    -------
    str
    """
    data = {k: v for k, v in results.items() if k != "responses"}
    return json.dumps(to_jsonable(data), indent=1, allow_nan=False, ensure_ascii=False) + "\n"


def results_csv(results: dict) -> str:
    """``results.csv``: one row per performance point (columns ``CSV_COLUMNS``; empty when unstable).

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.

    Returns
    -------
    str
    """
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(CSV_COLUMNS), lineterminator="\n")
    w.writeheader()
    for row in performance_table(results["performance"]):
        w.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return buf.getvalue()


def write_reproduction(results: dict, folder: str | Path, *, command: str = "retrofit reproduce", pdf: bool = False,
                       jobs: int = 1) -> list[str]:  # fmt: skip
    """Write a reproduction run into ``folder``: the figures, ``results.json``, ``results.csv``, ``report.md``.

    The writer named by the study (``report = "reproduce"``); ``retrofit reproduce`` calls it on the staging
    folder that replaces ``--out`` whole.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.reproduce.run_experiments`.
    folder : str or Path
        Target folder (exists).
    command : str
        The command line shown at the top of ``report.md``.
    pdf : bool
        Also write every figure as PDF (``--pdf``); default PNG only.
    jobs : int
        Processes drawing the figures at once (:func:`retrofit_control.reporting.figures.write_all`).

    Returns
    -------
    list of str
        Every file written (figures first, then ``results.json``, ``results.csv``, ``report.md``).
    """
    from retrofit_control.files.atomic import atomic_write_text
    from retrofit_control.reporting import figures
    from retrofit_control.reporting.plotting import VECTOR_FORMATS, companion_files

    folder = Path(folder)
    pngs = figures.write_all(results, folder, pdf=pdf, jobs=jobs)
    drawn = companion_files(pngs, VECTOR_FORMATS if pdf else ())
    atomic_write_text(folder / "results.json", results_json(results))
    atomic_write_text(folder / "results.csv", results_csv(results))
    atomic_write_text(folder / "report.md", render_report(results, drawn, command))
    return [*drawn, "results.json", "results.csv", "report.md"]
