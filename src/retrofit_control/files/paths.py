"""How file paths are shown in messages and reports."""

from __future__ import annotations

import os


def display_path(path: str | os.PathLike) -> str:
    """A path as shown to the user: relative to the working directory when possible.

    Parameters
    ----------
    path : path-like
        Any path.

    Returns
    -------
    str
        ``os.path.relpath(path)``, or ``str(path)`` when no relative path exists (another drive on
        Windows).
    """
    try:
        return os.path.relpath(path)
    except ValueError:  # pragma: no cover - other drive on Windows
        return str(path)
