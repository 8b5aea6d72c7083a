"""Identification files: data records (``.npz`` with w, v, dt), identified models (``.npz`` with A, B, C, D).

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


def load_identification_data(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, float]:
    """Read an ``.npz`` file with arrays ``w`` (N, dim w), ``v`` (N, dim v) and scalar ``dt``.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    (w, v, dt) : float arrays of shape (N, channels) and the sample time.

    Raises
    ------
    InputFileError
        The file is missing or not a readable ``.npz`` archive.
    DataError
        An array is missing, non-numeric, NaN/inf, too short, of mismatched length, or dt ≤ 0.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputFileError(f"data file {path!r} not found")
    try:
        with np.load(path, allow_pickle=False) as f:
            names = set(f.files)
            missing = [k for k in ("w", "v", "dt") if k not in names]
            if missing:
                raise DataError(
                    f"{path}: missing array(s) {missing}; the file needs w (samples × channels), v and dt"
                )
            w, v, dt = f["w"], f["v"], f["dt"]
    except DataError:
        raise
    except Exception as exc:  # zipfile.BadZipFile, ValueError (pickled objects), OSError
        raise InputFileError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})") from exc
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
    try:
        with np.load(os.fspath(path), allow_pickle=False) as f:
            if "feedthrough" not in f.files:
                return None
            D0 = np.array(f["feedthrough"], dtype=float)
            nv, nw = f["v"].reshape(len(f["v"]), -1).shape[1], f["w"].reshape(len(f["w"]), -1).shape[1]
    except Exception as exc:
        raise InputFileError(f"{path}: cannot read the feedthrough array ({type(exc).__name__}: {exc})") from exc
    D0 = np.atleast_2d(D0)
    if D0.shape != (nv, nw) or not np.all(np.isfinite(D0)):
        raise DataError(f"{path}: feedthrough must be a finite array of shape ({nv}, {nw}) (dim v × dim w)")
    return D0


def save_model(path: str | os.PathLike, ident: IdentifiedModel | Environment) -> None:
    """Write A, B, C, D (and the identification details) to an ``.npz`` file atomically.

    Parameters
    ----------
    path : path-like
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
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_model(path: str | os.PathLike) -> Environment:
    """Read an Environment from an ``.npz`` file with arrays A, B, C, D.

    Parameters
    ----------
    path : path-like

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
    if not os.path.isfile(path):
        raise InputFileError(f"model file {path!r} not found")
    try:
        with np.load(path, allow_pickle=False) as f:
            missing = [k for k in "ABCD" if k not in f.files]
            if missing:
                raise DataError(f"{path}: missing array(s) {missing}; a model file needs A, B, C, D")
            A, B, C, D = (np.array(f[k], dtype=float) for k in "ABCD")
    except DataError:
        raise
    except Exception as exc:
        raise InputFileError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})") from exc
    return Environment(A, B, C, D, name=f"model from {os.path.basename(path)}")


def identify_from_file(
    path: str | os.PathLike, order: int | None = None, method: str = "era", **options
) -> IdentifiedModel:
    """Read ``path`` (arrays w, v, dt; optional feedthrough) and identify Ḡ_apx, with all details.

    Parameters
    ----------
    path : path-like
        An ``.npz`` file as read by :func:`load_identification_data`.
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
