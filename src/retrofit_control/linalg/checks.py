"""Validation helpers shared by the whole package: matrices, shapes and finite numbers."""

from __future__ import annotations

import math

import numpy as np

from retrofit_control.errors import NonFiniteError, ShapeError


def as_matrix(value: object, name: str, *, owner: str) -> np.ndarray:
    """Return ``value`` as a 2-D float array, refusing NaN/inf and more than two dimensions.

    Parameters
    ----------
    value : array_like
        The matrix.
    name : str
        Its name in messages (``A``, ``B``, …).
    owner : str
        What it belongs to, named first in messages.
    """
    if np.iscomplexobj(value) and np.any(np.imag(value)):
        raise ShapeError(f"{owner}: matrix {name} is complex; give a real matrix")
    try:
        arr = np.array(np.real(value) if np.iscomplexobj(value) else value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{owner}: matrix {name} is not numeric ({exc}); give a real 2-D array") from exc
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    elif arr.ndim == 1:
        arr = arr.reshape(-1, 1) if arr.size else arr.reshape(0, 0)
    elif arr.ndim > 2:
        raise ShapeError(f"{owner}: matrix {name} has {arr.ndim} dimensions; give a 2-D array")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(
            f"{owner}: matrix {name} contains NaN or inf (first at index {tuple(int(i) for i in bad)}); "
            "replace it with finite numbers"
        )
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
