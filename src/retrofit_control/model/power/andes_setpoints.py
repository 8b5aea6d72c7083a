"""The setpoints of a case loaded by ANDES: their columns, the split at one machine and the checks against ANDES.

On a loaded :class:`~retrofit_control.model.power.andes_reduction.AndesGrid` (from
:func:`~retrofit_control.model.power.andes_case.load_andes_grid`), whose ``system`` is ANDES's own ``System``:

* :func:`parameter_columns`: ∂f/∂p and ∂g/∂p of one device parameter p by central differences of ANDES's residuals,
  the input columns of the setpoints u (the exciter's ``vref``) and d (the governor's ``pref``/``paux`` or the
  machine's ``tm0``) in eqs. timesys and envsys;
* :func:`split_andes_generator`: the split at one machine into G and Ḡ (the split itself is
  :func:`~retrofit_control.model.power.andes_split.split_jacobians`);
* the checks: :func:`input_check` (G's input column against a nonlinear finite difference of the grid) and
  :func:`andes_state_matrix` (ANDES's own state matrix, ``EIG.calc_As``, for the closure identity);
* :func:`andes_parameter` and :func:`quiet_andes`: a device parameter of the ``System``, ANDES's log kept to its
  errors; the co-simulation (:mod:`~retrofit_control.model.power.andes_cosim`) uses them too.

This module does not import ANDES (it calls the methods of a ``System`` that
:mod:`~retrofit_control.model.power.andes_case`, the one module that imports ANDES, has loaded); its names stay
importable from :mod:`~retrofit_control.model.power.andes_case`.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterator, Sequence

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ConfigError, DataError
from retrofit_control.model.power.andes_reduction import AndesGrid
from retrofit_control.model.power.andes_split import AndesSplit, Machine, resolve_generator, split_jacobians

#: Relative step of the finite differences of the input columns.
FD_STEP = 1e-6


@contextlib.contextmanager
def quiet_andes() -> Iterator[None]:
    """Keep ANDES's log to its errors while the block runs (ANDES logs every step at INFO), then restore its level.

    Returns
    -------
    contextlib.AbstractContextManager
        Use as ``with quiet_andes(): ...``.
    """
    log = logging.getLogger("andes")
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(level)


def _residuals(ss) -> tuple[np.ndarray, np.ndarray]:
    """ANDES's f and g at its current (x, y)."""
    with quiet_andes():
        ss.vars_to_models()
        ss.TDS.fg_update(ss.exist.pflow_tds)
    return np.array(ss.dae.f, dtype=float), np.array(ss.dae.g, dtype=float)


def andes_parameter(ss, model: str, idx, name: str) -> tuple[object, int]:
    """One parameter of one device of a loaded ANDES ``System``: ANDES's parameter object and the device's position.

    ``par.v[uid]`` is the value ANDES's equations read; setting it and re-evaluating the residuals (as
    :func:`parameter_columns` and :func:`input_check` do, and
    :meth:`~retrofit_control.model.power.andes_cosim.AndesStepper.set_parameter`) perturbs the setpoint u or d of
    eqs. timesys and envsys.

    Parameters
    ----------
    ss : andes.system.System
        The loaded case (:attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.system`).
    model : str
        ANDES model of the device (e.g. ``"EXDC2"``).
    idx : object
        The device's idx.
    name : str
        The parameter (e.g. ``"vref0"``).

    Returns
    -------
    (object, int)
        ANDES's parameter (its values in ``.v``) and the device's uid, the index into ``.v``.
    """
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
    par, uid = andes_parameter(ss, model, idx, name)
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
    with quiet_andes():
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
    par, uid = andes_parameter(ss, model, idx, name)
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
    "FD_STEP",
    "andes_parameter",
    "andes_state_matrix",
    "input_check",
    "parameter_columns",
    "quiet_andes",
    "split_andes_generator",
]
