"""Nonlinear validation on the grid DAE: a three-phase fault cleared by tripping a line, with a linear
controller on one generator acting on deviations from the equilibrium.

The DAE of :mod:`retrofit_control.model.power.dynamics` is integrated as an ODE in the machine states: at
every evaluation the network 0 = g(x, V) is solved for V (the machine current is affine in V for fixed
δ, E, so this is one real linear solve, :meth:`~retrofit_control.model.power.dynamics.PowerSystem.network_voltages`).
The controller u = K(y, w, v) (inputs ordered y, w, v, e.g. ``controller.npz`` of ``retrofit design`` on
the exported case of generator k) reads the deviations y = x_k − x_k*, w = (δ_k − δ_k*, E_k − E_k*),
v = V_k − V_k* (physical units, as the exported case's y, w, v) and drives u_avr of generator k.

The fault is a shunt admittance ``1/fault_impedance`` at the fault bus from ``t_fault`` to ``t_clear``;
at ``t_clear`` the branch ``trip`` is removed and stays out.  Each segment is integrated by SciPy's BDF
with the analytic Jacobian (machine Jacobians, network eliminated, controller coupling).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from retrofit_control.errors import NumericalError, ShapeError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.linearize import MACHINE_STATES, jacobians
from retrofit_control.model.power.network import admittance_matrix


@dataclass(frozen=True)
class FaultScenario:
    """A three-phase fault at a bus, cleared by tripping a branch.

    Attributes
    ----------
    bus : int
        Fault bus (index).
    trip : int
        Branch (index) removed at clearing.
    t_fault, t_clear, t_end : float
        Seconds.
    fault_impedance : complex
        Impedance of the fault to ground (per unit).
    """

    bus: int
    trip: int
    t_fault: float = 1.0
    t_clear: float = 1.07
    t_end: float = 20.0
    fault_impedance: complex = 1e-4j


@dataclass(frozen=True, eq=False)
class FaultResponse:
    """The simulated trajectories.

    Attributes
    ----------
    t : numpy.ndarray (N,)
    omega : numpy.ndarray (N, n_gen)
        Δω of every machine (per unit).
    delta : numpy.ndarray (N, n_gen)
        δ of every machine (rad).
    vabs : numpy.ndarray (N, n_gen)
        Terminal voltage magnitudes.
    u : numpy.ndarray (N,)
        The controller's output u_avr (zeros without controller).
    controlled : int or None
        Index of the controlled machine.
    evaluations : int
        Right-hand-side evaluations.
    """

    t: np.ndarray
    omega: np.ndarray
    delta: np.ndarray
    vabs: np.ndarray
    u: np.ndarray
    controlled: int | None
    evaluations: int


def _measurement(ps: PowerSystem, k: int, y_states: Sequence[str]):
    """Selection matrices: (y, w) from x and v from V (interleaved), physical deviations."""
    L = ps.layout
    sk = L.machine_states(k)
    names = list(MACHINE_STATES[: sk.size]) if ps.generators.has_pss[k] else list(MACHINE_STATES[:4])
    rows = [sk[names.index(s)] for s in y_states] + [sk[names.index("delta")], sk[names.index("E")]]
    Mx = np.zeros((len(rows) + 2, L.n))
    Mx[np.arange(len(rows)), rows] = 1.0
    b = int(ps.generators.bus[k])
    MV = np.zeros((len(rows) + 2, 2 * ps.grid.n_buses))
    MV[len(rows), 2 * b] = 1.0
    MV[len(rows) + 1, 2 * b + 1] = 1.0
    return Mx, MV


@blas_pinned
def simulate_segments(
    system: PowerSystem,
    segments: Sequence[tuple[float, float, np.ndarray]],
    *,
    controller: LTI | None = None,
    generator: int | None = None,
    y_states: Sequence[str] | None = None,
    x_start: np.ndarray | None = None,
    u_limit: float | None = None,
    dt: float = 0.02,
    rtol: float = 1e-6,
    atol: float = 1e-8,
) -> FaultResponse:
    """Integrate the nonlinear grid over consecutive segments, each with its own network matrix.

    Parameters
    ----------
    system : PowerSystem
        The operating point: the controller acts on deviations from its equilibrium.
    segments : sequence of (t_start, t_end, Y_net)
        Consecutive time intervals (the first starting at 0) and the network matrix (loads folded in)
        during each; a segment whose matrix ``is system.Y_net`` and that starts at the equilibrium is
        not integrated.
    controller : LTI, optional
        u = K(y, w, v) on machine ``generator``.
    generator : int, optional
        Machine index of the controller (required with ``controller``).
    y_states : sequence of str, optional
        What the controller's y measures (default all the machine's states, as an exported case).
    x_start : numpy.ndarray, optional
        Initial machine state (default the equilibrium); the controller starts at rest.
    u_limit : float, optional
        Limit abs(u_avr) ≤ u_limit on the controller's output (a PSS-like output limiter; ``None``: linear).
        The controller's state runs on as if unlimited (no anti-windup).
    dt : float
        Output sample time.
    rtol, atol : float
        Tolerances of the BDF integration.

    Returns
    -------
    FaultResponse

    Raises
    ------
    ShapeError
        The controller's sizes do not fit the machine, or no generator index with a controller.
    NumericalError
        The integration failed (e.g. the grid lost synchronism and the network became singular).
    """
    ps = system
    grid, g, L = ps.grid, ps.generators, ps.layout
    n, nb = L.n, grid.n_buses
    K = controller
    nk = 0
    if K is not None:
        if generator is None:
            raise ShapeError("a controller needs the generator index")
        k = int(generator)
        names = MACHINE_STATES[: L.machine_states(k).size]
        ys = tuple(names) if y_states is None else tuple(y_states)
        Mx, MV = _measurement(ps, k, ys)
        if K.n_inputs != Mx.shape[0] or K.n_outputs != 1:
            raise ShapeError(
                f"controller maps {K.n_inputs} inputs to {K.n_outputs} outputs; generator {grid.generator_bus_number(k)} "
                f"needs (y, w, v) of size {len(ys)} + 2 + 2 → u of size 1"
            )
        nk = K.n_states
    x_ref, V_ref = ps.x0, ps.V0
    vr_ref = np.empty(2 * nb)
    vr_ref[0::2], vr_ref[1::2] = V_ref.real, V_ref.imag
    count = [0]

    def controller_out(x, V, xk):
        if K is None:
            return 0.0, None
        vr = np.empty(2 * nb)
        vr[0::2], vr[1::2] = V.real, V.imag
        m = Mx @ (x - x_ref) + MV @ (vr - vr_ref)
        u_raw = float((K.C @ xk + K.D @ m)[0])
        if u_limit is not None:
            u_raw = min(max(u_raw, -u_limit), u_limit)
        return u_raw, m

    def make_rhs(Y):
        def rhs(t, z):
            count[0] += 1
            x, xk = z[:n], z[n:]
            V = ps.network_voltages(x, Y)
            u_val, m = controller_out(x, V, xk)
            uvec = np.zeros(len(g))
            if K is not None:
                uvec[generator] = u_val
            dx = ps.rhs(x, V, uvec)
            if K is None:
                return dx
            return np.concatenate([dx, K.A @ xk + K.B @ m])

        return rhs

    def make_jac(Y):
        sys_y = ps if Y is ps.Y_net else _with_network(ps, Y)

        def jac(t, z):
            x = z[:n]
            V = ps.network_voltages(x, Y)
            J = jacobians(sys_y, x, V)
            dV = -np.linalg.solve(J.g_V, J.g_x)
            Jxx = J.f_x + J.f_V @ dV
            if K is None:
                return Jxx
            Mfull = Mx + MV @ dV
            fu = J.f_u[:, generator : generator + 1]
            if u_limit is not None:
                u_raw = float((K.C @ z[n:] + K.D @ (Mx @ (x - x_ref) + MV @ (_interleave(V) - vr_ref)))[0])
                if abs(u_raw) >= u_limit:
                    fu = 0.0 * fu  # saturated: u does not depend on the state
            top = np.hstack([Jxx + fu @ K.D @ Mfull, fu @ K.C])
            bot = np.hstack([K.B @ Mfull, K.A])
            return np.vstack([top, bot])

        return jac

    t_end = float(segments[-1][1])
    t_grid = np.arange(0.0, t_end + dt / 2, dt)
    t_all, z_all, Ys = [], [], []
    x0 = x_ref if x_start is None else np.asarray(x_start, dtype=float)
    z = np.concatenate([x0, np.zeros(nk)])
    at_rest = x_start is None
    for i, (a, b, Y) in enumerate(segments):
        last = i == len(segments) - 1
        te = t_grid[(t_grid >= a) & ((t_grid <= b) if last else (t_grid < b))]
        Ys += [Y] * te.size
        if at_rest and Y is ps.Y_net:  # nothing happens until the network changes
            t_all.append(te)
            z_all.append(np.tile(z, (te.size, 1)))
            continue
        at_rest = False
        extra = te.size == 0 or te[-1] < b
        t_eval = np.append(te, b) if extra else te
        sol = solve_ivp(make_rhs(Y), (a, b), z, method="BDF", t_eval=t_eval, jac=make_jac(Y), rtol=rtol, atol=atol)
        if sol.status != 0:
            raise NumericalError(f"the grid simulation failed at t = {sol.t[-1]:.3f} s: {sol.message}")
        z = sol.y[:, -1]
        t_all.append(sol.t[: te.size])
        z_all.append(sol.y[:, : te.size].T)
    t = np.concatenate(t_all)
    Z = np.vstack(z_all)
    X = Z[:, :n]
    vabs = np.empty((t.size, len(g)))
    u = np.zeros(t.size)
    for i in range(t.size):
        V = ps.network_voltages(X[i], Ys[i])
        vabs[i] = np.abs(V[g.bus])
        if K is not None:
            u[i] = controller_out(X[i], V, Z[i, n:])[0]
    return FaultResponse(t=t, omega=X[:, L.omega], delta=X[:, L.delta], vabs=vabs, u=u,
                         controlled=generator if K is not None else None, evaluations=count[0])  # fmt: skip


def simulate_fault(
    system: PowerSystem,
    scenario: FaultScenario,
    *,
    controller: LTI | None = None,
    generator: int | None = None,
    y_states: Sequence[str] | None = None,
    u_limit: float | None = None,
    dt: float = 0.02,
    rtol: float = 1e-6,
    atol: float = 1e-8,
) -> FaultResponse:
    """Integrate the nonlinear grid through the fault scenario (module docstring).

    Parameters
    ----------
    system : PowerSystem
        The pre-fault operating point (the start is its equilibrium).
    scenario : FaultScenario
    controller, generator, y_states, u_limit, dt, rtol, atol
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
                             u_limit=u_limit, dt=dt, rtol=rtol, atol=atol)  # fmt: skip


def _interleave(V: np.ndarray) -> np.ndarray:
    out = np.empty(2 * V.size)
    out[0::2], out[1::2] = V.real, V.imag
    return out


def _with_network(ps: PowerSystem, Y: np.ndarray) -> PowerSystem:
    import dataclasses

    return dataclasses.replace(ps, Y_net=Y)


__all__ = ["FaultResponse", "FaultScenario", "simulate_fault", "simulate_segments"]
