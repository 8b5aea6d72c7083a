"""Reading named arrays from NumPy ``.npz`` and MATLAB ``.mat`` files: only the arrays asked for, after checks.

:func:`read_arrays` is the one reader behind every matrix file, data file and model file of the
package.  Before any array is decompressed it checks, in this order:

1. the path names a readable regular file (:func:`~retrofit_control.files.paths.check_input_file`:
   a folder, named pipe, device, dangling link or link loop is reported for what it is);
2. the file is what its suffix says: a ``.npz`` must be a zip archive (a ``.npy`` file, a text file, a
   pickle are each named; NumPy's "allow_pickle" advice never reaches the user), a ``.mat`` file must be
   readable by SciPy (MATLAB v7.3 / HDF5 files are named);
3. the arrays asked for are present (the message lists what the file has);
4. from the array headers alone: no array holds Python objects (pickled data are never loaded,
   ``allow_pickle`` is never set) and the arrays fit in memory
   (:func:`~retrofit_control.linalg.resources.require_memory`, with the size in the message).

Arrays that are not asked for are never read (a large ignored array costs nothing).
"""

from __future__ import annotations

import math
import os
import zipfile
from pathlib import Path

import numpy as np

from retrofit_control.errors import InputFileError
from retrofit_control.files.paths import check_input_file, display_path
from retrofit_control.linalg.resources import FLOAT, require_memory

#: File types read by :func:`read_arrays`.
SUFFIXES = (".npz", ".mat")
#: Classes of MATLAB variables that hold real or complex numbers (``whosmat``).
_MAT_NUMERIC = {"double", "single", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64"}


def _npz_members(path: Path, shown: str) -> dict[str, str]:
    """``array name -> zip member`` of a ``.npz`` file, or a clear refusal of anything else."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head.startswith(b"\x93NUMPY"):
        raise InputFileError(f"{shown}: is a single-array .npy file, not a .npz archive; save the arrays with numpy.savez")
    if not zipfile.is_zipfile(path):
        what = "an empty file" if not head else ("a pickle" if head[:1] == b"\x80" else "not a zip archive")
        raise InputFileError(f"{shown}: is not a readable .npz file ({what}); save the arrays with numpy.savez")
    try:
        with zipfile.ZipFile(path) as zf:
            names = zf.namelist()
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise InputFileError(f"{shown}: is not a readable .npz archive ({exc})") from exc
    return {n[:-4]: n for n in names if n.endswith(".npy")}


def _npz_header(zf: zipfile.ZipFile, member: str, shown: str, name: str) -> tuple[tuple[int, ...], np.dtype]:
    try:
        with zf.open(member) as fp:
            version = np.lib.format.read_magic(fp)
            reader = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
            if version not in reader:
                raise ValueError(f"unsupported .npy format version {version}")
            shape, _, dtype = reader[version](fp)
    except (ValueError, OSError, zipfile.BadZipFile, EOFError) as exc:
        raise InputFileError(f"{shown}: array {name} cannot be read ({exc})") from exc
    return tuple(int(s) for s in shape), dtype


def array_names(path: str | os.PathLike) -> list[str]:
    """The names of the arrays in a ``.npz`` or ``.mat`` file (nothing is decompressed).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    list of str

    Raises
    ------
    InputFileError
        As :func:`read_arrays` steps 1 and 2.
    """
    return list(array_shapes(path))


def array_shapes(path: str | os.PathLike) -> dict[str, tuple[int, ...]]:
    """``name -> shape`` of every array of a ``.npz`` or ``.mat`` file, from the headers only.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    dict

    Raises
    ------
    InputFileError
        As :func:`read_arrays` steps 1 and 2.
    """
    path = check_input_file(path)
    shown = display_path(path)
    if path.suffix.lower() == ".npz":
        members = _npz_members(path, shown)
        with zipfile.ZipFile(path) as zf:
            return {k: _npz_header(zf, m, shown, k)[0] for k, m in members.items()}
    return {name: tuple(shape) for name, shape, _ in _whosmat(path, shown)}


def _whosmat(path: Path, shown: str) -> list:
    import scipy.io

    try:
        return scipy.io.whosmat(path)
    except NotImplementedError as exc:  # MATLAB v7.3 files are HDF5
        raise InputFileError(f"{shown}: is a MATLAB v7.3 (HDF5) file, which is not read; save it with "
                             "save(..., '-v7') or as .npz") from exc
    except Exception as exc:  # noqa: BLE001 - scipy raises many types on corrupt files
        raise InputFileError(f"{shown}: is not a readable MATLAB .mat file ({type(exc).__name__}: {exc})") from exc


def read_arrays(
    path: str | os.PathLike,
    names: tuple[str, ...],
    *,
    optional: tuple[str, ...] = (),
    missing_error: type[Exception] = InputFileError,
    needs: str | None = None,
) -> dict[str, np.ndarray]:
    """Read the arrays ``names`` (and those of ``optional`` that are present) of a ``.npz``/``.mat`` file.

    Parameters
    ----------
    path : path-like
        The file (suffix ``.npz`` or ``.mat``).
    names : tuple of str
        Arrays that must be present.
    optional : tuple of str
        Arrays read when present.
    missing_error : exception class
        Raised when a required array is absent (default :class:`~retrofit_control.errors.InputFileError`).
    needs : str, optional
        What the file needs, for that message (default: the list of ``names``).

    Returns
    -------
    dict
        ``name -> numpy.ndarray`` as stored (the caller checks dtypes and values).

    Raises
    ------
    InputFileError
        See the module docstring: not a regular file, not the file type of its suffix, an array of
        Python objects, an unreadable array.
    ResourceLimitError
        The arrays would not fit in memory.
    """
    path = check_input_file(path)
    shown = display_path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputFileError(f"{shown}: unsupported file type {path.suffix!r}; use a NumPy .npz or MATLAB .mat file")
    if suffix == ".npz":
        members = _npz_members(path, shown)
        available = list(members)
    else:
        info = {n: (tuple(s), cls) for n, s, cls in _whosmat(path, shown)}
        available = list(info)
    missing = [n for n in names if n not in available]
    if missing:
        raise missing_error(
            f"{shown}: missing array(s) {missing}; the file has {sorted(available) or 'no arrays'} "
            f"and needs {needs or ', '.join(names)}"
        )
    wanted = [*names, *(o for o in optional if o in available and o not in names)]
    total = 0.0
    if suffix == ".npz":
        with zipfile.ZipFile(path) as zf:
            for n in wanted:
                shape, dtype = _npz_header(zf, members[n], shown, n)
                if dtype.hasobject:
                    raise InputFileError(
                        f"{shown}: array {n} holds Python objects (pickled data), which are never loaded; "
                        "store numbers (numpy.savez of a numeric array)"
                    )
                total += FLOAT * math.prod(shape) * (2 if dtype.kind == "c" else 1)
    else:
        for n in wanted:
            shape, cls = info[n]
            if cls not in _MAT_NUMERIC:
                kind = {"logical": "logical (boolean)", "char": "text (char)", "cell": "a cell array",
                        "struct": "a struct", "sparse": "sparse"}.get(cls, cls)
                raise InputFileError(f"{shown}: matrix {n} is {kind}; give a real 2-D array of numbers (double)")
            total += FLOAT * math.prod(shape)
    require_memory(2 * total, f"{shown}: reading arrays {', '.join(wanted)}", "store smaller arrays")
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                return {n: data[n] for n in wanted}
        import scipy.io

        raw = scipy.io.loadmat(path, variable_names=wanted, squeeze_me=False)
        return {n: raw[n] for n in wanted}
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - numpy/scipy raise many types on corrupt files
        raise InputFileError(f"{shown}: cannot read the file ({type(exc).__name__}: {exc})") from exc


#: Most names a label array of :func:`read_labels` may hold.
MAX_LABELS = 100_000


def _label_list(value, shown: str, name: str) -> list[str]:
    """The strings of a label array: a NumPy string array, a MATLAB cell array of strings or a char matrix."""
    arr = np.asarray(value)
    if arr.dtype.kind in "US":  # a MATLAB char matrix holds one name a row, padded with blanks
        return [(x.decode() if isinstance(x, bytes) else str(x)).rstrip() for x in arr.reshape(-1)]
    if arr.dtype.kind == "O":  # a MATLAB cell array (scipy.io.loadmat), each cell a string
        out = []
        for cell in arr.reshape(-1):
            c = np.asarray(cell)
            if c.dtype.kind not in "US" or c.size > 1:
                raise InputFileError(f"{shown}: array {name} must hold signal names (strings), got a cell of {c.dtype}")
            out.append(str(c.reshape(-1)[0]) if c.size else "")
        return out
    raise InputFileError(f"{shown}: array {name} must hold signal names (strings), got {arr.dtype} numbers")


def read_labels(path: str | os.PathLike, names: tuple[str, ...]) -> dict[str, list[str]]:
    """Read the string arrays ``names`` (signal names, e.g. a controller file's ``inputs`` and ``outputs``)
    that are present in a ``.npz`` or ``.mat`` file.

    A ``.npz`` string array is read without pickles (``allow_pickle`` is never set); a ``.mat`` cell array
    of strings (as :func:`retrofit_control.files.matrices.mat_bytes` writes) or char array is read by SciPy.
    Numbers, nested cells and arrays of more than :data:`MAX_LABELS` names are refused.

    Parameters
    ----------
    path : path-like
        The file.
    names : tuple of str
        The arrays to read when present.

    Returns
    -------
    dict
        ``name -> list of str`` for each array present (absent arrays are left out).

    Raises
    ------
    InputFileError
        As :func:`read_arrays`, or an array that does not hold strings.
    """
    path = check_input_file(path)
    shown = display_path(path)
    shapes = array_shapes(path)
    wanted = [n for n in names if n in shapes]
    for n in wanted:
        if math.prod(shapes[n]) > MAX_LABELS:
            raise InputFileError(f"{shown}: array {n} holds {math.prod(shapes[n])} names, more than {MAX_LABELS}")
    if not wanted:
        return {}
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path, allow_pickle=False) as data:
                raw = {n: data[n] for n in wanted}
        else:
            import scipy.io

            raw = scipy.io.loadmat(path, variable_names=wanted, squeeze_me=False)
    except MemoryError:
        raise
    except ValueError as exc:  # an object array in a .npz: pickled data are never loaded
        raise InputFileError(f"{shown}: arrays {wanted} must hold signal names (strings) ({exc})") from exc
    except Exception as exc:  # noqa: BLE001 - numpy/scipy raise many types on corrupt files
        raise InputFileError(f"{shown}: cannot read the file ({type(exc).__name__}: {exc})") from exc
    return {n: _label_list(raw[n], shown, n) for n in wanted}


__all__ = ["MAX_LABELS", "SUFFIXES", "array_names", "array_shapes", "read_arrays", "read_labels"]
