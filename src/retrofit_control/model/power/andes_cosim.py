"""A discrete-time controller in the loop of ANDES's nonlinear time-domain simulation (co-simulation).

ANDES integrates the whole DAE T ẋ = f(x, y), 0 = g(x, y) of a case (GENROU machines, exciters with their
ceilings, governors, faults); :func:`cosimulate` puts a controller x_K[k+1] = A_d x_K[k] + B_d m[k],
u[k] = C_d x_K[k] + D_d m[k] (given as matrices) in its loop at a fixed sample time h, with a zero-order hold:
at t_k = k h it reads m[k] = (y, w, v) from ANDES's variables, applies u = clip(u_raw, ±U) to the setpoint the
split perturbs (the exciter's ``vref0``: u of :class:`~.andes_split.AndesSplit`), and lets ANDES integrate to
t_{k+1} (:class:`AndesStepper`); :func:`cosimulate_form` runs the saturated controller with its anti-windup and ride-through
(:class:`~.saturated_form.DiscreteForm`).

**The measurement** (:func:`measurement_map`) is a linear map of the deviations of ANDES's variables from the
operating point, the one the split defines (module docstring of :mod:`.andes_split`):

* y = the physical deviations of G's states (``y_states``);
* w = Γ Δx_G: the active and reactive power G's *states* inject into the machine's bus at the operating-point
  voltage, Γ of the linearization (physical coordinates).  The measured electrical power of the nonlinear
  machine is *not* used: its deviation also contains the machine's Norton admittance times ΔV (the injection's
  dependence on V at fixed states), which the split puts into Ḡ, so feeding it to the controller would close a
  different loop than the one designed.  To first order Γ Δx_G is exactly the split's w;
* v = the deviations of the terminal bus's angle θ_k and magnitude V_k (ANDES's ``a`` and ``v``), and of any
  other variable of the rest that G's equations read.

So the co-simulation agrees with the linear loop of G, Ḡ and the discrete controller to first order in the
disturbance (:func:`linear_samples`, tested), and with u ≡ 0 it is ANDES's own run.  This module never imports
ANDES: :class:`AndesStepper` reads and drives the ANDES ``System`` that :func:`~.andes_case.load_andes_simulation`
made (its attributes only), and :func:`cosimulate_andes` loads the case and runs the loop.
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import DataError
from retrofit_control.model.power.andes_case import andes_parameter as _param
from retrofit_control.model.power.andes_case import load_andes_simulation
from retrofit_control.model.power.andes_case import quiet_andes as _quiet
from retrofit_control.model.power.andes_split import AndesSplit
from retrofit_control.model.power.saturated_form import DiscreteForm, tustin_form


class AndesStepper:
    """ANDES's time-domain simulation (``TDS``) of a case, advanced to given times and resumed from there.

    ANDES 2.0 resumes a run: ``TDS.run`` integrates from ``dae.t`` (after :meth:`TDS.init` at t = 0) to
    ``TDS.config.tf``, its last step clipped to end there, and a later call with a larger ``tf`` continues
    (``andes/routines/tds.py``: ``init_resume``; the switch times of the events are steps' ends).  Between calls
    a setpoint (a parameter or constant of a device, e.g. an exciter's ``vref0``) may be changed, as ANDES's
    ``TDS.reinit`` documents for control loops.  On the system of :func:`~.andes_case.load_andes_simulation`
    (:func:`andes_stepper`).

    Parameters
    ----------
    system : andes.system.System
        Set up, power flow solved, ``TDS.init()`` done.
    name : str
        The case's name, for messages.
    """

    def __init__(self, system, name: str) -> None:
        self.system = system
        self.name = name
        self.tstep = float(system.TDS.config.tstep)

    @property
    def names(self) -> tuple:
        """ANDES's names of (x, y): the states, then the algebraic variables (:meth:`values`' order)."""
        return (*self.system.dae.x_name, *self.system.dae.y_name)

    def values(self) -> np.ndarray:
        """The DAE's (x, y) now (a copy)."""
        return np.concatenate([np.asarray(self.system.dae.x, dtype=float), np.asarray(self.system.dae.y, dtype=float)])

    def variable(self, model: str, idx, name: str) -> int:
        """Position in :meth:`values` of variable ``name`` of device ``idx`` of ``model`` (e.g. an exciter's
        ``vout``, a bus's ``v``).

        Parameters
        ----------
        model : str
        idx : object
        name : str
        """
        mdl = self.system.models[model]
        a = int(np.asarray(getattr(mdl, name).a)[mdl.idx2uid(idx)])
        return a if name in mdl.states else self.system.dae.n + a

    def parameter(self, model: str, idx, name: str) -> float:
        """The value of a device's parameter or constant (e.g. ``vref0``).

        Parameters
        ----------
        model : str
        idx : object
        name : str
        """
        par, uid = _param(self.system, model, idx, name)
        return float(par.v[uid])

    def set_parameter(self, model: str, idx, name: str, value: float) -> None:
        """Set a device's parameter or constant for the steps that follow (as :func:`~.andes_case.parameter_columns` does).

        Parameters
        ----------
        model : str
        idx : object
        name : str
        value : float
        """
        par, uid = _param(self.system, model, idx, name)
        par.v[uid] = float(value)

    def advance(self, t: float) -> bool:
        """Integrate to time ``t`` (resuming from the present time); False when ANDES gives up.

        Parameters
        ----------
        t : float
            The end time (s), after the present one.
        """
        tds = self.system.TDS
        now, t = float(self.system.dae.t), float(t)
        # n equal steps, a hair longer than the interval's n-th part, so that ANDES's last step is clipped to end
        # exactly at t (ANDES's own t + tstep can fall an ulp short of tf and leave a step ANDES cannot take)
        n = max(1, math.ceil((t - now) / self.tstep - 1e-9))
        tds.config.tf, tds.config.tstep = t, (t - now) / n * (1 + 1e-9)
        log = logging.getLogger("andes")
        level = log.level
        log.setLevel(logging.CRITICAL)  # a failure is reported by :attr:`message`, not by ANDES's log
        try:
            ok = tds.run(no_summary=True)
        finally:
            log.setLevel(level)
        return bool(ok) and not tds.busted and abs(float(self.system.dae.t) - t) <= 1e-9 * max(1.0, t)

    def restart(self) -> None:
        """Back to t = 0 at the operating point, the events re-armed and every setpoint restored (ANDES's
        ``TDS.reinit``: the post-initialization snapshot of x, y, the devices' status, parameters and constants)."""
        with _quiet():
            self.system.TDS.reinit()

    @property
    def message(self) -> str:
        """Why the last :meth:`advance` failed (ANDES's message)."""
        return str(self.system.TDS.err_msg or "ANDES stopped before the end time")


def andes_stepper(case, *, faults: Sequence = (), steps: Sequence = (), dyr=None, tstep: float = 0.01) -> AndesStepper:
    """:func:`~.andes_case.load_andes_simulation` of the case with its events, as an :class:`AndesStepper`.

    Parameters
    ----------
    case : path-like or AndesCase
    faults : sequence of AndesFault
    steps : sequence of SetpointStep
    dyr : path-like, optional
    tstep : float
        ANDES's integration step (s).

    Returns
    -------
    AndesStepper
    """
    ss = load_andes_simulation(case, faults=faults, steps=steps, dyr=dyr, tstep=tstep)
    return AndesStepper(ss, Path(str(ss.files.case)).stem)


@dataclass(frozen=True)
class AndesFault:
    """A three-phase fault at a bus: a shunt 1/(rf + j·xf) from ``t_fault`` to ``t_clear`` (ANDES's ``Fault``).

    Attributes
    ----------
    bus : object
        The bus idx (the bus number of a PSS/E case).
    t_fault, t_clear : float
        Seconds.
    xf, rf : float
        The shunt's reactance and resistance (p.u. on the system base; ANDES's default xf = 1e-4).
    """

    bus: object
    t_fault: float
    t_clear: float
    xf: float = 1e-4
    rf: float = 0.0


@dataclass(frozen=True)
class SetpointStep:
    """A step of a device's setpoint at time ``t`` (ANDES's ``Alter``, method ``+``): e.g. ΔP_m of a machine
    through its governor's ``pref0`` (d of the split).

    Attributes
    ----------
    model : str
    idx : object
    name : str
        The parameter or constant (``pref0``, ``tm0``).
    amount : float
        Added at ``t`` (p.u.).
    t : float
        Seconds.
    """

    model: str
    idx: object
    name: str
    amount: float
    t: float


@dataclass(frozen=True)
class CosimMap:
    """What the co-simulation reads and drives, as names and numbers (it pickles; no ANDES object).

    Attributes
    ----------
    variables : tuple of str
        ANDES names of the variables read (states and algebraic variables).
    reference : numpy.ndarray
        Their values at the operating point of the split.
    matrix : numpy.ndarray
        m = matrix @ (values − reference), m = (y, w, v) in the order of G's signals.
    dims : tuple of int
        (n_y, n_w, n_v).
    u, d : tuple
        (model, idx, parameter) of the setpoints u and d (d may be None).
    machines : tuple of tuple
        Per machine of the case: (model, idx, bus idx, exciter (model, idx) or None).
    controlled : int
        Index in ``machines`` of G's machine.
    """

    variables: tuple
    reference: np.ndarray
    matrix: np.ndarray
    dims: tuple
    u: tuple
    d: tuple | None
    machines: tuple
    controlled: int


def _read_variables(split: AndesSplit) -> tuple[list[str], list[str]]:
    """ANDES names of the environment variables G's equations read (v), found as :func:`~.split_jacobians` finds
    them: the columns outside G's devices of G's rows."""
    grid = split.grid
    xg = np.asarray(split.subsystem_states)
    devs = set(split.machine.devices) | {grid.x_owner[i] for i in xg}
    yg = np.array([i for i, o in enumerate(grid.y_owner) if o in devs], dtype=int)
    rows_x, rows_y = np.zeros(grid.n_states, bool), np.zeros(len(grid.y_names), bool)
    rows_x[xg], rows_y[yg] = True, True
    dep_x = (np.abs(grid.fx[xg]).sum(0) + np.abs(grid.gx[yg]).sum(0)) > 0
    dep_y = (np.abs(grid.fy[xg]).sum(0) + np.abs(grid.gy[yg]).sum(0)) > 0
    return ([grid.x_names[i] for i in np.flatnonzero(dep_x & ~rows_x)],
            [grid.y_names[i] for i in np.flatnonzero(dep_y & ~rows_y)])  # fmt: skip


def measurement_map(split: AndesSplit) -> CosimMap:
    """The measurement m = (y, w, v) of the split as a linear map of ANDES's variables (module docstring).

    Parameters
    ----------
    split : AndesSplit
        From :func:`~retrofit_control.model.power.andes_case.split_andes_generator`.

    Returns
    -------
    CosimMap

    Raises
    ------
    DataError
        The variables G reads are not the split's v (their number differs).
    """
    grid, G = split.grid, split.subsystem
    d = G.dims
    n = G.n
    tg = np.asarray(split.scaling[:n], dtype=float)
    xs = [grid.x_names[i] for i in split.subsystem_states]
    vx, vy = _read_variables(split)
    if len(vx) + len(vy) != d.v:
        raise DataError(f"{grid.name}: G reads {len(vx) + len(vy)} variables of the grid ({', '.join(vx + vy)}) "
                        f"but the split's v has {d.v}; the co-simulation cannot measure v")  # fmt: skip
    variables = xs + vx + vy
    M = np.zeros((d.y + d.w + d.v, len(variables)))
    iy = [split.state_names.index(s) for s in split.y_states]
    M[np.arange(d.y), iy] = 1.0
    M[d.y : d.y + d.w, :n] = np.asarray(G.Gamma, dtype=float) / tg[None, :]  # Γ in physical coordinates
    M[d.y + d.w :, n:] = np.eye(d.v)
    xi = {nm: i for i, nm in enumerate(grid.x_names)}
    yi = {nm: i for i, nm in enumerate(grid.y_names)}
    ss = grid.system
    full = np.concatenate([np.asarray(ss.dae.x, dtype=float), np.asarray(ss.dae.y, dtype=float)])
    n_x, n_y = ss.dae.n, ss.dae.m

    def position(nm):  # in (dae.x, dae.y); an algebraic variable past dae.m is a folded state
        if nm in xi:
            return int(grid.x_index[xi[nm]])
        g = int(grid.y_var_index[yi[nm]])
        return g - n_y if g >= n_y else n_x + g

    ref = full[[position(nm) for nm in variables]]
    machines = tuple((mc.model, mc.idx, mc.bus, mc.exciter) for mc in grid.machines)
    k = [i for i, mc in enumerate(grid.machines) if (mc.model, mc.idx) == (split.machine.model, split.machine.idx)][0]
    return CosimMap(variables=tuple(variables), reference=ref, matrix=M, dims=(d.y, d.w, d.v), u=split.inputs["u"],
                    d=split.inputs["d"], machines=machines, controlled=k)  # fmt: skip


@dataclass(frozen=True, eq=False)
class CoSimulation:
    """The samples of one co-simulation (:func:`cosimulate`), at t_k = k h.

    Attributes
    ----------
    t : numpy.ndarray (N,)
    omega, delta : numpy.ndarray (N, n_machines)
        Δω (p.u.) and δ (rad) of every machine of the case (``CosimMap.machines``).
    vabs : numpy.ndarray (N, n_machines)
        abs(V) of every machine's bus (p.u.).
    efd : numpy.ndarray (N, n_machines)
        E_fd: the output ``vout`` of every machine's exciter (p.u.; NaN without one).
    u_raw, u : numpy.ndarray (N,)
        The controller's command and the one applied (within ±limit), held over [t_k, t_k+1).
    state : numpy.ndarray (N, n_K)
        The controller's state x_K[k].
    measurement : numpy.ndarray (N, n_m)
        m[k] = (y, w, v).
    controlled : int
        The controlled machine's index.
    failed : str or None
        Why ANDES stopped before the end (``None``: it ran to the end).
    seconds : float
        Wall time of the loop.
    held : numpy.ndarray (N,) of bool
        The ride-through hold was active over [t_k, t_k+1) (all False without ride-through).
    """

    t: np.ndarray
    omega: np.ndarray
    delta: np.ndarray
    vabs: np.ndarray
    efd: np.ndarray
    u_raw: np.ndarray
    u: np.ndarray
    state: np.ndarray
    measurement: np.ndarray
    controlled: int
    failed: str | None
    seconds: float
    held: np.ndarray | None = None


def _positions(stepper, cmap: CosimMap) -> tuple[np.ndarray, np.ndarray]:
    """Positions in the stepper's (x, y) of the measured variables and of every machine's ω, δ, V and E_fd."""
    names = {nm: i for i, nm in enumerate(stepper.names)}
    missing = [nm for nm in cmap.variables if nm not in names]
    if missing:
        raise DataError(f"{stepper.name}: the simulated case has no variable {', '.join(missing)}; load the same case")
    rec = []
    for model, idx, bus, exc in cmap.machines:
        rec += [stepper.variable(model, idx, "omega"), stepper.variable(model, idx, "delta"),
                stepper.variable("Bus", bus, "v"), stepper.variable(exc[0], exc[1], "vout") if exc else -1]  # fmt: skip
    return np.array([names[nm] for nm in cmap.variables], dtype=int), np.array(rec, dtype=int)


def cosimulate(stepper, cmap: CosimMap, Ad, Bd, Cd, Dd, *, h: float, t_end: float,
               limit: float = float("inf")) -> CoSimulation:  # fmt: skip
    """Run a stepped simulation with a linear discrete controller in its loop at sample time ``h`` (module docstring).

    Parameters
    ----------
    stepper : AndesStepper
        At t = 0 (:func:`~retrofit_control.model.power.andes_case.load_andes_simulation`).
    cmap : CosimMap
        From :func:`measurement_map` (of a split of the same case).
    Ad, Bd, Cd, Dd : array_like
        The discrete controller x_K[k+1] = A_d x_K + B_d m, u = C_d x_K + D_d m, m = (y, w, v).
    h : float
        The sample time (s).
    t_end : float
        The end (s), rounded to a multiple of ``h``.
    limit : float
        abs(u) ≤ limit (p.u.; ``inf``: none); the controller's state runs on unclipped.

    Returns
    -------
    CoSimulation
        As :func:`cosimulate_form` (its errors too).
    """
    return cosimulate_form(stepper, cmap, DiscreteForm.linear(Ad, Bd, Cd, Dd, limit=limit), h=h, t_end=t_end)


def cosimulate_form(stepper, cmap: CosimMap, form: DiscreteForm, *, h: float, t_end: float) -> CoSimulation:
    """Run a stepped simulation with a :class:`DiscreteForm` in its loop at sample time ``h``: the limit, the
    anti-windup channel and the ride-through hold (module docstring).

    Parameters
    ----------
    stepper : AndesStepper
        At t = 0 (:func:`~retrofit_control.model.power.andes_case.load_andes_simulation`).
    cmap : CosimMap
        From :func:`measurement_map` (of a split of the same case).
    form : DiscreteForm
        The controller (inputs m = (y, w, v), sample time ``h``).
    h : float
        The sample time (s).
    t_end : float
        The end (s), rounded to a multiple of ``h``.

    Returns
    -------
    CoSimulation
        ``state``: x̃[k]; ``u_raw``: u_c[k]; ``held``: the hold.

    Raises
    ------
    DataError
        The simulated case does not start at the split's operating point, or lacks a measured variable.
    """
    t0 = time.perf_counter()
    pos, rec = _positions(stepper, cmap)
    xy = stepper.values()
    ref = xy[pos]
    if not np.allclose(ref, cmap.reference, rtol=1e-8, atol=1e-8):
        worst = int(np.argmax(np.abs(ref - cmap.reference)))
        raise DataError(f"{stepper.name}: the simulation starts at another operating point than the split "
                        f"({cmap.variables[worst]}: {ref[worst]:.6g} against {cmap.reference[worst]:.6g})")  # fmt: skip
    p0 = stepper.parameter(*cmap.u)
    steps = int(round(t_end / h))
    nk = form.n_states
    xk = np.zeros(nk)
    vpos = rec[4 * cmap.controlled + 2]  # abs(V_k) of the controlled machine (ride-through)
    rt = form.voltage is not None
    low, release = False, -np.inf
    out: dict = {k: [] for k in ("t", "rec", "u_raw", "u", "xk", "m", "held")}
    failed = None
    for k in range(steps + 1):
        xy = stepper.values()
        m = cmap.matrix @ (xy[pos] - ref)
        held = False
        if rt:  # the RideThrough latch at the samples
            now_low = bool(xy[vpos] < form.voltage)
            if now_low:
                release = -np.inf
            elif low:
                release = k * h + float(form.hold or 0.0)
            low = now_low
            held = low or k * h < release
        ur, ua = form.sample(xk, m, held)
        out["t"].append(k * h)
        out["rec"].append(xy[rec])
        out["u_raw"].append(ur)
        out["u"].append(ua)
        out["xk"].append(xk.copy())
        out["m"].append(m)
        out["held"].append(held)
        if k == steps:
            break
        stepper.set_parameter(*cmap.u, p0 + ua)
        xk = form.update(xk, m, ua, ur)
        if not stepper.advance((k + 1) * h):
            failed = f"ANDES stopped at t = {float(stepper.system.dae.t):.4g} s: {stepper.message}"
            break
    R = np.asarray(out["rec"]).reshape(len(out["t"]), -1, 4)
    n_m = cmap.matrix.shape[0]
    return CoSimulation(
        t=np.asarray(out["t"]), omega=R[:, :, 0] - 1.0, delta=R[:, :, 1], vabs=R[:, :, 2],
        efd=np.where(rec.reshape(-1, 4)[None, :, 3] >= 0, R[:, :, 3], np.nan), u_raw=np.asarray(out["u_raw"]),
        u=np.asarray(out["u"]), state=np.asarray(out["xk"]).reshape(len(out["t"]), nk),
        measurement=np.asarray(out["m"]).reshape(-1, n_m),
        controlled=cmap.controlled, failed=failed, seconds=time.perf_counter() - t0,
        held=np.asarray(out["held"], dtype=bool),
    )  # fmt: skip


def cosimulate_andes(
    case,
    cmap: CosimMap,
    Ad,
    Bd,
    Cd,
    Dd,
    *,
    h: float,
    t_end: float,
    faults: Sequence[AndesFault] = (),
    steps: Sequence[SetpointStep] = (),
    limit: float = float("inf"),
    tstep: float | None = None,
    dyr: str | os.PathLike | None = None,
) -> CoSimulation:
    """Load an ANDES case with its events and co-simulate it with a discrete controller (:func:`cosimulate`).

    Parameters
    ----------
    case : path-like or AndesCase
        The case the split came from.
    cmap : CosimMap
        From :func:`measurement_map`.
    Ad, Bd, Cd, Dd : array_like
        The discrete controller (inputs (y, w, v), sample time ``h``).
    h : float
        Sample time (s).
    t_end : float
        End (s).
    faults : sequence of AndesFault
    steps : sequence of SetpointStep
    limit : float
        abs(u) ≤ limit (p.u.).
    tstep : float, optional
        ANDES's integration step (default ``h``).
    dyr : path-like, optional
        The ``.dyr`` of a ``.raw`` case.

    Returns
    -------
    CoSimulation
    """
    stepper = andes_stepper(case, faults=faults, steps=steps, dyr=dyr, tstep=h if tstep is None else tstep)
    return cosimulate(stepper, cmap, Ad, Bd, Cd, Dd, h=h, t_end=t_end, limit=limit)


def linear_samples(split: AndesSplit, Ad, Bd, Cd, Dd, *, h: float, t_end: float, d_step: float = 0.0,
                   t_step: float = 0.0) -> dict:  # fmt: skip
    """The linear loop at the samples: G and Ḡ of the split (eq. timepre), the discrete controller, u held
    (exact zero-order-hold transition, Franklin, Powell & Workman eq. 4.58), a step of d at ``t_step``.

    Parameters
    ----------
    split : AndesSplit
    Ad, Bd, Cd, Dd : array_like
        The discrete controller (as :func:`cosimulate`).
    h : float
        Sample time (s).
    t_end : float
        End (s).
    d_step : float
        Size of the step of d (p.u.).
    t_step : float
        Its time (s; rounded to a sample).

    Returns
    -------
    dict
        ``t``, ``z`` (Δω of the machine), ``u``, ``m`` (the measurement (y, w, v)), ``state`` (x_K).
    """
    from retrofit_control.model.interconnect import loop_matrices

    G, E = split.subsystem, split.environment
    d = G.dims
    A0 = loop_matrices(G, E)
    n0, ne = A0.shape[0], E.n_states
    Bu = np.vstack([G.B, np.zeros((ne, d.u))])
    Bw = np.vstack([G.W, np.zeros((ne, G.W.shape[1]))])
    M = np.hstack([np.vstack([G.C, G.Gamma, E.D @ G.Gamma]), np.vstack([np.zeros((d.y + d.w, ne)), E.C])])
    Cz = np.hstack([G.S, np.zeros((G.S.shape[0], ne))])
    big = np.zeros((n0 + 2, n0 + 2))
    big[:n0, :n0], big[:n0, n0], big[:n0, n0 + 1] = A0, Bu[:, 0], Bw[:, 0]
    F = sla.expm(big * h)
    Phi, Gu, Gd = F[:n0, :n0], F[:n0, n0], F[:n0, n0 + 1]
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (Ad, Bd, Cd, Dd))
    x, xk = np.zeros(n0), np.zeros(Ad.shape[0])
    steps, k0 = int(round(t_end / h)), int(round(t_step / h))
    out: dict = {"t": [], "z": [], "u": [], "m": [], "state": []}
    for k in range(steps + 1):
        m = M @ x
        u = float((Cd @ xk + Dd @ m)[0])
        for key, val in (("t", k * h), ("z", float((Cz @ x)[0])), ("u", u), ("m", m), ("state", xk.copy())):
            out[key].append(val)
        x = Phi @ x + Gu * u + Gd * (d_step if k >= k0 else 0.0)
        xk = Ad @ xk + Bd @ m
    return {key: np.asarray(val) for key, val in out.items()}


__all__ = [
    "AndesFault",
    "AndesStepper",
    "andes_stepper",
    "CoSimulation",
    "CosimMap",
    "DiscreteForm",
    "SetpointStep",
    "cosimulate",
    "cosimulate_andes",
    "cosimulate_form",
    "linear_samples",
    "measurement_map",
    "tustin_form",
]
