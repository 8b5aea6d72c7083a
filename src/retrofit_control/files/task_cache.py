"""A content-addressed cache of study tasks (``--cache DIR``): an interrupted or extended study resumes.

Each task's result is stored under a content hash (:func:`task_key`) of the task function's qualified
name, the task's arguments and the package version, in a file written atomically
(:func:`~retrofit_control.files.atomic.atomic_write_bytes`), so that a run killed at any moment leaves
whole entries only.  A rerun of the same study reads the finished tasks back and computes only the
others; the study's output folder is still written whole at the end (the cache lives outside it).

* **Layout**: ``DIR/RETROFIT-TASK-CACHE`` (a marker with the format) and one file per task,
  ``DIR/<k[:2]>/<k>.pkl``.  A folder that exists, is not empty and has no marker is refused
  (:func:`check_cache_dir`): it is somebody else's folder, never written into.
* **Never trusted blindly**: an entry holds its own key, the function's name and the version; an entry
  that cannot be read (truncated, corrupt) or whose key differs (a foreign file under that name) is
  ignored with a :class:`~retrofit_control.errors.TaskCacheWarning` and the task is computed again
  (and the entry rewritten).
* **The key** is a SHA-256 of a canonical encoding of the task (:func:`canonical_bytes`): dicts are
  encoded in their order (which a task may depend on), sets sorted, floats exactly (``float.hex``), NumPy arrays by dtype,
  shape and bytes, dataclasses and plain objects by their class and fields, an object that pickles as a call of a
  module-level function on its arguments (the package's controllers) by that function and those arguments; anything
  else by its pickle.
  Equal arguments give equal keys in any process (no dependence on ``PYTHONHASHSEED``; python-control's
  generated system names ``sys[N]``, a per-process counter, are left out).
* **Scope**: an entry is valid for one version of the package (:data:`retrofit_control.version.__version__`
  is part of the key).  While developing, when the code changes but the version does not, remove the
  folder (``rm -r DIR``) or give a new one.
* Entries are Python pickles: a cache folder is as trusted as the code that runs it; do not point
  ``--cache`` at a folder other people can write.
"""

from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import os
import pickle
import re
import struct
import types
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from retrofit_control.errors import OutputFileError, TaskCacheWarning
from retrofit_control.files.atomic import atomic_write_bytes, refuse_overwriting_inputs
from retrofit_control.files.paths import display_path, path_problem
from retrofit_control.version import __version__

#: The marker file of a cache folder.
MARKER = "RETROFIT-TASK-CACHE"
#: Format of the entries (part of the key: a new format never reads old entries).
CACHE_FORMAT = 1
_PICKLE_PROTOCOL = 4
#: python-control's generated system names (``sys[12]``, ``sys[12]$sampled``): a per-process counter, not data.
_GENERIC_NAME = re.compile(r"sys\[\d+\]")


# ------------------------------------------------------------------------------------------- keys
def function_name(func: Callable) -> str:
    """``module:qualname`` of a task function (``functools.partial`` unwrapped to its function).

    Parameters
    ----------
    func : callable
        A module-level function.

    Returns
    -------
    str
        E.g. ``"retrofit_control.workflows.reproduce.judge:compute_point"``.
    """
    inner = getattr(func, "func", func)  # functools.partial
    module = getattr(inner, "__module__", None) or type(inner).__module__
    name = getattr(inner, "__qualname__", None) or type(inner).__qualname__
    return f"{module}:{name}"


def canonical_bytes(obj: object) -> bytes:
    """A canonical byte encoding of a task's arguments: equal values give equal bytes in every process.

    Parameters
    ----------
    obj : object
        The task (dicts, lists, tuples, sets, numbers, strings, NumPy arrays, dataclasses, plain objects;
        anything else must be picklable).

    Returns
    -------
    bytes
        The encoding hashed by :func:`task_key`.

    Raises
    ------
    TypeError
        ``obj`` holds something that can be neither encoded nor pickled (a lambda, an open file).
    """
    out: list[bytes] = []
    _encode(obj, out, set())
    return b"".join(out)


def _tag(out: list[bytes], tag: bytes, payload: bytes) -> None:
    out.append(tag + struct.pack("<Q", len(payload)) + payload)


def _encode(obj: object, out: list[bytes], stack: set[int]) -> None:  # noqa: C901 - one branch per kind
    if obj is None or obj is Ellipsis:
        _tag(out, b"N", repr(obj).encode())
    elif isinstance(obj, bool):
        _tag(out, b"b", b"1" if obj else b"0")
    elif isinstance(obj, enum.Enum):
        _tag(out, b"e", f"{type(obj).__module__}:{type(obj).__qualname__}.{obj.name}".encode())
    elif isinstance(obj, int):
        _tag(out, b"i", str(int(obj)).encode())
    elif isinstance(obj, float):
        _tag(out, b"f", float(obj).hex().encode())
    elif isinstance(obj, complex):
        _tag(out, b"c", f"{obj.real.hex()},{obj.imag.hex()}".encode())
    elif isinstance(obj, str):
        _tag(out, b"s", obj.encode("utf-8", "surrogatepass"))
    elif isinstance(obj, bytes | bytearray):
        _tag(out, b"y", bytes(obj))
    elif isinstance(obj, np.ndarray | np.generic):
        a = np.asarray(obj)
        if a.dtype.hasobject:
            _container(b"O", [a.dtype.str, a.shape, a.tolist()], out, stack, obj)
        else:
            head = f"{a.dtype.str}{a.shape}".encode()
            _tag(out, b"a", head + b"|" + np.ascontiguousarray(a).tobytes())
    elif isinstance(obj, Path):
        _tag(out, b"p", str(obj).encode("utf-8", "surrogatepass"))
    elif isinstance(obj, type | types.FunctionType | types.BuiltinFunctionType):
        _tag(out, b"t", function_name(obj).encode())  # a class or module-level function (pickled by name)
    elif isinstance(obj, list | tuple):
        _container(b"L" if isinstance(obj, list) else b"T", list(obj), out, stack, obj,
                   name=type(obj).__qualname__ if type(obj) not in (list, tuple) else "")  # fmt: skip
    elif isinstance(obj, dict):
        _mapping(b"D", obj, out, stack, obj)
    elif isinstance(obj, set | frozenset):
        parts = sorted(canonical_bytes(x) for x in obj)
        _tag(out, b"S", b"".join(struct.pack("<Q", len(p)) + p for p in parts))
    elif dataclasses.is_dataclass(obj):
        fields = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
        _mapping(b"C" + _qualname(obj), fields, out, stack, obj)
    else:
        state = _plain_state(obj)
        if state is not None:
            _mapping(b"C" + _qualname(obj), state, out, stack, obj)
        elif (rebuilt := _constructor_call(obj)) is not None:  # its constructor's arguments, encoded as content
            _container(b"R", [rebuilt[0], *rebuilt[1]], out, stack, obj, name=_qualname(obj).decode())
        else:
            _tag(out, b"P", pickle.dumps(obj, protocol=_PICKLE_PROTOCOL))


def _constructor_call(obj: object) -> tuple | None:
    """``(function, arguments)`` of an object that pickles as a call of a module-level function or class on its
    arguments alone (``__reduce_ex__`` returns a pair: the package's controllers, ``ControllerSystem``), or None.

    Its pickle is no canonical encoding: pickle writes an object seen twice as a reference to the first, so a
    controller whose field names are the same string objects as keys inside its fields (``"stabilization"`` is a
    field of the retrofit controller and a key of its K̂'s ``info``) pickles shorter than the same controller read
    back from a pickle (where they are two strings), and a resumed study missed every task that carries one.
    """
    try:
        rv = obj.__reduce_ex__(_PICKLE_PROTOCOL)
    except Exception:  # noqa: BLE001 - not reducible this way: pickled (and refused) as before
        return None
    if not (isinstance(rv, tuple) and len(rv) == 2 and isinstance(rv[1], tuple)):
        return None
    if not isinstance(rv[0], type | types.FunctionType) or "<" in getattr(rv[0], "__qualname__", "<"):
        return None
    return rv


def _qualname(obj: object) -> bytes:
    t = type(obj)
    return f"{t.__module__}:{t.__qualname__}|".encode()


def _plain_state(obj: object) -> dict | None:
    """The attributes of a plain object (``__dict__`` and ``__slots__``), or None to pickle it instead."""
    if type(obj).__reduce_ex__ is not object.__reduce_ex__ or hasattr(obj, "__getstate__") and (
        type(obj).__getstate__ is not object.__getstate__
    ):
        return None  # the class defines its own pickling: its pickle is its state
    state = dict(getattr(obj, "__dict__", {}) or {})
    for cls in type(obj).__mro__:
        for s in getattr(cls, "__slots__", ()) or ():
            if s not in ("__dict__", "__weakref__") and hasattr(obj, s):
                state[s] = getattr(obj, s)
    if not state and not hasattr(obj, "__dict__"):
        return None
    if any(c.__module__.split(".")[0] == "control" for c in type(obj).__mro__):  # python-control numbers its unnamed
        # systems per process (sys[0], sys[1], ...): the name is a counter, not data
        state = {k: _GENERIC_NAME.sub("sys[*]", v) if isinstance(v, str) else v for k, v in state.items()}
    return state


def _container(tag: bytes, items: list, out: list[bytes], stack: set[int], owner: object, name: str = "") -> None:
    if id(owner) in stack:
        raise TypeError("a task that contains itself cannot be hashed")
    stack.add(id(owner))
    try:
        inner: list[bytes] = []
        for x in items:
            _encode(x, inner, stack)
        _tag(out, tag, name.encode() + b"|" + b"".join(inner))
    finally:
        stack.discard(id(owner))


def _mapping(tag: bytes, mapping: dict, out: list[bytes], stack: set[int], owner: object) -> None:
    if id(owner) in stack:
        raise TypeError("a task that contains itself cannot be hashed")
    stack.add(id(owner))
    try:
        pairs = []
        for k, v in mapping.items():
            kb: list[bytes] = []
            _encode(k, kb, stack)
            vb: list[bytes] = []
            _encode(v, vb, stack)
            pairs.append((b"".join(kb), b"".join(vb)))
        _tag(out, tag, b"".join(k + v for k, v in pairs))
    finally:
        stack.discard(id(owner))


def task_key(func: Callable, task: object, *, version: str = __version__) -> str:
    """The content hash of one task: SHA-256 of (function name, arguments, package version, format).

    Parameters
    ----------
    func : callable
        The task function (named by :func:`function_name`).
    task : object
        Its argument (encoded by :func:`canonical_bytes`).
    version : str
        The package version (default: the installed one).

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    h = hashlib.sha256()
    for part in (f"retrofit-task-cache/{CACHE_FORMAT}".encode(), version.encode(), function_name(func).encode(),
                 canonical_bytes(task)):  # fmt: skip
        h.update(struct.pack("<Q", len(part)))
        h.update(part)
    return h.hexdigest()


# ------------------------------------------------------------------------------------ the folder
def check_cache_dir(
    path: str | os.PathLike,
    *,
    label: str | None = None,
    outputs: Iterable[str | os.PathLike] = (),
    inputs: Iterable[str | os.PathLike] = (),
) -> Path:
    """Check a ``--cache`` folder before any work: new, empty, or a cache; outside the outputs; no input in it.

    Parameters
    ----------
    path : path-like
        The cache folder (it may not exist yet).
    label : str, optional
        How to name it in messages (default ``"--cache PATH"``).
    outputs : iterable of path-like
        The run's output folders and files (``--out``, ``--json``): the cache may be neither inside one nor
        hold one (an output folder is replaced whole, and would take the cache with it).
    inputs : iterable of path-like
        The run's inputs: none may be the cache folder or lie inside it
        (:func:`~retrofit_control.files.atomic.refuse_overwriting_inputs`).

    Returns
    -------
    pathlib.Path
        The folder.

    Raises
    ------
    OutputFileError
        ``path`` is not a folder, is a folder that is not empty and not a cache (no marker file),
        lies inside (or holds) an output, holds an input, or cannot be written.
    """
    p = Path(path)
    shown = label or f"--cache {display_path(p)}"
    real = Path(os.path.realpath(p))
    for o in outputs:
        ro = Path(os.path.realpath(o))
        if real == ro or ro in real.parents:
            raise OutputFileError(
                f"{shown}: is inside the output {display_path(o)}, which is replaced whole at the end of the run (the "
                "cache would be lost with it); give a cache folder outside the output, e.g. beside it"
            )
        if real in ro.parents:
            raise OutputFileError(
                f"{shown}: holds the output {display_path(o)}; give a cache folder of its own, outside the output"
            )
    refuse_overwriting_inputs(p, inputs, shown, folder=True)
    problem, st = path_problem(p)
    if problem == "missing":
        a = Path(os.path.abspath(p)).parent
        while not os.path.lexists(a) and a != a.parent:
            a = a.parent
        if not os.path.isdir(a) or not os.access(a, os.W_OK | os.X_OK):
            raise OutputFileError(f"{shown}: cannot be created under {display_path(a)}; give a folder where you can write")
        return p
    if not p.is_dir():
        what = problem.split(", not")[0] if problem else "is a file"
        raise OutputFileError(f"{shown}: {what}, not a folder; give a folder for the task cache")
    if not os.access(real, os.W_OK | os.X_OK):
        raise OutputFileError(f"{shown}: is read-only; make it writable (chmod u+w) or give another folder")
    if not (p / MARKER).is_file() and any(True for _ in os.scandir(real)):
        raise OutputFileError(
            f"{shown}: exists, is not empty and is not a task cache (it has no {MARKER} file); give a new or empty "
            "folder (the cache never writes into another folder)"
        )
    return p


class TaskCache:
    """The task results of earlier runs, one atomic file per task (module docstring).

    Parameters
    ----------
    directory : path-like
        The cache folder, checked by :func:`check_cache_dir` (created with its marker on first use).
    label : str, optional
        How to name it in messages and warnings.
    """

    def __init__(self, directory: str | os.PathLike, *, label: str | None = None) -> None:
        self.directory = Path(directory)
        self.label = label or f"--cache {display_path(self.directory)}"
        check_cache_dir(self.directory, label=self.label)
        self._ready = False

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.pkl"

    def _ensure(self) -> None:
        if self._ready:
            return
        marker = self.directory / MARKER
        if not marker.is_file():
            text = json.dumps({"format": CACHE_FORMAT, "written_by": f"retrofit-control {__version__}"}) + "\n"
            atomic_write_bytes(marker, text.encode(), label=f"{self.label}/{MARKER}")
        self._ready = True

    def get(self, key: str) -> tuple[bool, object]:
        """The stored result of the task ``key``.

        Parameters
        ----------
        key : str
            A :func:`task_key`.

        Returns
        -------
        (bool, object)
            ``(True, result)`` for a valid entry; ``(False, None)`` when there is none, or when the entry
            is unreadable or not this key's (then with a :class:`~retrofit_control.errors.TaskCacheWarning`).
        """
        path = self._path(key)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            return False, None
        except OSError as exc:
            self._warn(path, f"cannot be read ({exc.strerror or exc})")
            return False, None
        try:
            entry = pickle.loads(data)  # noqa: S301 - the user's own cache folder (module docstring)
        except Exception as exc:  # noqa: BLE001 - any unpickling failure means a corrupt entry
            self._warn(path, f"is corrupt ({type(exc).__name__})")
            return False, None
        if not (isinstance(entry, dict) and entry.get("format") == CACHE_FORMAT and entry.get("key") == key
                and "value" in entry):  # fmt: skip
            self._warn(path, "does not hold this task (its stored key differs)")
            return False, None
        return True, entry["value"]

    def put(self, key: str, func: Callable, value: object) -> None:
        """Store the result of the task ``key`` (atomically: a reader sees the whole entry or none).

        Parameters
        ----------
        key : str
            Its :func:`task_key`.
        func : callable
            The task function (recorded in the entry).
        value : object
            The result (picklable).
        """
        self._ensure()
        entry = {"format": CACHE_FORMAT, "key": key, "function": function_name(func), "version": __version__,
                 "value": value}  # fmt: skip
        atomic_write_bytes(self._path(key), pickle.dumps(entry, protocol=_PICKLE_PROTOCOL),
                           label=f"{self.label}/{key[:2]}/{key}.pkl")  # fmt: skip

    def _warn(self, path: Path, what: str) -> None:
        rel = path.relative_to(self.directory)
        warnings.warn(f"{self.label}: entry {rel} {what}; it is ignored and the task computed again",
                      TaskCacheWarning, stacklevel=3)  # fmt: skip

    def __len__(self) -> int:
        return sum(1 for _ in self.directory.glob("??/*.pkl")) if self.directory.is_dir() else 0


__all__ = ["CACHE_FORMAT", "MARKER", "TaskCache", "canonical_bytes", "check_cache_dir", "function_name", "task_key"]
