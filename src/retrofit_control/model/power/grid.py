"""Grid data: buses, branches, one-axis generators with AVR and PSS, impedance loads, read from CSV files.

The CSV layout is GUILDA's (the IEEE 68-bus files shipped in ``data/ieee68``):

* ``bus.csv`` — ``No, V_abs, V_angle, P_gen, Q_gen, P_load, Q_load, G_shunt, B_shunt, type, SetClass``;
  ``type`` is ``slack`` (one bus), ``PV`` or ``PQ``; ``SetClass`` is ``generator_1axis`` (a machine),
  ``load_impedance`` (a constant-impedance load) or empty.  Per unit; P_load, Q_load are consumption.
* ``branch.csv`` — ``bus_from, bus_to, x_real, x_imag, y, tap, phase``: series impedance
  x_real + j x_imag, charging susceptance ``y`` at *each* end, ``tap ≠ 0`` a transformer (ratio at
  ``bus_from``), ``phase`` its phase shift in radians.
* ``generator_1axis.csv`` — ``Xd, Xd_p, Xq, Td_p, M, D``, one row per machine, in the order of the
  ``generator_1axis`` buses.
* ``avr_sadamoto2019.csv`` — ``No_bus, Ka, Te``; ``pss.csv`` — ``No_bus, Kpss, Tpss, TL1p, TL1, TL2p, TL2``
  (``No_bus``: the machine's bus number).  Either file may be absent, or lack a machine: that machine
  then has no AVR (constant field voltage) or no PSS.

:func:`load_grid` reads a folder of these files or a built-in grid by name (``"ieee68"``).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import stat
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from retrofit_control.errors import ConfigError, DataError, InputFileError

#: Grids shipped with the package (folders under ``retrofit_control/model/power/data``).
BUILTIN_GRIDS = ("ieee68",)
#: Why a MATPOWER ``.m`` case is refused, and what to do.  ANDES reads MATPOWER, but a ``.m`` case has no machine
#: dynamics to split, and a ``.dyr`` cannot be attached to it: ANDES matches a ``.dyr`` to generators by their PSS/E
#: ids, which MATPOWER has not (measured: ``case14.m`` with ``ieee14.dyr`` fails in ANDES's parser).
MATPOWER_HINT = ("a MATPOWER case holds the power flow only, no machine, exciter or governor dynamics (and a .dyr "
                 "cannot be attached to it: its generators have no PSS/E ids); convert it with ANDES (andes run "
                 "CASE.m --convert-all xlsx writes every model's sheet), fill in the dynamic models' sheets (GENROU, "
                 "EXST1, TGOV1, ...) and give CASE.xlsx")
#: Nominal angular frequency ω₀ (rad/s) of the built-in grids: 60 Hz.
OMEGA0 = 2 * math.pi * 60.0

BUS_FILE, BRANCH_FILE, GENERATOR_FILE = "bus.csv", "branch.csv", "generator_1axis.csv"
AVR_FILE, PSS_FILE = "avr_sadamoto2019.csv", "pss.csv"
BUS_COLUMNS = ("No", "V_abs", "V_angle", "P_gen", "Q_gen", "P_load", "Q_load", "G_shunt", "B_shunt", "type", "SetClass")
BRANCH_COLUMNS = ("bus_from", "bus_to", "x_real", "x_imag", "y", "tap", "phase")
GENERATOR_COLUMNS = ("Xd", "Xd_p", "Xq", "Td_p", "M", "D")
AVR_COLUMNS = ("No_bus", "Ka", "Te")
PSS_COLUMNS = ("No_bus", "Kpss", "Tpss", "TL1p", "TL1", "TL2p", "TL2")


@dataclass(frozen=True, eq=False)
class Generators:
    """The machines of a grid, one entry per machine (arrays of equal length).

    Attributes
    ----------
    bus : numpy.ndarray of int
        Bus index (0-based, into the grid's buses) of each machine.
    Xd, Xd_p, Xq, Td_p, M, D : numpy.ndarray
        One-axis machine: synchronous and transient d-axis reactance, q-axis reactance, transient
        time constant T'_d, inertia M and damping D (per unit, seconds).
    has_avr : numpy.ndarray of bool
        The machine has an AVR (state V_fd, input u_avr).
    Ka, Te : numpy.ndarray
        AVR gain and time constant (NaN without AVR).
    has_pss : numpy.ndarray of bool
        The machine has a PSS (3 states; needs an AVR).
    Kpss, Tpss, TL1p, TL1, TL2p, TL2 : numpy.ndarray
        PSS gain, washout and lead-lag time constants (NaN without PSS).
    """

    bus: np.ndarray
    Xd: np.ndarray
    Xd_p: np.ndarray
    Xq: np.ndarray
    Td_p: np.ndarray
    M: np.ndarray
    D: np.ndarray
    has_avr: np.ndarray
    Ka: np.ndarray
    Te: np.ndarray
    has_pss: np.ndarray
    Kpss: np.ndarray
    Tpss: np.ndarray
    TL1p: np.ndarray
    TL1: np.ndarray
    TL2p: np.ndarray
    TL2: np.ndarray

    def __len__(self) -> int:
        return int(self.bus.size)


@dataclass(frozen=True, eq=False)
class Grid:
    """A power grid as read by :func:`load_grid`.

    Attributes
    ----------
    name : str
    bus_numbers : numpy.ndarray of int
        Bus numbers as in ``bus.csv`` (``No``); arrays below are indexed by position.
    bus_type : tuple of str
        ``"slack"``, ``"PV"`` or ``"PQ"``.
    v_abs, v_angle, p_gen, q_gen, p_load, q_load, g_shunt, b_shunt : numpy.ndarray
        Power-flow specification (per unit, radians).
    load : numpy.ndarray of bool
        The bus has a constant-impedance load.
    branch_from, branch_to : numpy.ndarray of int
        Bus indices of each branch.
    branch_r, branch_x, branch_b, branch_tap, branch_phase : numpy.ndarray
        Series resistance and reactance, charging susceptance at each end, tap ratio (0: a line) and
        phase shift (radians).
    generators : Generators
    omega0 : float
        Nominal angular frequency ω₀ (rad/s).
    """

    name: str
    bus_numbers: np.ndarray
    bus_type: tuple
    v_abs: np.ndarray
    v_angle: np.ndarray
    p_gen: np.ndarray
    q_gen: np.ndarray
    p_load: np.ndarray
    q_load: np.ndarray
    g_shunt: np.ndarray
    b_shunt: np.ndarray
    load: np.ndarray
    branch_from: np.ndarray
    branch_to: np.ndarray
    branch_r: np.ndarray
    branch_x: np.ndarray
    branch_b: np.ndarray
    branch_tap: np.ndarray
    branch_phase: np.ndarray
    generators: Generators
    omega0: float = OMEGA0

    # ------------------------------------------------------------------ sizes
    @property
    def n_buses(self) -> int:
        """Number of buses."""
        return int(self.bus_numbers.size)

    @property
    def n_branches(self) -> int:
        """Number of branches."""
        return int(self.branch_from.size)

    @property
    def n_generators(self) -> int:
        """Number of machines."""
        return len(self.generators)

    @property
    def slack(self) -> int:
        """Index of the slack bus."""
        return self.bus_type.index("slack")

    # ---------------------------------------------------------------- naming
    def bus_index(self, number: int) -> int:
        """Position of the bus numbered ``number`` in ``bus.csv``.

        Parameters
        ----------
        number : int
            Bus number (as in ``bus.csv``, e.g. 1..68).

        Raises
        ------
        DataError
            No bus has that number.
        """
        hits = np.flatnonzero(self.bus_numbers == int(number))
        if hits.size == 0:
            lo, hi = int(self.bus_numbers.min()), int(self.bus_numbers.max())
            raise DataError(f"{self.name}: no bus numbered {number}; buses are {lo}..{hi}")
        return int(hits[0])

    def branch_label(self, i: int) -> str:
        """``"17-36"``: the bus numbers of branch ``i``.

        Parameters
        ----------
        i : int
            Branch index (row of ``branch.csv``).
        """
        return f"{int(self.bus_numbers[self.branch_from[i]])}-{int(self.bus_numbers[self.branch_to[i]])}"

    def generator_bus_number(self, k: int) -> int:
        """Bus number of machine ``k`` (0-based).

        Parameters
        ----------
        k : int
            Machine index (0-based).
        """
        return int(self.bus_numbers[self.generators.bus[k]])

    # ------------------------------------------------------------- variants
    def without_branches(self, branches) -> Grid:
        """The grid with the given branches (indices) removed: an outage.

        Parameters
        ----------
        branches : iterable of int
            Indices of the branches to remove.
        """
        keep = np.ones(self.n_branches, dtype=bool)
        keep[np.asarray(list(branches), dtype=int)] = False
        names = ("branch_from", "branch_to", "branch_r", "branch_x", "branch_b", "branch_tap", "branch_phase")
        fields = {f: getattr(self, f)[keep] for f in names}
        label = ", ".join(self.branch_label(i) for i in np.flatnonzero(~keep))
        return dataclasses.replace(self, name=f"{self.name} without {label}", **fields)

    def with_load_scaled(self, bus: int, factor: float) -> Grid:
        """The grid with the load (P_load, Q_load) at bus index ``bus`` multiplied by ``factor``: a load step.

        Parameters
        ----------
        bus : int
            Bus index (0-based position, not the bus number).
        factor : float
            Multiplier of P_load and Q_load (1.1: a 10 % step).
        """
        p, q = self.p_load.copy(), self.q_load.copy()
        p[bus] *= factor
        q[bus] *= factor
        number = int(self.bus_numbers[bus])
        return dataclasses.replace(self, name=f"{self.name} with load {number} ×{factor:g}", p_load=p, q_load=q)


# -------------------------------------------------------------------------------- reading
def builtin_grid_folder(name: str) -> Path:
    """The folder of a built-in grid's CSV files (inside the installed package).

    Parameters
    ----------
    name : str
        Name of the built-in grid, e.g. ``"ieee68"``.
    """
    from importlib import resources

    return Path(str(resources.files("retrofit_control.model.power") / "data" / name))


def _not_a_file(path: Path) -> str:
    """Why ``path`` is no readable regular file ("" when it is; "missing" when nothing is there)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return "is a symbolic link to a missing file" if os.path.islink(path) else "missing"
    except OSError as exc:
        return f"cannot be examined ({exc.strerror or exc})"
    if stat.S_ISREG(st.st_mode):
        return ""
    kinds = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
    what = next((name for test, name in kinds if test(st.st_mode)), "something else")
    return f"is {what}, not a regular file"


def _read_csv(path: Path, columns: tuple[str, ...], *, required: bool = True) -> list[dict] | None:
    problem = _not_a_file(path)
    if problem == "missing":
        if required:
            raise InputFileError(
                f"{path}: file not found; a grid folder needs {BUS_FILE}, {BRANCH_FILE} and {GENERATOR_FILE}"
            )
        return None
    if problem:  # a named pipe would block the reader forever: never opened
        raise InputFileError(f"{path}: {problem}; a grid folder holds its tables as CSV files")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.DictReader(fh)
            rows = [dict(r) for r in reader]
            header = reader.fieldnames or []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputFileError(f"{path}: cannot read the CSV file ({exc})") from exc
    missing = [c for c in columns if c not in header]
    if missing:
        raise DataError(f"{path}: missing column(s) {', '.join(missing)}; the file has {header}")
    return rows


def _number(row: dict, key: str, path: Path, line: int) -> float:
    raw = (row.get(key) or "").strip()
    if raw == "":
        return 0.0
    try:
        x = float(raw)
    except ValueError:
        raise DataError(f"{path}: line {line}, column {key} = {raw!r} is not a number") from None
    if not math.isfinite(x):
        raise DataError(f"{path}: line {line}, column {key} = {raw!r} is not finite")
    return x


def _column(rows: list[dict], key: str, path: Path) -> np.ndarray:
    return np.array([_number(r, key, path, i + 2) for i, r in enumerate(rows)])


def _positive(values: np.ndarray, key: str, path: Path) -> None:
    bad = np.flatnonzero(~(values > 0))
    if bad.size:
        raise DataError(f"{path}: column {key} must be positive, got {values[bad[0]]:g} on line {bad[0] + 2}")


def load_grid(source: str | os.PathLike = "ieee68", *, omega0: float = OMEGA0) -> Grid:
    """Read a grid: a built-in name (:data:`BUILTIN_GRIDS`) or a folder of CSV files (module docstring).

    Parameters
    ----------
    source : str or path-like
        ``"ieee68"`` or a folder holding ``bus.csv``, ``branch.csv``, ``generator_1axis.csv`` and
        optionally ``avr_sadamoto2019.csv`` and ``pss.csv``.
    omega0 : float
        Nominal angular frequency ω₀ in rad/s (default 2π·60).

    Returns
    -------
    Grid

    Raises
    ------
    InputFileError
        The folder or a required file is missing or unreadable.
    DataError
        A column is missing, a value is not a number or out of range, the bus types or machine count
        are inconsistent, or a branch names an unknown bus.
    """
    if isinstance(source, str) and source in BUILTIN_GRIDS:
        folder, name = builtin_grid_folder(source), source
    else:
        folder = Path(source)
        name = folder.name
        if not folder.is_dir():
            if folder.suffix.lower() == ".m":
                raise ConfigError(f"{source}: {MATPOWER_HINT}")
            raise InputFileError(
                f"{source}: not a built-in grid ({', '.join(BUILTIN_GRIDS)}) and not a folder of grid CSV files"
            )
    p_bus, p_br, p_gen = folder / BUS_FILE, folder / BRANCH_FILE, folder / GENERATOR_FILE
    buses = _read_csv(p_bus, BUS_COLUMNS)
    branches = _read_csv(p_br, BRANCH_COLUMNS)
    gens = _read_csv(p_gen, GENERATOR_COLUMNS)
    avr = _read_csv(folder / AVR_FILE, AVR_COLUMNS, required=False) or []
    pss = _read_csv(folder / PSS_FILE, PSS_COLUMNS, required=False) or []
    if not buses:
        raise DataError(f"{p_bus}: no buses")
    numbers = _column(buses, "No", p_bus).astype(int)
    if len(set(numbers.tolist())) != numbers.size:
        raise DataError(f"{p_bus}: bus numbers (column No) must be unique")
    types = tuple((r["type"] or "").strip() for r in buses)
    bad = [t for t in types if t not in ("slack", "PV", "PQ")]
    if bad:
        raise DataError(f"{p_bus}: column type must be slack, PV or PQ, got {bad[0]!r}")
    if types.count("slack") != 1:
        raise DataError(f"{p_bus}: exactly one bus must be of type slack, found {types.count('slack')}")
    classes = [(r.get("SetClass") or "").strip() for r in buses]
    index = {int(n): i for i, n in enumerate(numbers)}

    def bus_of(num: float, path: Path, line: int) -> int:
        if int(num) not in index:
            raise DataError(f"{path}: line {line} names bus {int(num)}, which is not in {BUS_FILE}")
        return index[int(num)]

    f = np.array([bus_of(_number(r, "bus_from", p_br, i + 2), p_br, i + 2) for i, r in enumerate(branches)], dtype=int)
    t = np.array([bus_of(_number(r, "bus_to", p_br, i + 2), p_br, i + 2) for i, r in enumerate(branches)], dtype=int)
    r_, x_ = _column(branches, "x_real", p_br), _column(branches, "x_imag", p_br)
    if np.any((r_ == 0) & (x_ == 0)):
        raise DataError(f"{p_br}: a branch has zero impedance (x_real = x_imag = 0)")

    gen_buses = [i for i, c in enumerate(classes) if c == "generator_1axis"]
    if len(gen_buses) != len(gens):
        raise DataError(
            f"{p_gen}: {len(gens)} machine(s), but {BUS_FILE} marks {len(gen_buses)} bus(es) with SetClass generator_1axis"
        )
    ng = len(gens)
    gcol = {k: _column(gens, k, p_gen) for k in GENERATOR_COLUMNS}
    for k in ("Xd", "Xd_p", "Xq", "Td_p", "M"):
        _positive(gcol[k], k, p_gen)
    if np.any(gcol["D"] < 0):
        raise DataError(f"{p_gen}: column D must be non-negative")
    pos = {b: j for j, b in enumerate(gen_buses)}

    def attach(rows, cols, path):
        vals = {k: np.full(ng, np.nan) for k in cols if k != "No_bus"}
        has = np.zeros(ng, dtype=bool)
        for i, r in enumerate(rows):
            b = bus_of(_number(r, "No_bus", path, i + 2), path, i + 2)
            if b not in pos:
                raise DataError(f"{path}: line {i + 2} names bus {int(numbers[b])}, which has no generator_1axis machine")
            j = pos[b]
            has[j] = True
            for k in vals:
                vals[k][j] = _number(r, k, path, i + 2)
        for k, v in vals.items():
            _positive(v[has], k, path)
        return has, vals

    has_avr, a = attach(avr, AVR_COLUMNS, folder / AVR_FILE)
    has_pss, p = attach(pss, PSS_COLUMNS, folder / PSS_FILE)
    if np.any(has_pss & ~has_avr):
        j = int(np.flatnonzero(has_pss & ~has_avr)[0])
        raise DataError(f"{folder / PSS_FILE}: the machine at bus {int(numbers[gen_buses[j]])} has a PSS but no AVR")
    generators = Generators(bus=np.array(gen_buses, dtype=int), **gcol, has_avr=has_avr, **a, has_pss=has_pss, **p)
    return Grid(
        name=name,
        bus_numbers=numbers,
        bus_type=types,
        v_abs=_column(buses, "V_abs", p_bus),
        v_angle=_column(buses, "V_angle", p_bus),
        p_gen=_column(buses, "P_gen", p_bus),
        q_gen=_column(buses, "Q_gen", p_bus),
        p_load=_column(buses, "P_load", p_bus),
        q_load=_column(buses, "Q_load", p_bus),
        g_shunt=_column(buses, "G_shunt", p_bus),
        b_shunt=_column(buses, "B_shunt", p_bus),
        load=np.array([c == "load_impedance" for c in classes]),
        branch_from=f,
        branch_to=t,
        branch_r=r_,
        branch_x=x_,
        branch_b=_column(branches, "y", p_br),
        branch_tap=_column(branches, "tap", p_br),
        branch_phase=_column(branches, "phase", p_br),
        generators=generators,
        omega0=float(omega0),
    )


__all__ = ["BUILTIN_GRIDS", "OMEGA0", "Generators", "Grid", "builtin_grid_folder", "load_grid"]
