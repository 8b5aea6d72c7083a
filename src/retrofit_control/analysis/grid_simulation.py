"""Nonlinear validation on the grid DAE: faults cleared by tripping a line and the machine's own ΔP_m steps
and ramps, with a retrofit controller on one generator, linear or behind its limit with ride-through and
anti-windup.

The DAE of :mod:`retrofit_control.model.power.dynamics` is integrated as an ODE in the machine states: at
every evaluation the network 0 = g(x, V) is solved for V (the machine current is affine in V for fixed
δ, E, so this is one real linear solve, :meth:`~retrofit_control.model.power.dynamics.PowerSystem.network_voltages`).
The controller (inputs ordered y, w, v, e.g. ``controller.npz`` of ``retrofit design`` on the exported case
of generator k) reads y = x_k − x_k*, w = (δ_k − δ_k*, E_k − E_k*) and v, and drives u_avr of generator k.

**The interface measurement v** (polar by default, or the exported case's rectangular V_k − V_k*) and the
scenarios and the response are in :mod:`retrofit_control.analysis.grid_scenarios`.

**The controller.**  Either a linear :class:`~retrofit_control.linalg.lti.LTI` u = K(y, w, v), optionally
clipped to ``abs(u) ≤ u_limit`` with its state running on (no anti-windup), or a
:class:`~retrofit_control.synthesis.antiwindup.SaturatedRetrofitController` (its own limit, anti-windup and
ride-through): x_c' = F x_c + G_m m + G_δ (u − u_c), u_c = H x_c + J m, u = 0 during a hold, else
clip(u_c, ±ū).  Both run in this one form (an LTI is F = A, G_m = B, G_δ = 0, H = C, J = D), with x_c
integrated together with the machines.  Between switches it is linear, so the analytic Jacobian is exact:
u depends on the state only where it is not clipped and not held.

**Ride-through hold** (a latch managed per segment, by events).  While abs(V_k) < ``voltage`` the command is
held at 0; when abs(V_k) recovers the hold lasts ``hold`` seconds more.  Each segment is integrated in
sub-intervals of constant hold: at the segment start abs(V_k) is compared with the threshold (the network
jumps there), then a terminal event on abs(V_k) − voltage ends the sub-interval — rising while held low
(the release time is set to the event time + ``hold``), falling while free or in the after-hold (the
hold starts again, the release time is cleared) — and the after-hold ends at the release time.  So the
hold is a function of the trajectory, not of a fixed schedule, and u is piecewise smooth with its jumps
at sub-interval ends, where BDF restarts.

**Scenarios.**  :class:`FaultScenario`: a shunt admittance ``1/fault_impedance`` at the fault bus from
``t_fault`` to ``t_clear``; at ``t_clear`` the branch ``trip`` is removed and stays out (d = 0: a
grid-side event).  :class:`MechanicalPowerScenario`: the machine's own disturbance ΔP_m,k (d of the
exported case), a step or a ramp.  Each segment is integrated by SciPy's BDF with the analytic Jacobian
(machine Jacobians, network eliminated, controller coupling).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from retrofit_control.analysis.grid_scenarios import (
    INTERFACES,
    FaultResponse,
    FaultScenario,
    MechanicalPowerScenario,
    interface_measurement,
    measurement_matrix,
)
from retrofit_control.errors import NumericalError, ParameterError, ShapeError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.dynamics import PowerSystem, machine_terms
from retrofit_control.model.power.linearize import MACHINE_STATES, jacobians
from retrofit_control.model.power.network import admittance_matrix
from retrofit_control.synthesis.antiwindup import RideThrough, SaturatedRetrofitController


class _Budget(Exception):
    """Raised inside the right-hand side when the evaluation budget is spent."""


# ------------------------------------------------------------------------------------------ the controller
@dataclass(frozen=True, eq=False)
class _Form:
    """x_c' = F x_c + G_m m + G_δ (u − u_c), u_c = H x_c + J m, u = hold ? 0 : clip(u_c, ±limit)."""

    F: np.ndarray
    G_m: np.ndarray
    G_delta: np.ndarray
    H: np.ndarray
    J: np.ndarray
    limit: float
    ride_through: RideThrough | None

    @property
    def n(self) -> int:
        return self.F.shape[0]


def _controller_form(controller, u_limit) -> _Form | None:
    if controller is None:
        return None
    if isinstance(controller, SaturatedRetrofitController):
        if u_limit is not None:
            raise ParameterError(
                "u_limit is for a linear controller; a SaturatedRetrofitController carries its own limit "
                f"({controller.limit.tolist()}): leave u_limit out"
            )
        if controller.n_outputs != 1:
            raise ShapeError(f"the controller has {controller.n_outputs} outputs; u_avr of one machine is 1")
        return _Form(controller.F, controller.G_m, controller.G_delta, controller.H, controller.J,
                     float(controller.limit[0]), controller.ride_through)  # fmt: skip
    if isinstance(controller, LTI):
        lim = float("inf") if u_limit is None else float(u_limit)
        if not lim > 0:
            raise ParameterError(f"u_limit = {u_limit!r} must be > 0 (None: unlimited)")
        K = controller
        return _Form(K.A, K.B, np.zeros((K.n_states, K.n_outputs)), K.C, K.D, lim, None)
    raise ShapeError(
        f"controller must be an LTI or a SaturatedRetrofitController (rc.saturated_controller), got "
        f"{type(controller).__name__}"
    )


@blas_pinned
def simulate_segments(
    system: PowerSystem,
    segments: Sequence[tuple],
    *,
    controller: LTI | SaturatedRetrofitController | None = None,
    generator: int | None = None,
    y_states: Sequence[str] | None = None,
    x_start: np.ndarray | None = None,
    u_limit: float | None = None,
    interface: str = "polar",
    dt: float = 0.02,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_evaluations: int | None = None,
) -> FaultResponse:
    """Integrate the nonlinear grid over consecutive segments, each with its own network matrix.

    Parameters
    ----------
    system : PowerSystem
        The operating point: the controller acts on deviations from its equilibrium.
    segments : sequence of (t_start, t_end, Y_net) or (t_start, t_end, Y_net, delta_pm)
        Consecutive time intervals (the first starting at 0), the network matrix (loads folded in) during
        each and optionally ΔP_m during it, a callable t → (n_gen,) array (``None``: 0); a segment whose
        matrix ``is system.Y_net``, without ΔP_m, and that starts at the equilibrium is not integrated.
    controller : LTI or SaturatedRetrofitController, optional
        u = K(y, w, v) on machine ``generator``: linear (clipped by ``u_limit``) or with its own limit,
        ride-through and anti-windup (:func:`~retrofit_control.synthesis.antiwindup.saturated_controller`).
    generator : int, optional
        Machine index of the controller (required with ``controller``).
    y_states : sequence of str, optional
        What the controller's y measures (default all the machine's states, as an exported case).
    x_start : numpy.ndarray, optional
        Initial machine state (default the equilibrium); the controller starts at rest.
    u_limit : float, optional
        Limit abs(u_avr) ≤ u_limit on a linear controller's output (``None``: linear); its state runs on as
        if unlimited (no anti-windup).  Not with a SaturatedRetrofitController (it has its own).
    interface : str
        ``"polar"`` (default: rotation-invariant, module docstring) or ``"rectangular"`` (V_k − V_k*).
    dt : float
        Output sample time.
    rtol, atol : float
        Tolerances of the BDF integration.
    max_evaluations : int, optional
        Give up (``NumericalError``) after this many right-hand-side evaluations (``None``: no budget).

    Returns
    -------
    FaultResponse

    Raises
    ------
    ShapeError
        The controller's sizes do not fit the machine, or no generator index with a controller.
    ParameterError
        Unknown ``interface``, a bad ``u_limit``, or ``u_limit`` with a saturated controller.
    NumericalError
        The integration failed (e.g. the grid lost synchronism and the network became singular).
    """
    ps = system
    grid, g, L = ps.grid, ps.generators, ps.layout
    n, ng = L.n, len(g)
    if interface not in INTERFACES:
        raise ParameterError(f"interface = {interface!r} is unknown; use one of {', '.join(map(repr, INTERFACES))}")
    C = _controller_form(controller, u_limit)
    nk = 0
    k = -1
    if C is not None:
        if generator is None:
            raise ShapeError("a controller needs the generator index")
        k = int(generator)
        names = MACHINE_STATES[: L.machine_states(k).size]
        ys = tuple(names) if y_states is None else tuple(y_states)
        Mx = measurement_matrix(ps, k, ys)
        if C.G_m.shape[1] != Mx.shape[0] or C.H.shape[0] != 1:
            raise ShapeError(
                f"controller maps {C.G_m.shape[1]} inputs to {C.H.shape[0]} outputs; generator "
                f"{grid.generator_bus_number(k)} needs (y, w, v) of size {len(ys)} + 2 + 2 → u of size 1"
            )
        nk = C.n
        bk = int(g.bus[k])
        i_delta = int(L.delta[k])
    x_ref, V_ref = ps.x0, ps.V0
    count = [0]
    rt = C.ride_through if C is not None else None

    def measure(x, V):
        """m = (y, w, v) and ∂v/∂(V_r, V_i) at bus k."""
        m = Mx @ (x - x_ref)
        v, dv = interface_measurement(V[bk], x[i_delta], V_ref[bk], x_ref[i_delta], interface)
        m[-2:] = v
        return m, dv

    def control(x, V, xk, held):
        """(u, u_c, m, dv, clipped)."""
        m, dv = measure(x, V)
        u_c = float((C.H @ xk + C.J @ m)[0])
        if held:
            return 0.0, u_c, m, dv, True
        if abs(u_c) > C.limit:
            return float(np.copysign(C.limit, u_c)), u_c, m, dv, True
        return u_c, u_c, m, dv, False

    def make_rhs(Y, pm, held):
        def rhs(t, z):
            count[0] += 1
            if max_evaluations is not None and count[0] > max_evaluations:
                raise _Budget(t)
            x, xk = z[:n], z[n:]
            V = ps.network_voltages(x, Y)
            Pm = ps.Pm if pm is None else ps.Pm + pm(t)
            if C is None:
                return ps.rhs(x, V, None, Pm)
            u, u_c, m, _, _ = control(x, V, xk, held)
            uvec = np.zeros(ng)
            uvec[k] = u
            dx = ps.rhs(x, V, uvec, Pm)
            dxk = C.F @ xk + C.G_m @ m + C.G_delta[:, 0] * (u - u_c)
            return np.concatenate([dx, dxk])

        return rhs

    def make_jac(Y, held):
        sys_y = ps if Y is ps.Y_net else dataclasses.replace(ps, Y_net=Y)

        def jac(t, z):
            x = z[:n]
            V = ps.network_voltages(x, Y)
            J = jacobians(sys_y, x, V)
            dV = -np.linalg.solve(J.g_V, J.g_x)
            Jxx = J.f_x + J.f_V @ dV
            if C is None:
                return Jxx
            _, _, _, dv, clipped = control(x, V, z[n:], held)
            dm = Mx.copy()
            dm[-2:] += dv @ dV[2 * bk : 2 * bk + 2]  # ∂v/∂x through the network
            fu = J.f_u[:, k : k + 1]
            if clipped:  # u constant in the state; the dead-zone term −G_δ u_c remains
                top = np.hstack([Jxx, np.zeros((n, nk))])
                bot = np.hstack([(C.G_m - C.G_delta @ C.J) @ dm, C.F - C.G_delta @ C.H])
            else:
                top = np.hstack([Jxx + fu @ C.J @ dm, fu @ C.H])
                bot = np.hstack([C.G_m @ dm, C.F])
            return np.vstack([top, bot])

        return jac

    def vk_abs(z, Y):
        return float(abs(ps.network_voltages(z[:n], Y)[bk]))

    t_end = float(segments[-1][1])
    t_grid = np.arange(0.0, t_end + dt / 2, dt)
    t_all, z_all, Ys, held_all, pm_all = [], [], [], [], []
    x0 = x_ref if x_start is None else np.asarray(x_start, dtype=float)
    z = np.concatenate([x0, np.zeros(nk)])
    at_rest = x_start is None
    release = -np.inf  # end of the after-hold (ride-through latch)
    low = False
    for i, seg in enumerate(segments):
        a, b, Y = float(seg[0]), float(seg[1]), seg[2]
        pm = seg[3] if len(seg) > 3 else None
        last = i == len(segments) - 1
        te = t_grid[(t_grid >= a) & ((t_grid <= b) if last else (t_grid < b))]
        if at_rest and Y is ps.Y_net and pm is None:  # nothing happens until the network or P_m changes
            t_all.append(te)
            z_all.append(np.tile(z, (te.size, 1)))
            Ys += [Y] * te.size
            held_all += [False] * te.size
            pm_all += [pm] * te.size
            continue
        at_rest = False
        if rt is not None:  # the network jumps at a segment start: compare abs(V_k) with the threshold again
            now_low = vk_abs(z, Y) < rt.voltage
            if low and not now_low:
                release = a + rt.hold
            elif now_low:
                release = -np.inf
            low = now_low
        t0 = a
        remaining = te
        switches = 0
        while True:
            held = rt is not None and (low or t0 < release)
            stop = b if not (rt is not None and not low and t0 < release) else min(b, release)
            events = None
            if rt is not None:

                def ev(t, zz, _Y=Y):
                    return vk_abs(zz, _Y) - rt.voltage

                ev.terminal = True
                ev.direction = 1.0 if low else -1.0
                events = [ev]
            t_eval = remaining[remaining <= stop]
            if stop < b or t_eval.size == 0 or t_eval[-1] < stop:
                t_eval = np.append(t_eval, stop)
            try:
                sol = solve_ivp(make_rhs(Y, pm, held), (t0, stop), z, method="BDF", t_eval=t_eval,
                                jac=make_jac(Y, held), rtol=rtol, atol=atol, events=events)  # fmt: skip
            except _Budget as exc:
                raise NumericalError(
                    f"the grid simulation gave up at t = {exc.args[0]:.3f} s after {max_evaluations} right-hand-side "
                    "evaluations (ever smaller steps: the loop is far outside the linear range or losing synchronism)"
                ) from None
            if sol.status == -1:
                raise NumericalError(f"the grid simulation failed at t = {np.append(t0, sol.t)[-1]:.3f} s: "
                                     f"{sol.message}")  # fmt: skip
            sol_t = np.asarray(sol.t, dtype=float)  # a list when no sample was reached before an event
            sol_y = np.asarray(sol.y, dtype=float).reshape(z.size, sol_t.size)
            took = np.isin(sol_t, remaining)
            ts, zs = sol_t[took], sol_y[:, took].T
            t_all.append(ts)
            z_all.append(zs)
            Ys += [Y] * ts.size
            held_all += [held] * ts.size
            pm_all += [pm] * ts.size
            remaining = remaining[remaining > (sol_t[-1] if sol_t.size else t0)]
            if sol.status == 1 and sol.t_events[0].size:  # the voltage crossed the threshold
                switches += 1
                if switches > 10_000:
                    raise NumericalError(f"the ride-through hold switched more than 10000 times by t = {t0:.3f} s")
                t0 = float(sol.t_events[0][0])
                z = sol.y_events[0][0]
                if low:
                    low, release = False, t0 + rt.hold
                else:
                    low, release = True, -np.inf
                continue
            z = sol.y[:, -1]
            t0 = stop
            if stop >= b:
                break
    t = np.concatenate(t_all)
    Z = np.vstack(z_all)
    X = Z[:, :n]
    N = t.size
    vabs, efd, dpm = np.empty((N, ng)), np.empty((N, ng)), np.zeros((N, ng))
    u, u_raw = np.zeros(N), np.zeros(N)
    for i in range(N):
        V = ps.network_voltages(X[i], Ys[i])
        vabs[i] = np.abs(V[g.bus])
        efd[i] = machine_terms(g, X[i, L.delta], X[i, L.E], V[g.bus])["Efd"]
        if pm_all[i] is not None:
            dpm[i] = pm_all[i](t[i])
        if C is not None:
            u[i], u_raw[i] = control(X[i], V, Z[i, n:], held_all[i])[:2]
    return FaultResponse(t=t, omega=X[:, L.omega], delta=X[:, L.delta], vabs=vabs, u=u,
                         controlled=generator if C is not None else None, evaluations=count[0], u_raw=u_raw,
                         held=np.array(held_all, dtype=bool), efd=efd, delta_pm=dpm, interface=interface,
                         limit=C.limit if C is not None else float("inf"))  # fmt: skip


def simulate_fault(
    system: PowerSystem,
    scenario: FaultScenario,
    *,
    controller: LTI | SaturatedRetrofitController | None = None,
    generator: int | None = None,
    y_states: Sequence[str] | None = None,
    u_limit: float | None = None,
    interface: str = "polar",
    dt: float = 0.02,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_evaluations: int | None = None,
) -> FaultResponse:
    """Integrate the nonlinear grid through the fault scenario (module docstring).

    Parameters
    ----------
    system : PowerSystem
        The pre-fault operating point (the start is its equilibrium).
    scenario : FaultScenario
    controller, generator, y_states, u_limit, interface, dt, rtol, atol, max_evaluations
        As :func:`simulate_segments`.

    Returns
    -------
    FaultResponse

    Raises
    ------
    ShapeError
        Fault bus or branch out of range, times out of order, or a controller that does not fit.
    NumericalError
        The integration failed.
    """
    ps = system
    grid = ps.grid
    if not (0 <= scenario.bus < grid.n_buses and 0 <= scenario.trip < grid.n_branches):
        raise ShapeError(f"fault bus {scenario.bus} or tripped branch {scenario.trip} out of range")
    if not 0 < scenario.t_fault < scenario.t_clear < scenario.t_end:
        raise ShapeError("need 0 < t_fault < t_clear < t_end")
    Y_fault = ps.Y_net.copy()
    Y_fault[scenario.bus, scenario.bus] += 1.0 / scenario.fault_impedance
    Y_post = admittance_matrix(grid.without_branches([scenario.trip])) - np.diag(ps.Y_load)
    segments = [(0.0, scenario.t_fault, ps.Y_net), (scenario.t_fault, scenario.t_clear, Y_fault),
                (scenario.t_clear, scenario.t_end, Y_post)]  # fmt: skip
    return simulate_segments(ps, segments, controller=controller, generator=generator, y_states=y_states,
                             u_limit=u_limit, interface=interface, dt=dt, rtol=rtol, atol=atol,
                             max_evaluations=max_evaluations)  # fmt: skip


def simulate_disturbance(
    system: PowerSystem,
    scenario: MechanicalPowerScenario,
    *,
    controller: LTI | SaturatedRetrofitController | None = None,
    generator: int | None = None,
    y_states: Sequence[str] | None = None,
    u_limit: float | None = None,
    interface: str = "polar",
    dt: float = 0.02,
    rtol: float = 1e-6,
    atol: float = 1e-8,
    max_evaluations: int | None = None,
) -> FaultResponse:
    """Integrate the nonlinear grid through a ΔP_m step or ramp at one machine (module docstring).

    The machine's own disturbance d = ΔP_m,k of the exported case (eq. timesys): the event a retrofit
    controller is designed against (‖T_zd‖∞), where a grid-side fault (d = 0) only tests that it does no harm.

    Parameters
    ----------
    system : PowerSystem
        The operating point (the start is its equilibrium).
    scenario : MechanicalPowerScenario
    controller, generator, y_states, u_limit, interface, dt, rtol, atol, max_evaluations
        As :func:`simulate_segments` (``generator`` defaults to the scenario's machine).

    Returns
    -------
    FaultResponse
        With ``delta_pm`` the applied ΔP_m.

    Raises
    ------
    ShapeError
        Machine out of range, times out of order, or a controller that does not fit.
    NumericalError
        The integration failed.
    """
    ps = system
    ng = ps.grid.n_generators
    sc = scenario
    if not 0 <= int(sc.generator) < ng:
        raise ShapeError(f"machine index {sc.generator} out of range 0..{ng - 1}")
    if not (np.isfinite(sc.size) and np.isfinite(sc.ramp) and sc.ramp >= 0 and 0 < sc.t_start
            and sc.t_start + sc.ramp < sc.t_end):  # fmt: skip
        raise ShapeError("need a finite size, ramp ≥ 0 and 0 < t_start < t_start + ramp < t_end")
    e = np.zeros(ng)
    e[int(sc.generator)] = 1.0

    def pm(t: float) -> np.ndarray:
        return sc.delta_pm(t) * e

    segments: list[tuple] = [(0.0, sc.t_start, ps.Y_net)]
    if sc.ramp > 0:
        segments.append((sc.t_start, sc.t_start + sc.ramp, ps.Y_net, pm))
    segments.append((sc.t_start + sc.ramp, sc.t_end, ps.Y_net, pm))
    gen = int(sc.generator) if generator is None else generator
    return simulate_segments(ps, segments, controller=controller, generator=gen if controller is not None else None,
                             y_states=y_states, u_limit=u_limit, interface=interface, dt=dt, rtol=rtol,
                             atol=atol, max_evaluations=max_evaluations)  # fmt: skip


__all__ = [
    "INTERFACES",
    "FaultResponse",
    "FaultScenario",
    "MechanicalPowerScenario",
    "interface_measurement",
    "simulate_disturbance",
    "simulate_fault",
    "simulate_segments",
]
