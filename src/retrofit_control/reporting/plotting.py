"""matplotlib set-up shared by the reproduction figures: the Agg backend, the resolution and PNG writing.

Import ``plt`` from here (not ``matplotlib.pyplot`` directly) so that the Agg backend is selected before
pyplot loads; :func:`save_figure` writes every figure of :mod:`retrofit_control.reporting.figures` and
:mod:`retrofit_control.reporting.identification_figures` with the same settings.
"""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from retrofit_control.files.atomic import atomic_write_bytes  # noqa: E402

#: Resolution of every PNG figure (dots per inch).
DPI = 110


def save_figure(fig, folder: str | Path, name: str, **savefig_kw) -> str:
    """Write ``fig`` as PNG ``folder/name`` atomically, close it and return ``name``.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure; closed afterwards.
    folder : str or Path
        Target folder (must exist).
    name : str
        File name.
    **savefig_kw
        Extra arguments of :meth:`matplotlib.figure.Figure.savefig` (e.g. ``bbox_inches="tight"``);
        ``format="png"`` and ``dpi=DPI`` are always used.

    Returns
    -------
    str
        ``name``.
    """
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, **savefig_kw)
    plt.close(fig)
    atomic_write_bytes(Path(folder) / name, buf.getvalue())
    return name


__all__ = ["DPI", "plt", "save_figure"]
