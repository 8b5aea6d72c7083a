"""Figures of ``retrofit operators`` (PNG, matplotlib Agg), from the plain results of
:func:`~retrofit_control.workflows.operators.results.run_operators_study`."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from retrofit_control.reporting.operators_report import representative_point
from retrofit_control.reporting.plotting import plt, save_figure


def norms_figure(point: dict, folder: Path) -> str:
    """Heat maps of ‖T_{z_i d_j}‖∞ without control, with every retrofit controller, and their ratio.

    Parameters
    ----------
    point : dict
        One study point of :func:`~retrofit_control.workflows.operators.point.operators_point` (without ``error``).
    folder : pathlib.Path
        Output folder.

    Returns
    -------
    str
        The file name written.
    """
    names = point["operators"]
    none, full = np.array(point["retrofit"][0]["norms"]), np.array(point["retrofit"][-1]["norms"])
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8))
    for ax, M, title in ((axes[0], none, "no control"), (axes[1], full, "all retrofit controllers"),
                         (axes[2], full / none, "ratio (all / none)")):
        im = ax.imshow(M, cmap="viridis")
        ax.set_xticks(range(len(names)), [f"d {n}" for n in names], rotation=30)
        ax.set_yticks(range(len(names)), [f"z {n}" for n in names])
        for i in range(len(names)):
            for j in range(len(names)):
                ax.text(j, i, f"{M[i, j]:.2f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_title(title)
        fig.colorbar(im, ax=ax, shrink=0.8)
    t = point["task"]
    fig.suptitle(f"‖T_{{z_i d_j}}‖∞, N = {t['n_operators']}, k_c = {t['kc']:g}, α = {t['alpha']:g}, {t['model']}")
    fig.tight_layout()
    return save_figure(fig, folder, "operators_norms.png")


def performance_figure(point: dict, folder: Path) -> str:
    """Each operator's own ‖T_{z_i d_i}‖∞ and its ‖T_{z_i d}‖∞ against every disturbance: none, alone, together.

    Parameters
    ----------
    point : dict
        One study point of :func:`~retrofit_control.workflows.operators.point.operators_point` (without ``error``).
    folder : pathlib.Path
        Output folder.

    Returns
    -------
    str
        The file name written.
    """
    own = point["claim_c"]["own"]
    names = point["operators"]
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for ax, keys, title in ((axes[0], ("no_control", "alone", "together"), "own term ‖T_{z_i d_i}‖∞"),
                            (axes[1], ("row_no_control", "row_alone", "row_together"), "all disturbances ‖T_{z_i d}‖∞")):
        for k, (key, label) in enumerate(zip(keys, ("no control", "its controller alone", "all controllers"))):
            ax.bar(x + (k - 1) * 0.27, [o[key] or np.nan for o in own], 0.27, label=label)
        ax.set_xticks(x, names)
        ax.set_title(title)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, folder, "operators_performance.png")


def stability_figure(points: list[dict], folder: Path) -> str:
    """Fraction of stable subsets by subset size: retrofit against simple controllers, over all points.

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point` (failed ones skipped).
    folder : pathlib.Path
        Output folder.

    Returns
    -------
    str
        The file name written.
    """
    sizes = sorted({len(c["members"]) for p in points if not p.get("error") for c in p["retrofit"]})
    frac = {"retrofit": [], "simple": []}
    for kind in frac:
        for s in sizes:
            cs = [c for p in points if not p.get("error") for c in p[kind] if len(c["members"]) == s]
            frac[kind].append(np.mean([c["stable"] for c in cs]) if cs else np.nan)
    fig, ax = plt.subplots(figsize=(6, 3.6))
    x = np.arange(len(sizes))
    ax.bar(x - 0.2, frac["retrofit"], 0.4, label="retrofit K_i = K̂_i XR_i")
    ax.bar(x + 0.2, frac["simple"], 0.4, label="simple u_i = K̂_i(y_i, w_i)")
    ax.set_xticks(x, [str(s) for s in sizes])
    ax.set_xlabel("number of controllers in place")
    ax.set_ylabel("fraction of subsets stable")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, folder, "operators_stability.png")


def cross_figure(points: list[dict], folder: Path) -> str:
    """Cross terms ‖T_{z_j d_i}‖∞ with K_i against the network without control, by α.

    Parameters
    ----------
    points : list of dict
        The study points of :func:`~retrofit_control.workflows.operators.point.operators_point` (failed ones skipped).
    folder : pathlib.Path
        Output folder.

    Returns
    -------
    str
        The file name written.
    """
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    for alpha, marker in ((0.2, "o"), (0.01, "^")):
        rows = [r for p in points if not p.get("error") and p["task"]["alpha"] == alpha for r in p.get("cross_terms", [])]
        if rows:
            ax.scatter([r["no_control"] for r in rows], [r["total"] for r in rows], marker=marker, s=14,
                       label=f"α = {alpha:g}")
    lim = ax.get_xlim()[0], max(ax.get_xlim()[1], ax.get_ylim()[1])
    ax.plot(lim, lim, "k--", lw=0.8, label="unchanged")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("‖T_{z_j d_i}‖∞ without control")
    ax.set_ylabel("‖T_{z_j d_i}‖∞ with operator i's retrofit controller")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return save_figure(fig, folder, "operators_cross_terms.png")


def identification_figure(ident: dict, folder: Path) -> str:
    """σ̄ of operator i's environment: true and identified, before and after the others install controllers.

    Parameters
    ----------
    ident : dict
        The result of :func:`~retrofit_control.workflows.operators.experiments.identification_check` (``omega``,
        ``spectra``, ``operator``).
    folder : pathlib.Path
        Output folder.

    Returns
    -------
    str
        The file name written.
    """
    om = np.array(ident["omega"])
    fig, ax = plt.subplots(figsize=(7, 4))
    styles = {"true before": ("k", "-"), "identified before": ("C0", "-")}
    for label, mag in ident["spectra"].items():
        color, ls = styles.get(label, ("C1" if "retrofit" in label else "C3", "--" if "identified" in label else ":"))
        ax.loglog(om, mag, color=color, ls=ls, label=label)
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel(f"σ̄ of Ḡ_{ident['operator']}(jω)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, folder, "operators_identification.png")


def operators_figures(results: dict, folder: str | Path) -> dict[str, str]:
    """Every figure of the study into ``folder``; returns key → file name.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.operators.results.run_operators_study`.
    folder : str or pathlib.Path
        Output folder.

    Returns
    -------
    dict
        Figure key → file name (only the figures the results allow).
    """
    folder = Path(folder)
    out: dict[str, str] = {}
    rep = representative_point(results["points"])
    if rep is not None and rep["retrofit"][0]["norms"] is not None:
        out["T_{z_i d_j} without and with control"] = norms_figure(rep, folder)
        out["each operator alone and together"] = performance_figure(rep, folder)
    if any(not p.get("error") for p in results["points"]):
        out["stable subsets, retrofit vs simple"] = stability_figure(results["points"], folder)
        out["cross terms vs no control"] = cross_figure(results["points"], folder)
    if results.get("identification", {}).get("spectra"):
        out["identification before / after"] = identification_figure(results["identification"], folder)
    return out


__all__ = ["operators_figures"]
