"""File paths: how they are shown in messages, and what a path names when it is not a regular file.

:func:`check_input_file` is the one check every reader applies before opening a file the user named,
so that a folder, a named pipe (which would block a reader forever), a device, a socket, a dangling
symbolic link or a symbolic-link loop is reported for what it is instead of "file not found" or a hang.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from retrofit_control.errors import InputFileError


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


__all__ = ["check_input_file", "display_path", "kind_of", "path_problem"]
