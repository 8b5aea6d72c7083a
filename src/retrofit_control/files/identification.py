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
from retrofit_control.errors import DataError
from retrofit_control.files.arrays import array_names, read_arrays
from retrofit_control.files.atomic import atomic_write_bytes
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import real_array
from retrofit_control.model.systems import Environment

#: File types of identification data (NumPy ``.npz`` or MATLAB ``.mat``, as for the design's matrices).
DATA_SUFFIXES = (".npz", ".mat")
#: Arrays of a data file (Assumption 2.2: measured w and v, and the sample time).
DATA_ARRAYS = ("w", "v", "dt")
#: Optional arrays of a data file: the operator's recorded own inputs u and d (samples × dim u, samples × dim d),
#: the instruments of ``--method iv`` (ignored by the other methods).
INSTRUMENT_ARRAYS = ("u", "d")


def _data_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """w, v, dt (and feedthrough when present) of a data file, read once, nothing else decompressed."""
    return read_arrays(path, DATA_ARRAYS, optional=("feedthrough", *INSTRUMENT_ARRAYS), missing_error=DataError,
                       needs="w (samples × channels), v and dt")


def _record(x: np.ndarray) -> np.ndarray:
    """A record as samples × channels: a MATLAB row vector (1 × N, N > 1) is one channel of N samples."""
    return x.T if x.ndim == 2 and x.shape[0] == 1 and x.shape[1] > 1 else x


def _check_data(raw: dict, shown: str) -> tuple[np.ndarray, np.ndarray, float]:
    w, v, dt = _record(raw["w"]), _record(raw["v"]), raw["dt"]
    if np.size(dt) != 1:
        raise DataError(f"{shown}: dt must be one number, got an array of shape {np.shape(dt)}")
    for name, arr in (("w", w), ("v", v), ("dt", np.asarray(dt))):
        if arr.dtype.kind not in "fiu":
            raise DataError(f"{shown}: {name} must be an array of real numbers, got dtype {arr.dtype}")
    if w.ndim not in (1, 2) or v.ndim not in (1, 2):
        raise DataError(f"{shown}: w and v must be 1-D or 2-D (samples × channels)")
    try:
        (exp,), dtf = as_experiments(np.asarray(w), np.asarray(v), float(np.asarray(dt).reshape(-1)[0]))
    except DataError as exc:
        raise DataError(f"{shown}: {exc}") from exc
    a, b = exp
    return a, b, dtf


def load_identification_data(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, float]:
    """Read a ``.npz`` or MATLAB ``.mat`` file with arrays ``w`` (N, dim w), ``v`` (N, dim v) and scalar ``dt``.

    Only these arrays (and ``feedthrough``) are read (:func:`retrofit_control.files.arrays.read_arrays`).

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
        The file is missing, not a regular file, of another type, or not readable.
    DataError
        An array is missing, non-numeric, NaN/inf, too short, of mismatched length, constant (the data
        do not excite the environment), or dt ≤ 0.
    ResourceLimitError
        The arrays do not fit in memory.
    """
    return _check_data(_data_arrays(path), display_path(path))


def _feedthrough(raw: dict, shown: str, nv: int, nw: int) -> np.ndarray | None:
    if "feedthrough" not in raw:
        return None
    D0 = raw["feedthrough"]
    if D0.dtype.kind not in "fiu":
        raise DataError(f"{shown}: feedthrough must be an array of real numbers, got dtype {D0.dtype}")
    D0 = np.atleast_2d(np.array(D0, dtype=float))
    if D0.shape != (nv, nw) or not np.all(np.isfinite(D0)):
        raise DataError(f"{shown}: feedthrough must be a finite array of shape ({nv}, {nw}) (dim v × dim w)")
    return D0


def _instruments(raw: dict, shown: str, n: int) -> np.ndarray:
    """r = (u, d): the arrays u and d present in a data file, side by side (instruments of ``method="iv"``)."""
    parts = []
    for name in INSTRUMENT_ARRAYS:
        if name not in raw:
            continue
        a = _record(raw[name])
        if a.dtype.kind not in "fiu" or a.ndim not in (1, 2):
            raise DataError(f"{shown}: {name} must be a 1-D or 2-D array of real numbers (samples × channels)")
        a = np.asarray(a, dtype=float).reshape(a.shape[0], -1)
        if a.shape[0] != n:
            raise DataError(f"{shown}: {name} has {a.shape[0]} samples but w has {n}; record u and d at the sample "
                            "times of w and v")
        parts.append(a)
    if not parts:
        raise DataError(f"{shown}: --method iv needs the recorded excitation as arrays u (samples × dim u) and/or d "
                        "(samples × dim d) in the data file; add them, or use --method era")
    return np.hstack(parts)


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
    raw = _data_arrays(path)
    shown = display_path(path)
    w, v = np.asarray(_record(raw["w"])), np.asarray(_record(raw["v"]))
    nw = w.reshape(len(w), -1).shape[1] if w.ndim else 1
    nv = v.reshape(len(v), -1).shape[1] if v.ndim else 1
    return _feedthrough(raw, shown, nv, nw)


def load_instruments(path: str | os.PathLike) -> np.ndarray | None:
    """The recorded excitation r = (u, d) of a data file (arrays u and/or d side by side), or None without them.

    Parameters
    ----------
    path : path-like
        A data file as read by :func:`load_identification_data`.

    Returns
    -------
    numpy.ndarray or None
        (samples × dim r), the instruments of ``method="iv"``.

    Raises
    ------
    InputFileError, DataError
        Unreadable file, or u, d not real arrays with the samples of w.
    """
    raw = _data_arrays(path)
    if not any(name in raw for name in INSTRUMENT_ARRAYS):
        return None
    shown = display_path(path)
    w, _, _ = _check_data(raw, shown)
    return _instruments(raw, shown, w.shape[0])


def has_feedthrough(path: str | os.PathLike) -> bool:
    """Whether a data file has an array ``feedthrough`` (nothing is decompressed).

    Parameters
    ----------
    path : path-like
        A data file (``.npz`` or ``.mat``).

    Returns
    -------
    bool
    """
    return "feedthrough" in array_names(path)


def save_model(path: str | os.PathLike, ident: IdentifiedModel | Environment, *, label: str | None = None,
               extra: dict | None = None) -> None:
    """Write A, B, C, D (and the identification details) to an ``.npz`` or MATLAB ``.mat`` file atomically.

    Parameters
    ----------
    path : path-like
        The model file; a ``.mat`` suffix writes MATLAB, anything else NumPy ``.npz``.  A new file or a
        regular file to replace (a link to one is followed; anything else is refused,
        :func:`retrofit_control.files.atomic.atomic_write_bytes`).
    ident : IdentifiedModel or Environment
        With an :class:`~retrofit_control.envmodels.identification.IdentifiedModel`, also its singular
        values, order, dt, method, hold, stability and fit (``method="kernel"``: also the hyperparameters as
        ``kernel_c``, ``kernel_lambda``, …, ``kernel_noise_variance``).
    label : str, optional
        How to name the file in messages (e.g. ``"--out model.npz"``).
    extra : dict, optional
        Further arrays to store (e.g. ``choice_label`` and ``choice_reason`` of ``retrofit identify
        --subsystem``); they may not replace A, B, C, D.

    Raises
    ------
    OutputFileError
        The target is not a regular file, or writing failed.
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
        if ident.hyperparameters is not None:  # method="kernel": hyperparameters and noise variances
            arrays.update({f"kernel_{k}": np.asarray(a) for k, a in ident.hyperparameters.items()})
    if extra:
        arrays.update({k: np.asarray(a) for k, a in extra.items() if k not in ("A", "B", "C", "D")})
    if os.fspath(path).lower().endswith(".mat"):
        from retrofit_control.files.matrices import mat_bytes

        atomic_write_bytes(path, mat_bytes({k: np.asarray(a) for k, a in arrays.items()}), label=label)
        return
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue(), label=label)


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
    ShapeError, NonFiniteError
        An array is not a finite real matrix.
    """
    raw = read_arrays(path, ("A", "B", "C", "D"), missing_error=DataError, needs="A, B, C, D (a model file)")
    shown = display_path(path)
    mats = {k: real_array(v, k, owner=shown) for k, v in raw.items()}
    return Environment(mats["A"], mats["B"], mats["C"], mats["D"], name=f"model from {os.path.basename(path)}")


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
    method : {"era", "n4sid", "iv", "kernel"}
    **options
        Passed to :func:`~retrofit_control.envmodels.identification.identify_environment` (e.g.
        ``dc_constraint="momentum"``, ``hold``, ``rcond``).  An optional array ``feedthrough`` in the file
        (a known D₀) is used unless ``options`` set one.  With ``method="iv"`` the optional arrays ``u`` and
        ``d`` of the file (the recorded excitation, side by side) are the instruments unless ``options``
        set ``instruments``.  With ``method="kernel"``: ``kernel`` ({"tc", "dc", "ss"}) and ``n_lags``.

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
    raw = _data_arrays(path)
    shown = display_path(path)
    w, v, dt = _check_data(raw, shown)
    if "feedthrough" not in options:
        options["feedthrough"] = _feedthrough(raw, shown, v.shape[1], w.shape[1])
    if method == "iv" and options.get("instruments") is None:
        options["instruments"] = _instruments(raw, shown, w.shape[0])
    del raw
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


#: Suffix of the validation files beside a model file: ``model.npz`` → ``model_validation.json`` and ``.png``.
VALIDATION_SUFFIX = "_validation"


def validation_paths(model_path: str | os.PathLike) -> tuple[str, str]:
    """The validation JSON and figure beside a model file: stem + ``"_validation"`` + ``.json`` / ``.png``.

    Parameters
    ----------
    model_path : path-like
        The model file (``--out`` of ``retrofit identify``).

    Returns
    -------
    (str, str)
        ``model_validation.json`` and ``model_validation.png`` in the model's folder.
    """
    root, _ = os.path.splitext(os.fspath(model_path))
    return root + VALIDATION_SUFFIX + ".json", root + VALIDATION_SUFFIX + ".png"


def validation_from_file(path: str | os.PathLike, ident: IdentifiedModel, *, holdout: float = 0.3, truth=None,
                         **options) -> tuple:
    """The validation report and the data advice of a model identified from a data file.

    Parameters
    ----------
    path : path-like
        The data file ``ident`` was identified from (read again: w, v, dt, and the optional feedthrough and,
        for ``ident.method == "iv"``, u and d).
    ident : IdentifiedModel
        The model (:func:`identify_from_file`).
    holdout : float
        Held-out fraction (:func:`~retrofit_control.envmodels.identification.report.validation_report`).
    truth : Environment, optional
        The true environment, for the error profile.
    **options
        The options ``ident`` was identified with (passed again for the held-out fit).

    Returns
    -------
    (ValidationReport, list of Advice)
    """
    from retrofit_control.envmodels.identification.experiment import advise
    from retrofit_control.envmodels.identification.report import validation_report

    raw = _data_arrays(path)
    shown = display_path(path)
    w, v, dt = _check_data(raw, shown)
    if "feedthrough" not in options:
        options["feedthrough"] = _feedthrough(raw, shown, v.shape[1], w.shape[1])
    if ident.method == "iv" and options.get("instruments") is None:
        options["instruments"] = _instruments(raw, shown, w.shape[0])
    del raw
    report = validation_report(ident, w, v, dt, holdout=holdout, truth=truth, options=options)
    return report, advise(w, v, dt, ident)


def save_validation(path: str | os.PathLike, report, *, advice=(), prediction: dict | None = None,
                    inputs: dict | None = None, label: str | None = None) -> dict:
    """Write ``model_validation.json`` atomically: the report's JSON, the advice, and a place for a prediction.

    Parameters
    ----------
    path : path-like
        The JSON file (a new file or a regular file to replace).
    report : ValidationReport
        From :func:`~retrofit_control.envmodels.identification.report.validation_report`.
    advice : sequence of Advice
        From :func:`~retrofit_control.envmodels.identification.experiment.advise`.
    prediction : dict, optional
        A predicted-performance result (key ``prediction``; ``null`` when not computed).
    inputs : dict, optional
        The run's input files (key ``inputs``), e.g. ``{"data": "data.npz", "truth": None}``.
    label : str, optional
        How to name the file in messages.

    Returns
    -------
    dict
        What was written.
    """
    import json

    from retrofit_control.envmodels.identification.report import jsonable

    doc = report.as_json()
    doc["advice"] = [a.as_json() for a in advice]
    doc["prediction"] = jsonable(prediction)
    doc["inputs"] = jsonable(inputs or {})
    atomic_write_bytes(path, (json.dumps(doc, indent=1, ensure_ascii=False, allow_nan=False) + "\n").encode(),
                       label=label)
    return doc


__all__ = [
    "DATA_ARRAYS",
    "has_feedthrough",
    "identified_model_from_file",
    "identify_from_file",
    "load_feedthrough",
    "load_identification_data",
    "load_instruments",
    "load_model",
    "save_model",
    "save_validation",
    "validation_from_file",
    "validation_paths",
]
