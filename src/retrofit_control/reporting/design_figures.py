"""Figures of ``report.md``: impulse response and Bode magnitude of ẑ and ž (eq. sstzd, Fig. fignewsigflow).

Uses matplotlib's Agg backend; imported only when figures are written.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import scipy.linalg as sla  # noqa: E402

from retrofit_control.files.atomic import atomic_write_bytes  # noqa: E402
from retrofit_control.linalg.lti import LTI  # noqa: E402


def _save(fig, path: str | Path) -> None:
    """The figure as PNG (110 dpi) through the atomic writer (errors name the file), then closed."""
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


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


def _sigma_max(sys: LTI, omega: np.ndarray) -> np.ndarray:
    """Largest singular value of the frequency response (SLICOT TB05AD through python-control: a
    Hessenberg form once, instead of one dense complex solve per frequency)."""
    if sys.n_inputs == 0 or sys.n_outputs == 0:
        return np.zeros(len(omega))
    if sys.n_states == 0:
        return np.full(len(omega), np.linalg.norm(sys.D, 2))
    import control

    resp = control.ss(sys.A, sys.B, sys.C, sys.D).frequency_response(omega)
    H = np.asarray(resp.complex).reshape(sys.n_outputs, sys.n_inputs, len(omega))
    return np.array([np.linalg.norm(H[:, :, k], 2) for k in range(len(omega))])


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
    """Impulse response d[channel] → ẑ and → ž (and z = ẑ + ž) of a design; saves a PNG.

    Returns
    -------
    str
        A short description of the input, for the report's caption.
    """
    zhat = result.zhat
    ev = result.evaluation
    systems = [zhat] + ([ev.cascade.zcheck] if ev else [])
    t = np.linspace(0.0, min(_horizon(systems), 60.0), n_points)
    yh = _impulse(zhat, channel, t)
    panels = [("ẑ (G⁺ closed with K̂)", yh)]
    if ev is not None:
        yc = _impulse(ev.cascade.zcheck, channel, t)
        panels.append(("ž (driven by the modeling error)", yc))
        panels.append(("z = ẑ + ž", yh + yc))
    fig, axes = plt.subplots(len(panels), 1, figsize=(7.0, 2.3 * len(panels)), sharex=True, squeeze=False)
    for ax, (title, y) in zip(axes[:, 0], panels):
        for i in range(y.shape[1]):
            ax.plot(t, y[:, i], lw=1.0, label=f"{i}")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time t [s]")
    if yh.shape[1] <= 8:
        axes[0, 0].legend(title="component", fontsize=7, ncol=min(yh.shape[1], 8), loc="upper right")
    fig.tight_layout()
    _save(fig, path)
    return f"a unit impulse in d[{channel}]"


def bode_figure(result, path: str | Path, *, omega: np.ndarray | None = None) -> str:
    """Largest singular value of d → ẑ and d → ž over frequency (log–log); saves a PNG."""
    omega = np.logspace(-2, 2, 400) if omega is None else omega
    fig, ax = plt.subplots(figsize=(7.0, 3.6))
    ax.loglog(omega, _sigma_max(result.zhat, omega), label="d → ẑ  (T̂⁺_zd)")
    ev = result.evaluation
    if ev is not None:
        ax.loglog(omega, _sigma_max(ev.cascade.zcheck, omega), label="d → ž")
        ax.loglog(omega, _sigma_max(ev.cascade.t_zd(), omega), "k--", lw=0.8, label="d → z")
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("largest singular value")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)
    return "largest singular value"
