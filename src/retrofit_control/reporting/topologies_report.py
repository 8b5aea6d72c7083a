"""The report and tables of the topology study (``retrofit topologies``): ``report.md``, ``topologies.json``,
``topologies.csv``.

The report answers the study's question — which subsystem graphs (the paper's Fig. 3 is missing) make the
paper's topology-dependent claims (3–7 and 11) true — from the numbers of
:func:`retrofit_control.workflows.topologies.run_topology_study`: the share of graphs for which each claim
holds, the joint set, whether any graph makes all eleven claims hold, which claims never hold together,
the robustness to the regularization ε, and the chosen candidate's reproduction next to topology A's.
"""

from __future__ import annotations

import csv
import io
import json

from retrofit_control.reporting.report import claim_name, claims_table
from retrofit_control.workflows.results import to_jsonable

#: The fixed files of ``retrofit topologies`` (figures and the two reproduction folders come beside them).
TOPOLOGIES_FILES = ("topologies.json", "topologies.csv", "report.md")
#: The reproduction folders of the candidate and of topology A.
TOPOLOGIES_DIRS = ("candidate", "topology_a")
#: Every top-level file ``retrofit topologies`` may write (patterns with ``*``): an existing ``--out`` may hold
#: only these and the folders of :data:`TOPOLOGIES_DIRS`.
TOPOLOGIES_OWNED = (*TOPOLOGIES_FILES, "topologies_*.png", "topologies_*.pdf")


def _pct(x) -> str:
    return "—" if x is None else f"{100 * x:.1f} %"


def _frac(d: dict) -> str:
    return "—" if not d or not d.get("of") else f"{d['holds']}/{d['of']} ({_pct(d['share'])})"


def _num(study: dict, cid: str) -> int:
    return study["claims"]["numbers"][cid]


def _yes(h) -> str:
    return "yes" if h is True else ("no" if h is False else "—")


def topologies_json(study: dict) -> str:
    """``topologies.json``: the whole study, strict JSON.

    Parameters
    ----------
    study : dict
        From :func:`~retrofit_control.workflows.topologies.run_topology_study`.
    """
    return json.dumps(to_jsonable(study), indent=None, separators=(",", ":"), allow_nan=False, ensure_ascii=False) + "\n"


def topologies_csv(study: dict) -> str:
    """``topologies.csv``: one row per subsystem graph (first pass per environment and ε, study claims).

    Columns: ``edges``, ``n_edges``, ``design_gamma``, then per environment ``E``: ``E:fig4`` (claim 3 at the
    study's ε), ``E:max_real_kc1`` / ``kc4`` / ``kc10`` (the simple loop), ``E:fig4@ε`` per robustness ε,
    ``E:<claim id>`` per study claim (empty where not judged) and ``E:held`` (how many hold).

    Parameters
    ----------
    study : dict
        From :func:`~retrofit_control.workflows.topologies.run_topology_study`.
    """
    envs = study["config"]["environments"]
    claims = study["claims"]["study"]
    reps = [f"{e:g}" for e in study["config"]["robust_eps"]]
    cols = ["edges", "n_edges", "design_gamma"]
    for e in envs:
        cols += [f"{e}:fig4", f"{e}:max_real_kc1", f"{e}:max_real_kc4", f"{e}:max_real_kc10"]
        cols += [f"{e}:fig4@{r}" for r in reps]
        cols += [f"{e}:{c}" for c in claims] + [f"{e}:held"]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()

    def cell(v):
        return "" if v is None else (int(v) if isinstance(v, bool) else v)

    for g in study["graphs"]:
        row = {"edges": g["edges"], "n_edges": g["n_edges"], "design_gamma": cell(g["design_gamma"])}
        for e in envs:
            fp = g["first_pass"]["main"][e]
            row[f"{e}:fig4"] = cell(fp["holds"])
            mr = list(fp["max_real"]) + [None] * (3 - len(fp["max_real"]))
            for k, v in zip(("kc1", "kc4", "kc10"), mr):
                row[f"{e}:max_real_{k}"] = cell(v)
            for r in reps:
                row[f"{e}:fig4@{r}"] = cell(((g["first_pass"].get(r) or {}).get(e) or {}).get("holds"))
            main = (g["full"].get(e) or {}).get("main")
            for c in claims:
                row[f"{e}:{c}"] = cell(main.get(c)) if main else ""
            row[f"{e}:held"] = sum(main.get(c) is True for c in claims) if main else ""
        w.writerow(row)
    return buf.getvalue()


def _shares_table(study: dict) -> list[str]:
    envs = study["config"]["environments"]
    head = "| claim | " + " | ".join(f"{e}: among survivors | {e}: over all graphs" for e in envs) + " |"
    lines = [head, "|---|" + "---|---|" * len(envs)]
    for c in study["claims"]["study"]:
        cells = []
        for e in envs:
            sh = study["shares"][e][c]
            if c == "simple_unstable_fig4":
                cells += ["(the first-pass filter)", f"{_frac(sh['first_pass'])} exact"]
            else:
                cells += [_frac(sh["survivors"]), f"≈ {_pct(sh['estimated_share'])}"]
        lines.append(f"| {_num(study, c)}. {claim_name(c)} | " + " | ".join(cells) + " |")
    return lines


def _robust_lines(study: dict) -> list[str]:
    envs = study["config"]["environments"]
    eps = study["config"]["eps"]
    reps = study["config"]["robust_eps"]
    lines = [f"Claim 3 at ε = {eps:g} and again at ε = {', '.join(f'{e:g}' for e in reps)} (first pass repeated):", ""]
    for e in envs:
        r = study["shares"][e]["simple_unstable_fig4"]["robust"]
        lines.append(f"* {e}: {r['holds_at_every_eps']} of the {r['of']} graphs that pass at ε = {eps:g} pass at every ε.")
    prim = envs[0]
    rows = [g for g in study["graphs"] if len(g["full"].get(prim) or {}) > 1]
    if rows:
        claims = study["claims"]["study"]
        lines += [
            "",
            f"The best candidates' study claims at each ε ({prim}; claims held of {len(claims)}):",
            "",
            "| graph | " + " | ".join(f"ε = {x:g}" for x in (eps, *reps)) + " | claims failing at some ε |",
            "|---|" + "---|" * (len(reps) + 2),
        ]
        for g in sorted(rows, key=lambda g: study["ranking"].index(g["edges"]) if g["edges"] in study["ranking"] else 99):
            f = g["full"][prim]
            vals = [f.get("main")] + [f.get(f"{x:g}") for x in reps]
            held = ["—" if v is None else str(sum(v.get(c) is True for c in claims)) for v in vals]
            flips = [
                str(_num(study, c))
                for c in claims
                if len({v.get(c) for v in vals if v is not None}) > 1
            ]
            tag = {study["topology_a"]: " (A)", study["candidate"]: " (candidate)"}.get(g["edges"], "")
            lines.append(f"| `{g['edges']}`{tag} | " + " | ".join(held) + f" | {', '.join(flips) or 'none'} |")
    return lines


def _answer(study: dict) -> list[str]:
    envs = study["config"]["environments"]
    claims = study["claims"]["study"]
    lines = []
    for e in envs:
        j = study["joint"][e]
        a11 = study["all_eleven"][e]
        cf = study["conflicts"][e]
        exact = "" if j["exact"] else f" (among the {j['survivors_judged']} survivors judged, a seeded sample)"
        lines.append(
            f"* **{e}**: {study['survivors'][e]} of {study['n_graphs']} graphs pass claim 3; all six study claims "
            f"hold for {j['count']} graph(s){exact}; at most {cf['max_study_claims_held']} of the six hold on any "
            f"of the {cf['judged']} judged graphs."
        )
        env_claims = ", ".join(
            f"{_num(study, c)} {_yes(h)}" for c, h in a11["environment_claims"].items()
        )
        lines.append(
            f"  Environment-only claims 8–10 (Fig. 7; the same for every subsystem graph): {env_claims}. "
            + (
                f"**All eleven claims hold for {len(a11['graphs'])} graph(s)**: "
                + ", ".join(f"`{g}`" for g in a11["graphs"][:10])
                if a11["graphs"]
                else "**No graph makes all eleven claims hold** in this environment."
            )
        )
        nt = cf["never_together"]
        if nt:
            lines.append(
                "  Claims that each hold on some judged graph but never together: "
                + "; ".join(
                    f"{_num(study, p['a'])} & {_num(study, p['b'])} ({p['a_holds']} and {p['b_holds']} of "
                    f"{p['judged']} graphs, 0 both)"
                    for p in nt
                )
                + "."
            )
        ba = cf.get("by_alpha") or {}
        if ba:
            lines.append(
                f"  Each claim by its rule on one α's points alone (of {cf['judged']} judged graphs): "
                + "; ".join(
                    f"{_num(study, c)}: " + ", ".join(f"α = {a} {ba[a][c]}" for a in ba)
                    for c in claims if c != "simple_unstable_fig4"
                )
                + "."
            )
        mp = cf.get("model_points") or {}
        parts = []
        for label, text in (("pass_claim_3", "graphs that pass claim 3"), ("fail_claim_3", "the other judged graphs")):
            for a, cnt in (mp.get(label) or {}).items():
                if cnt["points"]:
                    parts.append(
                        f"{text}, α = {a}: simple loop unstable at {cnt['simple_unstable']}/{cnt['points']}, "
                        f"retrofit within 10 % of γ̂⁺ at {cnt['retrofit_comparable']}, simple at {cnt['simple_comparable']}"
                    )
        if parts:
            lines.append("  The bt2 / bt8 points (claims 5 and 6 need both halves): " + "; ".join(parts) + ".")
        never = [c for c in claims if not any(
            (g["full"].get(e) or {}).get("main", {}).get(c) is True for g in study["graphs"]
        )]
        if never:
            lines.append(
                "  Claims that hold on none of the judged graphs: "
                + ", ".join(f"{_num(study, c)} ({claim_name(c)})" for c in never)
                + "."
            )
    return lines


def _side_by_side(a_claims: list[dict], c_claims: list[dict]) -> list[str]:
    lines = ["| # | claim | topology A | candidate |", "|---|---|---|---|"]
    for i, (a, c) in enumerate(zip(a_claims, c_claims), 1):
        lines.append(f"| {i} | {claim_name(a['id'])} | {_yes(a['holds'])} | {_yes(c['holds'])} |")
    return lines


def render_topologies_report(
    study: dict,
    figures: list[str],
    command: str,
    candidate: dict | None = None,
    topology_a: dict | None = None,
    reproduction_figures: dict | None = None,
) -> str:
    """The Markdown report of the topology study.

    Parameters
    ----------
    study : dict
        From :func:`~retrofit_control.workflows.topologies.run_topology_study`.
    figures : list of str
        The study's PNG files beside the report.
    command : str
        The command line shown at the top.
    candidate, topology_a : dict, optional
        The reproductions (:func:`~retrofit_control.workflows.reproduce.run_experiments`) of the candidate and
        of topology A, written in the sub-folders ``candidate/`` and ``topology_a/``.
    reproduction_figures : dict, optional
        Folder name → the PNG files of that reproduction.
    """
    cfg = study["config"]
    tm = study["timing"]
    envs = cfg["environments"]
    figs = reproduction_figures or {}
    lines = [
        "# Topology study: which subsystem graphs make the paper's claims true",
        "",
        f"Command: `{command}`  ",
        f"{study['n_graphs']} subsystem graphs "
        + ("(every connected labelled graph on nodes 1..6)" if cfg["sample"] is None else
           f"(a seeded sample of {cfg['sample']}, seed {cfg['seed']}, plus topology A)")
        + f"; environment families {', '.join(envs)} (primary: {envs[0]}); ε = {cfg['eps']:g}; "
        f"{tm['total_seconds']:.0f} s with {tm['jobs']} job(s).",
        "",
        "The paper's Fig. 3 (its 36-node network) is missing; topology A "
        f"(`{study['topology_a']}`) is the reconstruction's guess. The ports stay on the paper's labels: u at",
        "2, 3, 4; d at 1, 2, 3; y at 2, 3, 4; w, v at 1, 5, 6, linked to the environment. The claims that depend on",
        "the subsystem graph are 3–7 and 11 of the claims table; they are judged with the rules of `retrofit",
        "reproduce` on its quick grid (k_c ∈ {1, 4, 10}, α ∈ {0.2, 0.01}, models none, static, bt2, bt8).",
        "",
        "## How the study is staged",
        "",
        f"1. First pass, every graph ({tm['first_pass_seconds']:.0f} s, "
        f"{1000 * tm['first_pass_seconds'] * max(1, tm['jobs']) / max(1, tm['first_pass_graphs']):.0f} ms per graph "
        "and core): the no-model design (α = 0.2) and the simple loop at k_c = 1, 4, 10 in each environment → claim 3.",
        f"2. Full claims ({tm['full_runs']} runs, {tm['full_seconds']:.0f} s): on every graph that passes claim 3 "
        + ("" if cfg["max_secondary"] is None else f"(at most {cfg['max_secondary']} per secondary environment, seeded) ")
        + f"and on a seeded sample of {cfg['unconditional']} that fail (to estimate each claim's share over all graphs).",
        f"3. Robustness ({tm['robust_runs']} runs, {tm['robust_seconds']:.0f} s): the first pass again at "
        f"ε = {', '.join(f'{e:g}' for e in cfg['robust_eps'])} for every survivor, and the full claims there for the "
        f"{cfg['robust_top']} best candidates and topology A.",
        "",
        "## Answer",
        "",
        *_answer(study),
        "",
        "## Share of graphs for which each claim holds",
        "",
        "Claim 3 over every graph is exact (the first pass judges it everywhere). The other claims are judged on",
        "the survivors of claim 3 (exact where every survivor is judged) and on the sample of failures; their",
        "share over all graphs combines the two, weighted by the counts (an estimate).",
        "",
        *_shares_table(study),
        "",
    ]
    for f in figures:
        if f == "topologies_shares.png":
            lines += [f"![{f}]({f})", ""]
    lines += ["## The joint set", ""]
    for e in envs:
        j = study["joint"][e]
        shown = ", ".join(f"`{g}`" for g in j["graphs"][:15]) + (" …" if j["count"] > 15 else "")
        lines.append(f"* {e}: {j['count']} graph(s) satisfy all six study claims" + (f": {shown}" if j["count"] else "."))
    lines.append("")
    for f in figures:
        if f in ("topologies_joint.png", "topologies_margin.png"):
            lines += [f"![{f}]({f})", ""]
    lines += ["## Robustness to the regularization", "",
              "On topology A the simple loop's margin is the regularization's (max Re λ ≈ −0.77 ε), so a verdict",
              "that flips with ε says more about ε than about the network.", "", *_robust_lines(study), ""]
    lines += [
        "## The candidate",
        "",
        "Rule (smallest key wins): (1) most study claims held on the primary environment at the study's ε;",
        "(2) most held at the other ε (summed); (3) most held in the other environments (summed); (4) fewest",
        "edges; (5) the edge string, lexicographically.",
        "",
        f"Candidate: `{study['candidate']}`. Ranking (best first): "
        + ", ".join(f"`{g}`" for g in study["ranking"][:8]),
        "",
    ]
    for f in figures:
        if f == "topologies_graphs.png":
            lines += [f"![{f}]({f})", ""]
    if candidate is not None and topology_a is not None:
        grid = candidate["config"]["kcs"]
        lines += [
            f"Full reproduction of both (k_c ∈ {{{', '.join(f'{k:g}' for k in grid)}}}, {envs[0]}): "
            "`candidate/` and `topology_a/` hold each one's `report.md`, `results.json`, `results.csv` and figures.",
            "",
            *_side_by_side(topology_a["claims"], candidate["claims"]),
            "",
            "### Candidate's claims",
            "",
            claims_table(candidate["claims"]),
            "",
            "### Topology A's claims",
            "",
            claims_table(topology_a["claims"]),
            "",
            "### Fig. 4 and Fig. 8, side by side (topology A left, candidate right)",
            "",
        ]
        for stem in ("fig4a.png", "fig4b.png", "fig4c.png", "fig8.png"):
            if stem in figs.get("candidate", []) and stem in figs.get("topology_a", []):
                lines.append(f"![A {stem}](topology_a/{stem}) ![candidate {stem}](candidate/{stem})")
        lines.append("")
    lines += ["## Files", "", "* " + "\n* ".join([*TOPOLOGIES_FILES, *figures, "candidate/", "topology_a/"]), ""]
    return "\n".join(lines)


def write_topologies(study: dict, repro: dict, stage, *, command: str, quick: bool = False) -> list[str]:
    """The study's writer (:data:`~retrofit_control.workflows.topologies.STUDY`'s report): the figures,
    ``topologies.json``, ``topologies.csv``, ``report.md`` and the reproductions ``candidate/`` and
    ``topology_a/`` (each like ``retrofit reproduce``'s output), into ``stage``.

    Parameters
    ----------
    study : dict
        From :func:`~retrofit_control.workflows.topologies.run_topology_study`.
    repro : dict
        ``"candidate"`` and ``"topology_a"`` → their reproductions
        (:func:`~retrofit_control.workflows.reproduce.run_experiments`, on the primary environment).
    stage : pathlib.Path
        The staging folder (:func:`~retrofit_control.files.atomic.staged_directory`).
    command : str
        The command line shown at the top of the report.
    quick : bool
        The reproductions are ``retrofit reproduce --quick``'s grid (named in their reports' command).

    Returns
    -------
    list of str
        The study's figure files (PNG).
    """
    from retrofit_control.files.atomic import atomic_write_text
    from retrofit_control.reporting.plotting import companion_files
    from retrofit_control.reporting.report import write_reproduction
    from retrofit_control.reporting.topologies_figures import topologies_figures

    primary = study["config"]["environments"][0]
    names = topologies_figures(study, stage)
    rfigs = {}
    for name, res in repro.items():
        sub = stage / name
        sub.mkdir()
        sub_cmd = f"retrofit reproduce{' --quick' if quick else ''} --subsystem-edges {study[name]}"
        if primary != "grid":
            sub_cmd += f" --environment {primary}"
        sub_cmd += " (identification study skipped)"
        written = write_reproduction(res, sub, command=sub_cmd)  # PNG figures only (no --pdf)
        rfigs[name] = [f for f in written if f.endswith(".png")]
    atomic_write_text(stage / "topologies.json", topologies_json(study))
    atomic_write_text(stage / "topologies.csv", topologies_csv(study))
    atomic_write_text(
        stage / "report.md",
        render_topologies_report(study, companion_files(names), command, repro["candidate"], repro["topology_a"], rfigs),
    )
    return names


__all__ = ["TOPOLOGIES_DIRS", "TOPOLOGIES_FILES", "TOPOLOGIES_OWNED", "render_topologies_report", "topologies_csv",
           "topologies_json", "write_topologies"]
