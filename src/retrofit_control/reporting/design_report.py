"""The files of ``retrofit design``: controllers, ``report.json``, ``report.md`` and its figures.

* :func:`write_design` — ``controller.npz``, ``controller.mat``, ``simple_controller.npz``,
  ``report.json`` and ``report.md`` (with figures), written atomically into one folder;
* :func:`report_markdown` — ``report.md``, the design for people, numbers from ``report.json``
  (:meth:`~retrofit_control.workflows.design.DesignResult.report`).

matplotlib is imported only when figures are written (:mod:`retrofit_control.reporting.design_figures`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from retrofit_control.files.atomic import atomic_write_bytes, atomic_write_text, staged_directory
from retrofit_control.files.matrices import (
    controller_arrays,
    interface_arrays,
    mat_bytes,
    npz_bytes,
    saturated_arrays,
)
from retrofit_control.workflows.design import DesignResult

#: Every file :func:`write_design` may write: an existing output folder may hold only these (it is
#: replaced whole, so a stale ``impulse.png`` does not survive a run without figures).
DESIGN_FILES = (
    "controller.npz",
    "controller.mat",
    "simple_controller.npz",
    "controller_discrete.npz",  # with --sample-time
    "report.json",
    "report.md",
    "impulse.png",
    "impulse.pdf",  # each figure also as PDF (reporting.plotting.VECTOR_FORMATS)
    "bode.png",
    "bode.pdf",
    "controller.png",  # the controller's own gains and K̂'s poles
    "controller.pdf",
    "fault.npz",  # a case with [grid]: the grid study's fault, simulated (workflows.design_grid)
    "fault.png",
    "fault.pdf",
)


def write_design(
    result: DesignResult, out_dir: str | os.PathLike, *, figures: bool = True, label: str | None = None
) -> Path:
    """Write the design's files into ``out_dir`` atomically (nothing changes there if a step fails).

    Files: ``controller.npz`` and ``controller.mat`` (arrays A, B, C, D of u = +K(y, w, v), eq. ssK,
    inputs ordered (y, w, v); string arrays ``inputs``, ``outputs`` and ``kind``; ``feedback_sign`` = +1),
    ``simple_controller.npz`` (the simple controller of eq. worec, same format), ``report.json``,
    ``report.md`` and, with ``figures``, ``impulse.png``, ``bode.png`` (ẑ and ž of eq. sstzd) and ``controller.png``
    (K's gains and K̂'s poles; 200 dpi, each with a PDF copy).  A design whose fault was simulated (a case with
    ``[grid]``, :mod:`retrofit_control.workflows.design_grid`) adds ``fault.npz`` (the traces in per unit) and,
    with ``figures``, ``fault.png``.

    Parameters
    ----------
    result : DesignResult
        From :func:`retrofit_control.workflows.design.design_case`.
    out_dir : path-like
        The output folder, replaced whole (:func:`retrofit_control.files.atomic.staged_directory`): created
        when missing; an existing one may hold only files of :data:`DESIGN_FILES`, and holds exactly the
        files of this design afterwards.
    figures : bool
        Also draw ``impulse.png``, ``bode.png``, ``controller.png`` and ``fault.png`` (imports matplotlib).
    label : str, optional
        How to name the folder in messages (e.g. ``"--out DIR"``).

    Returns
    -------
    pathlib.Path
        ``out_dir``.

    Raises
    ------
    OutputFileError
        The folder cannot be replaced (it is a file, holds other files) or writing failed; nothing
        changed in it.
    """
    out = Path(out_dir)
    report = result.report()
    text = json.dumps(report, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    arrays = controller_arrays(result.controller)
    if result.saturated is not None:
        arrays.update(saturated_arrays(result.saturated, result.case.interface))
    else:
        arrays.update(interface_arrays(result.case.interface))
    with staged_directory(out, owned=DESIGN_FILES, label=label) as stage:
        atomic_write_bytes(stage / "controller.npz", npz_bytes(arrays))
        atomic_write_bytes(stage / "controller.mat", mat_bytes(arrays))
        atomic_write_bytes(stage / "simple_controller.npz", npz_bytes(controller_arrays(result.simple)))
        if getattr(result, "sampled_controller", None) is not None:  # --sample-time: arrays A, B, C, D, dt, method
            atomic_write_bytes(stage / "controller_discrete.npz", npz_bytes(controller_arrays(result.sampled_controller)))
        atomic_write_text(stage / "report.json", text)
        traces = getattr(result, "fault", None)
        if traces is not None and traces.runs:
            atomic_write_bytes(stage / "fault.npz", npz_bytes(traces.arrays()))
        names = {}
        if figures:
            from retrofit_control.reporting.design_figures import (
                bode_figure,
                controller_figure,
                fault_figure,
                impulse_figure,
            )

            names["impulse"] = impulse_figure(result, stage / "impulse.png")
            names["bode"] = bode_figure(result, stage / "bode.png")
            names["controller"] = controller_figure(result, stage / "controller.png")
            if traces is not None and traces.runs:
                names["fault"] = fault_figure(traces, stage / "fault.png")
        atomic_write_text(stage / "report.md", report_markdown(result, report, names))
    return out


def _sampled_lines(sp: dict | None) -> list[str]:
    """report.md's lines on ``controller_discrete.npz`` (``--sample-time``)."""
    if not sp:
        return []
    out = [f"Sampled: `controller_discrete.npz`, K discretized at Ts = {sp['dt']:g} s ({sp['method']}; arrays `A`, "
           "`B`, `C`, `D`, `dt`, `method`). Theorem 3.3 does not cover it: the sampled-data loop (continuous G and "
           "Ḡ, sampled y, w, v, held u) is "
           + (f"**{sp['verdict']['verdict']}** under the given environment" if sp.get("verdict") else
              "not judged here (no `[environment]`)")
           + "; `retrofit check --controller controller_discrete.npz` judges random admissible environments."]
    if sp.get("largest_stable"):
        out.append("Largest sample time found stable under the given environment: " + ", ".join(
            f"{m} {_fmt(x['largest_stable'], 4)} s" for m, x in sp["largest_stable"].items()) + ".")
    return [*out, ""]


def _fault_lines(f: dict | None, figure: str | None) -> list[str]:
    """report.md's section on the grid study's fault (a case with ``[grid]``)."""
    if not f:
        return []
    head = ["## Fault at the grid", ""]
    if not f.get("simulated"):
        return [*head, f"`[grid]` {f['grid']}, generator {f['generator_bus']}: {f['note']}.", ""]
    rt = f.get("ride_through")
    lines = [
        *head,
        f"`[grid]` {f['grid']}, generator {f['generator_bus']}: the fault of `retrofit grid study`/`events` — bus "
        f"{f['fault_bus']} from {f['t_fault']:g} s to {f['t_clear']:g} s, "
        + (f"cleared by tripping {f['tripped']}, " if f["tripped"] else "cleared without a trip, ")
        + f"{f['t_end']:g} s of the nonlinear grid" + (f" ({f['engine']})" if f.get("engine") else "")
        + f" — with abs(u) ≤ {f['limit']:g} p.u. ({f['limit_from']}), "
        f"anti-windup {f['anti_windup']}"
        + (f", ride-through below {rt['voltage']:g} p.u. and {rt['hold']:g} s after" if rt else "")
        + f", {f['interface']} interface. The simple controller is clipped at the same limit. "
        "Per unit; ∫Δω² over the whole run; *no harm*: every machine's peak abs(Δω) within "
        f"{100 * (f['no_harm_tolerances']['peak_ratio'] - 1):g} % of no control and the final offset and δ drift "
        "not beyond its (the events judge's tolerances). Traces: `fault.npz`.",
        "",
        "| run | peak abs(Δω) | ∫Δω² dt | final Δω | δ drift [rad] | peak abs(u) raw / applied | limit hit (s) | "
        "worst peak ratio (machine) | no harm |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, m in f["runs"].items():
        if "failed" in m:
            lines.append(f"| {name} | failed: {_cell(m['failed'])} | | | | | | | |")
            continue
        ctl = name != "none"
        worst = f"{_fmt(m['worst_peak_ratio'], 4)} (bus {m['worst_machine_bus']})" if ctl else "—"
        lines.append(f"| {name} | {_fmt(m['peak_omega_k'], 4)} | {_fmt(m['energy_omega_k'], 4)} | "
                     f"{_fmt(m['final_omega_k'], 3)} | {_fmt(m['delta_k_drift'], 3)} | "
                     + (f"{_fmt(m['max_u_raw'], 3)} / {_fmt(m['max_u'], 3)} | {_fmt(m['limit_hit'])} "
                        f"({_fmt(m['time_clipped'], 3)}) | {worst} | {_fmt(m['no_harm'])} |" if ctl else
                        "— | — | — | — |"))  # fmt: skip
    lines += ["", f"Retrofit controller: **{'no harm' if f['no_harm'] else 'harm'}** against no control.", ""]
    if figure:
        lines += [f"Δω, u (raw dashed, applied solid), E_fd and abs(V) of {figure}.", "",
                  "![fault](fault.png) (vector: `fault.pdf`)", ""]  # fmt: skip
    return lines


def _fmt(x, digits: int = 6) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "**no**"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


def _cell(s) -> str:
    return str(s).replace("|", "\\|")


def report_markdown(result: DesignResult, report: dict | None = None, figures: dict | None = None) -> str:
    """``report.md``: the design for people, numbers from ``report.json``.

    Parameters
    ----------
    result : DesignResult
        The design.
    report : dict, optional
        ``result.report()`` when already computed.
    figures : dict, optional
        ``{"impulse": ..., "bode": ...}``: the figures written beside ``report.md`` (the value of
        ``"impulse"`` names the input of the impulse response); absent keys are left out.

    Returns
    -------
    str
    """
    r = report or result.report()
    m, mc, ev = r["model"], r["module_controller"], r["evaluation"]
    s = r["subsystem"]
    lines = [
        "# Retrofit controller design",
        "",
        f"Case `{r['case']}` (retrofit-control {r['retrofit_control_version']}).",
        "",
        f"Subsystem `{s['file']}`: {s['x']} states, u {s['u']}, v {s['v']}, d {s['d']}, w {s['w']}, z {s['z']}, y {s['y']}.",
        "",
        "## Controller",
        "",
        "u = +K(y, w, v) = K̂ ∘ XR (Theorem 3.3, eq. ssK): the module controller K̂ acts on the rectified "
        "signals (ŷ, ŵ). Whatever the environment, the network stays stable as long as it was stable "
        "without the controller (Definition 2.1).",
        "",
        "| item | value |",
        "|---|---|",
        f"| environment model | {m['kind']}, order {m['order']}" + (f" (`{m['file']}`)" if m["file"] else "") + " |",
    ]
    ident = m.get("identification")
    if ident:
        fit = ident.get("fit_mean")
        lines.append(
            f"| identification | {ident['method']}, order {ident['chosen_order']} ({_cell(ident['order_rule'])}), "
            + ("stable" if ident["stable"] else "**unstable** (allowed: Theorem 3.3)")
            + (f", fit {fit:.3f} on the identification data" if fit is not None else "")
            + (f", DC constraint {ident['dc_constraint']}" if ident.get("dc_constraint") else "")
            + " |"
        )
        sv = ", ".join(_fmt(x, 3) for x in ident["singular_values"][:8])
        lines.append(f"| leading singular values | {sv} |")
    slow = r.get("design_model_slowest_mode")
    if slow and slow.get("eigenvalue") is not None:
        re_, im_ = slow["eigenvalue"]
        lines.append(
            f"| slowest mode of G⁺ (eq. defGpls) | λ = {_fmt(re_, 4)}" + (f" ± {_fmt(im_, 4)}j" if im_ else "")
            + f", A⁺ {slow['verdict']['verdict']}" + (" (certified)" if slow["verdict"].get("certified") else "") + " |"
        )
    lines += [
        f"| module controller | {mc['method']}, {mc['states']} states" + (f" (`{mc['file']}`)" if mc["file"] else "") + " |",
    ]
    for key, what in (("bandwidth", "K̂ band-limited"), ("reduction", "K̂ reduced")):  # installable K̂
        rd = mc.get(key)
        if rd:
            lines.append(f"| {what} ({rd['method']}) | {rd['full_order']} → {rd['order']} states, γ̂⁺ "
                         f"{_fmt(rd['gamma_hat_full'], 4)} → {_fmt(rd['gamma_hat'], 4)}, stabilizes G⁺: "
                         f"{rd['stabilizes']} |")
    if mc.get("fastest_pole") is not None:
        lines.append(f"| fastest pole of K̂ | {_fmt(mc['fastest_pole'], 4)} rad/s |")
    if mc["method"] in ("hinf", "h2"):
        lines.append(f"| α, ε_n, ε_x | {_fmt(mc['alpha'])}, {_fmt(mc['eps_n'])}, {_fmt(mc['eps_x'])} |")
    if mc["gamma"] is not None:
        lines.append(f"| γ (verified, regularized plant) | {_fmt(mc['gamma'])} |")
    if mc.get("gamma_optimal") is not None and mc.get("gamma_margin_applied"):
        lines.append(
            f"| γ at the optimum (design backed off by {_fmt(mc['gamma_margin'])}) | {_fmt(mc['gamma_optimal'])} |"
        )
    if mc["j_alpha"] is not None:
        lines.append(f"| J_α of G⁺ with K̂ (eq. Jalp) | {_fmt(mc['j_alpha'])} |")
    cond = mc.get("conditioning")
    if cond:
        loop = cond.get("loop_eigenvalue_condition")
        lines.append(
            f"| conditioning of K̂ | ‖A_K‖₁ {_fmt(cond['a_k_norm1'])}, "
            f"eigenvalue condition {_fmt(cond['a_k_eigenvalue_condition'])}, "
            f"eigenvector basis {_fmt(cond['a_k_eigenvector_condition'])}"
            + (f"; design loop eigenvalue condition {_fmt(loop)}" if loop is not None else "") + " |"
        )
    act = r.get("actuator")
    if act:
        cert = act["certificate"]
        lim = ", ".join("∞" if x is None else _fmt(x, 4) for x in act["limit"])
        rt = act["ride_through"]
        hold = ""
        if rt:
            hold = f", ride-through: u = 0 while abs(V) < {_fmt(rt['voltage'], 3)} p.u. and {_fmt(rt['hold'], 3)} s after"
        lines.append(f"| actuator | abs(u) ≤ {lim}, anti-windup {act['anti_windup']}{hold}, interface {act['interface']} |")
        region = cert.get("region")
        lines.append(
            f"| saturated loop certificate | **{cert['kind']}** ({_cell(cert['reason'])})"
            + (f"; region level {_fmt(region['level'], 3)}, ball radius {_fmt(region['radius'], 3)}" if region else "")
            + " |"
        )
    lines += [
        f"| retrofit controller | {r['controller']['states']} states, inputs (y, w, v) |",
        "",
        "Files: `controller.npz`, `controller.mat` (arrays `A`, `B`, `C`, `D`, `inputs`, `outputs`, "
        "`feedback_sign` = +1), `simple_controller.npz` (u = K̂(y, w), eq. worec, for comparison only).",
        "",
        *_sampled_lines(r.get("sampled")),
        "Sign: the controller acts as **u = +K(y, w, v)**, positive feedback. In python-control close the loop "
        "with `control.feedback(plant, K, sign=1)`; the default `sign=-1` (also MATLAB's `feedback`) closes "
        "a different loop.",
        "",
        "## Evaluation",
        "",
    ]
    if ev is None:
        lines += ["No `[environment]` in the case: no closed-loop numbers. ẑ below is G⁺ closed with K̂.", ""]
    else:
        rr, sm = ev["retrofit"], ev["simple"]
        lines += [
            "| quantity | value |",
            "|---|---|",
            f"| ‖Ḡ − Ḡ_apx‖∞ (eq. modeler) | {_fmt(m['modeling_error_hinf']) if m['modeling_error_finite'] else '∞'} |",
            f"| pre-existing network stable | {_fmt(ev['preexisting_stable'])} |",
            f"| ‖T_zd‖∞ without control | {_fmt(ev['no_control_hinf'])} |",
            f"| retrofit: stable | {_fmt(rr['stable'])} |",
            f"| retrofit: verdict | {rr.get('verdict', '—')}{' (certified)' if rr.get('certified') else ''} |",
            f"| retrofit: ‖T_zd‖∞ | {_fmt(rr['hinf'])} |",
            f"| γ̂⁺ = ‖T̂⁺_zd‖∞ | {_fmt(rr['gamma_hat'])} |",
            f"| γ̌⁺ (eq. Tul2) | {_fmt(rr['gamma_check'])} |",
            f"| \\|γ̌⁺ − γ̂⁺\\| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺ (Theorem 3.2) | {_fmt(rr['bounds_hold'])} |",
            f"| simple controller: stable | {_fmt(sm['stable'])} |",
            f"| simple controller: verdict | {sm.get('verdict', '—')} |",
            f"| simple controller: ‖T_zd‖∞ | {_fmt(sm['hinf']) if sm['stable'] else sm.get('verdict', 'unstable')} |",
            "",
        ]
    figures = figures or {}
    if "impulse" in figures:
        lines += [
            "## Responses",
            "",
            f"Impulse response to {figures['impulse']}: z = ẑ + ž, where ẑ is G⁺ closed with K̂ and ž is driven "
            "by the modeling error (eq. sstzd).",
            "",
            "![impulse response](impulse.png) (vector: `impulse.pdf`)",
            "",
        ]
    if "bode" in figures:
        lines += [
            "Largest singular value of T̂⁺_zd (d → ẑ) and of d → ž over frequency.",
            "",
            "![Bode magnitude](bode.png) (vector: `bode.pdf`)",
            "",
        ]
    if "controller" in figures:
        lines += [
            f"The controller to install ({figures['controller']}): the largest singular value of u = K(y, w, v) "
            "from each input group, and the poles of K̂.",
            "",
            "![controller](controller.png) (vector: `controller.pdf`)",
            "",
        ]
    lines += _fault_lines(r.get("fault"), figures.get("fault"))
    if r["warnings"]:
        lines += ["## Warnings", ""] + [f"- {w}" for w in r["warnings"]] + [""]
    return "\n".join(lines)


__all__ = ["report_markdown", "write_design"]
