"""Figures of the topology study (``retrofit topologies``): the claims' shares, the joint set, the graphs.

* ``topologies_shares.png`` — per environment family, the share of graphs for which each study claim
  holds (claim 3 over every graph; the others among the first-pass survivors, and estimated over all);
* ``topologies_joint.png`` — the joint set: how many judged graphs satisfy each combination of the six
  study claims (primary environment), the all-six combination marked;
* ``topologies_margin.png`` — the simple loop's largest real part at k_c = 1, 4, 10 over every graph
  (first pass), against the regularization scale ε (the margin can be the regularization's);
* ``topologies_graphs.png`` — the chosen candidate next to topology A (subsystem nodes, ports, links).
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import networkx as nx
import numpy as np

from retrofit_control.reporting.plotting import plt, save_figure

_SHORT = {
    "simple_unstable_fig4": "3",
    "simple_unstable_most": "4",
    "bt2_comparable_below_4": "5",
    "bt8_comparable_all": "6",
    "retrofit_better_than_none": "7",
    "zcheck_grows_with_kc": "11",
}


def shares_figure(study: dict, folder: Path) -> str:
    """Bar chart of each study claim's share, per environment family.

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.topologies.run_topology_study`.
    folder : Path
        Target folder.
    """
    claims = study["claims"]["study"]
    envs = study["config"]["environments"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    width = 0.8 / max(1, len(envs))
    x = np.arange(len(claims))
    for k, e in enumerate(envs):
        sh = study["shares"][e]
        surv = [sh[c]["survivors"]["share"] if c != "simple_unstable_fig4" else 1.0 for c in claims]  # 3: the filter
        est = [sh[c]["estimated_share"] if c != "simple_unstable_fig4" else sh[c]["first_pass"]["share"] for c in claims]
        axes[0].bar(x + k * width, [np.nan if v is None else v for v in est], width, label=e)
        axes[1].bar(x + k * width, [np.nan if v is None else v for v in surv], width, label=e)
    for ax, title in zip(axes, ("over all graphs (claim 3 exact; others estimated)", "among graphs that pass claim 3")):
        ax.set_xticks(x + width * (len(envs) - 1) / 2, [f"claim {_SHORT[c]}" for c in claims])
        ax.set_title(title, fontsize=10)
        ax.set_ylim(0, 1.05)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("share of graphs where the claim holds")
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Study claims over {study['n_graphs']} subsystem graphs", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, folder, "topologies_shares.png")


def joint_figure(study: dict, folder: Path) -> str:
    """The joint set: counts of the combinations of study claims held, over the judged graphs (primary env).

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.topologies.run_topology_study`.
    folder : Path
        Target folder.
    """
    claims = study["claims"]["study"]
    env = study["config"]["environments"][0]
    combos = Counter()
    for g in study["graphs"]:
        main = (g["full"].get(env) or {}).get("main")
        if main:
            combos[tuple(bool(main.get(c)) for c in claims)] += 1
    items = sorted(combos.items(), key=lambda kv: (-sum(kv[0]), -kv[1]))[:20]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(max(6, 0.45 * len(items) + 2), 5.2), sharex=True,
                                   gridspec_kw={"height_ratios": [2, 1.3]})
    xs = np.arange(len(items))
    colors = ["tab:green" if all(c) else "tab:blue" for c, _ in items]
    ax1.bar(xs, [n for _, n in items], color=colors)
    for xi, (_, n) in zip(xs, items):
        ax1.text(xi, n, str(n), ha="center", va="bottom", fontsize=7)
    ax1.set_ylabel("judged graphs")
    ax1.set_title(f"Which study claims hold together ({env}; green: all six)", fontsize=10)
    for xi, (combo, _) in zip(xs, items):
        for yi, on in enumerate(combo):
            ax2.plot(xi, yi, "o", color="black" if on else "lightgray", ms=6)
    ax2.set_yticks(range(len(claims)), [f"claim {_SHORT[c]}" for c in claims], fontsize=8)
    ax2.set_xticks([])
    ax2.invert_yaxis()
    fig.tight_layout()
    return save_figure(fig, folder, "topologies_joint.png")


def margin_figure(study: dict, folder: Path) -> str:
    """Histogram of the simple loop's largest real part (first pass, k_c = 1, 4, 10) per environment family.

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.topologies.run_topology_study`.
    folder : Path
        Target folder.
    """
    envs = study["config"]["environments"]
    eps = study["config"]["eps"]
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for e in envs:
        vals = [
            max(v for v in g["first_pass"]["main"][e]["max_real"] if v is not None)
            for g in study["graphs"]
            if g["first_pass"]["main"][e]["max_real"]
        ]
        vals = np.asarray(vals) / eps
        edges = np.concatenate([-np.logspace(3, 0, 25), np.linspace(-1, 1, 41)[1:-1], np.logspace(0, 3, 25)])
        ax.hist(np.clip(vals, -999, 999), bins=edges, histtype="step", label=e)
    ax.set_xscale("symlog", linthresh=1.0)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("worst max Re λ of the simple loop over k_c = 1, 4, 10, in units of ε (symlog)")
    ax.set_ylabel("graphs")
    ax.set_title(f"Simple loop margins (ε = {eps:g}); right of 0: unstable at some k_c", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, folder, "topologies_margin.png")


def _draw(ax, edges: str, title: str) -> None:
    g = nx.Graph()
    g.add_nodes_from(range(1, 7))
    g.add_edges_from(tuple(int(v) for v in e.split("-")) for e in edges.split(","))
    angle = {k: np.pi / 2 - 2 * np.pi * (k - 1) / 6 for k in range(1, 7)}
    pos = {k: (np.cos(a), np.sin(a)) for k, a in angle.items()}
    colors = ["tab:orange" if n in (1, 5, 6) else "tab:blue" for n in g.nodes]
    nx.draw_networkx(g, pos, ax=ax, node_color=colors, font_color="white", node_size=420)
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()


def graphs_figure(study: dict, folder: Path) -> str:
    """The candidate subsystem graph next to topology A (orange: nodes 1, 5, 6 linked to the environment).

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.topologies.run_topology_study`.
    folder : Path
        Target folder.
    """
    fig, axes = plt.subplots(1, 2, figsize=(8, 4))
    _draw(axes[0], study["topology_a"], f"topology A\n{study['topology_a']}")
    _draw(axes[1], study["candidate"], f"candidate\n{study['candidate']}")
    fig.suptitle("Subsystem graphs (u at 2, 3, 4; d at 1, 2, 3; y at 2, 3, 4; links at 1, 5, 6)", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, folder, "topologies_graphs.png")


def topologies_figures(study: dict, folder: Path) -> list[str]:
    """Every figure of the study into ``folder``; returns the PNG names.

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.topologies.run_topology_study`.
    folder : Path
        Target folder.
    """
    folder = Path(folder)
    return [shares_figure(study, folder), joint_figure(study, folder), margin_figure(study, folder),
            graphs_figure(study, folder)]


#: The figure files of the study (PNG names).
TOPOLOGIES_FIGURES = ("topologies_shares.png", "topologies_joint.png", "topologies_margin.png", "topologies_graphs.png")

__all__ = [
    "TOPOLOGIES_FIGURES",
    "graphs_figure",
    "joint_figure",
    "margin_figure",
    "shares_figure",
    "topologies_figures",
]
