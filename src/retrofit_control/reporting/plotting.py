"""matplotlib set-up shared by every figure: the Agg backend, the resolution, PNG + PDF writing, labels.

Import ``plt`` from here (not ``matplotlib.pyplot`` directly) so that the Agg backend is selected before
pyplot loads; :func:`save_figure` writes every figure of the package with the same settings: a PNG at
:data:`DPI` dots per inch and a vector PDF beside it, both atomically.  Symbols in labels are matplotlib
mathtext (:data:`TEX`), so ‖T_zd‖∞, γ̂⁺ or k_c read as in the paper.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from retrofit_control.files.atomic import atomic_write_bytes  # noqa: E402

#: Resolution of every PNG figure (dots per inch).
DPI = 200
#: Vector formats written beside each PNG (same name, another suffix).
VECTOR_FORMATS = ("pdf",)

#: Mathtext of the symbols used in axis labels, legends and titles.
TEX = {
    "kc": r"$k_c$",
    "alpha": r"$\alpha$",
    "tzd": r"$\|T_{zd}\|_\infty$",
    "gamma_hat": r"$\hat{\gamma}^{+}$",
    "gamma_check": "$\\mathit{\u03b3\u030c}^{+}$",  # γ̌⁺: mathtext's \\check misplaces the accent
    "model_error": r"$\|\bar{G} - \bar{G}_{\mathrm{apx}}\|_\infty$",
    "env_norm": r"$\|\bar{G}\|_\infty$",
    "napx": r"$\bar{n}_{\mathrm{apx}}$",
    "z": r"$z$",
    "zhat": r"$\hat{z}$",
    "zcheck": "$\\mathit{\u017e}$",  # ž
    "omega": r"$\omega$",
    "khat": r"$\hat{K}$",
    "gplus": r"$G^{+}$",
    "sigma_max": r"$\sigma_{\max}$",
}


def save_figure(fig, folder: str | Path, name: str, **savefig_kw) -> str:
    """Write ``fig`` as PNG ``folder/name`` and as PDF beside it, atomically; close it and return ``name``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; closed afterwards.
    folder : str or Path
        Target folder (must exist).
    name : str
        File name of the PNG (``….png``); the PDF gets the same stem.
    **savefig_kw
        Extra arguments of :meth:`matplotlib.figure.Figure.savefig` (e.g. ``bbox_inches="tight"``);
        ``dpi=DPI`` is always used.

    Returns
    -------
    str
        ``name``.
    """
    folder = Path(folder)
    stem = name[:-4] if name.lower().endswith(".png") else name
    for fmt in ("png", *VECTOR_FORMATS):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=DPI, **savefig_kw)
        atomic_write_bytes(folder / (name if fmt == "png" else f"{stem}.{fmt}"), buf.getvalue())
    plt.close(fig)
    return name


def companion_files(names: list[str]) -> list[str]:
    """The files :func:`save_figure` wrote for the PNG ``names``: each PNG and its vector copies.

    Parameters
    ----------
    names : list of str
        PNG names returned by :func:`save_figure`.

    Returns
    -------
    list of str
    """
    out = []
    for n in names:
        out.append(n)
        if n.lower().endswith(".png"):
            out += [f"{n[:-4]}.{fmt}" for fmt in VECTOR_FORMATS]
    return out


__all__ = ["DPI", "TEX", "VECTOR_FORMATS", "companion_files", "plt", "save_figure"]
