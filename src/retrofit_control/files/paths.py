"""File paths: how they are shown in messages, what a path names when it is not a regular file, and
whether an output would overwrite one of the run's inputs.

:func:`check_input_file` is the one check every reader applies before opening a file the user named,
so that a folder, a named pipe (which would block a reader forever), a device, a socket, a dangling
symbolic link or a symbolic-link loop is reported for what it is instead of "file not found" or a hang.
:func:`overwritten_input` is the one check of every writer against the run's own inputs (the same file
through symbolic or hard links, or, for a folder replaced whole, an input inside it).
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterable
from pathlib import Path

from retrofit_control.errors import InputFileError


def display_path(path: str | os.PathLike) -> str:
    """A path as shown to the user: an absolute path as it is, a relative one relative to the working directory.

    Parameters
    ----------
    path : path-like
        Any path.

    Returns
    -------
    str
        ``str(path)`` for an absolute path (``/dev/zero``, never ``../../../dev/zero``), else
        ``os.path.relpath(path)`` (``a/./b`` shown as ``a/b``).
    """
    text = os.fspath(path)
    text = text.decode(errors="replace") if isinstance(text, bytes) else text
    if "\x00" in text:
        return text.replace("\x00", "\\0")
    if os.path.isabs(text):
        return text
    try:
        return os.path.relpath(text)
    except ValueError:  # pragma: no cover - other drive on Windows
        return text


def kind_of(mode: int) -> str:
    """What a file mode describes, e.g. ``"a folder"``, ``"a named pipe (FIFO)"``.

    Parameters
    ----------
    mode : int
        ``st_mode`` of :func:`os.stat`.

    Returns
    -------
    str

    Examples
    --------
    >>> kind_of(stat.S_IFDIR), kind_of(stat.S_IFREG)
    ('a folder', 'a regular file')
    """
    if stat.S_ISREG(mode):
        return "a regular file"
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def path_problem(path: str | os.PathLike) -> tuple[str, os.stat_result | None]:
    """Why ``path`` cannot be used as an existing regular file, or ``""`` with its ``stat`` when it can.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    (problem, st) : str and os.stat_result or None
        ``problem`` is ``""`` for a regular file (``st`` its stat, symbolic links followed), ``"missing"``
        when nothing is there, otherwise a phrase such as ``"is a folder, not a file"``.
    """
    raw = os.fspath(path)
    if ("\x00" if isinstance(raw, str) else b"\x00") in raw:
        return "holds a NUL character, which no file name can hold", None
    try:
        st = os.stat(path)
    except FileNotFoundError:
        try:
            os.lstat(path)
        except OSError:
            return "missing", None
        return f"is a symbolic link to a missing file ({os.readlink(path)})", None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "is a symbolic link loop (it never reaches a file)", None
        if exc.errno == errno.ENOTDIR:
            return "has a part that is a file, not a folder", None
        if exc.errno in (errno.EACCES, errno.EPERM):
            return "cannot be reached (permission denied)", None
        if exc.errno == errno.ENAMETOOLONG:
            return "is too long a file name", None
        return f"cannot be examined ({exc.strerror or exc})", None
    if stat.S_ISREG(st.st_mode):
        return "", st
    if stat.S_ISDIR(st.st_mode):
        return "is a folder, not a file", st
    return f"is {kind_of(st.st_mode)}, not a regular file", st


def check_input_file(path: str | os.PathLike, what: str = "file") -> Path:
    """Refuse anything but an existing, readable regular file (symbolic links are followed).

    Parameters
    ----------
    path : path-like
        The file the user named.
    what : str
        What it is, for the "not found" message, e.g. ``"case file"``.

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    InputFileError
        ``"<path>: <what> not found"``, or ``"<path>: is a folder, not a file; ..."`` and the like for a
        folder, named pipe, device, socket, dangling link, link loop or an unreadable file.
    """
    shown = display_path(path)
    problem, _ = path_problem(path)
    if problem == "missing":
        raise InputFileError(f"{shown}: {what} not found")
    if problem:
        raise InputFileError(f"{shown}: {problem}; give the path of a {what}")
    if not os.access(path, os.R_OK):
        raise InputFileError(f"{shown}: cannot read the {what} (permission denied)")
    return Path(path)


def _real(path: str | os.PathLike) -> str | None:
    try:
        return os.path.realpath(path)
    except (OSError, ValueError):  # a NUL character, a link loop on some systems
        return None


def _same(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether ``a`` and ``b`` are the same existing file (symbolic and hard links followed)."""
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def overwritten_input(
    output: str | os.PathLike, inputs: Iterable[str | os.PathLike], *, folder: bool = False
) -> Path | None:
    """The input of the run that writing ``output`` would destroy, or ``None``.

    Parameters
    ----------
    output : path-like
        An output file (replaced by a rename) or, with ``folder``, an output folder (replaced whole).
    inputs : iterable of path-like
        Every file (or folder) the run reads.
    folder : bool
        ``output`` is a folder: an input is destroyed when it is the folder or lies inside it.

    Returns
    -------
    pathlib.Path or None
        The first input that ``output`` resolves to (``os.path.realpath``, and ``os.path.samefile`` for hard
        links), or for a folder the first input inside it.

    Examples
    --------
    >>> overwritten_input("data.npz", ["./data.npz"]) == Path("./data.npz")
    True
    """
    out_real = _real(output)
    if out_real is None:
        return None
    for inp in inputs:
        in_real = _real(inp)
        if in_real is None:
            continue
        if in_real == out_real or _same(output, inp):
            return Path(inp)
        if folder and Path(out_real) in Path(in_real).parents:
            return Path(inp)
    return None


__all__ = ["check_input_file", "display_path", "kind_of", "overwritten_input", "path_problem"]
