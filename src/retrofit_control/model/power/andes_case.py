"""Grids in the engineer's own format (PSS/E ``.raw`` + ``.dyr``, ANDES ``.xlsx``/``.json``) through ANDES.

This is the only module of the package that imports ANDES (Cui, Li and Tomsovic, *Hybrid symbolic-numeric
framework for power system modeling and analysis*, IEEE Trans. Power Syst. 36(2), 2021; GPL-3.0-or-later;
``pip install retrofit-control[andes]``, an import-linter contract enforces it).  ANDES is imported inside
the functions, so this module imports without it and :func:`andes_available` tells whether it is there.

ANDES writes the grid as T ẋ = f(x, y), 0 = g(x, y) (x: states, y: algebraic variables, T = diag(T_f)).
:func:`load_andes_grid` loads a case, solves the power flow, initializes the dynamics and takes ANDES's
Jacobians f_x, f_y, g_x, g_y at that operating point; :func:`~retrofit_control.model.power.andes_reduction.reduce_jacobians`
brings them into the form whose Schur complement is the state matrix, as ANDES's own eigenvalue routine does
(``andes/routines/eig.py``: zero time constants folded, dead rows and columns, state constraints), so that
A = T⁻¹(f_x − f_y g_y⁻¹ g_x) (eq. presys of the whole grid).

:func:`split_andes_generator` splits that DAE at one synchronous machine (eqs. timesys and envsys): it looks up
the machine's setpoints u (exciter ``vref``) and d (governor ``pref`` or ``tm0``) in the case and their columns
by central differences of ANDES's equations (:func:`parameter_columns`); the split itself, the signals and
the closure identity are in :mod:`retrofit_control.model.power.andes_split`.  G with Ḡ gives back A (checked
against ANDES's own state matrix, :func:`andes_state_matrix`), and B is checked against a nonlinear finite
difference of ANDES's equations (:func:`input_check`).

The numpy-only parts never import ANDES: :mod:`~retrofit_control.model.power.andes_reduction` (``AndesGrid``,
``DEAD_TOL``) and :mod:`~retrofit_control.model.power.andes_split` (``AndesSplit``, ``Machine``,
``resolve_generator``, ``closure_error``, ``unstable_modes``, ``refuse_unstable``, ``SYMBOLS``); those names are
importable from here too.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ConfigError, DataError, InputFileError
from retrofit_control.linalg.checks import moved_names

# the Jacobians' reduction and the split are numpy only; their names stay importable from here
from retrofit_control.model.power.andes_reduction import DEAD_TOL as DEAD_TOL
from retrofit_control.model.power.andes_reduction import AndesCase, AndesGrid, reduce_jacobians
from retrofit_control.model.power.andes_split import SYMBOLS as SYMBOLS
from retrofit_control.model.power.andes_split import AndesSplit, Machine, resolve_generator, split_jacobians
from retrofit_control.model.power.andes_split import closure_error as closure_error
from retrofit_control.model.power.andes_split import refuse_unstable as refuse_unstable
from retrofit_control.model.power.andes_split import unstable_modes as unstable_modes

#: File suffixes that name an ANDES case (``.raw`` needs its ``.dyr``).
ANDES_SUFFIXES = (".raw", ".xlsx", ".json")
#: Groups of ANDES devices that belong to the generator's subsystem (besides the machine).
CONTROL_GROUPS = ("Exciter", "TurbineGov", "PSS")
#: Relative step of the finite differences of the input columns.
FD_STEP = 1e-6


def andes_available() -> bool:
    """Whether ANDES is installed (``pip install retrofit-control[andes]``).

    Returns
    -------
    bool
    """
    return importlib.util.find_spec("andes") is not None


def is_andes_case(source: object) -> bool:
    """Whether ``source`` names an ANDES case: an :class:`~.andes_reduction.AndesCase`, a loaded
    :class:`~.andes_reduction.AndesGrid` or a file whose suffix is in :data:`ANDES_SUFFIXES`.

    Parameters
    ----------
    source : object
        A grid argument (a name, a path or an object).

    Returns
    -------
    bool
    """
    if isinstance(source, AndesCase | AndesGrid):
        return True
    return isinstance(source, str | os.PathLike) and Path(source).suffix.lower() in ANDES_SUFFIXES


def _import_andes():
    if not andes_available():
        raise ConfigError(
            "reading a PSS/E or ANDES case needs ANDES (GPL-3.0-or-later, an optional extra): "
            "pip install 'retrofit-control[andes]'"
        )
    import andes

    return andes


@contextlib.contextmanager
def _quiet():
    """ANDES logs every step at INFO; keep only its errors while it runs."""
    log = logging.getLogger("andes")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def _dense(sp) -> np.ndarray:
    """A kvxopt sparse matrix as a dense numpy array (duplicate triplets summed)."""
    rows, cols = sp.size
    out = np.zeros((rows, cols))
    if len(sp.V):
        np.add.at(out, (np.asarray(sp.I, dtype=int).ravel(), np.asarray(sp.J, dtype=int).ravel()),
                  np.asarray(sp.V, dtype=float).ravel())  # fmt: skip
    return out


def _owners(ss, n_x: int, n_y: int):
    """(model, idx), unit and name of every state and algebraic variable, from the models' own variables."""
    x_owner, y_owner = [None] * n_x, [None] * n_y
    x_unit, y_unit = ["pu"] * n_x, ["pu"] * n_y
    for mname, mdl in ss.models.items():
        if mdl.n == 0:
            continue
        idx = list(mdl.idx.v)
        for store, owner, unit in ((mdl.states, x_owner, x_unit), (mdl.algebs, y_owner, y_unit)):
            for var in store.values():
                u = _unit(var.unit, var.name)
                for k, a in enumerate(np.asarray(var.a, dtype=int)):
                    owner[a] = (mname, idx[k])
                    unit[a] = u
    return x_owner, y_owner, x_unit, y_unit


def _unit(unit, name: str) -> str:
    if name in ("a", "delta") or (unit and "rad" in str(unit)):
        return "rad"
    return "pu"


def _machines(ss) -> tuple:
    """Every synchronous machine with the exciter, governor and PSS that name it."""
    out = []
    attached: dict = {}
    for group in CONTROL_GROUPS:
        if group not in ss.groups:
            continue
        for mname, mdl in ss.groups[group].models.items():
            if mdl.n == 0:
                continue
            ref = "avr" if group == "PSS" else "syn"
            for k, idx in enumerate(mdl.idx.v):
                if hasattr(mdl, "u") and not mdl.u.v[k]:
                    continue
                attached.setdefault((group, getattr(mdl, ref).v[k]), []).append((mname, idx))
    for mname, mdl in ss.groups["SynGen"].models.items():
        if mdl.n == 0 or not (mdl.states or mdl.algebs):
            continue
        for k, idx in enumerate(mdl.idx.v):
            if hasattr(mdl, "u") and not mdl.u.v[k]:
                continue
            exc = attached.get(("Exciter", idx), [])
            gov = attached.get(("TurbineGov", idx), [])
            pss = [p for e in exc for p in attached.get(("PSS", e[1]), [])]
            devices = ((mname, idx), *exc, *gov, *pss)
            out.append(Machine(idx=idx, model=mname, bus=mdl.bus.v[k], devices=devices,
                               exciter=exc[0] if exc else None, governor=gov[0] if gov else None))  # fmt: skip
    return tuple(out)


def _remove_diag_eps(ss) -> None:
    """Take ANDES's regularization ``diag_eps`` (1e-8, generated into g_y's diagonal for flagged variables) out
    of ``dae.gy``, in place, so that g_y is the derivative of g (ANDES's own state matrix then agrees too)."""
    from kvxopt import spmatrix

    rows, vals = [], []
    for mdl in ss.models.values():
        if mdl.n == 0:
            continue
        for var in mdl.algebs.values():
            eps = var.diag_eps
            if eps is True:
                eps = ss.config.diag_eps
            if not eps:
                continue
            a = np.asarray(var.a, dtype=int)
            rows += a.tolist()
            vals += [-float(eps)] * a.size
    if rows:
        ss.dae.gy = ss.dae.gy + spmatrix(vals, rows, rows, ss.dae.gy.size, "d")



def load_andes_grid(path: str | os.PathLike | AndesCase, dyr: str | os.PathLike | None = None) -> AndesGrid:
    """Load an ANDES case, solve its power flow, initialize its dynamics and take its Jacobians.

    Parameters
    ----------
    path : path-like or AndesCase
        A PSS/E ``.raw`` (with ``dyr``), or an ANDES ``.xlsx`` or ``.json`` case (or both named by an
        :class:`~.andes_reduction.AndesCase`).
    dyr : path-like, optional
        The PSS/E dynamic data of a ``.raw`` case (taken from ``path`` when it is an ``AndesCase``).

    Returns
    -------
    AndesGrid

    Raises
    ------
    ConfigError
        ANDES is not installed, or a ``.raw`` without ``dyr``.
    InputFileError
        A file is missing or ANDES cannot read it.
    DataError
        The power flow does not converge, the dynamics do not initialize (a limit clamps), the case has no dynamic
        model, or a dead algebraic equation constrains the states.
    """
    return _load_case(path, dyr)


def _case_files(path, dyr) -> tuple[Path, list[Path]]:
    """The case's files, checked (suffix, ``.dyr`` of a ``.raw``, existence)."""
    if isinstance(path, AndesCase):
        path, dyr = path.path, path.dyr if dyr is None else dyr
    path = Path(path)
    files = [path]
    if path.suffix.lower() not in ANDES_SUFFIXES:
        raise ConfigError(f"{path}: an ANDES case is a .raw (with --dyr), .xlsx or .json file")
    if path.suffix.lower() == ".raw" and dyr is None:
        raise ConfigError(f"{path}: a PSS/E .raw case needs its dynamic data: give --dyr CASE.dyr")
    if dyr is not None:
        files.append(Path(dyr))
    for f in files:
        if not f.is_file():
            raise InputFileError(f"{f}: no such file; give the path of the ANDES/PSS/E case")
    return path, files


def _system(path, dyr, change=None, what: str = "", before=None):
    """The case read by ANDES, ``before(ss)`` applied before its setup (new devices: events), ``change(ss)`` after
    it (a contingency, ``what`` naming it in messages), the power flow solved and ``TDS.init`` done."""
    andes = _import_andes()
    path, files = _case_files(path, dyr)
    kw = {"addfile": str(files[1])} if len(files) > 1 else {}
    where = f"{path}{what}"
    with _quiet():
        try:
            ss = andes.load(str(path), setup=False, no_output=True, default_config=True, **kw)
        except Exception as exc:  # ANDES raises many kinds on a bad file
            raise InputFileError(f"{path}: ANDES cannot read this case ({type(exc).__name__}: {exc})") from exc
        if ss is None:
            raise InputFileError(f"{path}: ANDES cannot read this case (see its log); check the file format")
        if before is not None:
            before(ss)
        ss.setup()
        if change is not None:
            change(ss)
        ss.PFlow.run()
        if not ss.PFlow.converged:
            err = DataError(f"{where}: the power flow does not converge; check the case's load flow data")
            err.reason = "no power flow solution"
            raise err
        ss.TDS.init()
        if getattr(ss.TDS, "test_ok", True) is False:  # ANDES's own test: the residuals of f and g at the point
            r = float(np.nanmax(np.abs(ss.dae.fg)))
            err = DataError(f"{where}: ANDES cannot initialize the dynamics at this operating point (residual {r:.2g}: "
                            "a limit clamps, so the point is no equilibrium to linearize at); check the case's limits")
            err.reason = f"dynamics do not initialize (residual {r:.2g}: a limit clamps)"
            raise err
    return ss, path, files, where


def _load_case(path, dyr, change=None, what: str = "") -> AndesGrid:
    """:func:`load_andes_grid`, with ``change(ss)`` applied to the set-up system before its power flow (a
    contingency, ``what`` naming it in messages)."""
    ss, path, files, where = _system(path, dyr, change, what)
    dae = ss.dae
    if dae.n == 0:
        raise DataError(f"{path}: the case has no dynamic model (no states); add its dynamic data (.dyr)")
    _remove_diag_eps(ss)
    fx, fy, gx, gy = (_dense(m) for m in (dae.fx, dae.fy, dae.gx, dae.gy))
    x_owner, y_owner, x_unit, y_unit = _owners(ss, dae.n, dae.m)
    reduced = reduce_jacobians(fx, fy, gx, gy, np.asarray(dae.Tf, dtype=float).copy(), x_names=list(dae.x_name),
                               y_names=list(dae.y_name), x_owner=x_owner, y_owner=y_owner, x_units=x_unit,
                               y_units=y_unit, machine_models=set(ss.groups["SynGen"].models), where=where)  # fmt: skip
    return AndesGrid(name=path.stem, files=tuple(files), machines=_machines(ss), system=ss, **reduced)


#: The contingency functions of :mod:`~retrofit_control.model.power.andes_contingency`, importable from here (lazily).
_CONTINGENCY_NAMES = ("andes_lines", "largest_andes_load", "load_andes_contingency", "machine_operating_point")


__getattr__ = moved_names(__name__, dict.fromkeys(_CONTINGENCY_NAMES, "retrofit_control.model.power.andes_contingency"))


def _residuals(ss) -> tuple[np.ndarray, np.ndarray]:
    """ANDES's f and g at its current (x, y)."""
    with _quiet():
        ss.vars_to_models()
        ss.TDS.fg_update(ss.exist.pflow_tds)
    return np.array(ss.dae.f, dtype=float), np.array(ss.dae.g, dtype=float)


def _param(ss, model: str, idx, name: str):
    mdl = ss.models[model]
    return getattr(mdl, name), mdl.idx2uid(idx)


def parameter_columns(grid: AndesGrid, model: str, idx, name: str, step: float = FD_STEP):
    """∂f/∂p and ∂g/∂p of a parameter p of one device, by central differences of ANDES's equations.

    The rows are those of :class:`~.AndesGrid` (kept states; algebraic variables with folded states last).

    Parameters
    ----------
    grid : AndesGrid
    model : str
        ANDES model of the device.
    idx : object
        Its idx.
    name : str
        The parameter (e.g. ``"vref0"``).
    step : float
        Relative step (times max(1, abs(p))).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        p_f (n_states,), p_g (n_algebraic,).
    """
    ss = grid.system
    par, uid = _param(ss, model, idx, name)
    p0 = float(par.v[uid])
    h = step * max(1.0, abs(p0))
    cols = []
    try:
        for s in (h, -h):
            par.v[uid] = p0 + s
            cols.append(_residuals(ss))
    finally:
        par.v[uid] = p0
        _residuals(ss)
    f = (cols[0][0] - cols[1][0]) / (2 * h)
    g = (cols[0][1] - cols[1][1]) / (2 * h)
    return f[grid.x_index], _algebraic_rows(grid, f, g)


def _algebraic_rows(grid: AndesGrid, f: np.ndarray, g: np.ndarray) -> np.ndarray:
    """ANDES's residuals in the order of :attr:`~.AndesGrid.y_names` (algebraic rows, then folded states' rows)."""
    m = g.size
    out = np.empty(grid.y_index.size)
    alg = grid.y_index < m
    out[alg] = g[grid.y_index[alg]]
    out[~alg] = f[grid.y_index[~alg] - m]
    return out


def _setpoint(grid: AndesGrid, machine: Machine, kind: str):
    """(model, idx, parameter) of the setpoint that u (``"vref"``: the exciter's) or d (``"pref"``: the governor's
    ``pref``, then its ``paux``, then the machine's ``tm0``) perturbs: the first that reaches an equation (IEEEG1 reads
    ``paux0`` but not ``pref0``), or the first found when none does (then d has a zero column)."""
    keys = ("vref",) if kind == "vref" else ("pref", "paux")
    order = [machine.exciter] if kind == "vref" else [machine.governor, (machine.model, machine.idx)]
    found = [(d[0], d[1], sp[k]) for d in order if d is not None
             for sp in [getattr(grid.system.models[d[0]], "_setpoints", {})] for k in keys if k in sp]  # fmt: skip
    live = (c for c in found if any(np.any(col != 0) for col in parameter_columns(grid, *c)))
    return next(live, found[0] if found else None)


def split_andes_generator(
    grid: AndesGrid,
    generator: object,
    *,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    balance: bool = True,
) -> AndesSplit:
    """Split the ANDES grid at one machine into G and Ḡ (eqs. timesys and envsys; :mod:`.andes_split`).

    The machine's setpoints (u: the exciter's ``vref``, d: the governor's ``pref``, or its ``paux`` where ``pref``
    reaches no equation, or the machine's ``tm0``: ``_setpoint``) are looked up in the ANDES case and their columns
    taken by :func:`parameter_columns`; the split itself is
    :func:`~retrofit_control.model.power.andes_split.split_jacobians`.

    Parameters
    ----------
    grid : AndesGrid
        From :func:`load_andes_grid`.
    generator : int, str or Machine
        The machine: a bus number, an ANDES idx (:func:`~retrofit_control.model.power.andes_split.resolve_generator`)
        or a :class:`~.andes_split.Machine`.
    y : sequence of str, optional
        ANDES names of G's states measured by y (default all of G's states).
    z : sequence of str, optional
        G's states in z (default the machine's ``omega``).
    balance : bool
        Realize G and Ḡ in the balanced coordinates of the whole A; physical ones with ``False``.

    Returns
    -------
    AndesSplit

    Raises
    ------
    ConfigError
        No such machine, or it has no exciter (no input u), or an unknown state name.
    DataError
        G's internal algebraic equations are singular.
    """
    mach = generator if isinstance(generator, Machine) else resolve_generator(grid.machines, generator)
    ss = grid.system
    u_sp, d_sp = _setpoint(grid, mach, "vref"), _setpoint(grid, mach, "pref")
    if mach.exciter is None or u_sp is None:
        raise ConfigError(f"--generator: the machine {mach.idx} ({mach.model}) at bus {mach.bus} has no exciter, so no "
                          "input u to retrofit; choose a machine with an exciter")  # fmt: skip
    # frequency measurements that G's devices read belong to G (the PSS's transducer)
    fm = ss.groups.get("FreqMeasurement") if hasattr(ss.groups, "get") else None
    fm_models = set(fm.models) if fm is not None else set()
    return split_jacobians(grid, mach, {"u": u_sp, "d": d_sp}, lambda *sp: parameter_columns(grid, *sp),
                           companions=tuple(fm_models), y=y, z=z, balance=balance)  # fmt: skip


def andes_state_matrix(grid: AndesGrid) -> np.ndarray:
    """ANDES's own state matrix (``EIG.calc_As``) on the states kept here (:attr:`~.AndesGrid.x_names`).

    ANDES keeps the measurement-only states (:attr:`~.AndesGrid.measurement`); A is block triangular there,
    so its block on the other states is comparable with :attr:`~.AndesGrid.A`.

    Parameters
    ----------
    grid : AndesGrid

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    DataError
        ANDES's states are not those kept here plus the measurement-only ones (the index reduction of
        :attr:`~.AndesGrid.reduced`, which ANDES does not do, makes them differ).
    """
    ss = grid.system
    with _quiet():
        As = np.array(ss.EIG.calc_As())
    names = list(ss.EIG.x_name)
    As = As.reshape(len(names), len(names)) if As.ndim == 1 else As
    if grid.reduced or set(names) != set(grid.x_names) | set(grid.measurement):
        raise DataError(f"{grid.name}: ANDES's eigenvalue states differ from the ones kept here ({len(names)} against "
                        f"{len(grid.x_names)} + {len(grid.measurement)} measurement-only; index reduction of "
                        f"{len(grid.reduced)} zero-time-constant lags)")  # fmt: skip
    pos = [names.index(n) for n in grid.x_names]
    return As[np.ix_(pos, pos)]


def input_check(split: AndesSplit, key: str = "u", step: float = FD_STEP, sweeps: int = 4) -> float:
    """Relative error of G's input column (``u`` or ``d``) against a nonlinear finite difference of the grid.

    The setpoint is moved by ±h, the algebraic equations (with the folded states) are solved again at
    the same states with ANDES's own residuals (a chord iteration on g_y), and the state derivative
    T⁻¹f/h is compared with [B; 0] of the split in physical coordinates.

    Parameters
    ----------
    split : AndesSplit
    key : str
        ``"u"`` or ``"d"``.
    step : float
        Relative step of the setpoint.
    sweeps : int
        Chord iterations.

    Returns
    -------
    float
        ‖b_fd − b‖ / ‖b‖.
    """
    grid, ss = split.grid, split.grid.system
    model, idx, name = split.inputs[key]
    par, uid = _param(ss, model, idx, name)
    p0 = float(par.v[uid])
    h = step * max(1.0, abs(p0))
    m = ss.dae.m
    x0, y0 = np.array(ss.dae.x, dtype=float), np.array(ss.dae.y, dtype=float)
    lu = sla.lu_factor(grid.gy)
    out = []
    try:
        for s in (h, -h):
            par.v[uid] = p0 + s
            for _ in range(sweeps):
                f, g = _residuals(ss)
                dz = sla.lu_solve(lu, -_algebraic_rows(grid, f, g))
                for j, gi in enumerate(grid.y_var_index):
                    if gi < m:
                        ss.dae.y[int(gi)] += dz[j]
                    else:
                        ss.dae.x[int(gi - m)] += dz[j]
            f, _ = _residuals(ss)
            out.append(f[grid.x_index] / grid.Tf)
            ss.dae.x[:], ss.dae.y[:] = x0, y0
    finally:
        par.v[uid] = p0
        ss.dae.x[:], ss.dae.y[:] = x0, y0
        _residuals(ss)
    b_fd = (out[0] - out[1]) / (2 * h)
    G = split.subsystem
    col = G.B if key == "u" else G.W
    b = np.zeros(grid.n_states)
    b[split.subsystem_states] = col[:, 0] * split.scaling[: G.n]
    return float(np.linalg.norm(b_fd - b) / max(np.linalg.norm(b), np.finfo(float).tiny))


__all__ = [
    "ANDES_SUFFIXES",
    "andes_available",
    "andes_state_matrix",
    "input_check",
    "is_andes_case",
    "load_andes_grid",
    "parameter_columns",
    "split_andes_generator",
]


# ANDES's time-domain simulation with events, to be stepped with a controller outside it (model.power.andes_cosim)

#: Timed-event models of the case switched off by :func:`load_andes_simulation` (the run's own events replace them).
TIMED_EVENTS = ("Toggle", "Fault", "Alter")


def load_andes_simulation(
    case: str | os.PathLike | AndesCase,
    *,
    faults: Sequence = (),
    steps: Sequence = (),
    dyr: str | os.PathLike | None = None,
    tstep: float = 0.01,
) -> object:
    """Load a case for ANDES's time-domain simulation with the given events, ready to be advanced
    (:class:`~retrofit_control.model.power.andes_cosim.AndesStepper`).

    As :func:`load_andes_grid` (the same files and refusals, power flow, ``TDS.init``), but the events are
    added before ANDES's ``setup`` (the only time ANDES takes new devices): the case's own timed events
    (:data:`TIMED_EVENTS`, e.g. the line trip at 2 s of Kundur's case) are switched off, each fault becomes a
    ``Fault`` device (a shunt 1/(rf + j·xf) at its bus from ``t_fault`` to ``t_clear``) and each setpoint step
    an ``Alter`` (the parameter raised by ``amount`` at ``t``).  ANDES's trapezoid at the fixed step ``tstep``
    (shrunk where Newton does not converge), nothing stored.

    Parameters
    ----------
    case : path-like or AndesCase
        The case (as :func:`load_andes_grid`).
    faults : sequence
        Objects with ``bus``, ``t_fault``, ``t_clear``, ``xf``, ``rf``
        (:class:`~retrofit_control.model.power.andes_cosim.AndesFault`).
    steps : sequence
        Objects with ``model``, ``idx``, ``name``, ``amount``, ``t``
        (:class:`~retrofit_control.model.power.andes_cosim.SetpointStep`).
    dyr : path-like, optional
        The ``.dyr`` of a ``.raw`` case.
    tstep : float
        ANDES's integration step (s).

    Returns
    -------
    andes.system.System
        Set up, power flow solved, ``TDS.init()`` done (t = 0).

    Raises
    ------
    ConfigError, InputFileError, DataError
        As :func:`load_andes_grid`; a fault at a bus the case does not have (ConfigError).
    """

    def add_events(ss):
        for name in TIMED_EVENTS:
            mdl = ss.models[name]
            for i in range(mdl.n):
                mdl.u.v[i] = 0
        buses = [str(b) for b in ss.Bus.idx.v]
        for f in faults:
            if str(f.bus) not in buses:
                raise ConfigError(f"fault at bus {f.bus}: the case has no such bus; its buses are {', '.join(buses)}")
            ss.add("Fault", {"bus": ss.Bus.idx.v[buses.index(str(f.bus))], "tf": float(f.t_fault),
                             "tc": float(f.t_clear), "xf": float(f.xf), "rf": float(f.rf)})  # fmt: skip
        for s in steps:
            ss.add("Alter", {"model": s.model, "dev": s.idx, "src": s.name, "attr": "v", "method": "+",
                             "amount": float(s.amount), "t": float(s.t)})  # fmt: skip

    ss = _system(case, dyr, before=add_events)[0]
    cfg = ss.TDS.config  # read when a run resumes (TDS.init_resume)
    cfg.tstep, cfg.no_tqdm, cfg.save_every = float(tstep), 1, 0
    return ss


__all__ += ["TIMED_EVENTS", "load_andes_simulation"]
