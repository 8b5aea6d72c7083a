"""The ``[grid]`` table of a case file: the grid a case was split from (written by ``retrofit grid export``).

.. code-block:: toml

    [grid]
    source = "ieee68"       # a built-in grid, a folder of grid CSV files, or a case read by ANDES (.raw/.xlsx/.json)
    generator = 13          # the bus number of the machine that is G (ANDES: or "idx:NAME")
    y = ["delta", "omega", "E", "Vfd", "pss1", "pss2", "pss3"]   # optional: the machine states y measures
    dyr = "/data/case.dyr"  # ANDES .raw cases only: the PSS/E dynamic data

``retrofit grid export`` writes the built-in name, or the **absolute** path of a CSV folder or ANDES file (the
case folder can then move without the grid); a relative path written by hand is resolved against the case
file's folder, like the case's other paths.  With ``[grid]`` on a GUILDA grid, ``retrofit design`` simulates
the grid study's fault with the designed controllers
(:func:`~retrofit_control.workflows.design_grid.fault_traces`); the linear design does not read it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from retrofit_control.errors import ConfigError, RetrofitError
from retrofit_control.files.paths import display_path
from retrofit_control.files.toml_values import reject_unknown_keys
from retrofit_control.model.systems import Subsystem

#: The keys of ``[grid]``.
GRID_KEYS = ("source", "generator", "y", "dyr")


@dataclass(frozen=True, eq=False)
class GridSpec:
    """The ``[grid]`` table: the grid the case was split from, so that ``retrofit design`` can simulate it.

    Attributes
    ----------
    source : str
        A built-in grid name (``"ieee68"``), the absolute path of a folder of grid CSV files, or the absolute path
        of a case read by ANDES (``.raw``, ``.xlsx``, ``.json``); relative paths in the file are resolved against
        the case file's folder.
    generator : int or str
        The bus number of the machine that is G (an ANDES case may name its idx as ``"idx:NAME"``).
    kind : str
        ``"guilda"`` (the package's own grid engine) or ``"andes"``.
    y : tuple of str or None
        The machine states y measures (``None``: all of them, as ``retrofit grid export`` without ``--y``).
    dyr : str or None
        The PSS/E dynamic data of a ``.raw`` ANDES case (absolute path).
    missing : str
        Why the grid cannot be read here ("" when it can): the folder or file named by ``source`` (or ``dyr``) is
        not there, e.g. the case was copied to another machine without its grid.  The case still loads (``check``
        and the linear design do not read the grid); ``retrofit design`` reports the fault traces as not simulated,
        with this reason.
    """

    source: str
    generator: int | str
    kind: str
    y: tuple | None = None
    dyr: str | None = None
    missing: str = ""



def _grid_path(value: str, case_file: Path) -> Path:
    p = Path(value).expanduser()
    return p if p.is_absolute() else case_file.parent / p


def grid_spec(table: dict | None, case_file: Path, subsystem: Subsystem) -> GridSpec | None:
    """The ``[grid]`` table, validated (module docstring).

    Parameters
    ----------
    table : dict or None
        The parsed ``[grid]`` table (``None``: the case has none).
    case_file : pathlib.Path
        The case file (relative paths are relative to its folder; named in messages).
    subsystem : Subsystem
        The case's G (``y`` must have as many names as G has measurements y).

    Returns
    -------
    GridSpec or None

    Raises
    ------
    ConfigError
        An unknown key, a missing or bad ``source`` (not a string, a folder that does not load as a grid), a
        ``generator`` that is not a machine bus of the grid, a bad ``y`` or ``dyr``; each message names the key and
        the fix.  A ``source`` (or ``dyr``) that is not there is no error: :attr:`GridSpec.missing` says so.
    """
    t = table
    if t is None:
        return None
    from retrofit_control.model.power.andes_case import is_andes_case
    from retrofit_control.model.power.grid import BUILTIN_GRIDS, load_grid
    from retrofit_control.model.power.linearize import MACHINE_STATES

    shown = display_path(case_file)
    reject_unknown_keys(t, GRID_KEYS, case_file, "grid")
    src = t.get("source")
    fix = (f"name a built-in grid ({', '.join(BUILTIN_GRIDS)}), a folder of grid CSV files or a case read by ANDES "
           "(.raw, .xlsx, .json), as retrofit grid export writes it; or delete [grid]")
    if not isinstance(src, str) or not src:
        raise ConfigError(f"{shown}: [grid] source " + ("is missing" if src is None else f"= {src!r} is not a string")
                          + f"; {fix}")
    gen = t.get("generator")
    if gen is None:
        raise ConfigError(f"{shown}: [grid] generator is missing; give the bus number of the machine G is (e.g. 13)")
    if is_andes_case(src):
        path = _grid_path(src, case_file)
        missing = "" if path.is_file() else f"[grid] source = {src!r}: no such file ({display_path(path)})"
        dyr = t.get("dyr")
        if dyr is not None:
            if not isinstance(dyr, str):
                raise ConfigError(f"{shown}: [grid] dyr = {dyr!r}: not a file; give the PSS/E .dyr of the .raw case "
                                  "(a path relative to the case file or absolute), or delete the key")  # fmt: skip
            if not missing and not _grid_path(dyr, case_file).is_file():
                missing = f"[grid] dyr = {dyr!r}: no such file ({display_path(_grid_path(dyr, case_file))})"
            dyr = str(_grid_path(dyr, case_file).resolve())
        ok = (isinstance(gen, int) and not isinstance(gen, bool) and gen > 0) or (
            isinstance(gen, str) and gen.startswith("idx:") and len(gen) > 4)
        if not ok:
            raise ConfigError(f"{shown}: [grid] generator = {gen!r}: give the machine's bus number (a positive "
                              "integer) or its ANDES idx as \"idx:NAME\"")  # fmt: skip
        if "y" in t:
            raise ConfigError(f"{shown}: [grid] y is for a GUILDA grid (its machine state names); delete it")
        return GridSpec(str(path.resolve()), gen, "andes", dyr=dyr, missing=missing)
    if "dyr" in t:
        raise ConfigError(f"{shown}: [grid] dyr: only a PSS/E case read by ANDES (.raw) has a .dyr file; {src!r} is a "
                          "GUILDA grid: delete dyr")  # fmt: skip
    y = t.get("y")
    if y is not None:
        if (not isinstance(y, list) or not y or any(not isinstance(s, str) or s not in MACHINE_STATES for s in y)
                or len(set(y)) != len(y) or len(y) != subsystem.dims.y):  # fmt: skip
            raise ConfigError(f"{shown}: [grid] y = {y!r}: give the {subsystem.dims.y} machine states y measures, "
                              f"distinct names of {', '.join(MACHINE_STATES)} (or delete y: all of them)")  # fmt: skip
        y = tuple(y)
    if src in BUILTIN_GRIDS:
        source = src
    else:
        folder = _grid_path(src, case_file)
        if not folder.is_dir():  # moved or on another machine: the case still loads, design says why no traces
            if isinstance(gen, bool) or not isinstance(gen, int) or gen <= 0:
                raise ConfigError(f"{shown}: [grid] generator = {gen!r}: give the machine's bus number (a positive "
                                  "integer)")  # fmt: skip
            return GridSpec(str(folder), gen, "guilda", y=y, missing=f"[grid] source = {src!r}: no such folder "
                            f"({display_path(folder)})")  # fmt: skip
        source = str(folder.resolve())
    try:
        grid = load_grid(source)
    except RetrofitError as exc:  # a folder that is not a grid: the key's error, with the file's problem
        raise ConfigError(f"{shown}: [grid] source = {src!r}: {exc}; {fix}") from exc
    buses = [grid.generator_bus_number(k) for k in range(grid.n_generators)]
    if isinstance(gen, bool) or not isinstance(gen, int) or gen not in buses:
        raise ConfigError(f"{shown}: [grid] generator = {gen!r}: {grid.name} has no generator at that bus; give one of "
                          f"the generator buses {', '.join(map(str, buses))}")  # fmt: skip
    return GridSpec(source, int(gen), "guilda", y=y)


__all__ = ["GRID_KEYS", "GridSpec", "grid_spec"]
