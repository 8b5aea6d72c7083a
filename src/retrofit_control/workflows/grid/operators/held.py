"""Operating points of a contingency for a set of owners, and the owners' network there (the N−1 stage of
``retrofit grid operators``, :mod:`~retrofit_control.workflows.grid.operators.n1`).

* :func:`held_operating_point`: every owner's machine keeps its operating point (its bus keeps the voltage phasor and
  the complex injection it has at the nominal point), so that each G_i, linearized there, is exactly the nominal G_i
  (Definition 2.1 for every owner at once).  Holding N buses takes 2N − 1 degrees of freedom beyond the ordinary
  power flow (the common rotation of the angles is the one left free; the slack bus's angle is free for it): a
  fictitious compensator at each owner's most strongly connected neighbour (:func:`compensation_buses`) supplies
  reactive power, as the single-generator held variant does
  (:func:`~retrofit_control.model.power.network.power_flow` with ``hold``), and active power, the compensators'
  active powers summing to zero (the slack machine still balances the losses).  With one owner this is exactly the
  single-generator held variant.  The compensators are constant admittances of the DAE, like loads.
* :func:`standard_operating_point`: the ordinary power flow re-solved (nothing held), the angle reference placed
  where the owners' bus voltages keep their nominal angles on average.
* :func:`owners_network`: :func:`~retrofit_control.model.power.owners.split_at_generators` in a given state scaling
  (the nominal split's), so that an unchanged G_i is exactly the nominal one; :func:`own_frames`: each owner's
  v_i measured in its own bus's frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from retrofit_control.errors import DataError, NumericalError
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import jacobians, split_at_generator
from retrofit_control.model.power.network import (
    PF_MAX_ITER,
    PF_TOL,
    PowerFlow,
    admittance_matrix,
    power_flow,
    power_flow_jacobian,
)
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.model.systems import Environment


def compensation_buses(grid: Grid, holds: Sequence[int], *, slack: int | None = None) -> list[int]:
    """Each held bus's most strongly connected neighbour (largest abs(Y_kj)) that is not held, not the slack and not
    already another held bus's compensator: where its fictitious compensator sits.

    Parameters
    ----------
    grid : Grid
        The grid (after the contingency).
    holds : sequence of int
        Bus indices (0-based) of the held buses, in owner order.
    slack : int, optional
        The balancing bus (default the grid's slack bus).

    Returns
    -------
    list of int
        One bus index per held bus.

    Raises
    ------
    DataError
        A held bus has no neighbour left for its compensator.
    """
    Y = admittance_matrix(grid)
    taken = {int(h) for h in holds} | {int(grid.slack if slack is None else slack)}
    out = []
    for h in holds:
        mag = np.abs(Y[h]).copy()
        mag[list(taken)] = 0.0
        if not np.any(mag > 0):
            raise DataError(f"{grid.name}: bus {int(grid.bus_numbers[h])} has no free neighbour for its compensator")
        c = int(np.argmax(mag))
        out.append(c)
        taken.add(c)
    return out


def held_power_flow(
    grid: Grid,
    holds: Sequence[int],
    reference: PowerSystem,
    *,
    tol: float = PF_TOL,
    max_iter: int = PF_MAX_ITER,
) -> tuple[PowerFlow, list[int], np.ndarray]:
    """Newton–Raphson power flow with every bus of ``holds`` keeping its voltage phasor and injection of ``reference``.

    Each held bus gets a compensator at :func:`compensation_buses`: its reactive power replaces the Q balance of a
    PQ neighbour (at a PV neighbour abs(V) is freed), its active power is an unknown of the P balance there, and the
    compensators' active powers sum to zero (module docstring).  The slack bus balances P with its angle free.

    Parameters
    ----------
    grid : Grid
        The grid after the contingency (the same buses as ``reference.grid``).
    holds : sequence of int
        Bus indices (0-based) of the owners' machines.
    reference : PowerSystem
        The nominal operating point (the phasors and injections held; the start of the iteration).
    tol : float
        Largest absolute mismatch accepted (per unit).
    max_iter : int
        Newton–Raphson iterations before giving up.

    Returns
    -------
    (PowerFlow, list of int, numpy.ndarray)
        The solution (``compensation`` unset: the compensators are returned beside it), the compensators' buses and
        their complex injections (per unit, into the network).

    Raises
    ------
    NumericalError
        Newton–Raphson did not converge.
    DataError
        A held bus has no neighbour for its compensator.
    """
    holds = [int(h) for h in holds]
    n = grid.n_buses
    Y = admittance_matrix(grid)
    types = np.array(grid.bus_type)
    slack = int(grid.slack)
    if slack in holds:
        pv = [i for i in np.flatnonzero(types == "PV") if i not in holds]
        if not pv:
            raise DataError(f"{grid.name}: no PV bus can balance the grid when the slack bus is held")
        slack = int(pv[int(np.argmax(grid.p_gen[pv]))])
    comp = compensation_buses(grid, holds, slack=slack)
    S_spec = (grid.p_gen - grid.p_load) + 1j * (grid.q_gen - grid.q_load)
    V0 = reference.V0
    vm = np.where(types == "PQ", np.abs(V0), grid.v_abs)
    va = np.angle(V0).copy()
    p_eq = np.ones(n, dtype=bool)
    q_eq = types == "PQ"
    vm_free = types == "PQ"
    va_free = np.ones(n, dtype=bool)
    p_eq[slack] = q_eq[slack] = vm_free[slack] = False
    for h in holds:
        S_spec[h] = complex(reference.flow.S[h])
        vm[h], va[h] = abs(V0[h]), float(np.angle(V0[h]))
        p_eq[h] = q_eq[h] = True
        vm_free[h] = va_free[h] = False
    for c in comp:
        if types[c] == "PQ":
            q_eq[c] = False
        else:
            vm_free[c] = True
    ia, im = np.flatnonzero(va_free), np.flatnonzero(vm_free)
    ip, iq = np.flatnonzero(p_eq), np.flatnonzero(q_eq)
    N = len(comp)
    rows_c = np.array([int(np.flatnonzero(ip == c)[0]) for c in comp])  # the P rows of the compensator buses
    pc = np.zeros(N)
    V = vm * np.exp(1j * va)
    mis = np.inf
    for it in range(max_iter + 1):
        S = V * np.conj(Y @ V)
        dS = S - S_spec
        Fp = dS.real[ip]
        Fp[rows_c] -= pc
        F = np.concatenate([Fp, dS.imag[iq], [pc.sum()]])
        mis = float(np.max(np.abs(F)))
        if mis <= tol:
            flow = PowerFlow(V=V, S=S, Y=Y, iterations=it, mismatch=mis, hold=holds[0], slack=slack)
            return flow, comp, dS[comp].copy()
        if it == max_iter or not np.isfinite(mis):
            break
        dVa, dVm = power_flow_jacobian(Y, V)
        Jp = np.zeros((ip.size, N))
        Jp[rows_c, np.arange(N)] = -1.0
        J = np.block([
            [dVa.real[np.ix_(ip, ia)], dVm.real[np.ix_(ip, im)], Jp],
            [dVa.imag[np.ix_(iq, ia)], dVm.imag[np.ix_(iq, im)], np.zeros((iq.size, N))],
            [np.zeros((1, ia.size + im.size)), np.ones((1, N))],
        ])  # fmt: skip
        try:
            dx = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError:
            break
        va[ia] += dx[: ia.size]
        vm[im] += dx[ia.size : ia.size + im.size]
        pc += dx[ia.size + im.size :]
        V = vm * np.exp(1j * va)
    raise NumericalError(
        f"{grid.name}: the power flow holding the buses {[int(grid.bus_numbers[h]) for h in holds]} did not converge "
        f"in {max_iter} Newton–Raphson iterations (largest mismatch {mis:.3g} p.u.)"
    )


@dataclass(frozen=True, eq=False)
class HeldPoint:
    """The operating point of a contingency with every owner's operating point held (:func:`held_operating_point`).

    Attributes
    ----------
    system : PowerSystem
        The grid at that point (its grid carries the compensators as loads).
    compensation_buses : list of int
        Bus index of each owner's compensator (owner order).
    compensation : numpy.ndarray
        Complex injection of each compensator into the network (per unit).
    """

    system: PowerSystem
    compensation_buses: list
    compensation: np.ndarray


def held_operating_point(grid: Grid, generators: Sequence[int], reference: PowerSystem) -> HeldPoint:
    """The grid after a contingency at its equilibrium with every owner's machine at its ``reference`` operating point.

    :func:`held_power_flow`, then the compensators placed as constant loads (−S_c at their buses) and the
    equilibrium of :func:`~retrofit_control.model.power.dynamics.operating_point` at that power flow.

    Parameters
    ----------
    grid : Grid
        The grid after the contingency.
    generators : sequence of int
        Machine indices (0-based) of the owners.
    reference : PowerSystem
        The nominal operating point.

    Returns
    -------
    HeldPoint

    Raises
    ------
    NumericalError
        No power flow (or no equilibrium at it).
    DataError
        A held bus has no neighbour for its compensator.
    """
    holds = [int(grid.generators.bus[k]) for k in generators]
    flow, comp, S_c = held_power_flow(grid, holds, reference)
    p, q, load = grid.p_load.copy(), grid.q_load.copy(), grid.load.copy()
    for c, s in zip(comp, S_c):
        p[c] -= s.real
        q[c] -= s.imag
        load[c] = True
    held = replace(grid, name=f"{grid.name} with compensators", p_load=p, q_load=q, load=load)
    return HeldPoint(operating_point(held, flow), comp, S_c)


def standard_operating_point(grid: Grid, generators: Sequence[int], reference: PowerSystem) -> PowerSystem:
    """The grid after a contingency at the equilibrium of its ordinary power flow (nothing held).

    The angle reference, arbitrary (the grid's equations are invariant under a common rotation), is placed where the
    owners' bus voltages keep their ``reference`` angles on average (the circular mean of their changes is zero), so
    that each G_i changes only by what the contingency changes at its bus (as the single-generator standard N−1 does
    for its one generator).

    Parameters
    ----------
    grid : Grid
        The grid after the contingency.
    generators : sequence of int
        Machine indices (0-based) of the owners.
    reference : PowerSystem
        The nominal operating point.

    Returns
    -------
    PowerSystem

    Raises
    ------
    NumericalError
        No power flow (or no equilibrium at it).
    """
    flow = power_flow(grid)
    buses = [int(grid.generators.bus[k]) for k in generators]
    turn = np.exp(1j * np.angle(np.sum(reference.flow.V[buses] / np.abs(reference.flow.V[buses])
                                       * np.conj(flow.V[buses]) / np.abs(flow.V[buses]))))  # fmt: skip
    return operating_point(grid, replace(flow, V=flow.V * turn))


def owners_network(system: PowerSystem, generators: Sequence[int], scale: np.ndarray, names: Sequence[str]) -> MultiNetwork:
    """The owners' network at an operating point, realized in a given state scaling (the nominal split's).

    :func:`~retrofit_control.model.power.owners.split_at_generators` with the whole-state scaling ``scale`` instead
    of the balancing of this point's state matrix (as
    :func:`~retrofit_control.model.power.linearize.split_at_generator` takes ``scale=``), so that a G_i at an
    unchanged operating point is exactly the nominal G_i.

    Parameters
    ----------
    system : PowerSystem
        The grid at its operating point.
    generators : sequence of int
        Machine indices (0-based) of the owners.
    scale : numpy.ndarray
        Physical state = scale × realization state, whole state in layout order (the nominal
        :attr:`~retrofit_control.model.power.linearize.GridSplit.state_scale`).
    names : sequence of str
        The owners' names.

    Returns
    -------
    MultiNetwork
    """
    J = jacobians(system)
    owners = split_at_generators(system, list(generators), jac=J)
    subs = tuple(split_at_generator(system, int(k), jac=J, scale=scale).subsystem for k in generators)
    R = owners.network.rest
    nr = R.A.shape[0]
    t = owners.scaling[owners.scaling.size - nr :] / scale[owners.rest_states]  # new = t × old realization state
    rest = Environment(R.A * t[:, None] / t[None, :], R.B * t[:, None], R.C / t[None, :], R.D, name=R.name)
    return MultiNetwork(subsystems=subs, rest=rest, names=tuple(names), info=dict(owners.network.info))


def own_frames(net: MultiNetwork, system: PowerSystem, generators: Sequence[int], reference: PowerSystem) -> MultiNetwork:
    """The owners' network with each owner's v_i = (Re V, Im V) measured in its own bus's frame.

    The frame of owner i is turned by φ_i = ∠V_i(reference) − ∠V_i(system): its bus voltage keeps its nominal angle
    in it (the frame of the single-generator standard N−1, and the one a controller measuring v in its own bus's
    frame sees).  G_i's L becomes L_i R(φ_i)ᵀ and the rows of v_i of the rest R(φ_i) times theirs; the network
    without control is unchanged (the rotations cancel), G_i is then G_i linearized at the operating point turned by
    φ_i (the grid's equations are invariant under a common rotation).

    Parameters
    ----------
    net : MultiNetwork
        The owners' network at ``system`` (one common frame, :func:`owners_network`).
    system : PowerSystem
        The operating point of ``net``.
    generators : sequence of int
        Machine indices (0-based) of the owners, in ``net``'s order.
    reference : PowerSystem
        The nominal operating point.

    Returns
    -------
    MultiNetwork
    """
    subs, C, D = [], net.rest.C.copy(), net.rest.D.copy()
    vs = net.slices("v")
    for G, k, sl in zip(net.subsystems, generators, vs):
        b = int(system.grid.generators.bus[k])
        phi = float(np.angle(reference.flow.V[b]) - np.angle(system.flow.V[b]))
        R = np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
        subs.append(replace(G, L=G.L @ R.T))
        C[sl] = R @ C[sl]
        D[sl] = R @ D[sl]
    rest = Environment(net.rest.A, net.rest.B, C, D, name=net.rest.name)
    return MultiNetwork(subsystems=tuple(subs), rest=rest, names=net.names, info=dict(net.info))


__all__ = [
    "HeldPoint",
    "compensation_buses",
    "held_operating_point",
    "held_power_flow",
    "own_frames",
    "owners_network",
    "standard_operating_point",
]
