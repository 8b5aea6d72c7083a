"""matplotlib set-up shared by every figure: the Agg backend, the resolution, PNG + PDF writing, labels.

Import ``plt`` from here (not ``matplotlib.pyplot`` directly) so that the Agg backend is selected before
pyplot loads; :func:`save_figure` writes every figure of the package with the same settings: a PNG at
:data:`DPI` dots per inch and, unless a writer asked for PNG only (:func:`figure_formats`, e.g.
``retrofit reproduce`` without ``--pdf``), a vector PDF beside it, both atomically.  Symbols in labels
are matplotlib mathtext (:data:`TEX`), so ‖T_zd‖∞, γ̂⁺ or k_c read as in the paper.
"""

from __future__ import annotations

import contextlib
import contextvars
import io
from collections.abc import Iterator, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from retrofit_control.files.atomic import atomic_write_bytes  # noqa: E402

#: Resolution of every PNG figure (dots per inch).
DPI = 200
#: Vector formats written beside each PNG (same name, another suffix), unless :func:`figure_formats` says otherwise.
VECTOR_FORMATS = ("pdf",)
_VECTOR: contextvars.ContextVar[tuple[str, ...]] = contextvars.ContextVar("vector_formats", default=VECTOR_FORMATS)


@contextlib.contextmanager
def figure_formats(vector: Sequence[str] = VECTOR_FORMATS) -> Iterator[tuple[str, ...]]:
    """Within the block, :func:`save_figure` writes these vector formats beside each PNG (``()``: PNG only).

    Parameters
    ----------
    vector : sequence of str
        Formats of :meth:`matplotlib.figure.Figure.savefig` (``"pdf"``, ``"svg"``); empty for PNG only.

    Yields
    ------
    tuple of str
        The formats in force.
    """
    token = _VECTOR.set(tuple(vector))
    try:
        yield _VECTOR.get()
    finally:
        _VECTOR.reset(token)


def vector_formats() -> tuple[str, ...]:
    """The vector formats :func:`save_figure` writes here and now (:func:`figure_formats`).

    Returns
    -------
    tuple of str
    """
    return _VECTOR.get()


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
    """Write ``fig`` as PNG ``folder/name`` and as PDF beside it (:func:`vector_formats`), atomically; close it and
    return ``name``.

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
    for fmt in ("png", *vector_formats()):
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=DPI, **savefig_kw)
        atomic_write_bytes(folder / (name if fmt == "png" else f"{stem}.{fmt}"), buf.getvalue())
    plt.close(fig)
    return name


def companion_files(names: list[str], vector: Sequence[str] | None = None) -> list[str]:
    """The files :func:`save_figure` wrote for the PNG ``names``: each PNG and its vector copies.

    Parameters
    ----------
    names : list of str
        PNG names returned by :func:`save_figure`.
    vector : sequence of str, optional
        The vector formats written (default: :func:`vector_formats`, those in force here).

    Returns
    -------
    list of str
    """
    vector = vector_formats() if vector is None else tuple(vector)
    out = []
    for n in names:
        out.append(n)
        if n.lower().endswith(".png"):
            out += [f"{n[:-4]}.{fmt}" for fmt in vector]
    return out


__all__ = ["DPI", "TEX", "VECTOR_FORMATS", "companion_files", "figure_formats", "plt", "save_figure", "vector_formats"]
