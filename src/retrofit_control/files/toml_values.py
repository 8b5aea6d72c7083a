"""Validators of the values of a TOML case file: tables, allowed keys, file names, integers, numbers.

Shared by the case reader (:mod:`retrofit_control.files.case`) and the model kinds
(:mod:`retrofit_control.files.model_kinds`).  Every refusal raises :class:`~retrofit_control.errors.ConfigError`
(or :class:`~retrofit_control.errors.InputFileError` for a missing file) with a message
``"case.toml: [table] key ..."`` that says what is wrong.
"""

from __future__ import annotations

import math
from pathlib import Path

from retrofit_control.errors import ConfigError, InputFileError
from retrofit_control.files.matrices import MATRIX_SUFFIXES
from retrofit_control.files.paths import display_path, path_problem
from retrofit_control.linalg.checks import number_in_range


def table_value(doc: dict, name: str, case_file: Path, *, required: bool) -> dict | None:
    """The table ``[name]`` of a parsed case file.

    Parameters
    ----------
    doc : dict
        The parsed TOML document.
    name : str
        Table name.
    case_file : pathlib.Path
        The case file, for messages.
    required : bool
        Refuse a missing table (else return ``None``).

    Returns
    -------
    dict or None
    """
    if name not in doc:
        if required:
            raise ConfigError(f"{display_path(case_file)}: the [{name}] table is missing")
        return None
    t = doc[name]
    if not isinstance(t, dict):
        raise ConfigError(f"{display_path(case_file)}: {name} must be a table [{name}], got a {type(t).__name__}")
    return t


def reject_unknown_keys(table: dict, allowed: tuple[str, ...], case_file: Path, name: str, context: str = "") -> None:
    """Refuse any key of ``table`` not in ``allowed``.

    Parameters
    ----------
    table : dict
        The table ``[name]``.
    allowed : tuple of str
        Its allowed keys.
    case_file : pathlib.Path
        The case file, for messages.
    name : str
        Table name.
    context : str
        Appended to the key in the message, e.g. ``" for kind = 'file'"``.
    """
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"{display_path(case_file)}: unknown key [{name}] {key}{context}; allowed keys are {', '.join(allowed)}"
            )


def path_value(table: dict, key: str, case_file: Path, name: str) -> Path:
    """A matrix file named by ``[name] key``, resolved relative to the case file and checked to exist.

    Parameters
    ----------
    table : dict
        The table ``[name]``.
    key : str
        The key holding the file name.
    case_file : pathlib.Path
        The case file (relative names are relative to its folder).
    name : str
        Table name.

    Returns
    -------
    pathlib.Path
    """
    if key not in table:
        raise ConfigError(f"{display_path(case_file)}: [{name}] {key} is missing")
    v = table[key]
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{display_path(case_file)}: [{name}] {key} must be a file name (a string), got {v!r}")
    p = Path(v).expanduser()
    if not p.is_absolute():
        p = case_file.parent / p
    if p.suffix.lower() not in MATRIX_SUFFIXES:
        raise ConfigError(
            f"{display_path(case_file)}: [{name}] {key} = {v!r}: unsupported file type; use a .npz or MATLAB .mat file"
        )
    problem, _ = path_problem(p)
    if problem == "missing":
        raise InputFileError(f"{display_path(case_file)}: [{name}] {key} = {v!r}: file not found ({display_path(p)})")
    if problem:
        raise InputFileError(
            f"{display_path(case_file)}: [{name}] {key} = {v!r}: {display_path(p)} {problem}; give a matrix file"
        )
    return p


def int_value(table: dict, key: str, case_file: Path, name: str, default: int | None) -> int | None:
    """A non-negative integer ``[name] key``, or ``default`` when absent.

    Parameters
    ----------
    table : dict
        The table ``[name]``.
    key : str
        The key.
    case_file : pathlib.Path
        The case file, for messages.
    name : str
        Table name.
    default : int or None
        Value when the key is absent.

    Returns
    -------
    int or None
    """
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ConfigError(f"{display_path(case_file)}: [{name}] {key} must be a non-negative integer, got {v!r}")
    return v


def positive_value(
    table: dict,
    key: str,
    case_file: Path,
    name: str,
    default: float,
    *,
    below: float | None = None,
    bounds: tuple[float, float] | None = None,
) -> float:
    """A positive finite number ``[name] key`` (optionally below a bound, or in a range), or ``default`` when absent.

    Parameters
    ----------
    table : dict
        The table ``[name]``.
    key : str
        The key.
    case_file : pathlib.Path
        The case file, for messages.
    name : str
        Table name.
    default : float
        Value when the key is absent.
    below : float, optional
        Exclusive upper bound.
    bounds : (lo, hi), optional
        The usable range, inclusive (:data:`retrofit_control.defaults.RANGES`).

    Returns
    -------
    float

    Raises
    ------
    ConfigError
        Not a positive finite number, or outside the bound or range (the message names key and range).
    """
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{display_path(case_file)}: [{name}] {key} must be a positive finite number, got {v!r}")
    if below is not None and v >= below:
        raise ConfigError(f"{display_path(case_file)}: [{name}] {key} must be below {below}, got {v!r}")
    if bounds is not None:
        number_in_range(v, key, bounds, owner=f"{display_path(case_file)}: [{name}] ", error=ConfigError)
    return float(v)


__all__ = ["int_value", "path_value", "positive_value", "reject_unknown_keys", "table_value"]
