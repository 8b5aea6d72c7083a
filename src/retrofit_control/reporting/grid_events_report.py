"""The files of ``retrofit grid events`` (and the events section of ``retrofit grid study``): the tables per
generator and variant, the summary, and the figures in physical units."""

from __future__ import annotations

import io
import json
import os

import numpy as np

from retrofit_control.files.atomic import atomic_write_bytes, atomic_write_text, staged_directory

#: Every file ``retrofit grid events`` may write (patterns with ``*``).
GRID_EVENTS_FILES = ("results.json", "report.md", "events.npz", "grid_events_*.png", "grid_events_*.pdf")
#: The runs drawn in the figures (besides no control and, for the ΔP_m events, the unlimited linear BT 8).
FIGURE_VARIANTS = ("bt8_rectangular", "bt8_polar_rt", "grounded_mr_polar_rt")
#: The same on a case read by ANDES (no rectangular interface there).
ANDES_FIGURE_VARIANTS = ("bt8_polar", "grounded_mr_polar", "grounded_mr_polar_rt_2s")
_EVENT_TITLES = {"pm_step": "ΔP_m step", "pm_ramp": "ΔP_m ramp", "fault": "fault"}


def _g(x, fmt: str = ".3g") -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    return format(x, fmt) if isinstance(x, int | float) else str(x)


def _scenario(ev: str, rec: dict) -> str:
    if ev == "fault":
        return (f"fault at bus {rec['fault_bus']} at {rec['t_fault']:g} s, cleared at {rec['t_clear']:g} s by tripping "
                f"{rec['tripped']}")  # fmt: skip
    kind = "step" if ev == "pm_step" else f"ramp over {rec['ramp']:g} s"
    return f"ΔP_m {kind} of {rec['size']:.3g} p.u. ({rec['fraction']:.0%} of P_m = {rec['pm']:.3g})"


def events_markdown(results: dict, *, heading: str = "##") -> list[str]:
    """The Markdown lines of the events tables (:func:`retrofit_control.workflows.grid.events.run_events`).

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.events.run_events`.
    heading : str
        Markdown heading level of the sections (``"##"`` or ``"###"``).
    """
    h = heading
    variants = {v["name"]: v for v in results["variants"]}
    limits = [str(x) for x in results["limits"]]
    nh = results["no_harm"]
    if results.get("engine") == "ANDES":  # a case read by ANDES (workflows.grid.events.andes)
        runs = (f"{results['pm_ramp_seconds']:g} s, not run here), where the controller should help; three-phase faults "
                f"cleared after {results['fault_duration']:g} s without a trip, where it must do no harm. "
                f"{results['t_end']:g} s of ANDES's own simulation of the case, the controller sampled every "
                f"{1000 * results['sample_time']:g} ms (zero-order hold).")  # fmt: skip
    else:
        runs = (f"{results['pm_ramp_seconds']:g} s), where the controller should help; faults cleared by a trip, where it "
                f"must do no harm. {results['t_end']:g} s of the nonlinear DAE. Ride-through: u = 0 while |V_k| < "
                f"{results['ride_through_voltage']:g} p.u. and for the hold after it recovers.")  # fmt: skip
    L = [f"{h} Limits, ride-through and anti-windup: the machine's own disturbance and grid-side faults", "",
         f"ΔP_m events of {results['pm_fraction']:.0%} of the machine's P_m at t = {results['t_event']:g} s (the ramp over "
         f"{runs} *No harm*: peak |Δω| of every "
         f"machine ≤ {nh['peak_ratio']:g} × no control, |final Δω_k| and |δ_k drift| ≤ {nh['relative']:g} × no control "
         f"(+{nh['offset_abs']:g} p.u., +{nh['drift_abs']:g} rad). *Kept*: (no-control peak / peak) / (no-control peak / "
         "unlimited linear peak) of the same design.", ""]  # fmt: skip
    L += ["Variants: " + "; ".join(f"`{n}`: {v['label']}" for n, v in variants.items()), ""]
    s = results["summary"]
    L += [f"{h}# Summary", "", "| variant | ū | faults without harm | failing at | worst peak ratio | ΔP_m step kept "
          "(min / geo. mean) | ramp kept (min / geo. mean) |", "|---|---|---|---|---|---|---|"]  # fmt: skip
    for n in variants:
        for lim in limits:
            r = s[n][lim]
            L.append(f"| {n} | {lim} | {r['no_harm']} / {r['faults']} | {', '.join(map(str, r['failing'])) or '—'} | "
                     f"{_g(r['worst_peak_ratio'])} | {_g(r['pm_step_kept_min'])} / {_g(r['pm_step_kept_geomean'])} | "
                     f"{_g(r['pm_ramp_kept_min'])} / {_g(r['pm_ramp_kept_geomean'])} |")  # fmt: skip
    L.append("")
    for g in results["generators"]:
        L += [f"{h}# Generator {g['bus']}", ""]
        certs = g.get("certificates", {})
        if certs:
            L.append("Certificates: " + "; ".join(f"{n}: {c['kind']}" for n, c in certs.items()) + ".")
            L.append("")
        for ev, rec in g["events"].items():
            if "skipped" in rec:
                L += [f"{_EVENT_TITLES.get(ev, ev)}: skipped ({rec['skipped']}).", ""]
                continue
            runs = rec["runs"]
            L += [f"**{_EVENT_TITLES.get(ev, ev)}**: {_scenario(ev, rec)}.", "",
                  "| run | ū | peak Δω_k | worst ratio (machine) | final Δω_k | δ_k drift (rad) | saturated (s) | "
                  "max u raw | benefit | kept | no harm |", "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
            L.append(_row(ev, "no control", "—", runs["none"]))
            for mname, m in runs.get("linear", {}).items():
                L.append(_row(ev, f"linear {mname}, unlimited", "∞", m))
            for vname, per in runs.get("variants", {}).items():
                if "skipped" in per:
                    L.append(_row(ev, vname, "—", per))
                    continue
                for lim, m in per.items():
                    L.append(_row(ev, vname, lim, m))
            L.append("")
    L += ["Machine numbers in 'worst ratio' are machine indices + 1 (= bus numbers on the 68-bus grid).", ""]
    return L


def _row(ev: str, name: str, lim: str, m: dict) -> str:
    if "failed" in m:
        return f"| {name} | {lim} | failed: {m['failed']} | | | | | | | | |"
    if "skipped" in m:
        return f"| {name} | {lim} | skipped: {m['skipped']} | | | | | | | | |"
    worst = f"{_g(m['worst_peak_ratio'])} ({m['worst_machine'] + 1})" if "worst_peak_ratio" in m else "—"
    harm = _g(m.get("no_harm")) if ev == "fault" else "—"
    return (f"| {name} | {lim} | {_g(m['peak_omega_k'])} | {worst} | {_g(m['final_omega_k'])} | "
            f"{m['delta_k_drift']:+.3f} | {m['time_saturated']:.2f} | {_g(m['max_u_raw'])} | "
            f"{_g(m.get('benefit'))} | {_g(m.get('benefit_kept'))} | {harm} |")  # fmt: skip


def _load(arrays: dict, bus: int, ev: str, name: str) -> dict | None:
    pre = f"{bus}__{ev}__{name}__"
    keys = [k for k in arrays if k.startswith(pre)]
    return {k[len(pre) :]: arrays[k] for k in keys} if keys else None


def draw_event_figures(results: dict, folder, *, prefix: str = "grid_events") -> list[str]:
    """One figure per generator with trajectories and event: Δω_k, u raw and applied, E_fd and abs(V_k) (per unit).

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.events.run_events`, with its ``_arrays``.
    folder : path-like
        Where the figures are written.
    prefix : str
        File name prefix (``grid_events_<bus>_<event>.png``).
    """
    from retrofit_control.reporting.plotting import plt, save_figure

    arrays = results.get("_arrays") or {}
    names: list[str] = []
    lim = str(results["limits"][0])
    labels = {v["name"]: v["label"] for v in results["variants"]}
    andes = results.get("engine") == "ANDES"  # a case read by ANDES: its controllers, the unlimited retrofit one
    shown = tuple(n for n in ANDES_FIGURE_VARIANTS if n in labels) if andes else FIGURE_VARIANTS
    reference = "linear_bt8"
    for g in results["generators"]:
        k = g["index"]
        for ev, rec in g["events"].items():
            curves = [("no control", _load(arrays, g["bus"], ev, "none"), "k", "-")]
            if ev != "fault":
                curves.append(("linear BT 8, unlimited",
                               _load(arrays, g["bus"], ev, reference), "0.6", "-"))  # fmt: skip
            for vn, col in zip(shown, ("tab:red", "tab:blue", "tab:green"), strict=False):
                tr = _load(arrays, g["bus"], ev, f"{vn}@{lim}")
                if tr is None:  # the variant's run was the unclipped linear one
                    m = rec.get("runs", {}).get("variants", {}).get(vn, {}).get(lim, {})
                    if m.get("same_as_unclipped_run"):
                        ref = ("linear_simple" if vn == "simple" else "linear_grounded" if vn.startswith("grounded")
                               else "linear_bt8")  # fmt: skip
                        tr = _load(arrays, g["bus"], ev, ref)
                curves.append((f"{labels.get(vn, vn)}, |u| ≤ {lim}", tr, col, "-"))
            curves = [c for c in curves if c[1] is not None]
            if len(curves) < 2:
                continue
            fig, axs = plt.subplots(4, 1, figsize=(9, 9.5), sharex=False)
            short = (0.5, 6.0) if ev == "fault" else (0.0, results["t_end"])
            for lab, tr, col, ls in curves:
                t = tr["t"]
                axs[0].plot(t, tr["omega"][:, k], color=col, ls=ls, lw=1.1, label=lab)
                axs[1].plot(t, tr["u"], color=col, lw=1.1)
                if lab != "no control":
                    axs[1].plot(t, tr["u_raw"], color=col, ls=":", lw=0.9)
                axs[2].plot(t, tr["efd_k"], color=col, lw=1.0)
                axs[3].plot(t, tr["vabs_k"], color=col, lw=1.0)
            axs[0].set_xlim(0.0, results["t_end"])
            for a in axs[1:]:
                a.set_xlim(*short)
            axs[0].set_ylabel(f"Δω_{g['bus']} [p.u.]")
            axs[1].set_ylabel("u_avr [p.u.]\n(solid applied, dotted raw)")
            axs[2].set_ylabel(f"E_fd,{g['bus']} [p.u.]")
            axs[3].set_ylabel(f"|V_{g['bus']}| [p.u.]")
            for a in axs:
                a.set_xlabel("t [s]")
                a.grid(alpha=0.3)
            # the raw command of a wound-up controller dwarfs the applied one: show the limit band and a bit more
            ulim = float(lim)
            axs[1].set_ylim(-3 * ulim, 3 * ulim)
            axs[1].axhline(ulim, color="0.5", lw=0.6, ls="--")
            axs[1].axhline(-ulim, color="0.5", lw=0.6, ls="--")
            axs[0].legend(fontsize=7, loc="best")
            axs[0].set_title(f"generator {g['bus']}: {_scenario(ev, rec)}", fontsize=9)
            fig.tight_layout()
            names.append(save_figure(fig, folder, f"{prefix}_{g['bus']}_{ev}.png"))
    return names


def write_results_files(stage, results: dict, npz_name: str) -> None:
    """``results.json`` (the keys not starting with ``_``) and, when there are ``_arrays``, ``npz_name``
    (compressed) into the staged folder ``stage`` (also for ``retrofit grid study``).

    Parameters
    ----------
    stage : pathlib.Path
        The staged output folder.
    results : dict
        JSON-ready results, with the trajectories under ``_arrays``.
    npz_name : str
        File name of the arrays (e.g. ``"events.npz"``).
    """
    public = {k: v for k, v in results.items() if not k.startswith("_")}
    atomic_write_text(stage / "results.json", json.dumps(public, indent=1, allow_nan=False) + "\n")
    arr = results.get("_arrays") or {}
    if arr:
        buf = io.BytesIO()
        np.savez_compressed(buf, **arr)
        atomic_write_bytes(stage / npz_name, buf.getvalue())


def write_events(
    results: dict, out: str | os.PathLike, *, command: str, figures: bool = True, label: str | None = None
) -> list[str]:
    """Write ``results.json``, ``report.md``, ``events.npz`` and the figures of ``retrofit grid events`` atomically.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.events.run_events`.
    out : path-like
        The folder (created; nothing in it changes if a step fails).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the figures (imports matplotlib).
    label : str, optional
        How to name ``out`` in messages.

    Returns
    -------
    list of str
        Every file written, sorted.
    """
    with staged_directory(out, owned=GRID_EVENTS_FILES, label=label) as stage:
        return write_events_files(results, stage, command=command, figures=figures)


def write_events_files(results: dict, stage, *, command: str, figures: bool = True) -> list[str]:
    """Write the files of :func:`write_events` into the (staged) folder ``stage``.

    Parameters
    ----------
    results : dict
        From :func:`~retrofit_control.workflows.grid.events.run_events`.
    stage : pathlib.Path
        The folder (e.g. :func:`~retrofit_control.files.atomic.staged_directory`'s).
    command : str
        The command line, quoted in ``report.md``.
    figures : bool
        Draw the figures (imports matplotlib).

    Returns
    -------
    list of str
        Every file in ``stage``, sorted.
    """
    names = draw_event_figures(results, stage) if figures else []
    write_results_files(stage, results, "events.npz")
    L = [f"# Retrofit controllers behind a limit on the {results['grid']} grid", "",
         f"Command: `{command}` (retrofit-control {results['retrofit_control_version']}; "
         f"{results['timing']['total_seconds']:.0f} s).", ""]  # fmt: skip
    L += events_markdown(results)
    L += [f"![{n}]({n})" for n in names if n.endswith(".png")]
    atomic_write_text(stage / "report.md", "\n".join(L) + "\n")
    return sorted(e.name for e in os.scandir(stage))


__all__ = [
    "FIGURE_VARIANTS",
    "GRID_EVENTS_FILES",
    "draw_event_figures",
    "events_markdown",
    "write_events",
    "write_events_files",
    "write_results_files",
]
