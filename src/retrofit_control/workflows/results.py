"""Plain-data helpers of the sweep's output files: JSON-ready copies and the flat performance table.

:func:`to_jsonable` makes a strict-JSON copy of a result (no numpy, no NaN/Infinity);
:data:`CSV_COLUMNS` and :func:`performance_table` give the rows of ``results.csv`` (one per
performance point of :func:`retrofit_control.workflows.reproduce.run_experiments`).
"""

from __future__ import annotations

from retrofit_control.linalg.checks import jsonable


def to_jsonable(obj):
    """Plain JSON-ready copy: numpy to lists/floats, NaN/Infinity to ``None``, tuples to lists.

    Parameters
    ----------
    obj : object
        Nested dicts, lists, tuples, numpy arrays and scalars; anything else becomes ``str(obj)``.

    Returns
    -------
    object
        The same structure of ``dict`` (with ``str`` keys), ``list``, ``bool``, ``int``, ``float``, ``str``
        and ``None``.
    """
    return jsonable(obj, dataclasses=False)


#: Columns of ``results.csv``, in order.
CSV_COLUMNS = (
    "kc",
    "alpha",
    "model",
    "model_order",
    "design_gamma",
    "j_alpha",
    "no_control_hinf",
    "retrofit_stable",
    "retrofit_hinf",
    "retrofit_gamma_hat",
    "retrofit_gamma_check",
    "retrofit_bounds_hold",
    "simple_stable",
    "simple_hinf",
)


def performance_table(performance: list[dict]) -> list[dict]:
    """Flat rows (``CSV_COLUMNS``) of the performance sweep; ``None`` for an unstable norm.

    A column ``retrofit_<key>`` / ``simple_<key>`` is ``row["retrofit"][key]`` / ``row["simple"][key]``.

    Parameters
    ----------
    performance : list of dict
        ``results["performance"]`` of a sweep.

    Returns
    -------
    list of dict
        One dict per point, keys :data:`CSV_COLUMNS` in that order.
    """

    def cell(r: dict, col: str):
        head, _, key = col.partition("_")
        return r[head][key] if head in ("retrofit", "simple") else r[col]

    return [{col: cell(r, col) for col in CSV_COLUMNS} for r in performance]


__all__ = ["CSV_COLUMNS", "performance_table", "to_jsonable"]
