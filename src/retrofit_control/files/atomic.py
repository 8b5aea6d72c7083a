"""Atomic output: files and folders are replaced all-or-nothing, and only regular files are ever replaced.

Every writer of the package goes through this module (``retrofit identify --out``, ``check --json``,
``bench --json``, the folders of ``design`` and ``reproduce``):

* **A file target** (:func:`atomic_write_bytes`) may be nothing yet (its folder is created) or a
  regular file, which is replaced.  A symbolic link is followed: the regular file it points to is
  replaced and the link kept.  A folder, device, named pipe, socket, a link to one of those, a dangling
  link or a link loop is refused with :class:`~retrofit_control.errors.OutputFileError` before anything
  is written.  The data go to a temporary file in the target's folder, are flushed to disk and then
  renamed over the target (``os.replace``), so a reader sees the old or the new file, never a part.
  New files get the mode ``0666 & ~umask`` (``-rw-r--r--`` for the usual umask 022), as ``open`` would give.
* **A folder target** (:func:`staged_directory`) is written into a staging folder beside it and then
  swapped in whole (``renameat2(RENAME_EXCHANGE)`` on Linux, otherwise two renames): after a run the folder
  holds exactly the files this run wrote, and a failure or interruption at any point leaves the old
  folder exactly as it was.  Files of the old folder that the run does not write are removed with it
  (a stale ``impulse.png`` does not survive a ``--no-figures`` run); to protect the user's own files, a
  folder is refused when it holds anything but regular files that a run of the same kind writes
  (``owned``), and the working folder (or one above it) is refused as a target.
* **No output is one of the run's inputs** (:func:`refuse_overwriting_inputs`, the one output guard): the
  writers' checks take the run's inputs (``inputs=``, listed by :mod:`retrofit_control.files.run_inputs`)
  and refuse a file that resolves to one of them (symbolic and hard links followed) and a folder that
  holds one.
* **Errors name the path the user gave**, never the temporary one: an operating-system failure (no
  space left on the device, permission denied) becomes an :class:`~retrofit_control.errors.OutputFileError`
  ``"<target>: cannot write (No space left on device)"``.
* SIGINT, SIGTERM and SIGHUP are blocked while a folder is swapped and while the staging folder is
  removed, so an interruption (the CLI turns SIGTERM into the same exception as Ctrl-C) never leaves a
  half-swapped folder or a ``.partial`` staging folder.  Staging folders left by a killed process
  (SIGKILL) are removed by the next run into the same folder.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import os
import re
import shutil
import signal
import stat
import sys
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from retrofit_control.errors import OutputFileError, RetrofitError
from retrofit_control.files.paths import display_path, kind_of, overwritten_input, path_problem

_UMASK_LOCK = threading.Lock()
#: Signals held back while a folder is swapped or a staging folder removed.
_HELD_SIGNALS = tuple(getattr(signal, s) for s in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, s))


def _umask() -> int:
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file under the current umask (``0o644`` for the usual umask 022)."""
    return 0o666 & ~_umask()


def folder_mode() -> int:
    """The mode of a new folder under the current umask (``0o755`` for the usual umask 022)."""
    return 0o777 & ~_umask()


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Block SIGINT, SIGTERM and SIGHUP in this thread for the duration (delivered when it ends)."""
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - Windows
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _HELD_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


# ----------------------------------------------------------------------------------------- files
def refuse_overwriting_inputs(
    output: str | os.PathLike, inputs: Iterable[str | os.PathLike], label: str | None = None, *, folder: bool = False
) -> None:
    """The output guard: refuse an output that resolves to one of the run's own inputs.

    Parameters
    ----------
    output : path-like
        An output file, or (``folder``) an output folder replaced whole.
    inputs : iterable of path-like
        Every file the run reads (the data, the case file and each file it names, the controllers, ...).
    label : str, optional
        How to name ``output`` in messages (default: the path as shown).
    folder : bool
        ``output`` is a folder: an input inside it is refused too.

    Raises
    ------
    OutputFileError
        ``output`` is (through symbolic or hard links) one of ``inputs``, or a folder holding one.
    """
    inputs = list(inputs)
    hit = overwritten_input(output, inputs, folder=folder)
    if hit is None:
        return
    shown = label or display_path(output)
    same = os.path.realpath(output) == os.path.realpath(hit) and os.path.normpath(output) != os.path.normpath(hit)
    how = " (through a link)" if same or os.path.islink(output) else ""
    if folder and os.path.realpath(output) != os.path.realpath(hit):
        raise OutputFileError(
            f"{shown}: holds {display_path(hit)}, an input of this run; the folder is replaced whole, so the input "
            "would be lost: give another output folder"
        )
    raise OutputFileError(
        f"{shown}: is {display_path(hit)}{how}, an input of this run; writing it would destroy the input: give "
        "another output name"
    )


def output_file_target(
    path: str | os.PathLike, label: str | None = None, *, inputs: Iterable[str | os.PathLike] = ()
) -> Path:
    """The file to write for the output ``path``: ``path`` itself, or the regular file its link points to.

    Parameters
    ----------
    path : path-like
        The output file the user named.
    label : str, optional
        How to name it in messages (default: the path as shown, e.g. ``"--out model.npz"``).
    inputs : iterable of path-like
        The run's inputs: ``path`` may resolve to none of them (:func:`refuse_overwriting_inputs`).

    Returns
    -------
    pathlib.Path
        Nothing exists there yet, or a regular file does.

    Raises
    ------
    OutputFileError
        ``path`` is (or links to) a folder, device, named pipe or socket, is a dangling link or a
        link loop, or is one of ``inputs``.
    """
    p = Path(path)
    shown = label or display_path(p)
    refuse_overwriting_inputs(p, inputs, shown)
    problem, _ = path_problem(p)
    if problem == "missing":
        if os.path.islink(p):  # pragma: no cover - path_problem reports dangling links itself
            raise OutputFileError(f"{shown}: is a symbolic link to nothing; give a regular file")
        return p
    if problem:
        raise OutputFileError(
            f"{shown}: {problem}; only a regular file (or nothing) is replaced: give a new file name"
        )
    return Path(os.path.realpath(p)) if os.path.islink(p) else p


def atomic_write_bytes(path: str | os.PathLike, data: bytes, *, label: str | None = None) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and ``os.replace``.

    Parameters
    ----------
    path : path-like
        The target (see the module docstring for what it may be).
    data : bytes
        The new content.
    label : str, optional
        How to name the target in messages (default: the path as shown).

    Raises
    ------
    OutputFileError
        A target that is not a regular file (:func:`output_file_target`), or the operating system
        refused the write (no space, permission); the message names ``label`` or ``path``.
    """
    shown = label or display_path(path)
    target = output_file_target(path, shown)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFileError(f"{shown}: cannot create its folder ({exc.strerror or exc})") from exc
    tmp = None
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, file_mode())
        output_file_target(target, shown)  # it may have become something else meanwhile
        os.replace(tmp, target)
        tmp = None
    except OSError as exc:
        raise OutputFileError(f"{shown}: cannot write ({exc.strerror or exc})") from exc
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike, text: str, *, label: str | None = None) -> None:
    """Text version of :func:`atomic_write_bytes` (UTF-8).

    Parameters
    ----------
    path : path-like
        The target.
    text : str
        The new content.
    label : str, optional
        How to name the target in messages.
    """
    atomic_write_bytes(path, text.encode("utf-8"), label=label)


# --------------------------------------------------------------------------------------- folders
def check_output_dir(
    out: str | os.PathLike,
    owned: Iterable[str] | None = None,
    *,
    label: str | None = None,
    written: Iterable[str] | None = None,
    owned_dirs: Iterable[str] = (),
    inputs: Iterable[str | os.PathLike] = (),
) -> Path:
    """Check that ``out`` can be replaced whole by :func:`staged_directory`; return the folder to replace.

    Call it before a long computation to refuse a bad ``--out`` at once; :func:`staged_directory`
    checks again before the swap.

    Parameters
    ----------
    out : path-like
        The output folder (it may not exist yet).
    owned : iterable of str, optional
        Names of every file a run of this kind may write; an existing folder may hold only those.  A name
        with ``*`` is a pattern (``fnmatch``, e.g. ``grid_n1_*.png``).  ``None``: only the files of
        ``written`` (when given).
    label : str, optional
        How to name ``out`` in messages (default: the path as shown, e.g. ``"--out results"``).
    written : iterable of str, optional
        The files this run wrote (top-level names), when known.
    owned_dirs : iterable of str
        Names of sub-folders a run of this kind writes (e.g. ``candidate``): an existing one may hold only
        regular files, and is replaced with the folder.
    inputs : iterable of path-like
        The run's inputs: none may be ``out`` or lie inside it (:func:`refuse_overwriting_inputs`).

    Returns
    -------
    pathlib.Path
        The folder to replace (a symbolic link to a folder is followed).

    Raises
    ------
    OutputFileError
        ``out`` is (or links to) something other than a folder, is the working folder or one above it,
        holds an input of the run, an entry that is not a regular file or one that this kind of run does not
        write, or cannot be written (a read-only folder).
    """
    p = Path(out)
    shown = label or display_path(p)
    problem, st = path_problem(p)
    if problem == "missing":
        _require_writable_ancestor(p, shown)
        return p
    if st is None or not stat.S_ISDIR(st.st_mode):
        what = problem.removeprefix("is ").split(", not")[0] if problem else kind_of(st.st_mode)
        raise OutputFileError(f"{shown}: exists and is {what}, not a folder; give a folder name")
    real = Path(os.path.realpath(p))
    cwd = Path(os.path.realpath(os.getcwd()))
    if cwd == real or real in cwd.parents:
        raise OutputFileError(
            f"{shown}: is the working folder (or contains it); the output folder is replaced whole, so give "
            "a folder of its own, e.g. a new name"
        )
    refuse_overwriting_inputs(p, inputs, shown, folder=True)
    if not os.access(real, os.W_OK | os.X_OK):
        raise OutputFileError(
            f"{shown}: is read-only (the new folder would keep its permissions and could not be written); make it "
            "writable (chmod u+w) or give another folder"
        )
    allowed = set(owned) if owned is not None else (set(written) if written is not None else None)
    try:
        entries = list(os.scandir(real))
    except OSError as exc:
        raise OutputFileError(f"{shown}: cannot list the folder ({exc.strerror or exc})") from exc
    sub_dirs = set(owned_dirs)
    for e in sorted(entries, key=lambda e: e.name):
        if _IN_PLACE_STAGE.match(e.name):
            continue  # a staging folder of a run into this folder (see staged_directory)
        est = e.stat(follow_symlinks=False)
        if e.name in sub_dirs and stat.S_ISDIR(est.st_mode):
            for sub in os.scandir(e.path):
                if not stat.S_ISREG(sub.stat(follow_symlinks=False).st_mode):
                    raise OutputFileError(
                        f"{shown}: holds {e.name}/{sub.name}, which is not a regular file; the folder is replaced "
                        "whole, so move it away or give another folder"
                    )
            continue
        if not stat.S_ISREG(est.st_mode):
            what = "a symbolic link" if stat.S_ISLNK(est.st_mode) else kind_of(est.st_mode)
            raise OutputFileError(
                f"{shown}: holds {e.name!r}, which is {what}, not a regular file; the folder is replaced "
                "whole, so move it away or give another folder"
            )
        if allowed is not None and not _is_owned(e.name, allowed):
            raise OutputFileError(
                f"{shown}: holds {e.name!r}, which this command does not write; the folder is replaced whole "
                "(files it does not write are removed), so move that file away or give another folder"
            )
    return real


def _is_owned(name: str, owned: Iterable[str]) -> bool:
    """``name`` is one of ``owned``, or matches one of its patterns (names with ``*``)."""
    return name in owned or any("*" in o and fnmatch.fnmatchcase(name, o) for o in owned)


def _require_writable_ancestor(p: Path, shown: str) -> None:
    """Refuse a folder to be created under a folder that cannot be written (read-only, or not a folder)."""
    a = Path(os.path.abspath(p)).parent
    while not os.path.lexists(a) and a != a.parent:
        a = a.parent
    if not os.path.isdir(a):
        raise OutputFileError(f"{shown}: {display_path(a)} is not a folder; give an output folder in a folder")
    if not os.access(a, os.W_OK | os.X_OK):
        raise OutputFileError(
            f"{shown}: cannot be created: {display_path(a)} is read-only; give an output folder where you can write"
        )


_STAGE_RE = r"^\.{name}\.(\d+)\.[A-Za-z0-9_]+\.(partial|old)$"
_IN_PLACE_STAGE = re.compile(_STAGE_RE.format(name="retrofit"))


def _remove_dead_stages(parent: Path, name: str) -> None:
    """Remove staging folders of ``name`` left in ``parent`` by processes that no longer run (SIGKILL)."""
    pattern = re.compile(_STAGE_RE.format(name=re.escape(name)))
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return
    for e in entries:
        m = pattern.match(e.name)
        if not m or not e.is_dir(follow_symlinks=False):
            continue
        pid = int(m.group(1))
        if pid == os.getpid():
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            shutil.rmtree(e.path, ignore_errors=True)
        except (PermissionError, OSError):
            continue  # alive (another user's) or unknown: keep it


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _swap_in(stage: Path, real: Path) -> None:
    """Put ``stage`` in place of ``real``; afterwards ``stage`` holds the old folder (or is gone)."""
    if not os.path.lexists(real):
        try:
            os.rename(stage, real)
            return
        except OSError as exc:  # another run created it meanwhile
            if exc.errno not in (errno.EEXIST, errno.ENOTEMPTY):
                raise
    if _exchange(stage, real):
        return
    old = Path(tempfile.mkdtemp(dir=real.parent, prefix=f".{real.name}.{os.getpid()}.", suffix=".old"))
    os.rmdir(old)
    os.rename(real, old)
    try:
        os.rename(stage, real)
    except BaseException:
        os.rename(old, real)
        raise
    os.rename(old, stage)


def _in_place(stage: Path, real: Path, written: set[str], owned: set[str] | None, owned_dirs: set[str]) -> None:
    """Fallback when ``real``'s parent is not writable (or another file system): every target was checked;
    replace the files one by one and remove the old files this run did not write."""
    for e in list(os.scandir(real)):
        if e.path == str(stage) or _IN_PLACE_STAGE.match(e.name):
            continue
        if e.name in owned_dirs and e.is_dir(follow_symlinks=False):
            shutil.rmtree(e.path)  # checked: regular files only; replaced or removed whole
        elif e.name not in written and (owned is None or _is_owned(e.name, owned)):
            os.unlink(e.path)
    for name in sorted(written):
        os.replace(stage / name, real / name)


def _translated(exc: BaseException, stage: Path, shown: str) -> OutputFileError:
    text = str(exc.strerror or exc) if isinstance(exc, OSError) else str(exc)
    where = getattr(exc, "filename", None)
    if isinstance(exc, OSError) and where:
        try:
            rel = Path(where).resolve().relative_to(stage.resolve())
            return OutputFileError(f"{shown}/{rel}: cannot write ({text})")
        except ValueError:
            return OutputFileError(f"{shown}: cannot write {display_path(where)} ({text})")
    for form in sorted({display_path(stage), str(stage), os.path.realpath(stage)}, key=len, reverse=True):
        text = text.replace(form, shown)
    return OutputFileError(text if text.startswith(shown) else f"{shown}: {text}")


@contextlib.contextmanager
def staged_directory(
    out: str | os.PathLike,
    *,
    owned: Iterable[str] | None = None,
    label: str | None = None,
    owned_dirs: Iterable[str] = (),
    inputs: Iterable[str | os.PathLike] = (),
) -> Iterator[Path]:
    """Write a whole output folder atomically: yield a staging folder, then swap it in for ``out``.

    When the block succeeds, ``out`` is replaced whole by the staging folder (created if it did not
    exist): it holds exactly the files written in the block.  When the block raises, or the process is
    interrupted (SIGINT, or SIGTERM through the CLI), ``out`` is untouched and the staging folder is
    removed.  See the module docstring for the rules.

    Parameters
    ----------
    out : path-like
        The output folder.
    owned : iterable of str, optional
        Names of every file a run of this kind may write (names with ``*`` are patterns): an existing ``out``
        may hold only those (regular files).  ``None``: only files this run writes again.
    label : str, optional
        How to name ``out`` in messages, e.g. ``"--out results"`` (default: the path as shown).
    owned_dirs : iterable of str
        Sub-folders a run of this kind writes (see :func:`check_output_dir`); replaced with the folder.
    inputs : iterable of path-like
        The run's inputs: none may be ``out`` or lie inside it.

    Yields
    ------
    pathlib.Path
        The staging folder to write into.

    Raises
    ------
    OutputFileError
        ``out`` cannot be replaced (:func:`check_output_dir`), or writing failed (no space, permission);
        messages name ``out``, never the staging folder.
    """
    shown = label or display_path(out)
    owned = None if owned is None else set(owned)
    owned_dirs = set(owned_dirs)
    real = check_output_dir(out, owned, label=shown, owned_dirs=owned_dirs, inputs=inputs)
    parent = real.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputFileError(f"{shown}: cannot create its parent folder ({exc.strerror or exc})") from exc
    _remove_dead_stages(parent, real.name)
    in_place = real.is_dir() and os.stat(real).st_dev != os.stat(parent).st_dev  # a mount point
    stage = None
    if not in_place:
        try:
            stage = Path(tempfile.mkdtemp(dir=parent, prefix=f".{real.name}.{os.getpid()}.", suffix=".partial"))
        except OSError as exc:
            if not real.is_dir():
                raise OutputFileError(f"{shown}: cannot create the folder ({exc.strerror or exc})") from exc
            in_place = True  # parent not writable: stage inside the folder, replace file by file
    if in_place:
        _remove_dead_stages(real, "retrofit")
        try:
            stage = Path(tempfile.mkdtemp(dir=real, prefix=f".retrofit.{os.getpid()}.", suffix=".partial"))
        except OSError as exc:
            raise OutputFileError(f"{shown}: cannot write into the folder ({exc.strerror or exc})") from exc
    try:
        old_mode = stat.S_IMODE(os.stat(real).st_mode) if real.is_dir() else folder_mode()
        os.chmod(stage, old_mode)
        try:
            yield stage
        except (OSError, RetrofitError) as exc:
            if isinstance(exc, RetrofitError) and stage.name not in str(exc):
                raise
            raise _translated(exc, stage, shown) from exc
        written = {e.name for e in os.scandir(stage)}
        with signals_held():
            try:
                if in_place:
                    check_output_dir(out, owned, label=shown, written=written, owned_dirs=owned_dirs)
                    _in_place(stage, real, written, owned, owned_dirs)
                else:
                    check_output_dir(out, owned, label=shown, written=written, owned_dirs=owned_dirs)
                    _swap_in(stage, real)
            except OSError as exc:
                raise OutputFileError(f"{shown}: cannot replace the folder ({exc.strerror or exc})") from exc
    finally:
        with signals_held():
            shutil.rmtree(stage, ignore_errors=True)


__all__ = [
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "file_mode",
    "folder_mode",
    "output_file_target",
    "refuse_overwriting_inputs",
    "signals_held",
    "staged_directory",
]
