"""Grids in the engineer's own format (PSS/E ``.raw`` + ``.dyr``, ANDES ``.xlsx``/``.json``) through ANDES.

This is the only module of the package that imports ANDES (Cui, Li and Tomsovic, *Hybrid symbolic-numeric
framework for power system modeling and analysis*, IEEE Trans. Power Syst. 36(2), 2021; GPL-3.0-or-later;
``pip install retrofit-control[andes]``, an import-linter contract enforces it).  ANDES is imported inside
the functions, so this module imports without it and :func:`andes_available` tells whether it is there.

ANDES writes the grid as T ẋ = f(x, y), 0 = g(x, y) (x: states, y: algebraic variables, T = diag(T_f)).
:func:`load_andes_grid` loads a case, solves the power flow, initializes the dynamics and takes ANDES's
Jacobians f_x, f_y, g_x, g_y at that operating point, then brings them into the form whose Schur
complement is the state matrix, as ANDES's own eigenvalue routine does (``andes/routines/eig.py``):

* **zero time constants** (T_f = 0) make a state algebraic: its row moves from (f_x, f_y) into (g_x, g_y)
  (*folded*);
* **dead algebraic rows** (norm of the g_y row below 1e-6: an equation left without algebraic terms, e.g.
  a folded filter state of a zero time constant) are removed with their variable; a dead row that still
  depends on states is a constraint 0 = C x, which eliminates one state each (x = R x_free, the pivot the
  largest coefficient, as ANDES does);
* **dead algebraic columns** (a variable no equation reads) get a unit diagonal, so that its perturbation
  is zero.

Then A = T⁻¹(f_x − f_y g_y⁻¹ g_x) (eq. presys of the whole grid).

:func:`split_andes_generator` splits that DAE at one synchronous machine (eqs. timesys and envsys): G is the
machine with its exciter, governor and PSS (and the frequency measurements its PSS reads), with the
algebraic variables of those devices eliminated inside G; Ḡ is everything else.  The signals:

* **v** = what G reads of the grid: the terminal bus voltage angle θ_k and magnitude V_k (ANDES's
  ``a`` and ``v`` of the bus; any other variable of the rest that G's equations read is added to v, named);
* **w** = what the rest of the grid reads of G: the machine's active and reactive power injected into
  its bus *at the operating-point voltage*, ΔP = −∂g_a/∂x_G·Δx_G and ΔQ likewise (the Norton source in
  power coordinates: ANDES writes the bus equations as power balances).  The machine's dependence of its
  injection on the terminal voltage at fixed states (its Norton admittance) is part of Ḡ, as generator
  k's stator equation is part of Ḡ in :func:`~retrofit_control.model.power.linearize.split_at_generator`;
* **u** = the exciter's voltage reference (ANDES setpoint ``vref``, parameter ``vref0``, pu);
* **d** = the governor's power reference (setpoint ``pref``, parameter ``pref0``, pu on the system base),
  or the machine's mechanical power ``tm0`` where it has no governor;
* **z** = the rotor speed deviation Δω (pu), **y** = every state of G.

G with Ḡ gives back A (the closure identity, checked against ANDES's own state matrix by
:func:`closure_error`), and B is checked against a nonlinear finite difference of ANDES's equations
(:func:`input_check`).  Like the GUILDA split, G and Ḡ are realized in the balanced coordinates of the
whole A (powers of 2); y, w and z read physical deviations, u, d and v are unscaled.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ConfigError, DataError, InadmissibleEnvironmentError, InputFileError
from retrofit_control.model.systems import Environment, Subsystem

#: File suffixes that name an ANDES case (``.raw`` needs its ``.dyr``).
ANDES_SUFFIXES = (".raw", ".xlsx", ".json")
#: Row-norm threshold of a dead algebraic equation (ANDES's ``EIG.config.gy_tol``).
DEAD_TOL = 1e-6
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
    """Whether ``source`` names an ANDES case file (suffix in :data:`ANDES_SUFFIXES`).

    Parameters
    ----------
    source : object
        A grid argument (a name, a path or an object).

    Returns
    -------
    bool
    """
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


@dataclass(frozen=True)
class Machine:
    """A synchronous machine of an ANDES case and the controls attached to it.

    Attributes
    ----------
    idx : str or int
        Its ANDES idx.
    model : str
        Its ANDES model (``GENROU``, ``GENCLS``).
    bus : int or str
        The idx of its bus (the bus number of a PSS/E case).
    devices : tuple of (str, object)
        (model, idx) of the machine, its exciter, governor and PSS.
    exciter : (str, object) or None
    governor : (str, object) or None
    """

    idx: object
    model: str
    bus: object
    devices: tuple
    exciter: tuple | None
    governor: tuple | None


@dataclass(frozen=True, eq=False)
class AndesGrid:
    """An ANDES case at its operating point: the DAE Jacobians ready for the Schur complement.

    Attributes
    ----------
    name : str
        The case (file stem).
    files : tuple of pathlib.Path
        The files read.
    fx, fy, gx, gy : numpy.ndarray
        Dense Jacobians after folding zero time constants and removing dead algebraics (module docstring).
    Tf : numpy.ndarray
        Time constants of the states kept.
    x_names, y_names : tuple of str
        ANDES's names of the states kept and of the algebraic variables (folded states last).
    x_units, y_units : tuple of str
    x_owner, y_owner : tuple of (str, object)
        (model, idx) of the device each variable belongs to.
    x_index, y_index : numpy.ndarray of int
        Position of each kept state in ANDES's ``dae.x``; of each algebraic variable in ``dae.y`` (a folded
        state: ``dae.m`` + its position in ``dae.x``).
    machines : tuple of Machine
    folded, dead, regularized, constrained : tuple of str
        Names of the zero-time-constant states folded, the dead algebraics removed, the columns regularized,
        and the states eliminated by the constraints 0 = C x of dead rows (x = R x_free; ANDES's
        ``EIG._apply_state_constraints``, the same pivots).
    reduced : tuple of (str, str)
        (variable, state) pairs of the index reduction: an algebraic variable (a folded state) that no
        algebraic equation reads and only one state's derivative reads, ẋ_i = … + x_j, is that state's
        derivative; its equation determines the state, which becomes algebraic (module docstring).
    measurement : tuple of str
        States removed because no path leads from them to any machine state (measurement-only dynamics, e.g.
        a bus frequency filter read only by an area-control-error output): A is block triangular, their block
        is judged on its own (:attr:`measurement_verdict`) and G, Ḡ and the rest of A do not change (checked).
    measurement_verdict : StabilityVerdict or None
        The three-valued verdict of that block.
    y_var_index : numpy.ndarray of int
        Position of each algebraic *variable* in (``dae.y``, ``dae.x`` after ``dae.m``); differs from
        :attr:`y_index` (its equation) for the states made algebraic by the index reduction.
    system : object
        The ANDES ``System`` (for the finite differences).
    """

    name: str
    files: tuple
    fx: np.ndarray
    fy: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    Tf: np.ndarray
    x_names: tuple
    y_names: tuple
    x_units: tuple
    y_units: tuple
    x_owner: tuple
    y_owner: tuple
    x_index: np.ndarray
    y_index: np.ndarray
    machines: tuple
    folded: tuple
    dead: tuple
    regularized: tuple
    constrained: tuple
    reduced: tuple
    y_var_index: np.ndarray
    measurement: tuple
    measurement_verdict: object
    system: object = field(repr=False)

    @property
    def A(self) -> np.ndarray:
        """The state matrix T⁻¹(f_x − f_y g_y⁻¹ g_x), states in :attr:`x_names` order."""
        return (self.fx - self.fy @ np.linalg.solve(self.gy, self.gx)) / self.Tf[:, None]

    @property
    def n_states(self) -> int:
        """Number of states kept."""
        return self.fx.shape[0]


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


def _reduce_index(nz, fx, fy, gx, gy, yn, yo, yu, y_var, x_names, x_owner, x_unit, m):
    """Index reduction of zero-time-constant lags (see :attr:`AndesGrid.reduced`), repeated until none is left.

    A folded state x_j that no algebraic equation reads (zero g_y column) and whose only reader is the
    derivative of one state i (ẋ_i = … + x_j: a second-order lag or lead-lag whose time constants are zero)
    is ẋ_i itself; then the algebraic equation of x_j determines x_i (the block is a gain).  State i becomes
    the algebraic variable of that equation (its g_y column = its old g_x column), its differential equation
    and x_j are dropped.  Without this, regularizing the dead column (ANDES's choice) turns the equation
    0 = K u − x_i into 0 = K u − x_i + x_j and adds a spurious mode at +1/T_f (IEEE 39: +1.03).
    """
    nz = np.asarray(nz)
    reduced = []
    while True:
        coln = np.linalg.norm(gy, axis=0)
        hit = None
        for j in np.flatnonzero(coln < DEAD_TOL):
            readers = np.flatnonzero(np.abs(fy[:, j]) > 0)
            if readers.size == 1 and np.linalg.norm(gx[:, readers[0]]) >= DEAD_TOL:
                hit = (int(j), int(readers[0]))
                break
        if hit is None:
            return nz, fx, fy, gx, gy, reduced
        j, i = hit
        k = int(nz[i])
        reduced.append((yn[j], x_names[k]))
        gy[:, j] = gx[:, i]
        fy[:, j] = fx[:, i]
        keep = np.setdiff1d(np.arange(nz.size), [i])
        fx, fy, gx = fx[np.ix_(keep, keep)], fy[keep], gx[:, keep]
        yn[j], yo[j], yu[j] = x_names[k], x_owner[k], x_unit[k]
        y_var[j] = m + k
        nz = nz[keep]


def _syngen_models(ss) -> set:
    return set(ss.groups["SynGen"].models)


def _sinks(A: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """States from which no path of nonzero entries of ``A`` leads to an ``anchor`` state."""
    reach = anchor.copy()
    nzp = A != 0
    while True:
        new = reach | nzp[reach].any(axis=0)  # j reaches i when A[i, j] ≠ 0
        if (new == reach).all():
            return np.flatnonzero(~reach)
        reach = new


def load_andes_grid(path: str | os.PathLike, dyr: str | os.PathLike | None = None) -> AndesGrid:
    """Load an ANDES case, solve its power flow, initialize its dynamics and take its Jacobians.

    Parameters
    ----------
    path : path-like
        A PSS/E ``.raw`` (with ``dyr``), or an ANDES ``.xlsx`` or ``.json`` case.
    dyr : path-like, optional
        The PSS/E dynamic data of a ``.raw`` case.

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
        The power flow does not converge, the case has no dynamic model, or a dead algebraic equation
        constrains the states.
    """
    andes = _import_andes()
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
    kw = {"addfile": str(files[1])} if dyr is not None else {}
    with _quiet():
        try:
            ss = andes.load(str(path), setup=True, no_output=True, default_config=True, **kw)
        except Exception as exc:  # ANDES raises many kinds on a bad file
            raise InputFileError(f"{path}: ANDES cannot read this case ({type(exc).__name__}: {exc})") from exc
        if ss is None:
            raise InputFileError(f"{path}: ANDES cannot read this case (see its log); check the file format")
        ss.PFlow.run()
        if not ss.PFlow.converged:
            raise DataError(f"{path}: the power flow does not converge; check the case's load flow data")
        ss.TDS.init()
    dae = ss.dae
    if dae.n == 0:
        raise DataError(f"{path}: the case has no dynamic model (no states); add its dynamic data (.dyr)")
    _remove_diag_eps(ss)
    fx, fy, gx, gy = (_dense(m) for m in (dae.fx, dae.fy, dae.gx, dae.gy))
    Tf = np.asarray(dae.Tf, dtype=float).copy()
    x_owner, y_owner, x_unit, y_unit = _owners(ss, dae.n, dae.m)
    x_names, y_names = list(dae.x_name), list(dae.y_name)
    # fold zero-time-constant states into the algebraic system (ANDES EIG._fold_zstates)
    zs = np.flatnonzero(Tf == 0)
    nz = np.flatnonzero(Tf != 0)
    fx2, fy2 = fx[np.ix_(nz, nz)], np.hstack([fy[nz], fx[np.ix_(nz, zs)]])
    gx2 = np.vstack([gx[:, nz], fx[np.ix_(zs, nz)]])
    gy2 = np.block([[gy, gx[:, zs]], [fy[zs], fx[np.ix_(zs, zs)]]])
    y_index = np.concatenate([np.arange(dae.m), dae.m + zs])
    yn = y_names + [x_names[i] for i in zs]
    yo = y_owner + [x_owner[i] for i in zs]
    yu = y_unit + [x_unit[i] for i in zs]
    y_var = y_index.copy()
    nz, fx2, fy2, gx2, gy2, reduced = _reduce_index(nz, fx2, fy2, gx2, gy2, yn, yo, yu, y_var, x_names, x_owner,
                                                    x_unit, dae.m)  # fmt: skip
    # dead rows: removed with their variable; a dead row with states in it is a constraint (refused)
    rown = np.linalg.norm(gy2, axis=1)
    dead = np.flatnonzero(rown < DEAD_TOL)
    coupled = dead[np.linalg.norm(gx2[dead], axis=1) >= DEAD_TOL] if dead.size else dead
    Cx = gx2[coupled]  # state constraints 0 = C x of dead rows that read states
    alive = np.setdiff1d(np.arange(gy2.shape[0]), dead)
    fy2, gx2, gy2 = fy2[:, alive], gx2[alive], gy2[np.ix_(alive, alive)]
    coln = np.linalg.norm(gy2, axis=0)
    reg = np.flatnonzero(coln < DEAD_TOL)
    gy2[reg, reg] = 1.0
    keep = [int(i) for i in alive]
    free = np.arange(nz.size)
    if coupled.size:  # x = R x_free (ANDES EIG._apply_state_constraints: the largest unused coefficient is the pivot)
        dep: list[int] = []
        for row in np.abs(Cx):
            piv = next((int(j) for j in np.argsort(-row) if j not in dep and row[j] > 0), None)
            if piv is None:
                raise DataError(f"{path}: the state constraints of dead equations {[yn[i] for i in coupled]} have no "
                                "pivot; check the parameters of those devices")  # fmt: skip
            dep.append(piv)
        free = np.setdiff1d(np.arange(nz.size), dep)
        R = np.zeros((nz.size, free.size))
        R[free, np.arange(free.size)] = 1.0
        R[dep] = -np.linalg.solve(Cx[:, dep], Cx[:, free])
        fx2, fy2, gx2 = fx2[free] @ R, fy2[free], gx2 @ R
    xs = nz[free]
    # measurement-only states: no path to any machine state (e.g. a bus frequency feeding only an ACE output)
    A_all = (fx2 - fy2 @ np.linalg.solve(gy2, gx2)) / Tf[xs][:, None]
    machine = np.array([x_owner[i] is not None and x_owner[i][0] in _syngen_models(ss) for i in xs])
    sink = _sinks(A_all, machine)
    meas_verdict = None
    if sink.size:
        from retrofit_control.linalg.verdicts import judge

        kept = np.setdiff1d(np.arange(xs.size), sink)
        fxk, fyk, gxk = fx2[np.ix_(kept, kept)], fy2[kept], gx2[:, kept]
        Ak = (fxk - fyk @ np.linalg.solve(gy2, gxk)) / Tf[xs[kept]][:, None]
        if np.linalg.norm(Ak - A_all[np.ix_(kept, kept)]) <= 1e-12 * max(1.0, np.linalg.norm(A_all)):
            meas_verdict = judge(A_all[np.ix_(sink, sink)])
            meas_names = tuple(x_names[i] for i in xs[sink])
            fx2, fy2, gx2, xs = fxk, fyk, gxk, xs[kept]
        else:  # pragma: no cover - the algebraic coupling cancels only numerically: keep them
            sink = sink[:0]
    if not sink.size:
        meas_names = ()
    return AndesGrid(
        name=path.stem, files=tuple(files), fx=fx2, fy=fy2, gx=gx2, gy=gy2, Tf=Tf[xs],
        x_names=tuple(x_names[i] for i in xs), y_names=tuple(yn[i] for i in keep),
        x_units=tuple(x_unit[i] for i in xs), y_units=tuple(yu[i] for i in keep),
        x_owner=tuple(x_owner[i] for i in xs), y_owner=tuple(yo[i] for i in keep),
        x_index=xs, y_index=y_index[keep], y_var_index=y_var[keep], machines=_machines(ss),
        folded=tuple(x_names[i] for i in zs), dead=tuple(yn[i] for i in dead),
        regularized=tuple(yn[keep[i]] for i in reg),
        constrained=tuple(x_names[i] for i in np.setdiff1d(nz, nz[free])), reduced=tuple(reduced), measurement=meas_names,
        measurement_verdict=meas_verdict, system=ss,
    )  # fmt: skip


def resolve_generator(machines: Sequence[Machine], key: object) -> Machine:
    """The machine that ``--generator KEY`` names: a bus number, or an ANDES idx (``idx:NAME`` forces it).

    Parameters
    ----------
    machines : sequence of Machine
        The case's machines (:attr:`AndesGrid.machines`).
    key : int or str
        A bus number (the machine on that bus), or the ANDES idx of the machine; ``"idx:NAME"`` reads it as an
        idx only.

    Returns
    -------
    Machine

    Raises
    ------
    ConfigError
        No machine matches, or the bus holds several (the message lists their idx).
    """
    text = str(key).strip()
    listing = "; ".join(f"bus {m.bus}: idx {m.idx} ({m.model})" for m in machines)
    if text.startswith("idx:"):
        hits = [m for m in machines if str(m.idx) == text[4:]]
        if not hits:
            raise ConfigError(f"--generator {text}: no machine has ANDES idx {text[4:]!r}; machines are {listing}")
        return hits[0]
    on_bus = [m for m in machines if str(m.bus) == text]
    if len(on_bus) == 1:
        return on_bus[0]
    if len(on_bus) > 1:
        raise ConfigError(
            f"--generator {text}: bus {text} holds {len(on_bus)} machines, "
            + ", ".join(f"idx {m.idx} ({m.model})" for m in on_bus)
            + f"; give the machine's idx, e.g. --generator idx:{on_bus[0].idx}"
        )
    by_idx = [m for m in machines if str(m.idx) == text]
    if by_idx:
        return by_idx[0]
    raise ConfigError(f"--generator {text}: no machine at bus {text} and none with idx {text!r}; machines are {listing}")


@dataclass(frozen=True, eq=False)
class AndesSplit:
    """An ANDES grid split at one machine: G (machine, exciter, governor, PSS) and its environment Ḡ.

    Attributes
    ----------
    subsystem : Subsystem
        G of eq. (timesys), signals named with units (module docstring).
    environment : Environment
        Ḡ : w → v of eq. (envsys).
    grid : AndesGrid
    machine : Machine
    bus_number : int or str
        The machine's bus.
    subsystem_states, environment_states : numpy.ndarray of int
        Positions of G's and Ḡ's states in :attr:`AndesGrid.x_names`.
    state_names : tuple of str
        ANDES names of G's states.
    y_states, z_states : tuple of str
        What y and z measure.
    scaling : numpy.ndarray
        Physical state = scaling × realization state, for (x_G, x_Ḡ).
    inputs : dict
        ``{"u": (model, idx, parameter), "d": (...)}``: the setpoints u and d perturb.
    input_columns : dict
        ``{"u": (p_f, p_g), "d": ...}``: ∂f/∂p and ∂g/∂p of the whole DAE (finite differences, exact for the
        affine setpoint equations).
    """

    subsystem: Subsystem
    environment: Environment
    grid: AndesGrid
    machine: Machine
    bus_number: object
    subsystem_states: np.ndarray
    environment_states: np.ndarray
    state_names: tuple
    y_states: tuple
    z_states: tuple
    scaling: np.ndarray
    inputs: dict
    input_columns: dict

    def permutation(self) -> np.ndarray:
        """Whole-state positions of the closed loop's state (x_G, x_Ḡ) of eq. (timepre)."""
        return np.concatenate([self.subsystem_states, self.environment_states])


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

    The rows are those of :class:`AndesGrid` (kept states; algebraic variables with folded states last).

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
    """ANDES's residuals in the order of :attr:`AndesGrid.y_names` (algebraic rows, then folded states' rows)."""
    m = g.size
    out = np.empty(grid.y_index.size)
    alg = grid.y_index < m
    out[alg] = g[grid.y_index[alg]]
    out[~alg] = f[grid.y_index[~alg] - m]
    return out


def _setpoint(ss, machine: Machine, kind: str):
    """(model, idx, parameter) of the setpoint that u (``"vref"``) or d (``"pref"``) perturbs."""
    order = [machine.exciter] if kind == "vref" else [machine.governor, (machine.model, machine.idx)]
    for dev in order:
        if dev is None:
            continue
        sp = getattr(ss.models[dev[0]], "_setpoints", {})
        if kind in sp:
            return (dev[0], dev[1], sp[kind])
    return None


#: Physical symbols of ANDES variable names in signal labels.
SYMBOLS = {"a": "θ", "v": "V", "omega": "ω", "delta": "δ"}


def _label(name: str, unit: str, role: str = "") -> str:
    var, *rest = name.split(" ")
    return f"Δ{SYMBOLS.get(var, var)} {' '.join(rest)}{role} [{unit}]".replace("  ", " ")


def split_andes_generator(
    grid: AndesGrid,
    generator: object,
    *,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    balance: bool = True,
) -> AndesSplit:
    """Split the ANDES grid at one machine into G and Ḡ (module docstring).

    Parameters
    ----------
    grid : AndesGrid
        From :func:`load_andes_grid`.
    generator : int, str or Machine
        The machine: a bus number, an ANDES idx (:func:`resolve_generator`) or a :class:`Machine`.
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
    u_sp, d_sp = _setpoint(ss, mach, "vref"), _setpoint(ss, mach, "pref")
    if mach.exciter is None or u_sp is None:
        raise ConfigError(f"--generator: the machine {mach.idx} ({mach.model}) at bus {mach.bus} has no exciter, so no "
                          "input u to retrofit; choose a machine with an exciter")  # fmt: skip
    devs = set(mach.devices)
    # frequency measurements that G's devices read belong to G (the PSS's transducer)
    fm = ss.groups.get("FreqMeasurement") if hasattr(ss.groups, "get") else None
    fm_models = set(fm.models) if fm is not None else set()
    while True:
        xg = np.array([i for i, o in enumerate(grid.x_owner) if o in devs], dtype=int)
        yg = np.array([i for i, o in enumerate(grid.y_owner) if o in devs], dtype=int)
        rows_x, rows_y = np.zeros(grid.n_states, bool), np.zeros(len(grid.y_names), bool)
        rows_x[xg], rows_y[yg] = True, True
        dep_x = (np.abs(grid.fx[xg]).sum(0) + np.abs(grid.gx[yg]).sum(0)) > 0
        dep_y = (np.abs(grid.fy[xg]).sum(0) + np.abs(grid.gy[yg]).sum(0)) > 0
        ext = [grid.x_owner[i] for i in np.flatnonzero(dep_x & ~rows_x)]
        ext += [grid.y_owner[i] for i in np.flatnonzero(dep_y & ~rows_y)]
        more = {o for o in ext if o is not None and o[0] in fm_models} - devs
        if not more:
            break
        devs |= more
    xo = np.setdiff1d(np.arange(grid.n_states), xg)
    yn = np.setdiff1d(np.arange(len(grid.y_names)), yg)
    vx = np.flatnonzero(dep_x & ~rows_x)  # environment states G reads (rare)
    vy = np.flatnonzero(dep_y & ~rows_y)  # environment algebraics G reads: the bus's a, v
    # G: T ẋ = Fxx x + Fxy y_G + Fv v, 0 = Gxx x + Gyy y_G + Gv v
    Fxx, Fxy = grid.fx[np.ix_(xg, xg)], grid.fy[np.ix_(xg, yg)]
    Gxx, Gyy = grid.gx[np.ix_(yg, xg)], grid.gy[np.ix_(yg, yg)]
    Fv = np.hstack([grid.fx[np.ix_(xg, vx)], grid.fy[np.ix_(xg, vy)]])
    Gv = np.hstack([grid.gx[np.ix_(yg, vx)], grid.gy[np.ix_(yg, vy)]])
    try:
        lu = sla.lu_factor(Gyy) if yg.size else None
    except (ValueError, np.linalg.LinAlgError) as exc:  # pragma: no cover - lu_factor warns rather than raises
        raise DataError(f"machine {mach.idx}: its devices' algebraic equations are singular ({exc})") from exc

    def inside(M):  # G_yy⁻¹ M
        return sla.lu_solve(lu, M) if yg.size else np.zeros((0, M.shape[1]))

    Tg = grid.Tf[xg][:, None]
    A = (Fxx - Fxy @ inside(Gxx)) / Tg
    L = (Fv - Fxy @ inside(Gv)) / Tg
    cols = {}
    BW = []
    for key, sp in (("u", u_sp), ("d", d_sp)):
        pf, pg = parameter_columns(grid, *sp)
        if np.abs(pf[xo]).max(initial=0) > 0 or np.abs(pg[yn]).max(initial=0) > 0:
            raise DataError(f"{sp[0]} {sp[1]}.{sp[2]} reaches equations outside the machine's devices")
        cols[key] = (pf, pg)
        BW.append(((pf[xg] - Fxy @ inside(pg[yg][:, None]).ravel()) / Tg.ravel())[:, None])
    B, W = BW
    # what the rest reads of G: its equations' coupling to (x_G, y_G), y_G eliminated
    Kx = np.vstack([grid.fx[np.ix_(xo, xg)], grid.gx[np.ix_(yn, xg)]])
    Ky = np.vstack([grid.fy[np.ix_(xo, yg)], grid.gy[np.ix_(yn, yg)]])
    Mx = Kx - Ky @ inside(Gxx)  # rows: (x_o, y_N) equations; w = −M x_G on the bus rows
    Mv = -Ky @ inside(Gv)  # the machine's Norton admittance, moved into Ḡ
    tol = 1e-12 * max(1.0, np.abs(Mx).max(initial=0))
    wrows = np.flatnonzero(np.abs(Mx).max(axis=1) > tol)
    sign = np.array([-1.0 if (r >= xo.size and grid.y_names[yn[r - xo.size]].split(" ")[0] in ("a", "v")
                              and grid.y_owner[yn[r - xo.size]][0] == "Bus") else 1.0 for r in wrows])  # fmt: skip
    Gamma = sign[:, None] * Mx[wrows]
    # Ḡ: T_o ẋ_o = Fo [x_o; y_N] + Ew w, 0 = Go [x_o; y_N] + Ew w; v = [x_o; y_N] selected
    no, nn = xo.size, yn.size
    full = np.vstack([np.hstack([grid.fx[np.ix_(xo, xo)], grid.fy[np.ix_(xo, yn)]]),
                      np.hstack([grid.gx[np.ix_(yn, xo)], grid.gy[np.ix_(yn, yn)]])])  # fmt: skip
    vpos = np.concatenate([np.searchsorted(xo, vx), no + np.searchsorted(yn, vy)]).astype(int)
    full[:, vpos] += Mv
    Ew = np.zeros((no + nn, wrows.size))
    Ew[wrows, np.arange(wrows.size)] = sign
    Gnn = full[no:, no:]
    sol = np.linalg.solve(Gnn, np.hstack([full[no:, :no], Ew[no:]]))
    To = grid.Tf[xo][:, None]
    Ae = (full[:no, :no] - full[:no, no:] @ sol[:, :no]) / To
    Be = (Ew[:no] - full[:no, no:] @ sol[:, no:]) / To
    Sel = np.zeros((vpos.size, no + nn))
    Sel[np.arange(vpos.size), vpos] = 1.0
    Ce = Sel[:, :no] - Sel[:, no:] @ sol[:, :no]
    De = -Sel[:, no:] @ sol[:, no:]
    # signals
    names = [grid.x_names[i] for i in xg]
    units = [grid.x_units[i] for i in xg]
    omega = [n for i, n in zip(xg, names, strict=True)
             if grid.x_owner[i] == (mach.model, mach.idx) and n.split(" ")[0] == "omega"]  # fmt: skip
    iz = _pick(z, names, "z", omega)
    iy = _pick(y, names, "y", names)
    if balance:
        perm = np.concatenate([xg, xo])
        scale_full = sla.matrix_balance(grid.A, permute=False, separate=True)[1][0]
        scale = scale_full[perm]
    else:
        scale = np.ones(grid.n_states)
    tg, te = scale[: xg.size], scale[xg.size :]
    A, B, L, W = A * tg[None, :] / tg[:, None], B / tg[:, None], L / tg[:, None], W / tg[:, None]
    Gamma = Gamma * tg[None, :]
    Ae, Be, Ce = Ae * te[None, :] / te[:, None], Be / te[:, None], Ce * te[None, :]
    eye = np.diag(tg)
    vnames = [grid.x_names[i] for i in vx] + [grid.y_names[i] for i in vy]
    vunits = [grid.x_units[i] for i in vx] + [grid.y_units[i] for i in vy]
    wlabels = []
    for r, s in zip(wrows, sign, strict=True):
        eq = grid.x_names[xo[r]] if r < no else grid.y_names[yn[r - no]]
        if s < 0:
            kind, bus = eq.split(" ")[0], " ".join(eq.split(" ")[1:])
            wlabels.append(f"Δ{'P' if kind == 'a' else 'Q'} into {bus} at fixed V (w) [pu]")
        else:
            wlabels.append(f"Δ(equation of {eq}) from G (w)")
    upar = f"{u_sp[0]} {u_sp[1]} {u_sp[2]}"
    dpar = f"{d_sp[0]} {d_sp[1]} {d_sp[2]}" if d_sp else "none"
    labels = {
        "v": tuple(_label(n, u) for n, u in zip(vnames, vunits, strict=True)),
        "w": tuple(wlabels),
        "u": (f"Δvref {upar.rsplit(' ', 1)[0]} [pu]",),
        "d": (f"Δ{dpar.split(' ')[-1]} {' '.join(dpar.split(' ')[:2])} [pu]",),
        "z": tuple(_label(names[i], units[i]) for i in iz),
        "y": tuple(_label(names[i], units[i], " (y)") for i in iy),
    }
    G = Subsystem(A=A, B=B, L=L, W=W, Gamma=Gamma, S=eye[iz], C=eye[iy],
                  name=f"generator {mach.model} {mach.idx} (bus {mach.bus})", labels=labels)  # fmt: skip
    env = Environment(Ae, Be, Ce, De, name=f"{grid.name} seen from {mach.model} {mach.idx}")
    return AndesSplit(
        subsystem=G, environment=env, grid=grid, machine=mach, bus_number=mach.bus, subsystem_states=xg,
        environment_states=xo, state_names=tuple(names), y_states=tuple(names[i] for i in iy),
        z_states=tuple(names[i] for i in iz), scaling=np.concatenate([tg, te]),
        inputs={"u": u_sp, "d": d_sp}, input_columns=cols,
    )  # fmt: skip


def _pick(chosen, names: list, what: str, default) -> list[int]:
    chosen = list(default) if chosen is None else list(chosen)
    out = []
    for c in chosen:
        hits = [i for i, n in enumerate(names) if n == c or n.split(" ")[0] == c]
        if not hits:
            raise ConfigError(f"--{what}: unknown state {c!r}; the generator's states are {', '.join(names)}")
        if len(hits) > 1:
            several = ", ".join(names[i] for i in hits)
            raise ConfigError(f"--{what}: {c!r} names several states ({several}); give the full name")
        if hits[0] in out:
            raise ConfigError(f"--{what}: state {c!r} is given twice; name each state once")
        out.append(hits[0])
    if not out:
        raise ConfigError(f"--{what}: give at least one state")
    return out


def closure_error(split: AndesSplit, reference: np.ndarray | None = None) -> float:
    """Relative distance of G closed with Ḡ (eq. timepre) from the grid's state matrix, in the split's order.

    Parameters
    ----------
    split : AndesSplit
    reference : numpy.ndarray, optional
        The state matrix to compare with, states of :attr:`AndesGrid.x_names` (default :attr:`AndesGrid.A`,
        the Schur complement of the whole DAE; :func:`andes_state_matrix` gives ANDES's own where its
        states are the same).

    Returns
    -------
    float
        ‖S⁻¹ loop S − A[p, p]‖_F / ‖A‖_F with S the scaling and p :meth:`AndesSplit.permutation`.
    """
    from retrofit_control.model.interconnect import loop_matrices

    if reference is None:
        reference = split.grid.A
    p = split.permutation()
    t = split.scaling
    loop = loop_matrices(split.subsystem, split.environment)
    phys = loop * t[:, None] / t[None, :]
    Ap = np.asarray(reference)[np.ix_(p, p)]
    return float(np.linalg.norm(phys - Ap) / np.linalg.norm(Ap))


def andes_state_matrix(grid: AndesGrid) -> np.ndarray:
    """ANDES's own state matrix (``EIG.calc_As``) on the states kept here (:attr:`AndesGrid.x_names`).

    ANDES keeps the measurement-only states (:attr:`AndesGrid.measurement`); A is block triangular there,
    so its block on the other states is comparable with :attr:`AndesGrid.A`.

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
        :attr:`AndesGrid.reduced`, which ANDES does not do, makes them differ).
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


def unstable_modes(A: np.ndarray, names: Sequence[str], tol: float = 0.0, top: int = 3) -> list[dict]:
    """The eigenvalues of ``A`` with Re λ > ``tol``, their frequency, damping and dominant states.

    Participation factors abs(v_ki·w_ik), normalized per mode (Kundur 1994, §12.3).

    Parameters
    ----------
    A : numpy.ndarray
        A state matrix.
    names : sequence of str
        Its states' names.
    tol : float
        Real parts above this count as unstable.
    top : int
        States listed per mode.

    Returns
    -------
    list of dict
        ``eigenvalue``, ``frequency_hz``, ``damping``, ``dominant_states`` (name, share), one per mode
        (a complex pair once), largest real part first.
    """
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V).T
    out = []
    for j in np.argsort(-lam.real):
        if lam[j].real <= tol:
            break
        if lam[j].imag < 0:
            continue
        p = np.abs(V[:, j] * W[:, j])
        p = p / p.sum()
        order = np.argsort(-p)[:top]
        mag = abs(lam[j])
        out.append({"eigenvalue": complex(lam[j]), "frequency_hz": float(abs(lam[j].imag) / (2 * np.pi)),
                    "damping": float(-lam[j].real / mag) if mag else 0.0,
                    "dominant_states": [(str(names[i]), float(p[i])) for i in order]})  # fmt: skip
    return out


def refuse_unstable(split: AndesSplit) -> None:
    """Refuse a split whose pre-existing grid is not proven stable (Definition 2.1), naming its unstable modes.

    Parameters
    ----------
    split : AndesSplit

    Raises
    ------
    InadmissibleEnvironmentError
        The three-valued verdict of :func:`~retrofit_control.model.interconnect.check_admissible` is not
        *stable*; the message lists each mode with Re λ ≥ −1e-9 (frequency, damping ratio, the three states of
        largest participation).
    """
    from retrofit_control.model.interconnect import check_admissible

    mv = split.grid.measurement_verdict
    if mv is not None and mv.status != "stable":
        raise InadmissibleEnvironmentError(
            f"{split.grid.name}: the measurement-only states {', '.join(split.grid.measurement)} are not proven stable "
            f"({mv.status}: {mv.reason}); retrofit control needs a stable pre-existing grid (Definition 2.1)"
        )
    adm = check_admissible(split.subsystem, split.environment, raise_error=False)
    if adm.admissible:
        return
    modes = unstable_modes(split.grid.A, split.grid.x_names, tol=-1e-9)
    modes = [m for m in modes if abs(m["eigenvalue"]) > 1e-9] or modes
    text = "; ".join(
        f"λ = {m['eigenvalue'].real:.4g}{m['eigenvalue'].imag:+.4g}j ({m['frequency_hz']:.3g} Hz, ζ = {m['damping']:.3g}; "
        + ", ".join(f"{n} {s:.2f}" for n, s in m["dominant_states"]) + ")"
        for m in modes[:5]
    )
    if not text:  # undecided: no eigenvalue at or right of -1e-9 in double precision
        text = f"no eigenvalue with Re λ ≥ −1e-9 in double precision, but {adm.message}"
    more = f" and {len(modes) - 5} more" if len(modes) > 5 else ""
    raise InadmissibleEnvironmentError(
        f"{split.grid.name}: the pre-existing grid is not stable ({adm.verdict.status if adm.verdict else 'unstable'}, "
        f"largest Re λ = {adm.max_real:.3g}): {text}{more}. Retrofit control needs a stable pre-existing grid "
        "(Definition 2.1); fix the case's dynamic data (or its operating point) first"
    )


__all__ = [
    "ANDES_SUFFIXES",
    "AndesGrid",
    "AndesSplit",
    "Machine",
    "andes_available",
    "andes_state_matrix",
    "closure_error",
    "input_check",
    "is_andes_case",
    "load_andes_grid",
    "parameter_columns",
    "refuse_unstable",
    "resolve_generator",
    "split_andes_generator",
    "unstable_modes",
]
