"""The inputs of a run, known before anything is read, for the output guard.

No output of a run may resolve to one of the run's own inputs (``retrofit identify data.npz --out
data.npz``, ``retrofit check case.toml --json case.toml``, ``--json`` onto the controller or a file the case
names): each verb lists its inputs with these helpers and passes them to the writers' checks
(:func:`~retrofit_control.files.atomic.output_file_target`,
:func:`~retrofit_control.files.atomic.check_output_dir`, both through
:func:`~retrofit_control.files.atomic.refuse_overwriting_inputs`) before the work starts.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

from retrofit_control.errors import RetrofitError
from retrofit_control.files.case import read_case_toml
from retrofit_control.files.matrices import MATRIX_SUFFIXES
from retrofit_control.files.paths import path_problem

#: Keys of a case file whose string values name files (besides any value ending in .npz or .mat).
FILE_KEYS = ("file", "subsystem", "data", "rest")


def _strings(node, key: str = "") -> Iterator[tuple[str, str]]:
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _strings(v, str(k))
    elif isinstance(node, list):
        for v in node:
            yield from _strings(v, key)
    elif isinstance(node, str):
        yield key, node


def _case_doc(case_file: Path) -> dict | None:
    """The TOML of a case file, or ``None`` when it is no readable TOML file (the case reader reports it later)."""
    if path_problem(case_file)[0]:  # a FIFO is never opened here; the case reader names the problem
        return None
    try:
        return read_case_toml(case_file)
    except (RetrofitError, OSError):
        return None


def case_inputs(path: str | os.PathLike) -> list[Path]:
    """The case file and every file it names, from its TOML alone (no matrix is read).

    Parameters
    ----------
    path : path-like
        A case file (one subsystem, or ``[[operator]]`` tables).

    Returns
    -------
    list of pathlib.Path
        ``path`` first, then each value of a key in :data:`FILE_KEYS` or ending in ``.npz``/``.mat``, resolved
        relative to the case file's folder as the case reader does.  A file that is not a readable TOML case
        gives ``[path]`` (the case reader reports it later).
    """
    case_file = Path(path)
    out = [case_file]
    doc = _case_doc(case_file)
    if doc is None:
        return out
    for key, value in _strings(doc):
        if not value or "\x00" in value:
            continue
        if key in FILE_KEYS or value.lower().endswith(MATRIX_SUFFIXES):
            p = Path(value).expanduser()
            out.append(p if p.is_absolute() else case_file.parent / p)
    return out


def checks_something(path: str | os.PathLike) -> bool:
    """Whether a check of the case file at ``path`` with no random environment would still close a loop.

    Parameters
    ----------
    path : path-like
        A case file.

    Returns
    -------
    bool
        ``True`` when it has an ``[environment]`` (one subsystem) or ``[rest]`` table (several operators), or
        cannot be read as TOML (the case reader reports it); ``False`` otherwise.
    """
    doc = _case_doc(Path(path))
    return doc is None or "environment" in doc or "rest" in doc


def grid_inputs(source: str | os.PathLike, dyr: str | os.PathLike | None = None) -> list[Path]:
    """The files a grid is read from: the CSV files of a grid folder, the case file (and ``dyr``) of a case read by
    ANDES, nothing for a built-in grid name.

    Parameters
    ----------
    source : str or path-like
        ``GRID`` of ``retrofit grid``: a built-in name, a folder of grid CSV files or an ANDES case file.
    dyr : str or path-like, optional
        ``--dyr`` of a PSS/E ``.raw`` case.

    Returns
    -------
    list of pathlib.Path
        The input files (an output must never resolve to one of them).
    """
    from retrofit_control.model.power.andes_case import is_andes_case
    from retrofit_control.model.power.grid import BUILTIN_GRIDS

    if is_andes_case(source):
        files = getattr(source, "files", None)  # a loaded AndesGrid
        if files is not None:
            return list(files)
        path, dyr = (source.path, source.dyr or dyr) if hasattr(source, "path") else (source, dyr)  # an AndesCase
        return [Path(path), *([Path(dyr)] if dyr is not None else [])]
    if isinstance(source, str) and source in BUILTIN_GRIDS:
        return []
    folder = Path(source)
    try:
        return sorted(p for p in folder.iterdir() if p.suffix.lower() == ".csv")
    except OSError:
        return []


__all__ = ["FILE_KEYS", "case_inputs", "checks_something", "grid_inputs"]
