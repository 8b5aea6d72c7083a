"""``retrofit grid modes`` output: ``results.json``, ``report.md`` and ``modes.png`` written atomically.

The report lists, per loop (no control, retrofit, simple or a given controller), the least damped oscillatory
modes with frequency (Hz), damping ratio, the states that participate most and the shares of the generator, the
rest of the grid and the controller (:mod:`retrofit_control.workflows.grid.modes`). The figure places every
mode of each loop in the (damping ratio, frequency) plane, the plane a power engineer reads damping in.
"""

from __future__ import annotations

import os

from retrofit_control.files.atomic import atomic_write_text, staged_directory
from retrofit_control.reporting.grid_events_report import write_results_files

#: Every file ``retrofit grid modes`` writes (an existing ``--out`` may hold only these).
GRID_MODES_FILES = ("results.json", "report.md", "modes.png", "modes.pdf")
#: Damping ratios marked in the figure and named in the report (5 % is a common planning criterion).
DAMPING_MARKS = (0.05, 0.1)


def draw_modes_figure(results: dict, folder) -> list[str]:
    """``modes.png``: damping ratio against frequency of the listed modes of every loop.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.modes.grid_modes`.
    folder : path-like
        Where the figure is written.

    Returns
    -------
    list of str
        The file names written.
    """
    from retrofit_control.reporting.plotting import plt, save_figure

    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    styles = {"no control": ("ko", 7), "retrofit": ("bs", 5), "simple": ("m^", 5), "controller": ("gd", 5)}
    for name, rows in results["loops"].items():
        style, ms = styles.get(name, ("c*", 5))
        f = [r["frequency_hz"] for r in rows]
        z = [100 * r["damping"] for r in rows if r["damping"] is not None]
        ax.plot(f[: len(z)], z, style, ms=ms, mfc="none", label=name)
    for mark in DAMPING_MARKS:
        ax.axhline(100 * mark, color="r", lw=0.7, ls=":")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("damping ratio ζ [%]")
    ax.set_title(f"least damped modes, {results['grid']} split at generator {results['generator_bus']}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return [save_figure(fig, folder, "modes.png", bbox_inches="tight")]


def _row(r: dict) -> str:
    dom = ", ".join(f"{d['state']} ({d['participation']:.2f})" for d in r["dominant_states"])
    share = " / ".join(f"{r['share'].get(g, 0.0):.2f}" for g in ("subsystem", "environment", "controller"))
    z = "—" if r["damping"] is None else f"{100 * r['damping']:.2f}"
    return f"| {r['frequency_hz']:.3f} | {z} | {r['eigenvalue'][0]:.4f} ± {abs(r['eigenvalue'][1]):.4f}j | {dom} | {share} |"


def report_markdown(results: dict, names: list[str], command: str) -> str:
    """``report.md``: one table per loop, the cascade check, the figure.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.modes.grid_modes`.
    names : list of str
        Figures written (linked when present).
    command : str
        The command line, quoted.
    """
    bus = results["generator_bus"]
    L = [f"# Small-signal modes of the {results['grid']} grid split at generator {bus}", "",
         f"Command: `{command}` (retrofit-control {results['retrofit_control_version']}; "
         f"{results['timing']['total_seconds']:.1f} s).", "",
         f"G: the machine at bus {bus} with its controls ({results.get('subsystem_name', 'AVR and PSS')}, "
         f"{results['states']['subsystem']} states); Ḡ: the rest "
         f"of the grid ({results['states']['environment']} states). Design: {results['design']['model']}.", "",
         "Participation factors are abs(v_ki·w_ik) normalized per mode (Kundur 1994, §12.3); 'share' is the sum over "
         "the generator's states / the rest of the grid's / the controller's. Eigenvalues come from double-precision "
         "eigendecompositions (a table for judgement; the stability verdicts are those of `retrofit design` and "
         "`retrofit check`).", ""]  # fmt: skip
    for name, rows in results["loops"].items():
        L += [f"## {name}", "", "| frequency (Hz) | damping (%) | eigenvalue | most participating states | "
              "share G / Ḡ / K |", "|---|---|---|---|---|"]  # fmt: skip
        L += [_row(r) for r in rows]
        L.append("")
    kept = results["preexisting_kept"]
    if "retrofit" in kept:
        L += [f"Cascade (Theorem 3.2): every eigenvalue of the grid without control is an eigenvalue of the retrofit "
              f"loop to a relative distance of {kept['retrofit']:.1e}; the retrofit controller leaves the grid's "
              "modes where they were and acts through the upstream block (G⁺ closed with K̂)."
              + (f" The simple controller moves them (largest relative shift {kept['simple']:.2g})."
                 if "simple" in kept else ""), ""]  # fmt: skip
    if "modes.png" in names:
        L += ["![modes](modes.png) (vector: `modes.pdf`; dotted: ζ = "
              + ", ".join(f"{100 * m:g} %" for m in DAMPING_MARKS) + ")", ""]
    return "\n".join(L)


def write_modes(
    results: dict, out: str | os.PathLike, *, command: str, figures: bool = True, label: str | None = None
) -> list[str]:
    """Write ``results.json``, ``report.md`` and ``modes.png`` (and its PDF) into ``out`` atomically.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.modes.grid_modes`.
    out : path-like
        The folder (replaced whole; nothing in it changes if a step fails).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the figure (imports matplotlib).
    label : str, optional
        How to name ``out`` in messages.

    Returns
    -------
    list of str
        Every file written, sorted.
    """
    with staged_directory(out, owned=GRID_MODES_FILES, label=label) as stage:
        return write_modes_files(results, stage, command=command, figures=figures)


def write_modes_files(results: dict, stage, *, command: str, figures: bool = True) -> list[str]:
    """Write the files of :func:`write_modes` into the (staged) folder ``stage``.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.modes.grid_modes`.
    stage : pathlib.Path
        The folder (e.g. :func:`~retrofit_control.files.atomic.staged_directory`'s).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the figure (imports matplotlib).

    Returns
    -------
    list of str
        Every file in ``stage``, sorted.
    """
    names = draw_modes_figure(results, stage) if figures else []
    write_results_files(stage, results, "modes.npz")  # results.json (no arrays: the npz is not written)
    atomic_write_text(stage / "report.md", report_markdown(results, names, command))
    return sorted(p.name for p in stage.iterdir())


__all__ = ["DAMPING_MARKS", "GRID_MODES_FILES", "draw_modes_figure", "report_markdown", "write_modes", "write_modes_files"]
