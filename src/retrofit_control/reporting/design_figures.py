"""Figures of ``report.md``: impulse response and Bode magnitude of ẑ and ž (eq. sstzd, Fig. fignewsigflow).

Each figure is written as PNG (200 dpi) and PDF (:func:`~retrofit_control.reporting.plotting.save_figure`);
matplotlib (Agg backend) is imported only when figures are written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.linalg as sla

from retrofit_control.linalg.lti import LTI
from retrofit_control.reporting.plotting import TEX, plt, save_figure


def _impulse(sys: LTI, channel: int, t: np.ndarray) -> np.ndarray:
    """y(t) = C e^{At} B e_channel on a uniform grid, shape (len(t), outputs)."""
    if sys.n_states == 0:
        return np.zeros((len(t), sys.n_outputs))
    Ad = sla.expm(sys.A * (t[1] - t[0]))
    x = sys.B[:, channel].copy()
    out = np.empty((len(t), sys.n_outputs))
    for k in range(len(t)):
        out[k] = sys.C @ x
        x = Ad @ x
    return out


def _response(sys: LTI, omega: np.ndarray) -> np.ndarray:
    """The frequency response, ``(outputs, inputs, len(omega))`` (SLICOT TB05AD through python-control: a
    Hessenberg form once, instead of one dense complex solve per frequency)."""
    if sys.n_states == 0 or sys.n_inputs == 0 or sys.n_outputs == 0:
        return np.repeat(np.asarray(sys.D, dtype=complex)[:, :, None], len(omega), axis=2)
    import control

    resp = control.ss(sys.A, sys.B, sys.C, sys.D).frequency_response(omega)
    return np.asarray(resp.complex).reshape(sys.n_outputs, sys.n_inputs, len(omega))


def _sigma_of(H: np.ndarray) -> np.ndarray:
    """Largest singular value of each frequency's response ``H[:, :, k]`` (zero for an empty one)."""
    if H.shape[0] == 0 or H.shape[1] == 0:
        return np.zeros(H.shape[2])
    return np.array([np.linalg.norm(H[:, :, k], 2) for k in range(H.shape[2])])


def _sigma_max(sys: LTI, omega: np.ndarray) -> np.ndarray:
    """Largest singular value of the frequency response (:func:`_response`)."""
    return _sigma_of(_response(sys, omega))


#: The impulse figure ends when every response has stayed below this fraction of its peak (times 1.5).
SETTLED = 0.02


def _window(systems: list[LTI], channel: int) -> float:
    """The impulse figure's time window: 1.5 × the time after which every response of d[channel] stays below
    :data:`SETTLED` of its peak (searched within :func:`_horizon`), at least 1 s."""
    horizon = _horizon(systems)
    t = np.linspace(0.0, horizon, 4001)
    last = 0.0
    for sys in systems:
        y = np.max(np.abs(_impulse(sys, channel, t)), axis=1)
        peak = float(np.max(y)) if y.size else 0.0
        if peak > 0:
            above = np.flatnonzero(y > SETTLED * peak)
            last = max(last, float(t[above[-1]]) if above.size else 0.0)
    return float(np.clip(1.5 * last, 1.0, horizon))


def _horizon(systems: list[LTI]) -> float:
    """A time horizon of about five slowest visible time constants, between 10 and 200 s."""
    rates = []
    for s in systems:
        if s.n_states:
            re = -np.linalg.eigvals(s.A).real
            re = re[re > 1e-6]
            if re.size:
                rates.append(re.min())
    if not rates:
        return 20.0
    return float(np.clip(5.0 / min(rates), 10.0, 200.0))


def impulse_figure(result, path: str | Path, *, channel: int = 0, n_points: int = 1500) -> str:
    """Impulse response d[channel] → ẑ and → ž (and z = ẑ + ž) of a design; saves a PNG and a PDF.

    Parameters
    ----------
    result : DesignResult
        From :func:`retrofit_control.workflows.design.design_case`.
    path : path-like
        The PNG file (the PDF gets the same stem).
    channel : int
        The disturbance input d[channel] that receives the unit impulse.
    n_points : int
        Samples of the time grid.

    Returns
    -------
    str
        A short description of the input, for the report's caption.
    """
    path = Path(path)
    labels = result.case.subsystem.labels
    zhat = result.zhat
    ev = result.evaluation
    systems = [zhat] + ([ev.cascade.zcheck] if ev else [])
    t = np.linspace(0.0, _window(systems, channel), n_points)
    yh = _impulse(zhat, channel, t)
    panels = [(f"{TEX['zhat']} ({TEX['gplus']} closed with {TEX['khat']})", TEX["zhat"], yh)]
    if ev is not None:
        yc = _impulse(ev.cascade.zcheck, channel, t)
        panels.append((f"{TEX['zcheck']} (driven by the modeling error)", TEX["zcheck"], yc))
        panels.append((f"{TEX['z']} = {TEX['zhat']} + {TEX['zcheck']}", TEX["z"], yh + yc))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.0, 2.6 * len(panels)), sharex=True, squeeze=False)
    for ax, (title, ylabel, y) in zip(axes[:, 0], panels):
        for i in range(y.shape[1]):
            ax.plot(t, y[:, i], lw=1.0, label=labels["z"][i])
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(ylabel if y.shape[1] > 1 else f"{ylabel}: {labels['z'][0]}")
        ax.set_xlabel("time $t$ [s]")
        ax.tick_params(labelbottom=True)
        ax.grid(alpha=0.3)
    if yh.shape[1] <= 8:
        axes[0, 0].legend(title="output", fontsize=7, ncol=min(yh.shape[1], 8), loc="upper right")
    fig.tight_layout()
    save_figure(fig, path.parent, path.name)
    name = labels["d"][channel]
    return f"a unit impulse in {name}" + ("" if name == f"d[{channel}]" else f" (d[{channel}])")


def bode_figure(result, path: str | Path, *, omega: np.ndarray | None = None) -> str:
    """Largest singular value of d → ẑ and d → ž over frequency (log–log); saves a PNG and a PDF.

    Parameters
    ----------
    result : DesignResult
        From :func:`retrofit_control.workflows.design.design_case`.
    path : path-like
        The PNG file (the PDF gets the same stem).
    omega : numpy.ndarray, optional
        Frequencies (rad/s); default 400 points from 1e-2 to 1e2.

    Returns
    -------
    str
        What is plotted, for the report's caption.
    """
    path = Path(path)
    omega = np.logspace(-2, 2, 400) if omega is None else omega
    fig, ax = plt.subplots(figsize=(7.0, 3.8))
    ax.loglog(omega, _sigma_max(result.zhat, omega), label=f"$d \\to$ {TEX['zhat']}  ($\\hat{{T}}^{{+}}_{{zd}}$)")
    ev = result.evaluation
    if ev is not None:
        ax.loglog(omega, _sigma_max(ev.cascade.zcheck, omega), label=f"$d \\to$ {TEX['zcheck']}")
        ax.loglog(omega, _sigma_max(ev.cascade.t_zd(), omega), "k--", lw=0.8, label=f"$d \\to$ {TEX['z']}")
    ax.set_xlabel(f"frequency {TEX['omega']} [rad/s]")
    ax.set_ylabel(f"largest singular value {TEX['sigma_max']}")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path.parent, path.name)
    return "largest singular value"


def controller_figure(result, path: str | Path, *, omega: np.ndarray | None = None) -> str:
    """The installed controller itself: σ_max of u = K(y, w, v) from each input group over frequency, the phase of
    each group's strongest channel (the one of largest peak gain), and the poles of K (eq. ssK) and of the module
    controller K̂ (eq. modcons) in the complex plane; saves a PNG and a PDF.

    K = (K̂ after the rectifier, eq. ssK) is what runs on the hardware; its gain from y, w and v and the
    speed of K̂'s poles are what an engineer checks before installing it (bandwidth, noise amplification).

    Parameters
    ----------
    result : DesignResult
        From :func:`retrofit_control.workflows.design.design_case`.
    path : path-like
        The PNG file (the PDF gets the same stem).
    omega : numpy.ndarray, optional
        Frequencies (rad/s); default 400 points from 1e-2 to 1e3.

    Returns
    -------
    str
        What is plotted, for the report's caption.
    """
    path = Path(path)
    omega = np.logspace(-2, 3, 400) if omega is None else omega
    K = result.controller.lti
    G = result.case.subsystem
    fig = plt.figure(figsize=(10.0, 5.6))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.6, 1.0], height_ratios=[1.4, 1.0])
    ax = fig.add_subplot(grid[0, 0])
    axh = fig.add_subplot(grid[1, 0], sharex=ax)
    axp = fig.add_subplot(grid[:, 1])
    start = 0
    in_names = list(getattr(K, "inputs", ()) or ())
    for group in ("y", "w", "v"):
        k = getattr(G.dims, group)
        if k:
            part = LTI(K.A, K.B[:, start : start + k], K.C, K.D[:, start : start + k])
            H = _response(part, omega)
            (line,) = ax.loglog(omega, np.maximum(_sigma_of(H), 1e-300), label=f"from {group}")
            # the phase of the group's strongest channel (largest peak gain): the Bode phase an engineer reads
            o, j = np.unravel_index(int(np.argmax(np.max(np.abs(H), axis=2))), H.shape[:2])
            name = in_names[start + j] if len(in_names) > start + j else f"{group}[{j}]"
            axh.semilogx(omega, np.degrees(np.unwrap(np.angle(H[o, j]))), color=line.get_color(),
                         label=f"from {name}")  # fmt: skip
        start += k
    ax.set_xlabel(f"frequency {TEX['omega']} [rad/s]")
    ax.set_ylabel(f"{TEX['sigma_max']} of $K$ to {G.labels['u'][0] if G.dims.u == 1 else 'u'}")
    ax.set_title(f"retrofit controller $K$ ({K.n_states} states)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    axh.set_xlabel(f"frequency {TEX['omega']} [rad/s]")
    axh.set_ylabel("phase [deg]")
    axh.set_title("phase of each group's strongest channel", fontsize=9)
    axh.grid(alpha=0.3, which="both")
    axh.legend(fontsize=6)
    Ah = result.module_controller.lti.A
    poles = np.linalg.eigvals(Ah) if Ah.size else np.zeros(0, dtype=complex)
    installed = np.linalg.eigvals(K.A) if K.A.size else np.zeros(0, dtype=complex)
    axp.plot(installed.real, installed.imag, "o", mfc="none", color="C0", ms=7, label=f"$K$ ({installed.size})")
    axp.plot(poles.real, poles.imag, "x", color="C3", ms=6, label=f"{TEX['khat']} ({poles.size})")
    axp.legend(fontsize=7, loc="upper left")
    everything = np.concatenate([poles, installed])
    axp.axvline(0.0, color="k", lw=0.6)
    fastest = float(np.max(np.abs(poles))) if poles.size else 0.0
    re_max = float(np.max(np.abs(everything.real))) if everything.size else 1.0
    im_max = float(np.max(np.abs(everything.imag))) if everything.size else 1.0
    axp.set_xscale("symlog", linthresh=1.0)  # rad/s: linear within ±1, logarithmic beyond
    axp.set_yscale("symlog", linthresh=1.0)
    axp.set_xlim(-3.0 * max(re_max, 1.0), 3.0)
    axp.set_ylim(-3.0 * max(im_max, 1.0), 3.0 * max(im_max, 1.0))
    axp.set_xlabel("Re (rad/s)")
    axp.set_ylabel("Im (rad/s)")
    axp.set_title(f"poles of $K$ and {TEX['khat']} ({TEX['khat']}'s fastest abs {fastest:.3g} rad/s)", fontsize=10)
    axp.grid(alpha=0.3, which="both")
    fig.tight_layout()
    save_figure(fig, path.parent, path.name)
    return f"{K.n_states}-state controller, module controller's fastest pole {fastest:.3g} rad/s"



#: Colours and labels of the fault runs (``retrofit design`` on a case with ``[grid]``).
FAULT_STYLE = {"none": ("0.55", "no control"), "retrofit": ("C0", "retrofit $K$"), "simple": ("C3", "simple")}


def fault_figure(traces, path: str | Path) -> str:
    """The grid study's fault at the case's generator k: Δω_k, u (raw dashed, applied solid), E_fd,k and abs(V_k),
    all in per unit over time in s, for no control, the retrofit and the simple controller; saves a PNG and a PDF.

    The time axis runs from 0.5 s before the fault to ``traces.window`` (1.5 × the latest settling time after the
    fault, as the impulse figure chooses its window).

    Parameters
    ----------
    traces : FaultTraces
        From :func:`retrofit_control.workflows.design_grid.fault_traces` (with runs).
    path : path-like
        The PNG file (the PDF gets the same stem).

    Returns
    -------
    str
        What is plotted, for the report's caption.
    """
    path = Path(path)
    k, bus, rep = traces.generator, traces.bus, traces.report
    fig, axes = plt.subplots(4, 1, figsize=(7.0, 9.0), sharex=True)
    ax_w, ax_u, ax_e, ax_v = axes
    for name, r in traces.runs.items():
        color, label = FAULT_STYLE[name]
        keep = r.t <= traces.window + 1e-9
        t = r.t[keep]
        lw = 2.2 if name == "none" else 1.0  # no control wide and grey: a controlled run on it shows as a line on it
        ax_w.plot(t, r.omega[keep, k], color=color, lw=lw, label=label)
        if name != "none":
            raw = r.u_raw if r.u_raw is not None else r.u
            ax_u.plot(t, raw[keep], color=color, lw=0.8, ls="--", label=f"{label}, raw")
            ax_u.plot(t, r.u[keep], color=color, lw=1.2, label=f"{label}, applied")
        ax_e.plot(t, r.efd[keep, k], color=color, lw=lw, label=label)
        ax_v.plot(t, r.vabs[keep, k], color=color, lw=lw, label=label)
    if np.isfinite(traces.limit):
        for s in (-1.0, 1.0):
            ax_u.axhline(s * traces.limit, color="0.5", lw=0.6, ls=":")
    for ax in axes:
        ax.axvspan(rep["t_fault"], rep["t_clear"], color="0.85", lw=0)
        ax.grid(alpha=0.3)
    ax_w.set_ylabel(f"Δω{bus} [pu]")
    ax_u.set_ylabel(f"u_avr{bus} [pu]")
    ax_e.set_ylabel(f"E_fd{bus} [pu]")
    ax_v.set_ylabel(f"abs(V{bus}) [pu]")
    ax_v.set_xlabel("time $t$ [s]")
    rt = rep.get("ride_through")
    hold = f", ride-through {rt['voltage']:g} p.u. + {rt['hold']:g} s" if rt else ""
    cleared = f"cleared by tripping {rep['tripped']}" if rep["tripped"] else "cleared without a trip"
    ax_w.set_title(f"fault at bus {rep['fault_bus']}, {rep['t_clear'] - rep['t_fault']:.2f} s, {cleared}; "
                   f"abs(u) ≤ {traces.limit:g}{hold} ({rep['interface']} v)", fontsize=9)  # fmt: skip
    ax_w.legend(fontsize=7, loc="upper right")
    ax_u.legend(fontsize=7, loc="upper right", ncol=2)
    ax_v.set_xlim(max(0.0, rep["t_fault"] - 0.5), traces.window)
    fig.tight_layout()
    save_figure(fig, path.parent, path.name)
    return f"generator {bus}, fault at bus {rep['fault_bus']} {cleared}"
