"""Validation helpers shared by the whole package: matrices, shapes, numbers in range, argument types.

One validator for matrices, :func:`real_array`, serves the Python API (:func:`as_matrix`, used by
:class:`~retrofit_control.linalg.lti.LTI`, :class:`~retrofit_control.model.systems.Subsystem` and
:class:`~retrofit_control.model.systems.Environment`) and the file loader
(:func:`retrofit_control.files.matrices.load_matrices`), so that both refuse the same things: ragged
nested lists, booleans, strings and other non-numeric data, complex numbers (also with a zero imaginary
part), more than two dimensions, NaN and inf.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from retrofit_control.errors import ArgumentError, NonFiniteError, ParameterError, ShapeError


def real_array(value: object, name: str, *, owner: str) -> np.ndarray:
    """``value`` as a float array of at most two dimensions, refusing anything but finite real numbers.

    Parameters
    ----------
    value : array_like
        The matrix as given (nested lists, a NumPy array, an array read from a file).
    name : str
        Its name in messages, e.g. ``"A"``.
    owner : str
        Who owns it in messages, e.g. a subsystem's name or a file name.

    Returns
    -------
    numpy.ndarray
        A new float64 array with the dimensions of ``value`` (0, 1 or 2).

    Raises
    ------
    ShapeError
        Ragged, boolean, complex (even with a zero imaginary part), non-numeric (strings, objects) or
        more than two dimensions.
    NonFiniteError
        NaN or inf (the message gives the index of the first).

    Examples
    --------
    >>> real_array([[1, 2], [3, 4]], "A", owner="G").dtype
    dtype('float64')
    """
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences, objects NumPy cannot convert
        detail = str(exc).split(" after ")[0].split(". ")[0]
        raise ShapeError(
            f"{owner}: matrix {name} is not a rectangular array of numbers ({detail}); give a real 2-D array "
            "whose rows all have the same length"
        ) from exc
    kind = arr.dtype.kind
    if kind == "c":
        raise ShapeError(f"{owner}: matrix {name} is complex; give a real matrix (complex numbers are refused even "
                         "with a zero imaginary part)")
    if kind == "b":
        raise ShapeError(f"{owner}: matrix {name} is boolean (dtype bool); give real numbers, e.g. 0.0 and 1.0")
    if kind not in "iuf":
        raise ShapeError(f"{owner}: matrix {name} is not numeric (dtype {arr.dtype}); give a real 2-D array")
    if arr.ndim > 2:
        raise ShapeError(f"{owner}: matrix {name} has {arr.ndim} dimensions {arr.shape}; give a 2-D array")
    with np.errstate(over="ignore"):
        out = np.array(arr, dtype=float)
    if not np.all(np.isfinite(out)):
        bad = np.argwhere(~np.isfinite(np.atleast_1d(out)))[0]
        raise NonFiniteError(
            f"{owner}: matrix {name} contains NaN or inf (first at index {tuple(int(i) for i in bad)}); "
            "replace it with finite numbers"
        )
    return out


def as_matrix(value: object, name: str, *, owner: str) -> np.ndarray:
    """Return ``value`` as a 2-D float array (:func:`real_array`; a scalar is 1 × 1, a 1-D array a column).

    Parameters
    ----------
    value : array_like
        The matrix.
    name : str
        Its name in messages.
    owner : str
        Who owns it in messages.

    Returns
    -------
    numpy.ndarray
        Two-dimensional float64 array (an empty 1-D array gives 0 × 0).

    Raises
    ------
    ShapeError, NonFiniteError
        As :func:`real_array`.
    """
    arr = real_array(value, name, owner=owner)
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1) if arr.size else arr.reshape(0, 0)
    return arr


def expect_shape(arr: np.ndarray, shape: tuple[int, int], name: str, *, owner: str, hint: str) -> None:
    """Raise :class:`ShapeError` unless ``arr.shape == shape``.

    Parameters
    ----------
    arr : numpy.ndarray
        The matrix.
    shape : tuple of int
        The shape it must have.
    name : str
        Its name in messages.
    owner : str
        What it belongs to.
    hint : str
        How to fix it, shown in the message.
    """
    if arr.shape != shape:
        raise ShapeError(f"{owner}: matrix {name} has shape {arr.shape}, expected {shape} ({hint})")


def expect_type(value: object, types: type | tuple[type, ...], name: str, *, owner: str) -> None:
    """Raise :class:`~retrofit_control.errors.ArgumentError` unless ``value`` is an instance of ``types``.

    Parameters
    ----------
    value : object
        The argument.
    types : type or tuple of types
        What is expected.
    name : str
        The argument's name, e.g. ``"subsystem"``.
    owner : str
        The function, e.g. ``"design_hinf"``.

    Examples
    --------
    >>> expect_type(3, int, "n", owner="f")
    """
    if not isinstance(value, types):
        want = " or ".join(t.__name__ for t in (types if isinstance(types, tuple) else (types,)))
        raise ArgumentError(f"{owner}: argument {name} must be a {want}, got {type(value).__name__} {_short(value)}")


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def number_in_range(
    value: object,
    name: str,
    bounds: tuple[float, float],
    *,
    owner: str = "",
    integer: bool = False,
    error: type[Exception] = ParameterError,
) -> float | int:
    """``value`` checked to be a finite number (an integer with ``integer``) in ``bounds`` (inclusive).

    Parameters
    ----------
    value : object
        The value given.
    name : str
        Its name in messages (a key, an option, an argument).
    bounds : (lo, hi)
        The usable range (:data:`retrofit_control.defaults.RANGES`).
    owner : str
        Prefix of the message, e.g. ``"case.toml: [module_controller] "``; empty for none.
    integer : bool
        Require an integer (``bool`` is refused either way).
    error : exception class
        Raised on refusal (a :class:`~retrofit_control.errors.RetrofitError` subclass).

    Returns
    -------
    float or int

    Raises
    ------
    ParameterError (or ``error``)
        Not a number, not finite, not an integer when one is needed, or outside ``bounds``; the message
        names ``name``, the range and the value.

    Examples
    --------
    >>> number_in_range(0.2, "alpha", (1e-6, 1e6))
    0.2
    """
    lo, hi = bounds
    if integer:
        what = f"an integer from {lo} to {hi}"
        ok = isinstance(value, numbers.Integral) and not isinstance(value, bool)
        if ok and lo <= int(value) <= hi:
            return int(value)
    else:
        what = (f"a positive finite number from {lo:g} to {hi:g}" if lo > 0 else f"a finite number from {lo:g} to {hi:g}")
        ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
        if ok and math.isfinite(float(value)) and lo <= float(value) <= hi:
            return float(value)
    raise error(f"{owner}{name} must be {what}, got {_short(value)}")


def finite_or_none(x: object) -> float | None:
    """``float(x)``, or ``None`` for ``None``, NaN and ±inf (JSON has neither NaN nor Infinity).

    Parameters
    ----------
    x : object
        A number or ``None``.

    Examples
    --------
    >>> finite_or_none(2), finite_or_none(float("inf")), finite_or_none(None)
    (2.0, None, None)
    """
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def jsonable(obj: object, *, dataclasses: bool = True) -> object:
    """Plain JSON-ready copy: numpy to lists and floats, NaN and ±inf to ``None``, mappings (and dataclasses)
    to dicts with ``str`` keys, tuples to lists; anything else becomes ``str(obj)``.

    Parameters
    ----------
    obj : object
        Nested mappings, sequences, numpy arrays and scalars, dataclasses.
    dataclasses : bool
        Turn dataclass instances into dicts of their fields (else they become ``str(obj)``).

    Examples
    --------
    >>> jsonable({"a": np.array([1.0, np.inf]), 2: (np.int64(3), True)})
    {'a': [1.0, None], '2': [3, True]}
    """
    from collections.abc import Mapping

    def walk(x):
        if isinstance(x, Mapping):
            return {str(k): walk(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [walk(v) for v in x]
        if isinstance(x, np.ndarray):
            return walk(x.tolist())
        if isinstance(x, bool | np.bool_):
            return bool(x)
        if isinstance(x, int | np.integer):
            return int(x)
        if isinstance(x, float | np.floating):
            return finite_or_none(x)
        if x is None or isinstance(x, str):
            return x
        if dataclasses and hasattr(x, "__dataclass_fields__"):
            return walk({k: getattr(x, k) for k in x.__dataclass_fields__})
        return str(x)

    return walk(obj)



def moved_names(module: str, moved: dict[str, str]):
    """A module ``__getattr__`` (PEP 562) that gives the names a module once defined and that now live elsewhere.

    Used where a module was split (e.g. :mod:`retrofit_control.linalg.modal` and
    :mod:`~retrofit_control.linalg.modal_norm`): ``__getattr__ = moved_names(__name__, {"name": "new.module"})``
    keeps ``from old.module import name`` working, and imports the new module only when such a name is read.

    Parameters
    ----------
    module : str
        The old module's ``__name__`` (named in the ``AttributeError`` of any other name).
    moved : dict
        Name → the dotted path of the module that now defines it.

    Returns
    -------
    callable
        The module's ``__getattr__``.
    """
    import importlib

    def __getattr__(name: str):
        if name in moved:
            return getattr(importlib.import_module(moved[name]), name)
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__
