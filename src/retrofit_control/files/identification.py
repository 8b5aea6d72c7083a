"""Identification files: data records (``.npz`` or ``.mat`` with w, v, dt), identified models (A, B, C, D).

* :func:`load_identification_data`, :func:`load_feedthrough` read a data file;
* :func:`save_model` (atomic) and :func:`load_model` write and read a model file;
* :func:`identify_from_file` and :func:`identified_model_from_file` read a data file and run
  :func:`~retrofit_control.envmodels.identification.identify_environment`.
"""

from __future__ import annotations

import io
import os

import numpy as np

from retrofit_control.envmodels.identification import IdentifiedModel, as_experiments, identify_environment
from retrofit_control.errors import DataError, InputFileError
from retrofit_control.files.atomic import atomic_write_bytes
from retrofit_control.model.systems import Environment

#: File types of identification data (NumPy ``.npz`` or MATLAB ``.mat``, as for the design's matrices).
DATA_SUFFIXES = (".npz", ".mat")


def _read_arrays(path: str | os.PathLike, what: str = "data file") -> dict[str, np.ndarray]:
    """Every array of a ``.npz`` or MATLAB ``.mat`` file (MATLAB's own ``__header__`` entries left out)."""
    path = os.fspath(path)
    suffix = os.path.splitext(path)[1].lower()
    if not os.path.isfile(path):
        raise InputFileError(f"{what} {path!r} not found")
    if suffix not in DATA_SUFFIXES:
        raise InputFileError(f"{path}: unsupported file type {suffix!r}; use a NumPy .npz or MATLAB .mat file")
    try:
        if suffix == ".mat":
            import scipy.io

            return {k: np.asarray(v) for k, v in scipy.io.loadmat(path, squeeze_me=False).items() if not k.startswith("__")}
        with np.load(path, allow_pickle=False) as f:
            return {k: f[k] for k in f.files}
    except Exception as exc:  # zipfile.BadZipFile, ValueError (pickled objects), OSError, MatReadError
        kind = "MATLAB .mat" if suffix == ".mat" else ".npz"
        raise InputFileError(f"{path}: not a readable {kind} file ({type(exc).__name__}: {exc})") from exc


def _record(x: np.ndarray) -> np.ndarray:
    """A record as samples × channels: a MATLAB row vector (1 × N, N > 1) is one channel of N samples."""
    return x.T if x.ndim == 2 and x.shape[0] == 1 and x.shape[1] > 1 else x


def load_identification_data(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, float]:
    """Read a ``.npz`` or MATLAB ``.mat`` file with arrays ``w`` (N, dim w), ``v`` (N, dim v) and scalar ``dt``.

    Parameters
    ----------
    path : path-like
        The data file; in a ``.mat`` file a row vector (1 × N) is read as one channel of N samples.

    Returns
    -------
    (w, v, dt) : tuple
        Float arrays of shape (N, channels) and the sample time.

    Raises
    ------
    InputFileError
        The file is missing, of another type, or not readable.
    DataError
        An array is missing, non-numeric, NaN/inf, too short, of mismatched length, or dt ≤ 0.
    """
    arrays = _read_arrays(path)
    missing = [k for k in ("w", "v", "dt") if k not in arrays]
    if missing:
        raise DataError(f"{os.fspath(path)}: missing array(s) {missing}; the file needs w (samples × channels), v and dt")
    w, v, dt = _record(arrays["w"]), _record(arrays["v"]), arrays["dt"]
    path = os.fspath(path)
    if np.size(dt) != 1:
        raise DataError(f"{path}: dt must be one number, got an array of shape {np.shape(dt)}")
    if w.dtype.kind not in "fiu" or v.dtype.kind not in "fiu" or np.asarray(dt).dtype.kind not in "fiu":
        raise DataError(f"{path}: w, v and dt must be numeric arrays")
    if w.ndim not in (1, 2) or v.ndim not in (1, 2):
        raise DataError(f"{path}: w and v must be 1-D or 2-D (samples × channels)")
    (exp,), dtf = as_experiments(np.asarray(w), np.asarray(v), float(np.asarray(dt).reshape(-1)[0]))
    a, b = exp
    return a, b, dtf


def load_feedthrough(path: str | os.PathLike) -> np.ndarray | None:
    """The optional array ``feedthrough`` (dim v × dim w, a known D₀) of a data file, or None.

    Parameters
    ----------
    path : path-like
        A data file as read by :func:`load_identification_data`.

    Returns
    -------
    numpy.ndarray or None

    Raises
    ------
    InputFileError, DataError
        Unreadable file, or a feedthrough of the wrong shape or not finite.
    """
    arrays = _read_arrays(path)
    if "feedthrough" not in arrays:
        return None
    try:
        D0 = np.array(arrays["feedthrough"], dtype=float)
        w, v = _record(arrays["w"]), _record(arrays["v"])
        nv, nw = v.reshape(len(v), -1).shape[1], w.reshape(len(w), -1).shape[1]
    except Exception as exc:
        raise InputFileError(f"{path}: cannot read the feedthrough array ({type(exc).__name__}: {exc})") from exc
    D0 = np.atleast_2d(D0)
    if D0.shape != (nv, nw) or not np.all(np.isfinite(D0)):
        raise DataError(f"{path}: feedthrough must be a finite array of shape ({nv}, {nw}) (dim v × dim w)")
    return D0


def save_model(path: str | os.PathLike, ident: IdentifiedModel | Environment) -> None:
    """Write A, B, C, D (and the identification details) to an ``.npz`` or MATLAB ``.mat`` file atomically.

    Parameters
    ----------
    path : path-like
        The model file; a ``.mat`` suffix writes MATLAB, anything else NumPy ``.npz``.
    ident : IdentifiedModel or Environment
        With an :class:`~retrofit_control.envmodels.identification.IdentifiedModel`, also its singular
        values, order, dt, method, hold, stability and fit.
    """
    env = ident.model if isinstance(ident, IdentifiedModel) else ident
    arrays = {"A": env.A, "B": env.B, "C": env.C, "D": env.D}
    if isinstance(ident, IdentifiedModel):
        arrays.update(
            singular_values=ident.singular_values,
            order=np.array(ident.order),
            dt=np.array(ident.dt),
            method=np.array(ident.method),
            hold=np.array(ident.hold),
            stable=np.array(ident.stable),
            fit=ident.fit,
        )
    if os.fspath(path).lower().endswith(".mat"):
        from retrofit_control.files.matrices import mat_bytes

        atomic_write_bytes(path, mat_bytes({k: np.asarray(a) for k, a in arrays.items()}))
        return
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_model(path: str | os.PathLike) -> Environment:
    """Read an Environment from an ``.npz`` or MATLAB ``.mat`` file with arrays A, B, C, D.

    Parameters
    ----------
    path : path-like
        The model file.

    Returns
    -------
    Environment
        Named ``"model from <file name>"``.

    Raises
    ------
    InputFileError, DataError
        Missing or unreadable file, or an array missing.
    """
    path = os.fspath(path)
    arrays = _read_arrays(path, "model file")
    missing = [k for k in "ABCD" if k not in arrays]
    if missing:
        raise DataError(f"{path}: missing array(s) {missing}; a model file needs A, B, C, D")
    try:
        A, B, C, D = (np.array(arrays[k], dtype=float) for k in "ABCD")
    except (TypeError, ValueError) as exc:
        raise DataError(f"{path}: A, B, C, D must be numeric arrays ({exc})") from exc
    return Environment(A, B, C, D, name=f"model from {os.path.basename(path)}")


def identify_from_file(
    path: str | os.PathLike, order: int | None = None, method: str = "era", **options
) -> IdentifiedModel:
    """Read ``path`` (arrays w, v, dt; optional feedthrough) and identify Ḡ_apx, with all details.

    Parameters
    ----------
    path : path-like
        An ``.npz`` or ``.mat`` file as read by :func:`load_identification_data`.
    order : int, optional
        Model order; default: chosen from the singular values
        (:func:`~retrofit_control.envmodels.identification.select_order`).
    method : {"era", "n4sid"}
    **options
        Passed to :func:`~retrofit_control.envmodels.identification.identify_environment` (e.g.
        ``dc_constraint="momentum"``, ``hold``, ``rcond``).  An optional array ``feedthrough`` in the file
        (a known D₀) is used unless ``options`` set one.

    Returns
    -------
    IdentifiedModel
        The model with singular values, order rule, stability, fit and warnings.

    Raises
    ------
    InputFileError, DataError
        Unreadable file or unusable data.
    RetrofitError
        Bad settings (unknown method, an order the data cannot support, …).
    """
    w, v, dt = load_identification_data(path)
    if "feedthrough" not in options:
        options["feedthrough"] = load_feedthrough(path)
    return identify_environment(w, v, dt, order=order, method=method, **options)


def identified_model_from_file(
    path: str | os.PathLike, order: int | None = None, method: str = "era", **options
) -> Environment:
    """Ḡ_apx for a design case with ``[model] kind = "identified"``: read ``path`` (w, v, dt) and identify.

    ``options`` go to :func:`~retrofit_control.envmodels.identification.identify_environment` (e.g.
    ``dc_constraint="momentum"``, ``hold``).  An optional array ``feedthrough`` in the file (a known D₀) is
    used unless ``options`` set one.  Warnings (e.g. :class:`~retrofit_control.errors.UnstableModelWarning`)
    are emitted as usual; an unstable model is returned.  :func:`identify_from_file` returns the full
    :class:`~retrofit_control.envmodels.identification.IdentifiedModel` instead.

    Parameters
    ----------
    path : path-like
    order : int, optional
    method : {"era", "n4sid"}
    **options
        As for :func:`identify_from_file`.

    Returns
    -------
    Environment
    """
    return identify_from_file(path, order, method, **options).model


__all__ = [
    "identified_model_from_file",
    "identify_from_file",
    "load_feedthrough",
    "load_identification_data",
    "load_model",
    "save_model",
]
