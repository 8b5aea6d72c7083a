"""Grids in the engineer's own format (PSS/E ``.raw`` + ``.dyr``, ANDES ``.xlsx``/``.json``) through ANDES.

This is the only module of the package that imports ANDES (Cui, Li and Tomsovic, *Hybrid symbolic-numeric
framework for power system modeling and analysis*, IEEE Trans. Power Syst. 36(2), 2021; GPL-3.0-or-later;
``pip install retrofit-control[andes]``, an import-linter contract enforces it).  ANDES is imported inside
the functions (:func:`import_andes`), so this module imports without it and :func:`andes_available` tells whether
it is there.

ANDES writes the grid as T ẋ = f(x, y), 0 = g(x, y) (x: states, y: algebraic variables, T = diag(T_f)).
:func:`load_andes_grid` loads a case, solves the power flow, initializes the dynamics and takes ANDES's
Jacobians f_x, f_y, g_x, g_y at that operating point; :func:`~retrofit_control.model.power.andes_reduction.reduce_jacobians`
brings them into the form whose Schur complement is the state matrix, as ANDES's own eigenvalue routine does
(``andes/routines/eig.py``: zero time constants folded, dead rows and columns, state constraints), so that
A = T⁻¹(f_x − f_y g_y⁻¹ g_x) (eq. presys of the whole grid).  :func:`load_andes_simulation` loads a case for
ANDES's own time-domain simulation with events instead.

What works on the loaded ``System`` without importing ANDES is in
:mod:`~retrofit_control.model.power.andes_setpoints`: the setpoints' columns by central differences of ANDES's
equations (``parameter_columns``), the split at one machine (``split_andes_generator``, eqs. timesys and envsys)
and its checks against ANDES (``input_check``, ``andes_state_matrix``).  The numpy-only parts:
:mod:`~retrofit_control.model.power.andes_reduction` (``AndesGrid``, ``DEAD_TOL``) and
:mod:`~retrofit_control.model.power.andes_split` (``AndesSplit``, ``Machine``, ``resolve_generator``,
``closure_error``, ``unstable_modes``, ``refuse_unstable``, ``SYMBOLS``).  All those names are importable from here
too.
"""

from __future__ import annotations

import importlib.util
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from retrofit_control.errors import ConfigError, DataError, InputFileError
from retrofit_control.linalg.checks import moved_names

# the Jacobians' reduction and the split are numpy only, the setpoints' columns, the split at a machine and its
# checks work on a loaded System without importing ANDES; their names stay importable from here
from retrofit_control.model.power.andes_reduction import DEAD_TOL as DEAD_TOL
from retrofit_control.model.power.andes_reduction import AndesCase, AndesGrid, reduce_jacobians
from retrofit_control.model.power.andes_setpoints import FD_STEP as FD_STEP
from retrofit_control.model.power.andes_setpoints import andes_parameter as andes_parameter
from retrofit_control.model.power.andes_setpoints import andes_state_matrix as andes_state_matrix
from retrofit_control.model.power.andes_setpoints import input_check as input_check
from retrofit_control.model.power.andes_setpoints import parameter_columns as parameter_columns
from retrofit_control.model.power.andes_setpoints import quiet_andes as quiet_andes
from retrofit_control.model.power.andes_setpoints import split_andes_generator as split_andes_generator
from retrofit_control.model.power.andes_split import SYMBOLS as SYMBOLS
from retrofit_control.model.power.andes_split import AndesSplit as AndesSplit
from retrofit_control.model.power.andes_split import Machine
from retrofit_control.model.power.andes_split import closure_error as closure_error
from retrofit_control.model.power.andes_split import refuse_unstable as refuse_unstable
from retrofit_control.model.power.andes_split import resolve_generator as resolve_generator
from retrofit_control.model.power.andes_split import unstable_modes as unstable_modes
from retrofit_control.model.power.grid import MATPOWER_HINT as MATPOWER_HINT

#: File suffixes that name an ANDES case (``.raw`` needs its ``.dyr``).
ANDES_SUFFIXES = (".raw", ".xlsx", ".json")
#: Groups of ANDES devices that belong to the generator's subsystem (besides the machine).
CONTROL_GROUPS = ("Exciter", "TurbineGov", "PSS")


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


def import_andes():
    """ANDES, imported on first use (the one place of the package that imports it; the module docstring).

    Returns
    -------
    module
        The ``andes`` package.

    Raises
    ------
    ConfigError
        ANDES is not installed, naming the optional extra that installs it.
    """
    if not andes_available():
        raise ConfigError(
            "reading a PSS/E or ANDES case needs ANDES (GPL-3.0-or-later, an optional extra): "
            "pip install 'retrofit-control[andes]'"
        )
    import andes

    return andes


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



def load_andes_grid(
    path: str | os.PathLike | AndesCase,
    dyr: str | os.PathLike | None = None,
    change: Callable[[object], None] | None = None,
    what: str = "",
) -> AndesGrid:
    """Load an ANDES case, solve its power flow, initialize its dynamics and take its Jacobians.

    Parameters
    ----------
    path : path-like or AndesCase
        A PSS/E ``.raw`` (with ``dyr``), or an ANDES ``.xlsx`` or ``.json`` case (or both named by an
        :class:`~.andes_reduction.AndesCase`).
    dyr : path-like, optional
        The PSS/E dynamic data of a ``.raw`` case (taken from ``path`` when it is an ``AndesCase``).
    change : callable, optional
        Applied to ANDES's set-up ``System`` before its power flow: a contingency (a branch out of service, a load
        step; :func:`~retrofit_control.model.power.andes_contingency.load_andes_contingency`).
    what : str
        Names the change in messages (e.g. ``" with Line_3 out of service"``).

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


def _case_files(path, dyr) -> tuple[Path, list[Path]]:
    """The case's files, checked (suffix, ``.dyr`` of a ``.raw``, existence)."""
    if isinstance(path, AndesCase):
        path, dyr = path.path, path.dyr if dyr is None else dyr
    path = Path(path)
    files = [path]
    if path.suffix.lower() == ".m":
        raise ConfigError(f"{path}: {MATPOWER_HINT}")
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
    andes = import_andes()
    path, files = _case_files(path, dyr)
    kw = {"addfile": str(files[1])} if len(files) > 1 else {}
    where = f"{path}{what}"
    with quiet_andes():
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


#: The contingency functions of :mod:`~retrofit_control.model.power.andes_contingency`, importable from here (lazily).
_CONTINGENCY_NAMES = ("andes_lines", "largest_andes_load", "load_andes_contingency", "machine_operating_point")


__getattr__ = moved_names(__name__, dict.fromkeys(_CONTINGENCY_NAMES, "retrofit_control.model.power.andes_contingency"))


__all__ = [
    "ANDES_SUFFIXES",
    "MATPOWER_HINT",
    "andes_available",
    "import_andes",
    "is_andes_case",
    "load_andes_grid",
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
