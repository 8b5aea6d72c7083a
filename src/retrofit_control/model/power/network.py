"""The network: bus admittance matrix and Newton–Raphson power flow.

Y-bus (GUILDA's convention, the same as MATPOWER's): a branch with series admittance
y = 1/(x_real + j x_imag) and charging b = j·``y`` at each end adds [[y + b, −y], [−y, y + b]]; a
transformer with t = tap·e^{j·phase} adds [[(y + b)/tap², −y/conj(t)], [−y/t, y + b]].  Bus shunts
G_shunt + j B_shunt go on the diagonal.

Power flow: the injections S = (P_gen − P_load) + j(Q_gen − Q_load) must equal V·conj(Y V) at every
bus, except P and Q at the slack bus and Q at PV buses; abs(V) is given at slack and PV buses, the angle
at the slack bus.  :func:`power_flow` solves it by Newton–Raphson in polar coordinates.

``hold`` (a bus index) solves a variant used for N−1 studies at a retrofitted generator: that bus keeps
its voltage phasor *and* its complex injection, so the generator's operating point (and with it its
linearized subsystem G) does not change after an outage.  The angle reference moves to the held bus
(the slack bus's angle is free, it still balances P) and the reactive power that holds the machine's
operating point comes from a shunt compensator at the ``compensation`` bus, by default the held bus's
most strongly connected neighbour (its Q balance is dropped; at a PV neighbour its abs(V) is freed instead).
The compensator is then a constant admittance of the DAE, like a load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import DataError, NumericalError
from retrofit_control.model.power.grid import Grid

#: Largest absolute power mismatch (per unit) accepted as converged.
PF_TOL = 1e-11
#: Newton–Raphson iterations before giving up.
PF_MAX_ITER = 30


def admittance_matrix(grid: Grid) -> np.ndarray:
    """The bus admittance matrix Y (complex, n_buses × n_buses), branches and bus shunts only.

    Parameters
    ----------
    grid : Grid

    Returns
    -------
    numpy.ndarray
        Dense complex Y with I = Y V the currents injected into the network.
    """
    n = grid.n_buses
    Y = np.zeros((n, n), dtype=complex)
    y = 1.0 / (grid.branch_r + 1j * grid.branch_x)
    b = 1j * grid.branch_b
    tap = grid.branch_tap
    is_tr = tap != 0
    ratio = np.where(is_tr, tap, 1.0)
    t = ratio * np.exp(1j * np.where(is_tr, grid.branch_phase, 0.0))
    yff = (y + b) / ratio**2
    yft = -y / np.conj(t)
    ytf = -y / t
    ytt = y + b
    f, to = grid.branch_from, grid.branch_to
    np.add.at(Y, (f, f), yff)
    np.add.at(Y, (f, to), yft)
    np.add.at(Y, (to, f), ytf)
    np.add.at(Y, (to, to), ytt)
    Y[np.diag_indices(n)] += grid.g_shunt + 1j * grid.b_shunt
    return Y


@dataclass(frozen=True, eq=False)
class PowerFlow:
    """A power-flow solution.

    Attributes
    ----------
    V : numpy.ndarray
        Complex bus voltages.
    S : numpy.ndarray
        Complex power injected into the network at each bus, V·conj(Y V).
    Y : numpy.ndarray
        The admittance matrix used.
    iterations : int
    mismatch : float
        Largest absolute mismatch of the specified injections at the end.
    hold : int or None
        The held bus of the N−1 variant, if any.
    slack : int
        The bus whose injection balances the grid.
    compensation : int or None
        With ``hold``: the bus of the shunt compensator.
    compensation_power : complex
        The compensator's injection (per unit; ≈ 0 at the nominal operating point).
    """

    V: np.ndarray
    S: np.ndarray
    Y: np.ndarray
    iterations: int
    mismatch: float
    hold: int | None
    slack: int
    compensation: int | None = None
    compensation_power: complex = 0j


def power_flow_jacobian(Y: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """dS/d∠V and dS/dabs(V) of the bus injections S = V conj(Y V) (MATPOWER's ``dSbus_dV``, dense; Zimmerman,
    Murillo-Sánchez and Thomas, IEEE Trans. Power Syst. 26(1), 2011).

    Parameters
    ----------
    Y : numpy.ndarray
        Bus admittance matrix (:func:`admittance_matrix`).
    V : numpy.ndarray
        Complex bus voltages.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        dS/d∠V and dS/dabs(V).
    """
    I = Y @ V
    Vn = V / np.abs(V)
    dS_dVm = np.diag(V) @ np.conj(Y * Vn[None, :]) + np.diag(np.conj(I) * Vn)
    dS_dVa = 1j * np.diag(V) @ np.conj(np.diag(I) - Y * V[None, :])
    return dS_dVa, dS_dVm


def compensation_bus(grid: Grid, hold: int) -> int:
    """The held bus's most strongly connected neighbour (largest abs(Y_kj)): where the N−1 compensator sits.

    Parameters
    ----------
    grid : Grid
        The grid.
    hold : int
        Index of the held bus (the generator's bus whose operating point is held).

    Raises
    ------
    DataError
        The bus has no branch.
    """
    Y = admittance_matrix(grid)
    mag = np.abs(Y[hold]).copy()
    mag[hold] = 0.0
    if not np.any(mag > 0):
        raise DataError(f"{grid.name}: bus {int(grid.bus_numbers[hold])} has no branch")
    return int(np.argmax(mag))


def power_flow(
    grid: Grid,
    *,
    hold: int | None = None,
    compensation: int | None = None,
    hold_voltage: complex | None = None,
    hold_power: complex | None = None,
    slack: int | None = None,
    V0: np.ndarray | None = None,
    tol: float = PF_TOL,
    max_iter: int = PF_MAX_ITER,
) -> PowerFlow:
    """Newton–Raphson power flow of ``grid`` (polar coordinates, dense Jacobian).

    Parameters
    ----------
    grid : Grid
    hold : int, optional
        A bus whose voltage phasor ``hold_voltage`` and injection ``hold_power`` are kept (module
        docstring); the slack bus's abs(V) and angle are then free.
    compensation : int, optional
        With ``hold``: the compensator's bus (default :func:`compensation_bus`).
    hold_voltage, hold_power : complex
        Required with ``hold``.
    slack : int, optional
        The balancing bus (default: the grid's slack bus; with ``hold`` at the slack bus, the PV
        bus with the largest P_gen).
    V0 : numpy.ndarray, optional
        Start (default: abs(V) of the data at PV/slack buses and 1 elsewhere, the slack's angle).
    tol : float
        Largest absolute mismatch accepted (per unit).
    max_iter : int

    Returns
    -------
    PowerFlow

    Raises
    ------
    NumericalError
        Newton–Raphson did not converge (no solution near the start, e.g. an overloaded grid).
    DataError
        ``hold`` without its voltage and power.
    """
    n = grid.n_buses
    Y = admittance_matrix(grid)
    types = np.array(grid.bus_type)
    S_spec = (grid.p_gen - grid.p_load) + 1j * (grid.q_gen - grid.q_load)
    if slack is None:
        slack = grid.slack
        if hold is not None and hold == slack:
            pv = np.flatnonzero(types == "PV")
            if pv.size == 0:
                raise DataError(f"{grid.name}: no PV bus can balance the grid when the slack bus is held")
            slack = int(pv[np.argmax(grid.p_gen[pv])])
    vm = np.where(types == "PQ", 1.0, grid.v_abs)
    va = np.full(n, float(grid.v_angle[grid.slack]))
    if V0 is not None:  # a start for the free values; the specified ones are kept
        vm = np.where(types == "PQ", np.abs(V0), grid.v_abs)
        va = np.angle(V0).copy()
        if hold is None:
            va[slack] = grid.v_angle[grid.slack] if slack == grid.slack else va[slack]
    p_eq = np.ones(n, dtype=bool)
    q_eq = types == "PQ"
    vm_free = types == "PQ"
    va_free = np.ones(n, dtype=bool)
    if hold is None:
        p_eq[slack] = False
        va_free[slack] = False
        vm_free[slack] = False
        q_eq[slack] = False
    else:
        if hold_voltage is None or hold_power is None:
            raise DataError("power_flow(hold=...) needs hold_voltage and hold_power")
        if compensation is None:
            compensation = compensation_bus(grid, hold)
        S_spec = S_spec.copy()
        S_spec[hold] = hold_power
        vm[hold], va[hold] = abs(hold_voltage), float(np.angle(hold_voltage))
        p_eq[slack] = q_eq[slack] = vm_free[slack] = False
        va_free[slack] = True
        p_eq[hold] = q_eq[hold] = True
        vm_free[hold] = va_free[hold] = False
        if types[compensation] == "PQ":
            q_eq[compensation] = False
        else:
            vm_free[compensation] = True
    ia, im = np.flatnonzero(va_free), np.flatnonzero(vm_free)
    ip, iq = np.flatnonzero(p_eq), np.flatnonzero(q_eq)
    V = vm * np.exp(1j * va)
    mis = np.inf
    for it in range(max_iter + 1):
        S = V * np.conj(Y @ V)
        dS = S - S_spec
        F = np.concatenate([dS.real[ip], dS.imag[iq]])
        mis = float(np.max(np.abs(F))) if F.size else 0.0
        if mis <= tol:
            comp_power = complex(dS[compensation]) if compensation is not None else 0j
            return PowerFlow(V=V, S=S, Y=Y, iterations=it, mismatch=mis, hold=hold, slack=slack,
                             compensation=compensation, compensation_power=comp_power)  # fmt: skip
        if it == max_iter or not np.isfinite(mis):
            break
        dVa, dVm = power_flow_jacobian(Y, V)
        J = np.block(
            [
                [dVa.real[np.ix_(ip, ia)], dVm.real[np.ix_(ip, im)]],
                [dVa.imag[np.ix_(iq, ia)], dVm.imag[np.ix_(iq, im)]],
            ]
        )
        try:
            dx = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            break
        va[ia] += dx[: ia.size]
        vm[im] += dx[ia.size :]
        V = vm * np.exp(1j * va)
    raise NumericalError(
        f"{grid.name}: the power flow did not converge in {max_iter} Newton–Raphson iterations "
        f"(largest mismatch {mis:.3g} p.u.); the grid has no operating point near the data's"
    )


__all__ = ["PF_MAX_ITER", "PF_TOL", "PowerFlow", "admittance_matrix", "compensation_bus", "power_flow",
           "power_flow_jacobian"]
