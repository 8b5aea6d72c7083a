"""The files of ``retrofit grid study``: ``results.json``, ``report.md``, ``fault.npz`` and the figures."""

from __future__ import annotations

import os

import numpy as np

from retrofit_control.files.atomic import atomic_write_text, staged_directory
from retrofit_control.reporting.grid_events_report import draw_event_figures, events_markdown, write_results_files

#: Every file ``retrofit grid study`` may write (patterns with ``*``): an existing ``--out`` may hold only these.
GRID_STUDY_FILES = ("results.json", "report.md", "fault.npz", "grid_*.png", "grid_*.pdf")


def _num(x, fmt: str = ".4g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return str(x)
    return format(x, fmt) if isinstance(x, int | float) else str(x)


def g_designed(generator: dict, model: str) -> bool:
    """Whether ``model`` was designed at this generator of a study's results.

    Parameters
    ----------
    generator : dict
        One entry of the results' ``generators``.
    model : str
        A design model name.
    """
    return bool(generator["designs"].get(model, {}).get("designed"))


def draw_figures(results: dict, folder) -> list[str]:
    """Draw the study's figures into ``folder``; returns their names.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.grid.study.run_study` (with its ``_arrays`` for the fault figure).
    folder : path-like
        Where the PNG files are written.
    """
    from retrofit_control.reporting.plotting import plt, save_figure

    gens = results["generators"]
    buses = [g["bus"] for g in gens]
    x = np.arange(len(buses))
    names = []
    # modeling errors and ‖Ḡ‖∞
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.semilogy(x, [g["gbar_hinf"] for g in gens], "k-s", label="‖Ḡ‖∞")
    for m in results["error_models"]:
        ax.semilogy(x, [g["modeling_errors"][m] or np.nan for g in gens], "-o", ms=3, label=f"‖Ḡ − Ḡ_apx‖∞, {m}")
    ax.set_xticks(x, buses)
    ax.set_xlabel("generator (bus)")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    names.append(save_figure(fig, folder, "grid_errors.png", bbox_inches="tight"))
    # performance
    head = results["headline_model"]
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.semilogy(x, [g["no_control_hinf"] for g in gens], "r--o", label="no control")
    # the simple and retrofit values are often within 2 %: the retrofit lines are drawn last and on top, with open
    # markers larger than the simple controller's filled diamonds, so both stay visible
    simple = [g["designs"][head].get("simple_hinf") if g["designs"].get(head, {}).get("designed") else None for g in gens]
    unstable = [i for i, s in enumerate(simple) if s is None and g_designed(gens[i], head)]
    lab = f"simple, {head}" + (f" (not drawn: unstable at {len(unstable)} generator(s))" if unstable else "")
    ax.semilogy(x, [s if s is not None else np.nan for s in simple], "m:d", ms=4, label=lab, zorder=2)
    for j, m in enumerate(results["design_models"]):
        vals = [g["designs"][m].get("retrofit_hinf") if g["designs"][m].get("designed") else np.nan for g in gens]
        ax.semilogy(x, [v if v is not None else np.nan for v in vals], ("-", "--", "-.", ":")[j % 4], marker="s",
                    ms=7 - j, mfc="none", lw=1.2, label=f"retrofit, {m}", zorder=3 + j)
    ax.set_xticks(x, buses)
    ax.set_xlabel("generator (bus)")
    ax.set_ylabel("‖T_zd‖∞  (d = ΔP_m → z = Δω, pu)")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    names.append(save_figure(fig, folder, "grid_performance.png", bbox_inches="tight"))
    # N−1
    for bus, rows in results["n1"].items():
        adm = [r for r in rows if r["admissible"]]
        fig, ax = plt.subplots(figsize=(9, 3.5))
        xi = np.arange(len(adm))
        bad_any = False
        series = [("none", "r.", "no control", adm), ("simple", "m^", "simple", adm), ("retrofit", "bs", "retrofit", adm)]
        std = [(r.get("standard") or {}) for r in adm]
        if any(s.get("retrofit") for s in std):  # the standard N−1 beside the held one (a check, not a guarantee)
            series.append(("retrofit", "c+", "retrofit, standard N−1", std))
        for key, style, lab, rows_ in series:
            vals = [r[key]["hinf"] if r.get(key) and r[key]["stable"] else np.nan for r in rows_]
            ax.semilogy(xi, vals, style, ms=4, mfc="none" if style == "bs" else None, label=lab)
            bad = [i for i, r in enumerate(rows_) if r.get(key) and not r[key]["stable"]]
            if bad:  # unstable (or undecided) loops: an x at the top of the axes, in the line's colour
                bad_any = True
                ax.plot(bad, [0.97] * len(bad), "x", color=style[0], ms=7, transform=ax.get_xaxis_transform(),
                        label=f"{lab}: not stable")
        ax.set_xticks(xi, [r["name"].replace("outage ", "") for r in adm], rotation=90, fontsize=6)
        ax.set_ylabel("‖T_zd‖∞ (pu)")
        ax.set_title(f"generator {bus}: admissible contingencies" + (" (x: not stable)" if bad_any else ""))
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        names.append(save_figure(fig, folder, f"grid_n1_{bus}.png", bbox_inches="tight"))
    # fault
    arr = results.get("_arrays") or {}
    fault = results.get("fault")
    if fault and "t" in arr:
        k = fault["generator_index"]
        t = arr["t"]
        fig, axs = plt.subplots(5, 1, figsize=(9, 12), sharex=True)
        bus = fault["generator_bus"]
        for name, col in (("none", "r"), ("retrofit", "b"), ("simple", "m")):
            if f"omega_{name}" in arr:
                w = arr[f"omega_{name}"]
                axs[0].plot(t, w[:, k], col, lw=1.2, label=name)
                axs[1].plot(t, np.delete(w, k, axis=1), col, lw=0.5, alpha=0.7)
            if name != "none" and f"u_{name}" in arr:
                if f"u_raw_{name}" in arr:
                    axs[2].plot(t, arr[f"u_raw_{name}"], col, lw=0.8, ls="--", label=f"{name}, raw")
                axs[2].plot(t, arr[f"u_{name}"], col, lw=1.2, label=f"{name}, applied")
            for ax, key in ((axs[3], "efd"), (axs[4], "vabs")):
                if f"{key}_{name}" in arr:
                    ax.plot(t, arr[f"{key}_{name}"], col, lw=1.0, label=name)
        if np.isfinite(fault.get("u_limit", np.inf)):
            for sgn in (-1.0, 1.0):
                axs[2].axhline(sgn * fault["u_limit"], color="0.5", lw=0.6, ls=":")
        axs[0].set_ylabel(f"Δω{bus} [pu]")
        axs[1].set_ylabel("Δω, other generators [pu]")
        axs[2].set_ylabel(f"u_avr{bus} [pu]")
        axs[3].set_ylabel(f"E_fd{bus} [pu]")
        axs[4].set_ylabel(f"abs(V{bus}) [pu]")
        axs[4].set_xlabel("time $t$ [s]")
        axs[0].legend(fontsize=8)
        axs[2].legend(fontsize=7)
        axs[0].set_title(f"fault at bus {fault['fault_bus']} at {fault['t_fault']} s, cleared at {fault['t_clear']} s "
                         f"by tripping {fault['tripped']}")  # fmt: skip
        for a in axs:
            a.axvspan(fault["t_fault"], fault["t_clear"], color="0.85", lw=0)
            a.grid(alpha=0.3)
        names.append(save_figure(fig, folder, "grid_fault.png", bbox_inches="tight"))
    ev = results.get("events")
    if ev:  # the events at the fault's generator; their trajectories are in the study's arrays as "events__..."
        sub = {**ev, "_arrays": {key[len("events__"):]: v for key, v in arr.items() if key.startswith("events__")}}
        names += draw_event_figures(sub, folder)
    return names


def _states(gens: list, key: str) -> str:
    """The state counts of G or Ḡ over the generators: one number, or the range."""
    n = sorted({g["states"][key] for g in gens if "states" in g})
    return "" if not n else (f"{n[0]}" if len(n) == 1 else f"{n[0]}–{n[-1]}")


def _subsystem_text(results: dict) -> str:
    """The report's sentence on G, Ḡ and the signals, for the grid's engine (GUILDA's one-axis machines or a case
    read by ANDES)."""
    gens = results["generators"]
    ns, ne = _states(gens, "subsystem"), _states(gens, "environment")
    alpha = f"H∞ module controllers with α = {results['alpha']:g}"
    if results.get("engine") == "ANDES":
        return (f"Case read by ANDES. Subsystem G: one machine with its exciter, governor and PSS ({ns} states); v = its "
                "terminal bus voltage (Δθ, ΔV), w = (ΔP, ΔQ) it injects at the operating-point voltage, u = the "
                f"exciter's Δvref, d = the governor's Δpref (or the machine's Δtm), z = Δω; {alpha}. The environment Ḡ "
                f"is everything else ({ne} states).")  # fmt: skip
    return (f"Subsystem G: one generator with its AVR and PSS ({ns or 7} states); v = its bus voltage (Re, Im), "
            f"w = (δ, E), u = u_avr, d = ΔP_m, z = Δω; {alpha}. The environment Ḡ is everything else "
            f"({ne or 'the other machines and the network'} states).")  # fmt: skip


def _checks_markdown(results: dict) -> list[str]:
    """The split's checks at every machine of a case read by ANDES (closure identity, B against ANDES's equations)."""
    rows = results.get("checks")
    if not rows:
        return []
    L = ["## The splits (checked before the study)", "",
         "G closed with Ḡ against the state matrix of the whole DAE (closure) and the columns of u and d against a "
         "nonlinear finite difference of ANDES's equations (relative errors); every split's pre-existing grid proven "
         "stable (Definition 2.1).", "",
         "| machine | bus | closure | B (u) | B (d) |", "|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        d = "—" if r["input_d"] is None else f"{r['input_d']:.1e}"
        L.append(f"| {r['machine']} | {r['bus']} | {r['closure']:.1e} | {r['input_u']:.1e} | {d} |")
    return [*L, ""]


def report_markdown(results: dict, names: list[str], command: str) -> str:
    """``report.md`` of the study: the tables of results.json, the figures, what they show.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.grid.study.run_study`.
    names : list of str
        File names of the figures drawn (:func:`draw_figures`), linked from the report.
    command : str
        The command line, quoted in the report.
    """
    gens = results["generators"]
    head = results["headline_model"]
    version, seconds = results["retrofit_control_version"], results["timing"]["total_seconds"]
    L = [f"# Retrofit control on the {results['grid']} grid", "",
         f"Command: `{command}` (retrofit-control {version}; {seconds:.1f} s).", ""]  # fmt: skip
    L += [_subsystem_text(results), ""]
    L += _checks_markdown(results)
    modes = results["preexisting_modes"]
    L += ["## The pre-existing grid", "", "Least damped modes in the inter-area band "
          f"{results['inter_area_band_hz'][0]}–{results['inter_area_band_hz'][1]} Hz:", "",
          "| frequency (Hz) | damping ratio |", "|---|---|"]  # fmt: skip
    L += [f"| {m['frequency_hz']:.3f} | {m['damping']:.3f} |" for m in modes]
    L += ["", "## Every generator", ""]
    em = results["error_models"]
    L += ["| bus | ‖Ḡ‖∞ | " + " | ".join(f"err {m}" for m in em) + " |", "|---" * (2 + len(em)) + "|"]
    for g in gens:
        L.append(f"| {g['bus']} | {_num(g['gbar_hinf'])} | " + " | ".join(_num(g["modeling_errors"][m]) for m in em) + " |")
    L += ["", "‖T_zd‖∞ (d = ΔP_m → z = Δω of the same generator); 'unst.' = unstable loop:", ""]
    dm = results["design_models"]
    L += ["| bus | no control | " + " | ".join(f"retrofit {m}" for m in dm) + f" | simple {head} | benefit |",
          "|---" * (3 + len(dm) + 1) + "|"]  # fmt: skip
    for g in gens:
        cells = []
        for m in dm:
            d = g["designs"][m]
            if not d.get("designed"):
                cells.append("no design")
            else:
                cells.append(_num(d["retrofit_hinf"]) if d["retrofit_stable"] else "unst.")
        hd = g["designs"].get(head, {})
        simple = "—" if not hd.get("designed") else (_num(hd["simple_hinf"]) if hd["simple_stable"] else "unst.")
        row = " | ".join(cells)
        L.append(f"| {g['bus']} | {_num(g['no_control_hinf'])} | {row} | {simple} | {g['benefit']:.2f} |")
    n_unst = sum(1 for g in gens for d in g["designs"].values() if d.get("designed") and not d["retrofit_stable"])
    n_simple = sum(1 for g in gens for d in g["designs"].values() if d.get("designed") and not d["simple_stable"])
    n_des = sum(1 for g in gens for d in g["designs"].values() if d.get("designed"))
    L += ["", f"Of {n_des} designs, {n_unst} retrofit loops are unstable (Theorem 3.3: none can be) and {n_simple} simple "
          "controllers destabilize the grid.", ""]  # fmt: skip
    L += [f"Damping of the least damped inter-area mode and the peak of |T_zd| over the band, model {head}:", "",
          "| bus | ζ none | ζ retrofit | ζ simple | pre-existing eigenvalues kept by retrofit | peak none | peak retrofit "
          "| peak simple |",
          "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for g in gens:
        d = g["designs"].get(head, {})
        if not d.get("designed") or "modes_retrofit" not in d:
            continue
        zs = d["modes_simple"][0]["damping"] if d["modes_simple"] else None
        L.append(f"| {g['bus']} | {g['modes_none'][0]['damping']:.4f} | {d['modes_retrofit'][0]['damping']:.4f} | "
                 f"{_num(zs, '.4f')} | {d['preexisting_eigs_kept']:.1e} | {_num(g['band_peak_none'])} | "
                 f"{_num(d['band_peak_retrofit'])} | {_num(d['band_peak_simple'])} |")  # fmt: skip
    L += ["", "The retrofit loop is a cascade whose downstream block is the pre-existing grid (eq. sstzd): it keeps every "
          "pre-existing eigenvalue (column 'kept': largest relative distance to the loop's eigenvalues) and with it "
          "every pre-existing damping ratio; where ζ retrofit differs from ζ none, the least damped mode of the loop is "
          "a new one, of the upstream block G⁺ closed with K̂. What the retrofit controller changes is how much the "
          "generator's disturbance excites the modes (the band peak). The simple controller moves the modes.",
          ""]  # fmt: skip
    for n in names:
        if n in ("grid_errors.png", "grid_performance.png"):
            L += [f"![{n}]({n})", ""]
    held = ("the nominal G with the contingency's Ḡ (the compensation that holds the generator's operating point is "
            "in results.json, point_change)") if results.get("engine") == "ANDES" else (
            "generator operating point held (only Ḡ changes)")  # fmt: skip
    L += ["## N−1 contingencies", "", f"Every single-branch outage and a 10 % load step at the largest load, {held}: "
          "Theorem 3.3's setting, where no retrofit loop can be unstable. Inadmissible: islanding, no power flow, or an "
          "unstable pre-existing grid. Standard: the power flow re-solved and G re-linearized, the same controllers "
          "(a check, not a guarantee).", "",
          "| generator | cases | admissible | retrofit stable | simple stable | no control stable | standard judged "
          "| standard retrofit stable |", "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for g in gens:
        s = g.get("n1_summary")
        if s:
            std = f"{s.get('standard_judged', '—')} | {s.get('standard_retrofit_stable', '—')}"
            L.append(f"| {g['bus']} | {s['cases']} | {s['admissible']} | {s['retrofit_stable']} | {s['simple_stable']} | "
                     f"{s['none_stable']} | {std} |")  # fmt: skip
    L.append("")
    for bus, rows in results["n1"].items():
        if f"grid_n1_{bus}.png" in names:
            L += [f"![grid_n1_{bus}.png](grid_n1_{bus}.png)", ""]
        L += _n1_cases(bus, rows)
    f = results.get("fault")
    if f:
        L += ["## Nonlinear fault simulation", "",
              f"Generator {f['generator_bus']}: three-phase fault at bus {f['fault_bus']} at t = {f['t_fault']} s, "
              f"cleared at {f['t_clear']} s by tripping {f['tripped']}; {f['t_end']} s of the nonlinear DAE (network "
              f"solved at every step), the linear controllers acting on deviations, |u| ≤ {f['u_limit']} p.u.", "",
              "| controller | peak Δω_k after clearing | ∫(Δω_k − final)² | ∫ others | final Δω_k | δ_k drift (rad) "
              "| max u |", "|---|---|---|---|---|---|---|"]  # fmt: skip
        for name, m in f["runs"].items():
            if "failed" in m:
                L.append(f"| {name} | failed: {m['failed']} | | | | | |")
            else:
                L.append(f"| {name} | {m['peak_omega_k']:.3g} | {m['energy_omega_k']:.3g} | "
                         f"{m['energy_omega_others']:.3g} | {m['final_omega_k']:.3g} | {m['delta_k_drift']:.3g} | "
                         f"{m['max_u']:.3g} |")  # fmt: skip
        scan = f.get("duration_scan")
        if scan:
            durations = scan["none"]["durations"]
            L += ["", f"Fault duration at which synchronism is first lost (5 s runs, durations {durations} s; "
                  "angle deviation above π):", ""]  # fmt: skip
            for name, v in scan.items():
                first = v["first_unstable_duration"]
                verdict = f"{first} s" if first is not None else "keeps synchronism at every duration tried"
                L.append(f"- {name}: {verdict}")
        if "grid_fault.png" in names:
            L += ["", "![grid_fault.png](grid_fault.png)"]
        L.append("")
    ev = results.get("events")
    if ev:
        L += events_markdown(ev)
        L += [f"![{n}]({n})" for n in names if n.startswith("grid_events_") and n.endswith(".png")]
        L.append("")
    t = results["timing"]
    L += ["## Timing", "", ", ".join(f"{k} {v:.2f} s" if isinstance(v, float) else f"{k} {v}"
                                    for k, v in t.items() if v is not None), ""]  # fmt: skip
    return "\n".join(L)


def write_study(
    results: dict, out: str | os.PathLike, *, command: str, figures: bool = True, label: str | None = None
) -> list[str]:
    """Write ``results.json``, ``report.md``, ``fault.npz`` and (``figures``) the PNGs into ``out`` atomically.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.grid.study.run_study`.
    out : path-like
        The folder (created; nothing in it changes if a step fails).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the PNG figures (imports matplotlib).
    label : str, optional
        How to name ``out`` in messages (e.g. ``"--out DIR"``).

    Returns
    -------
    list of str
        Every file written (the PNG figures, their PDF copies and the rest), sorted.
    """
    with staged_directory(out, owned=GRID_STUDY_FILES, label=label) as stage:
        return write_study_files(results, stage, command=command, figures=figures)


def write_study_files(results: dict, stage, *, command: str, figures: bool = True) -> list[str]:
    """Write the files of :func:`write_study` into the (staged) folder ``stage``.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.workflows.grid.study.run_study`.
    stage : pathlib.Path
        The folder (e.g. :func:`~retrofit_control.files.atomic.staged_directory`'s).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the PNG figures (imports matplotlib).

    Returns
    -------
    list of str
        Every file in ``stage``, sorted.
    """
    names = draw_figures(results, stage) if figures else []
    write_results_files(stage, results, "fault.npz")
    atomic_write_text(stage / "report.md", report_markdown(results, names, command))
    return sorted(e.name for e in os.scandir(stage))


def _loop_cell(v) -> str:
    """‖T_zd‖∞ of a stable loop, else its verdict (a row of the N−1 table)."""
    if not v:
        return "—"
    if not v.get("stable"):
        return v.get("status") or "not stable"
    return _num(v.get("hinf"))


def _n1_cases(bus, rows: list) -> list[str]:
    """Every contingency of one generator, the held and the standard N−1 side by side (a collapsed table)."""
    L = [f"<details><summary>Generator {bus}: every contingency, held and standard N−1 side by side</summary>", "",
         "| contingency | held: retrofit | held: no control | standard: retrofit | standard: no control | "
         "compensation (p.u.) |", "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        std = r.get("standard") or {}
        held = (f"{_loop_cell(r.get('retrofit'))} | {_loop_cell(r.get('none'))}" if r.get("admissible")
                else f"not admissible: {r.get('reason', '')} | —")  # fmt: skip
        stand = (f"{_loop_cell(std.get('retrofit'))} | {_loop_cell(std.get('none'))}" if std.get("retrofit") or
                 std.get("none") else f"{std.get('reason') or '—'} | —")  # fmt: skip
        L.append(f"| {r['name']} | {held} | {stand} | {_num(r.get('compensation'))} |")
    return L + ["", "</details>", ""]


__all__ = ["GRID_STUDY_FILES", "draw_figures", "report_markdown", "write_study", "write_study_files"]
