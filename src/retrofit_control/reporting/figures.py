"""Figures of the reproduction (PNG at 200 dpi, PDF on request; matplotlib Agg), laid out like the paper's Figs. 4-9.

Every function takes the plain results of :func:`retrofit_control.workflows.reproduce.run_experiments` and a
target folder, writes each figure there as PNG (and PDF when asked, atomically,
:func:`~retrofit_control.reporting.plotting.save_figure`) and returns the PNG names.  :func:`write_all`
draws them all, each figure a task of ``jobs`` worker processes (the figures are independent).
Every panel has its axis labels (with units where the quantity has one) in mathtext.  Unstable cases are
never plotted as numbers: they are marked with an ``x`` at the top edge of the axes, labelled "unstable".
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path

import numpy as np
from matplotlib.transforms import blended_transform_factory

from retrofit_control.reporting.identification_figures import identification_figures
from retrofit_control.reporting.plotting import TEX, VECTOR_FORMATS, figure_formats, plt, save_figure
from retrofit_control.workflows.reproduce.config import FIG9_MODELS, PAPER_MODELS

MODEL_TITLES = {"none": "no model", "static": "static model", "bt2": "2-dim model", "bt8": "8-dim model"}


def _title(name: str) -> str:
    if name in MODEL_TITLES:
        return MODEL_TITLES[name]
    if name.startswith("bt"):
        return f"{name[2:]}-dim model (BT)"
    if name.startswith("dc"):
        return f"{name[2:]}-dim DC-matched"
    return name


def _clip_unstable(y: np.ndarray, ylim: float) -> np.ndarray:
    """Hide a diverging trajectory beyond the axis range (NaN beyond the first exit)."""
    y = np.array(y, dtype=float)
    out = np.abs(y) > ylim
    if out.any():
        rows = np.where(out.any(axis=1))[0]
        y[rows[0] :] = np.nan
    return y


def impulse_figure(resp: dict, folder: Path, name: str, title: str) -> str:
    """One impulse-response figure (Figs. 4 and 9): z on top, ẑ in the middle, ž at the bottom.

    Top: z with the retrofit controller (blue), without control (red), with the simple controller
    u = K̂(y, w) of eq. (worec) (magenta dotted; cut where it leaves the axes when unstable).
    Middle / bottom: ẑ and ž of eq. (sstzd), retrofit (blue) and no control (red).

    Parameters
    ----------
    resp : dict
        One ``"responses"`` entry of the results.
    folder : Path
        Target folder.
    name : str
        PNG file name.
    title : str
        Figure title (mathtext allowed).

    Returns
    -------
    str
        ``name``.
    """
    t = resp["t"]
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 8.0), sharex=True)
    zr, zn = resp["retrofit"]["z"], resp["none"]["z"]
    lim = 1.3 * max(np.max(np.abs(zr)), np.max(np.abs(zn)))
    ax = axes[0]
    ax.plot(t, zn, color="tab:red", lw=0.9)
    ax.plot(t, _clip_unstable(resp["simple"]["z"], lim), color="m", ls=":", lw=1.0)
    ax.plot(t, zr, color="tab:blue", lw=0.9)
    ax.set_ylim(-lim, lim)
    ax.set_ylabel(TEX["z"] + r" = $\dot{\theta}_{1..6}$ [rad/s]")
    handles = [
        plt.Line2D([], [], color="tab:blue", label="retrofit"),
        plt.Line2D([], [], color="tab:red", label="no control"),
        plt.Line2D([], [], color="m", ls=":", label="simple" + ("" if resp["simple"]["stable"] else " (unstable)")),
    ]
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    for ax, key in ((axes[1], "zhat"), (axes[2], "zcheck")):
        ax.plot(t, resp["none"][key], color="tab:red", lw=0.9)
        ax.plot(t, resp["retrofit"][key], color="tab:blue", lw=0.9)
        ax.set_ylim(-lim, lim)
        ax.set_ylabel(TEX[key] + " [rad/s]")
    for ax in axes:
        ax.set_xlabel("time $t$ [s]")
        ax.tick_params(labelbottom=True)
        ax.grid(alpha=0.3)
    axes[0].set_title(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, folder, name)


def fig4(results: dict, folder: Path) -> list[str]:
    """Fig. 4 (a)–(c): impulse at node 1, α = 0.2, no model, k_c = 1, 4, 10.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    """
    out = []
    rs = sorted([r for r in results["responses"] if r["model"] == "none"], key=lambda r: r["kc"])
    for letter, r in zip("abc", rs):
        title = f"Fig. 4({letter}): {TEX['kc']} = {r['kc']:g}, {TEX['alpha']} = 0.2, no model"
        out.append(impulse_figure(r, folder, f"fig4{letter}.png", title))
    return out


def fig9(results: dict, folder: Path) -> list[str]:
    """Fig. 9 (a)–(c): impulse at node 1, k_c = 10, α = 0.2, static, 2-dim and 8-dim models.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    """
    out = []
    by = {r["model"]: r for r in results["responses"] if r["model"] != "none"}
    for letter, m in zip("abc", FIG9_MODELS):
        if m in by:
            r = by[m]
            title = f"Fig. 9({letter}): {TEX['kc']} = 10, {TEX['alpha']} = 0.2, {_title(m)}"
            out.append(impulse_figure(r, folder, f"fig9{letter}.png", title))
    return out


def fig7(results: dict, folder: Path) -> list[str]:
    """Fig. 7: modeling error ‖Ḡ − Ḡ_apx‖∞ vs k_c, absolute (left) and relative to ‖Ḡ‖∞ (right).

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    """
    rows = results["modeling_error"]
    models = list(dict.fromkeys(r["model"] for r in rows))
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for m in models:
        rr = sorted([r for r in rows if r["model"] == m], key=lambda r: r["kc"])
        kc = [r["kc"] for r in rr]
        ls = "--" if m.startswith("dc") else "-"
        lab = f"{TEX['napx']} = {rr[0]['order']}" + (" (DC-matched)" if m.startswith("dc") else "")
        axes[0].plot(kc, _nan(r["hinf"] for r in rr), ls, marker="o", ms=3, label=lab)
        axes[1].plot(kc, _nan(r["relative"] for r in rr), ls, marker="o", ms=3, label=lab)
    axes[0].set_ylabel(f"modeling error {TEX['model_error']}")
    axes[1].set_ylabel(f"relative error {TEX['model_error']} / {TEX['env_norm']}")
    axes[1].axhline(0.3, color="gray", lw=0.6, ls=":")
    axes[0].set_title("absolute", fontsize=9)
    axes[1].set_title("relative (dotted: 30 %)", fontsize=9)
    for ax in axes:
        ax.set_xlabel(f"coupling constant {TEX['kc']}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 7: modeling errors vs coupling constant", fontsize=10)
    fig.tight_layout()
    return [save_figure(fig, folder, "fig7.png")]


def _nan(values) -> np.ndarray:
    return np.array([np.nan if v is None else v for v in values], dtype=float)


def _perf_panel(ax, rows: list[dict]) -> None:
    rows = sorted([r for r in rows if not r.get("error")], key=lambda r: r["kc"])  # failed designs: no point
    kc = np.array([r["kc"] for r in rows])
    ax.plot(kc, _nan(r["no_control_hinf"] for r in rows), "r:", label="no control")
    ax.plot(kc, _nan(r["retrofit"]["gamma_hat"] for r in rows), "b-^", ms=4, label=TEX["gamma_hat"])
    ax.plot(kc, _nan(r["retrofit"]["gamma_check"] for r in rows), "b-v", ms=4, mfc="none", label=TEX["gamma_check"])
    ax.plot(kc, _nan(r["simple"]["hinf"] for r in rows), "m-D", ms=3, lw=0.8, label=f"simple {TEX['tzd']}")
    ax.plot(kc, _nan(r["retrofit"]["hinf"] for r in rows), "k-s", ms=4, label=f"retrofit {TEX['tzd']}")
    trans = blended_transform_factory(ax.transData, ax.transAxes)
    uns = [r["kc"] for r in rows if not r["simple"]["stable"]]
    if uns:
        ax.plot(uns, [0.97] * len(uns), "mx", ms=6, transform=trans, clip_on=False, label="simple unstable")
    unr = [r["kc"] for r in rows if not r["retrofit"]["stable"]]
    if unr:
        ax.plot(unr, [0.92] * len(unr), "kx", ms=7, transform=trans, clip_on=False, label="retrofit unstable")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)


def fig8(results: dict, folder: Path, models=PAPER_MODELS, name: str = "fig8.png") -> list[str]:
    """Fig. 8: performance vs k_c, rows α = 0.2 (a) and 0.01 (b), columns the models (1)–(4).

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    models : tuple of str
        The columns (model names).
    name : str
        PNG file name.
    """
    perf = results["performance"]
    alphas = sorted({r["alpha"] for r in perf}, reverse=True)
    models = [m for m in models if any(r["model"] == m for r in perf)]
    fig, axes = plt.subplots(len(alphas), len(models), figsize=(3.4 * len(models), 3.2 * len(alphas)), squeeze=False)
    for i, a in enumerate(alphas):
        for j, m in enumerate(models):
            ax = axes[i, j]
            _perf_panel(ax, [r for r in perf if r["alpha"] == a and r["model"] == m])
            ax.set_title(f"({'ab'[i] if i < 2 else i}{j + 1}) {TEX['alpha']} = {a:g}, {_title(m)}", fontsize=9)
            ax.set_xlabel(TEX["kc"])
            ax.set_ylabel(r"$H_\infty$ norm")
    handles, labels = [], []
    for ax in axes.flat:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in labels:
                handles.append(h)
                labels.append(lab)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return [save_figure(fig, folder, name)]


def fig_dc(results: dict, folder: Path) -> list[str]:
    """The steady-state effect: σ_max(ž(jω)) for balanced-truncation vs DC-matched models, α = 0.01.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    """
    dc = results["dc"]
    if not dc:
        return []
    kcs = sorted({r["kc"] for r in dc})
    fig, axes = plt.subplots(1, len(kcs), figsize=(max(4.4 * len(kcs), 5.0), 3.8), squeeze=False)
    for ax, kc in zip(axes[0], kcs):
        for r in [r for r in dc if r["kc"] == kc]:
            ls = "--" if r["model"].startswith("dc") else "-"
            ax.loglog(r["omega"], r["zcheck_sigma"], ls, label=_title(r["model"]))
        ax.set_title(f"{TEX['kc']} = {kc:g}, {TEX['alpha']} = {dc[0]['alpha']:g}", fontsize=9)
        ax.set_xlabel(f"frequency {TEX['omega']} [rad/s]")
        ax.set_ylabel(f"{TEX['sigma_max']} of $d \\to$ {TEX['zcheck']}")
        ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Steady state: balanced-truncation vs DC-matched models", fontsize=10)
    fig.tight_layout()
    return [save_figure(fig, folder, "fig_dc.png")]


def _fig4_one(results: dict, folder: Path, index: int) -> list[str]:
    rs = sorted([r for r in results["responses"] if r["model"] == "none"], key=lambda r: r["kc"])
    if index >= len(rs):
        return []
    r, letter = rs[index], "abc"[index]
    title = f"Fig. 4({letter}): {TEX['kc']} = {r['kc']:g}, {TEX['alpha']} = 0.2, no model"
    return [impulse_figure(r, folder, f"fig4{letter}.png", title)]


def _fig9_one(results: dict, folder: Path, index: int) -> list[str]:
    by = {r["model"]: r for r in results["responses"] if r["model"] != "none"}
    m = FIG9_MODELS[index]
    if m not in by:
        return []
    title = f"Fig. 9({'abc'[index]}): {TEX['kc']} = 10, {TEX['alpha']} = 0.2, {_title(m)}"
    return [impulse_figure(by[m], folder, f"fig9{'abc'[index]}.png", title)]


def figure_units(results: dict) -> list[tuple[float, Callable[[Path], list[str]]]]:
    """The independent drawing units of :func:`write_all`, in the order of its names: (relative cost, draw).

    One unit per figure (the identification study's three figures are one unit); ``draw(folder)`` writes it and
    returns its PNG names.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.

    Returns
    -------
    list of (float, callable)
    """
    units: list[tuple[float, Callable[[Path], list[str]]]] = []
    units += [(2.0, partial(_fig4_one, results, index=i)) for i in range(3)]
    units.append((1.5, partial(fig7, results)))
    units.append((3.0, partial(fig8, results)))
    extra = [m for m in dict.fromkeys(r["model"] for r in results["performance"]) if m not in PAPER_MODELS]
    if extra:
        units.append((1.5, partial(fig8, results, models=tuple(extra), name="fig8_extra.png")))
    units += [(2.0, partial(_fig9_one, results, index=i)) for i in range(len(FIG9_MODELS))]
    units.append((1.5, partial(fig_dc, results)))
    if results.get("identification"):
        units.append((4.0, partial(identification_figures, results["identification"])))
    return units


def _draw(draw: Callable[[Path], list[str]], folder: Path, vector: tuple[str, ...]) -> list[str]:
    """One unit of :func:`figure_units` in the formats ``vector`` (module-level: it runs in a worker process)."""
    with figure_formats(vector):
        return draw(folder)


def _draw_task(task: tuple) -> list[str]:
    """:func:`_draw` of one ``(draw, folder, vector)`` task (a worker's unit)."""
    return _draw(*task)


def write_all(results: dict, folder: Path, *, pdf: bool = False, jobs: int = 1) -> list[str]:
    """Write every figure into ``folder`` (with the identification study's, when it ran); returns the PNG names.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.reproduce.run_experiments`.
    folder : Path
        Target folder.
    pdf : bool
        Also write each figure as PDF (:data:`~retrofit_control.reporting.plotting.VECTOR_FORMATS`) beside its PNG.
    jobs : int
        Worker processes drawing the figures at once, longest first (:func:`~retrofit_control.workflows.parallel.local_map`:
        the study runner's loky processes, still running after its stages, are reused); 1 draws them here, in turn.

    Returns
    -------
    list of str
        The PNG names, in the order of :func:`figure_units` (the same whatever ``jobs``).
    """
    folder = Path(folder)
    vector = VECTOR_FORMATS if pdf else ()
    units = figure_units(results)
    if jobs <= 1 or len(units) <= 1:
        return [n for _, draw in units for n in _draw(draw, folder, vector)]
    from retrofit_control.workflows.parallel import local_map

    order = sorted(range(len(units)), key=lambda i: -units[i][0])
    drawn = local_map(_draw_task, [(units[i][1], folder, vector) for i in order], jobs)
    by_unit = dict(zip(order, drawn))
    return [n for i in range(len(units)) for n in by_unit[i]]
