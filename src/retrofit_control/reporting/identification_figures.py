"""Figures and the report section of the identification study (matplotlib, Agg backend).

``identification_figures(study, out_dir)`` writes each figure as PNG (200 dpi) and PDF (PNG only inside
:func:`~retrofit_control.reporting.plotting.figure_formats`, as ``retrofit reproduce`` without ``--pdf``) and returns
the PNG names;
``identification_report_section(study, figure_names)`` returns the markdown section;
``validation_figure(doc, path)`` writes the figure ``model_validation.png`` of ``retrofit identify`` from its
validation JSON (σ_max over frequency, the fit per channel, the singular values with the chosen order).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.ticker import NullFormatter

from retrofit_control.files.atomic import atomic_write_bytes
from retrofit_control.reporting.plotting import DPI, TEX, plt, save_figure


def _val(x):
    return np.nan if x is None else float(x)


def identification_figures(study: dict, out_dir: str | os.PathLike) -> list[str]:
    """Write the study's figures (PNG and PDF) into ``out_dir``; return the PNG file names.

    ``identification_record_length.png`` (modeling error and ‖T_zd‖∞ vs record length, balanced
    truncation dashed), ``identification_order.png`` (the same vs order) and
    ``identification_stress.png`` (‖T_zd‖∞ of the retrofit and the simple controller in the stress cases).

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.workflows.reproduce.identification.run_identification_study`.
    out_dir : path-like
        Target folder (created).

    Returns
    -------
    list of str
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = []
    rl = study["record_length"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, kc in enumerate(rl["kcs"]):
        rows = [r for r in rl["rows"] if r["kc"] == kc]
        L = [r["length"] for r in rows]
        c = f"C{i}"
        ax[0].loglog(L, [_val(r["modeling_error"]) for r in rows], "o-", color=c, label=f"identified, {TEX['kc']} = {kc:g}")
        ax[1].semilogx(L, [_val(r["tzd"]) for r in rows], "s-", color=c, label=f"retrofit, {TEX['kc']} = {kc:g}")
        ref = rl["balanced_truncation"][str(kc)]
        ax[0].axhline(_val(ref["modeling_error"]), color=c, ls="--", lw=1)
        ax[1].axhline(_val(ref["tzd"]), color=c, ls="--", lw=1)
    ax[0].set(xlabel="record length [s]", ylabel=f"modeling error {TEX['model_error']}",
              title=f"modeling error, order {rl['order']}")
    ax[1].set(xlabel="record length [s]", ylabel=f"retrofit {TEX['tzd']}",
              title=f"retrofit performance ({TEX['alpha']} = 0.2)")
    for a in ax:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=7)
        a.set_xticks(rl["lengths"], [f"{x:g}" for x in rl["lengths"]])  # short ranges: no overlapping minor labels
        a.xaxis.set_minor_formatter(NullFormatter())
    fig.text(0.5, -0.02, "dashed: balanced truncation of the same order", ha="center", fontsize=8)
    names.append(save_figure(fig, out_dir, "identification_record_length.png", bbox_inches="tight"))

    od = study["order"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for i, kc in enumerate(od["kcs"]):
        rows = [r for r in od["rows"] if r["kc"] == kc]
        n = [r["order"] for r in rows]
        c = f"C{i}"
        ident, bt = f"identified, {TEX['kc']} = {kc:g}", f"bal. trunc., {TEX['kc']} = {kc:g}"
        ax[0].semilogy(n, [_val(r["identified"]["modeling_error"]) for r in rows], "o-", color=c, label=ident)
        ax[0].semilogy(n, [_val(r["balanced_truncation"]["modeling_error"]) for r in rows], "x--", color=c, label=bt)
        ax[1].plot(n, [_val(r["identified"]["tzd"]) for r in rows], "s-", color=c, label=ident)
        ax[1].plot(n, [_val(r["balanced_truncation"]["tzd"]) for r in rows], "x--", color=c, label=bt)
    ax[0].set(xlabel=f"model order {TEX['napx']}", ylabel=f"modeling error {TEX['model_error']}",
              title=f"modeling error ({od['length']:g} s of data)")
    ax[1].set(xlabel=f"model order {TEX['napx']}", ylabel=f"retrofit {TEX['tzd']}",
              title=f"retrofit performance ({TEX['alpha']} = 0.2)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    names.append(save_figure(fig, out_dir, "identification_order.png", bbox_inches="tight"))

    st = study["stress"]["rows"]
    # horizontal bars: one row per case, so the case labels stay horizontal and never overlap
    fig, ax = plt.subplots(figsize=(9.0, max(3.0, 0.42 * len(st) + 1.2)))
    y = np.arange(len(st))[::-1]
    ret = [_val(r["tzd"]) for r in st]
    sim = [_val(r.get("simple_tzd")) for r in st]
    ax.barh(y + 0.2, ret, 0.4, label="retrofit controller")
    ax.barh(y - 0.2, [s if np.isfinite(s) else 0 for s in sim], 0.4, label="simple controller $u = \\hat{K}(y, w)$")
    top = np.nanmax(ret + sim) if np.any(np.isfinite(ret + sim)) else 1.0
    for k, r in enumerate(st):
        if not r.get("simple_stable", True):
            ax.text(0.01 * top, y[k] - 0.2, "unstable", ha="left", va="center", fontsize=7, color="red")
        if not r["model_stable"]:
            ax.text(ret[k] + 0.01 * top, y[k] + 0.2, "model unstable", ha="left", va="center", fontsize=7)
    ax.set_yticks(y, [f"{r['case']}, {TEX['kc']} = {r['kc']:g}, seed {r['seed']}" for r in st], fontsize=7)
    ax.set_xlim(0, 1.2 * top)
    ax.set(xlabel=TEX["tzd"], ylabel="stress case", title="stress cases: bad identification data")
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(True, axis="x", alpha=0.3)
    names.append(save_figure(fig, out_dir, "identification_stress.png", bbox_inches="tight"))
    return names


def _f(x, fmt=".3f"):
    return "—" if x is None else ("∞" if not np.isfinite(x) else format(x, fmt))


def identification_report_section(study: dict, figure_names: list[str] | tuple[str, ...] = ()) -> str:
    """The markdown section "Environment models from data" of the reproduction report.

    Parameters
    ----------
    study : dict
        From :func:`~retrofit_control.workflows.reproduce.identification.run_identification_study`.
    figure_names : sequence of str
        The study's PNG figures written beside the report.
    """
    s = study.get("settings", {})
    lines = ["## Environment models from data (identification)", ""]
    lines.append(
        "Ḡ_apx identified from simulated records of w and v (Assumption 2.2): the pre-existing network driven "
        f"through u and d by {s.get('excitation', 'white noise')}, sampled every {s.get('dt', 0.1)} s with "
        f"measurement noise at {s.get('snr_db')} dB SNR; ARX least-squares Markov parameters + ERA "
        "(`retrofit_control.envmodels.identification`), first-order-hold continuous-time conversion, "
        + ("known feedthrough D₀ (the operator's own link stiffness). " if s.get("feedthrough_known") else
           "feedthrough estimated from the data. ")
        + f"K̂ by H∞ design with α = {s.get('alpha', 0.2)}; dashed lines / columns: balanced truncation of the same "
        "order (Fig. 8)."
    )
    lines.append("")
    rl = study["record_length"]
    lines += [f"### Modeling error and ‖T_zd‖∞ vs record length (order {rl['order']})", "",
              "| k_c | record [s] | ‖Ḡ−Ḡ_apx‖∞ | ‖T_zd‖∞ retrofit | stable | held-out fit | bal. trunc. error "
              "| bal. trunc. ‖T_zd‖∞ |",
              "|---|---|---|---|---|---|---|---|"]
    for r in rl["rows"]:
        ref = rl["balanced_truncation"][str(r["kc"])]
        lines.append(
            f"| {r['kc']:g} | {r['length']:g} | {_f(r['modeling_error'])} | {_f(r['tzd'])} | {r['retrofit_stable']} | "
            f"{_f(r['fit'], '.2f')} | {_f(ref['modeling_error'])} | {_f(ref['tzd'])} |"
        )
    od = study["order"]
    lines += ["", f"### vs order ({od['length']:g} s of data)", "",
              "| k_c | order | identified error | identified ‖T_zd‖∞ | bal. trunc. error | bal. trunc. ‖T_zd‖∞ |",
              "|---|---|---|---|---|---|"]
    for r in od["rows"]:
        i, b = r["identified"], r["balanced_truncation"]
        lines.append(f"| {r['kc']:g} | {r['order']} | {_f(i['modeling_error'])} | {_f(i['tzd'])} | "
                     f"{_f(b['modeling_error'])} | {_f(b['tzd'])} |")
    st = study["stress"]
    lines += ["", "### Stress cases (bad data)", "",
              f"Retrofit loop stable in every designed case: **{st['all_retrofit_stable']}** ({st['n_designed']} designs; "
              f"{st['n_unstable_models']} identified model(s) unstable). The simple controller u = K̂(y, w) of the same "
              f"K̂ destabilizes the network in {st['n_simple_unstable']} of them.", "",
              "| case | k_c | seed | model order | model stable | ‖Ḡ−Ḡ_apx‖∞ | retrofit stable | retrofit ‖T_zd‖∞ "
              "| simple stable | simple ‖T_zd‖∞ |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in st["rows"]:
        lines.append(
            f"| {r['case']} | {r['kc']:g} | {r['seed']} | {r['order']} | {r['model_stable']} | {_f(r['modeling_error'])} | "
            f"{r['retrofit_stable']} | {_f(r['tzd'])} | {r.get('simple_stable')} | {_f(r.get('simple_tzd'))} |"
        )
    gr = study["grounding"]
    lines += ["", f"### Steady state (grounding), order {gr['order']}, {gr['length']:g} s", "",
              "Momentum residual max(|1ᵀḠ_apx(0)|, |Ḡ_apx(0)1|)/max|Ḡ_apx(0)| (0 for the true environment) and whether "
              "G⁺ keeps the network's zero eigenvalue (common angle); `dc_constraint=\"momentum\"` adjusts D only.", "",
              "| k_c | model | momentum residual | zero mode kept | ‖Ḡ−Ḡ_apx‖∞ | ‖T_zd‖∞ | held-out fit |",
              "|---|---|---|---|---|---|---|"]
    for r in gr["rows"]:
        lines.append(f"| {r['kc']:g} | {r['model']} | {r['momentum_residual']:.2e} | {r['zero_mode_kept']} | "
                     f"{_f(r['modeling_error'])} | {_f(r['tzd'])} | {_f(r['fit'], '.2f')} |")
    lines.append("")
    for name in figure_names:
        lines += [f"![{name}]({name})", ""]
    lines.append(f"Computed in {study.get('seconds', float('nan')):.1f} s"
                 + (" (quick mode)." if s.get("quick") else "."))
    return "\n".join(lines) + "\n"


def _floats(xs) -> np.ndarray:
    return np.array([np.nan if x is None else float(x) for x in (xs or [])], dtype=float)


#: Fits below this are drawn at it (a diverging prediction has fit −∞); the value is written on the bar.
FIT_FLOOR = -1.0


def validation_figure_png(doc: dict) -> bytes:
    """The validation figure of ``retrofit identify`` as PNG bytes (:data:`~.plotting.DPI` dots per inch).

    Left: σ_max(Ḡ_apx(jω)) — with the truth, σ_max(Ḡ(jω)) and the error σ_max((Ḡ − Ḡ_apx)(jω)) with its
    peak ‖Ḡ − Ḡ_apx‖∞ — between a decade below 2π/T and the Nyquist frequency π/Δt (the band below 2π/T, which
    the record does not resolve, shaded).  Middle: the NRMSE fit per v channel on the identification data, on
    the held-out tail and on a validation record.  Right: the singular values with the chosen order marked.

    Parameters
    ----------
    doc : dict
        ``model_validation.json`` (:meth:`~retrofit_control.envmodels.identification.report.ValidationReport.as_json`).

    Returns
    -------
    bytes
    """
    import io

    fr = doc["frequency_response"]
    om = _floats(fr["frequencies"])
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.0), gridspec_kw={"width_ratios": [1.5, 1, 1]})
    a = ax[0]
    a.loglog(om, _floats(fr["sigma_max_model"]), color="C0", label=r"model $\sigma_{\max}(\bar{G}_{\mathrm{apx}})$")
    if fr.get("sigma_max_truth") is not None:
        a.loglog(om, _floats(fr["sigma_max_truth"]), color="k", lw=1.2, label=r"truth $\sigma_{\max}(\bar{G})$")
        a.loglog(om, _floats(fr["sigma_max_error"]), color="C3", ls="--",
                 label=r"error $\sigma_{\max}(\bar{G} - \bar{G}_{\mathrm{apx}})$")
        err = doc.get("error") or {}
        if err.get("peak") is not None:
            hinf = err.get("hinf")
            txt = f"{TEX['model_error']} = {hinf:.3g}" if hinf is not None else "unstable model: ‖Δ‖∞ = ∞"
            a.plot([err["peak_frequency"]], [err["peak"]], "o", color="C3", label=txt)
    rec = fr.get("record_frequency")
    if rec is not None and om.size:
        a.axvspan(om[0], rec, color="0.9", zorder=0, label="below 2π/T (not in the record)")
    if fr.get("nyquist") is not None:
        a.axvline(fr["nyquist"], color="0.5", lw=0.8, ls=":")
    a.set(xlabel=f"{TEX['omega']} [rad/s] (up to the Nyquist frequency π/Δt)", ylabel=TEX["sigma_max"],
          title="frequency response")
    a.grid(True, which="both", alpha=0.3)
    a.legend(fontsize=7)

    a = ax[1]
    series = [("identification data", doc.get("fit"))]
    ho = doc.get("holdout") or {}
    if ho.get("fit") is not None:
        series.append((f"held-out last {100 * ho['fraction']:.0f} %", ho["fit"]))
    va = doc.get("validation") or {}
    if va.get("fit") is not None:
        series.append(("validation record", va["fit"]))
    nch = max(len(f or []) for _, f in series)
    width = 0.8 / len(series)
    for i, (name, f) in enumerate(series):
        vals = _floats(f)
        vals = np.where(np.isnan(vals), FIT_FLOOR, vals)
        x = np.arange(vals.size) + (i - (len(series) - 1) / 2) * width
        a.bar(x, np.maximum(vals, FIT_FLOOR), width, color=f"C{i}", label=name)
        for xi, vi in zip(x, vals, strict=True):
            if vi < FIT_FLOOR:
                a.text(xi, FIT_FLOOR, f"{vi:.3g}", ha="center", va="bottom", fontsize=6, rotation=90)
    a.axhline(0, color="k", lw=0.6)
    a.set_xticks(range(nch), [f"v[{j}]" for j in range(nch)])
    a.set_ylim(FIT_FLOOR * 1.05, 1.05)
    a.set(ylabel="NRMSE fit (1 = perfect)", title="fit per channel")
    a.legend(fontsize=7, loc="lower left")
    a.grid(True, axis="y", alpha=0.3)

    a = ax[2]
    S = _floats(doc.get("singular_values"))
    r = int(doc.get("chosen_order") or 0)
    if S.size:
        k = np.arange(1, S.size + 1)
        a.semilogy(k, S, "o-", ms=3, color="0.5")
        a.semilogy(k[:r], S[:r], "o", ms=4, color="C0", label=f"chosen order {r} ({doc.get('order_rule', '')})")
        a.axvline(r + 0.5, color="C0", ls="--", lw=1)
    a.set(xlabel="index r", ylabel=r"singular value $\sigma_r$", title=f"singular values ({doc.get('method', '')})")
    a.grid(True, which="both", alpha=0.3)
    if S.size:
        a.legend(fontsize=7)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.14, top=0.92, wspace=0.25)  # fixed: no layout pass
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def validation_figure(doc: dict, path: str | os.PathLike, *, label: str | None = None) -> str:
    """Write :func:`validation_figure_png` to ``path`` atomically (a new or a regular file); return ``path``.

    Parameters
    ----------
    doc : dict
        The validation JSON (:func:`~retrofit_control.files.identification.save_validation` returns it).
    path : path-like
        The PNG file, e.g. ``model_validation.png``.
    label : str, optional
        How to name the file in messages.

    Returns
    -------
    str
    """
    atomic_write_bytes(path, validation_figure_png(doc), label=label)
    return os.fspath(path)
