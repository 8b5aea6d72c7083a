"""Device equations of the grid DAE x' = f(x, V, u), 0 = g(x, V), and its equilibrium.

ω₀ is the nominal angular frequency; V = V_r + j V_i the bus voltage phasor.  Per machine (one-axis
model, states δ, Δω, E), with v_c = V_r cos δ + V_i sin δ and v_s = V_r sin δ − V_i cos δ:

* δ' = ω₀ Δω
* M Δω' = −D Δω − P_out + P_m,   P_out = E v_s / X'_d − (1/X'_d − 1/X_q) v_s v_c
  (= abs(V) E sin(δ − ∠V)/X'_d − abs(V)² (1/X'_d − 1/X_q) sin(2(δ − ∠V))/2)
* T'_d E' = −E_fd + V_fd,   E_fd = (X_d/X'_d) E − (X_d/X'_d − 1) v_c
* current injection I_r = (E − v_c) sin δ / X'_d + v_s cos δ / X_q,
  I_i = −(E − v_c) cos δ / X'_d + v_s sin δ / X_q, i.e. I = a(δ, E) + M(δ) V: affine in V.

AVR (state V_fd): T_e V_fd' = −V_fd + V_fd* − K_a (abs(V) − abs(V)* + u_avr − v_pss).  Without an AVR,
V_fd = V_fd* is constant.  PSS (3 states, input Δω, output v_pss):
K_pss · s/(1 + s T_pss) · (1 + s T_L1p)/(1 + s T_L1) · (1 + s T_L2p)/(1 + s T_L2), realized as GUILDA does
(:func:`pss_realization`).  Loads are constant impedances Y_L = I/V at the power-flow solution, folded
into the network matrix.  Network: I_dev = Y V at every bus (I_dev = 0 at a bus without a device).

State order: per machine in machine order, (δ, Δω, E, V_fd, PSS₁, PSS₂, PSS₃), V_fd and the PSS states
only where present (:class:`StateLayout`).  Equilibrium: (δ, E) from I_gen = (Y V)_bus at the power-flow
V; V_fd* = E_fd, P_m = P_out, Δω = 0, PSS states 0 (:func:`operating_point`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ShapeError
from retrofit_control.model.power.grid import Generators, Grid
from retrofit_control.model.power.network import PowerFlow, power_flow


def pss_realization(Kpss: float, Tpss: float, TL1p: float, TL1: float, TL2p: float, TL2: float):
    """GUILDA's state-space realization (A, B, C, D) of the PSS (input Δω, output v_pss).

    Transfer function K_pss · s/(1 + s T_pss) · (1 + s T_L1p)/(1 + s T_L1) · (1 + s T_L2p)/(1 + s T_L2).

    Parameters
    ----------
    Kpss : float
        Gain K_pss.
    Tpss : float
        Washout time constant T_pss (s).
    TL1p, TL1 : float
        Lead and lag time constants of the first lead-lag stage (s).
    TL2p, TL2 : float
        Lead and lag time constants of the second lead-lag stage (s).

    Returns
    -------
    tuple of numpy.ndarray
        A (3, 3), B (3,), C (3,), D (float).
    """
    E = np.diag(1.0 / np.array([Tpss, TL1, TL2]))
    A = E @ np.array(
        [
            [-1.0, 0.0, 0.0],
            [-(Kpss / Tpss) * (1 - TL1p / TL1), -1.0, 0.0],
            [-(Kpss * TL1p / Tpss / TL1) * (1 - TL2p / TL2), 1 - TL2p / TL2, -1.0],
        ]
    )
    B = -A[:, 0]
    C = np.array([-(Kpss / Tpss) * (TL1p / TL1) * (TL2p / TL2), TL2p / TL2, 1.0])
    D = float(-C[0])
    return A, B, C, D


@dataclass(frozen=True, eq=False)
class StateLayout:
    """Where each machine's states sit in x.

    Attributes
    ----------
    delta, omega, E : numpy.ndarray of int
        Index of δ, Δω, E of each machine.
    vfd : numpy.ndarray of int
        Index of V_fd (−1 without AVR).
    pss : numpy.ndarray of int, (n_gen, 3)
        Indices of the PSS states (−1 without PSS).
    start : numpy.ndarray of int
        First state of each machine; ``start[k]:start[k + 1]`` are machine k's states.
    names : tuple of str
        ``"delta[1]"``, ``"omega[1]"``, …, by bus number.
    """

    delta: np.ndarray
    omega: np.ndarray
    E: np.ndarray
    vfd: np.ndarray
    pss: np.ndarray
    start: np.ndarray
    names: tuple

    @property
    def n(self) -> int:
        """Number of states."""
        return int(self.start[-1])

    def machine_states(self, k: int) -> np.ndarray:
        """Indices of machine k's states, in order (δ, Δω, E, V_fd, PSS…).

        Parameters
        ----------
        k : int
            Machine index (0-based).
        """
        return np.arange(self.start[k], self.start[k + 1])


def state_layout(grid: Grid) -> StateLayout:
    """The :class:`StateLayout` of a grid's machines (module docstring).

    Parameters
    ----------
    grid : Grid
        The grid (its machines' AVR and PSS flags give each machine's number of states).
    """
    g = grid.generators
    ng = len(g)
    delta, omega, E, vfd = (np.full(ng, -1) for _ in range(4))
    pss = np.full((ng, 3), -1)
    start = np.zeros(ng + 1, dtype=int)
    names = []
    i = 0
    for k in range(ng):
        start[k] = i
        bus = grid.generator_bus_number(k)
        delta[k], omega[k], E[k] = i, i + 1, i + 2
        names += [f"delta[{bus}]", f"omega[{bus}]", f"E[{bus}]"]
        i += 3
        if g.has_avr[k]:
            vfd[k] = i
            names.append(f"Vfd[{bus}]")
            i += 1
        if g.has_pss[k]:
            pss[k] = (i, i + 1, i + 2)
            names += [f"pss1[{bus}]", f"pss2[{bus}]", f"pss3[{bus}]"]
            i += 3
    start[ng] = i
    return StateLayout(delta, omega, E, vfd, pss, start, tuple(names))


@dataclass(frozen=True, eq=False)
class PSSBank:
    """The PSS realizations of all machines stacked (zeros where a machine has none).

    Attributes
    ----------
    A : numpy.ndarray
        (ng, 3, 3): state matrix of each machine's PSS.
    B : numpy.ndarray
        (ng, 3): input vector (input Δω).
    C : numpy.ndarray
        (ng, 3): output vector (output v_pss).
    D : numpy.ndarray
        (ng,): feedthrough.
    """

    A: np.ndarray  # (ng, 3, 3)
    B: np.ndarray  # (ng, 3)
    C: np.ndarray  # (ng, 3)
    D: np.ndarray  # (ng,)


def pss_bank(g: Generators) -> PSSBank:
    """Every machine's PSS realization (:func:`pss_realization`), stacked.

    Parameters
    ----------
    g : Generators
        The machines (``has_pss`` and the PSS gains and time constants).
    """
    ng = len(g)
    A, B, C, D = np.zeros((ng, 3, 3)), np.zeros((ng, 3)), np.zeros((ng, 3)), np.zeros(ng)
    for k in np.flatnonzero(g.has_pss):
        A[k], B[k], C[k], D[k] = pss_realization(g.Kpss[k], g.Tpss[k], g.TL1p[k], g.TL1[k], g.TL2p[k], g.TL2[k])
    return PSSBank(A, B, C, D)


# ------------------------------------------------------------------------------ machine algebra
def machine_terms(g: Generators, delta: np.ndarray, E: np.ndarray, Vg: np.ndarray) -> dict:
    """v_c, v_s, P_out, E_fd, the current I and abs(V) of each machine at its bus voltage ``Vg`` (complex).

    Parameters
    ----------
    g : Generators
        The machines (reactances X_d, X'_d, X_q).
    delta : numpy.ndarray
        Rotor angle δ of each machine.
    E : numpy.ndarray
        Internal voltage E of each machine.
    Vg : numpy.ndarray
        Complex voltage at each machine's bus.
    """
    s, c = np.sin(delta), np.cos(delta)
    Vr, Vi = Vg.real, Vg.imag
    vc = Vr * c + Vi * s
    vs = Vr * s - Vi * c
    a, b = 1.0 / g.Xd_p, 1.0 / g.Xq
    P = a * E * vs - (a - b) * vs * vc
    r = g.Xd / g.Xd_p
    Efd = r * E - (r - 1) * vc
    Ir = (E - vc) * s * a + vs * c * b
    Ii = -(E - vc) * c * a + vs * s * b
    return {"vc": vc, "vs": vs, "P": P, "Efd": Efd, "I": Ir + 1j * Ii, "Vabs": np.abs(Vg), "sin": s, "cos": c}


def current_affine(g: Generators, delta: np.ndarray, E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """I = a + M V of each machine for fixed (δ, E): ``a`` (complex, (ng,)) and M (real, (ng, 2, 2)) acting on
    (V_r, V_i).

    Parameters
    ----------
    g : Generators
        The machines (reactances X'_d, X_q).
    delta : numpy.ndarray
        Rotor angle δ of each machine.
    E : numpy.ndarray
        Internal voltage E of each machine.
    """
    s, c = np.sin(delta), np.cos(delta)
    a, b = 1.0 / g.Xd_p, 1.0 / g.Xq
    M = np.empty((delta.size, 2, 2))
    M[:, 0, 0] = (b - a) * s * c
    M[:, 0, 1] = -(a * s * s + b * c * c)
    M[:, 1, 0] = a * c * c + b * s * s
    M[:, 1, 1] = (a - b) * s * c
    return a * E * (s - 1j * c), M


# ------------------------------------------------------------------------------ the system
@dataclass(frozen=True, eq=False)
class PowerSystem:
    """A grid at an operating point: everything the DAE needs.

    Attributes
    ----------
    grid : Grid
    flow : PowerFlow
        The power flow it was built from.
    Y_load : numpy.ndarray
        Constant-impedance load admittance at each bus (0 where none), I_dev = Y_load V.
    Y_net : numpy.ndarray
        Y − diag(Y_load): the network with the loads folded in.
    layout : StateLayout
    pss : PSSBank
    x0 : numpy.ndarray
        Equilibrium state.
    V0 : numpy.ndarray
        Equilibrium bus voltages (complex).
    Pm : numpy.ndarray
        Mechanical power of each machine at the equilibrium.
    Vfd_ref, Vabs_ref : numpy.ndarray
        V_fd* and abs(V)* of each machine.
    """

    grid: Grid
    flow: PowerFlow
    Y_load: np.ndarray
    Y_net: np.ndarray
    layout: StateLayout
    pss: PSSBank
    x0: np.ndarray
    V0: np.ndarray
    Pm: np.ndarray
    Vfd_ref: np.ndarray
    Vabs_ref: np.ndarray

    @property
    def generators(self) -> Generators:
        """The machines."""
        return self.grid.generators

    def rhs(self, x: np.ndarray, V: np.ndarray, u_avr: np.ndarray | None = None, Pm: np.ndarray | None = None) -> np.ndarray:
        """f(x, V, u): the state derivative at state ``x`` and bus voltages ``V`` (complex, all buses).

        Parameters
        ----------
        x : numpy.ndarray
            State (layout of :attr:`layout`).
        V : numpy.ndarray
            Complex bus voltages.
        u_avr : numpy.ndarray, optional
            AVR inputs of every machine (default 0).
        Pm : numpy.ndarray, optional
            Mechanical powers (default the equilibrium's).
        """
        g, L, ps = self.generators, self.layout, self.pss
        ng = len(g)
        u = np.zeros(ng) if u_avr is None else u_avr
        pm = self.Pm if Pm is None else Pm
        delta, omega, E = x[L.delta], x[L.omega], x[L.E]
        t = machine_terms(g, delta, E, V[g.bus])
        vfd = np.where(g.has_avr, x[np.maximum(L.vfd, 0)], self.Vfd_ref)
        dx = np.zeros_like(x)
        dx[L.delta] = self.grid.omega0 * omega
        dx[L.omega] = (-g.D * omega - t["P"] + pm) / g.M
        dx[L.E] = (-t["Efd"] + vfd) / g.Td_p
        hp = g.has_pss
        if np.any(hp):
            p = x[L.pss[hp]]
            dx[L.pss[hp]] = np.einsum("kij,kj->ki", ps.A[hp], p) + ps.B[hp] * omega[hp, None]
        vpss = np.zeros(ng)
        if np.any(hp):
            vpss[hp] = np.einsum("ki,ki->k", ps.C[hp], x[L.pss[hp]]) + ps.D[hp] * omega[hp]
        ha = g.has_avr
        if np.any(ha):
            dx[L.vfd[ha]] = (
                -vfd[ha] + self.Vfd_ref[ha] - g.Ka[ha] * (t["Vabs"][ha] - self.Vabs_ref[ha] + u[ha] - vpss[ha])
            ) / g.Te[ha]
        return dx

    def network_residual(self, x: np.ndarray, V: np.ndarray, Y_net: np.ndarray | None = None) -> np.ndarray:
        """g(x, V): real and imaginary parts of I_dev − Y_net V per bus, interleaved (zero on the DAE's manifold).

        Parameters
        ----------
        x : numpy.ndarray
            State of all machines (:class:`StateLayout` order).
        V : numpy.ndarray
            Complex bus voltages.
        Y_net : numpy.ndarray, optional
            Network admittance with the loads folded in (default ``self.Y_net``; a faulted or tripped network).
        """
        g, L = self.generators, self.layout
        Yn = self.Y_net if Y_net is None else Y_net
        I = -(Yn @ V)
        I[g.bus] += machine_terms(g, x[L.delta], x[L.E], V[g.bus])["I"]
        out = np.empty(2 * V.size)
        out[0::2], out[1::2] = I.real, I.imag
        return out

    def network_voltages(self, x: np.ndarray, Y_net: np.ndarray | None = None) -> np.ndarray:
        """Solve the network 0 = g(x, V) for V at state ``x``: (Y_net − M(δ)) V = a(δ, E), one real linear solve.

        Parameters
        ----------
        x : numpy.ndarray
        Y_net : numpy.ndarray, optional
            Another network matrix (loads folded in), e.g. during a fault or after a trip.

        Returns
        -------
        numpy.ndarray
            Complex bus voltages.
        """
        g, L = self.generators, self.layout
        Yn = self.Y_net if Y_net is None else Y_net
        n = Yn.shape[0]
        a, M = current_affine(g, x[L.delta], x[L.E])
        K = real_matrix(Yn)
        r0, r1 = 2 * g.bus, 2 * g.bus + 1
        K[r0, r0] -= M[:, 0, 0]
        K[r0, r1] -= M[:, 0, 1]
        K[r1, r0] -= M[:, 1, 0]
        K[r1, r1] -= M[:, 1, 1]
        rhs = np.zeros(2 * n)
        rhs[r0] = a.real
        rhs[r1] = a.imag
        v = np.linalg.solve(K, rhs)
        return v[0::2] + 1j * v[1::2]


def real_matrix(Y: np.ndarray) -> np.ndarray:
    """The real 2n × 2n form of a complex n × n matrix acting on interleaved (Re, Im) per bus.

    Parameters
    ----------
    Y : numpy.ndarray
        Complex n × n matrix (e.g. an admittance matrix).
    """
    n = Y.shape[0]
    K = np.empty((2 * n, 2 * n))
    K[0::2, 0::2] = Y.real
    K[0::2, 1::2] = -Y.imag
    K[1::2, 0::2] = Y.imag
    K[1::2, 1::2] = Y.real
    return K


def machine_state(g: Generators, I: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(δ, E) of each machine delivering current ``I`` at bus voltage ``V``: δ = ∠(V + j X_q I),
    E = v_c + X'_d (I_r sin δ − I_i cos δ).

    Parameters
    ----------
    g : Generators
        The machines (reactances X'_d, X_q).
    I : numpy.ndarray
        Complex current each machine injects into its bus.
    V : numpy.ndarray
        Complex voltage at each machine's bus.
    """
    delta = np.angle(V + 1j * g.Xq * I)
    s, c = np.sin(delta), np.cos(delta)
    vc = V.real * c + V.imag * s
    E = vc + g.Xd_p * (I.real * s - I.imag * c)
    return delta, E


def load_admittances(grid: Grid, flow: PowerFlow) -> np.ndarray:
    """Constant-impedance load admittance of each bus at the power-flow solution (I_dev = Y_L V).

    At a load-only bus Y_L = (Y V)_bus / V_bus (the network current); at a bus that also has a machine,
    Y_L = −conj(S_load)/abs(V)².  The shunt compensator of an N−1 power flow (``flow.compensation``) is added
    the same way.

    Parameters
    ----------
    grid : Grid
        The grid (its loads and machine buses).
    flow : PowerFlow
        The power-flow solution (bus voltages, admittance matrix, compensator).
    """
    V = flow.V
    YL = np.zeros(grid.n_buses, dtype=complex)
    has_gen = np.zeros(grid.n_buses, dtype=bool)
    has_gen[grid.generators.bus] = True
    I = flow.Y @ V
    devices = grid.load.copy()
    if flow.compensation is not None:
        devices[flow.compensation] = True
    only = devices & ~has_gen
    YL[only] = I[only] / V[only]
    both = grid.load & has_gen
    S_load = grid.p_load + 1j * grid.q_load
    YL[both] = -np.conj(S_load[both]) / np.abs(V[both]) ** 2
    if flow.compensation is not None and has_gen[flow.compensation]:
        c = flow.compensation
        YL[c] += np.conj(flow.compensation_power) / abs(V[c]) ** 2
    return YL


def operating_point(
    grid: Grid, flow: PowerFlow | None = None, *, hold_generator: int | None = None, reference: PowerSystem | None = None
) -> PowerSystem:
    """The grid at its equilibrium (module docstring): power flow, loads, machine states, references.

    Parameters
    ----------
    grid : Grid
    flow : PowerFlow, optional
        A solved power flow (default: :func:`~retrofit_control.model.power.network.power_flow` of ``grid``).
    hold_generator : int, optional
        Machine whose bus keeps the voltage phasor and injection it has in ``reference`` (the N−1 variant
        of :func:`~retrofit_control.model.power.network.power_flow`): its states and its linearized
        subsystem are then exactly those of ``reference``.
    reference : PowerSystem, optional
        Required with ``hold_generator``.

    Returns
    -------
    PowerSystem

    Raises
    ------
    NumericalError
        The power flow does not converge.
    ShapeError
        ``hold_generator`` without ``reference``, or out of range.
    """
    if flow is None:
        if hold_generator is None:
            flow = power_flow(grid)
        else:
            if reference is None:
                raise ShapeError("operating_point(hold_generator=...) needs the reference operating point")
            if not 0 <= hold_generator < grid.n_generators:
                raise ShapeError(f"generator index {hold_generator} out of range 0..{grid.n_generators - 1}")
            b = int(grid.generators.bus[hold_generator])
            flow = power_flow(
                grid, hold=b, hold_voltage=complex(reference.V0[b]), hold_power=complex(reference.flow.S[b]), V0=reference.V0
            )
    g = grid.generators
    YL = load_admittances(grid, flow)
    Y_net = flow.Y - np.diag(YL)
    V = flow.V
    I_gen = (flow.Y @ V)[g.bus] - YL[g.bus] * V[g.bus]
    delta, E = machine_state(g, I_gen, V[g.bus])
    t = machine_terms(g, delta, E, V[g.bus])
    layout = state_layout(grid)
    x0 = np.zeros(layout.n)
    x0[layout.delta] = delta
    x0[layout.E] = E
    ha = g.has_avr
    x0[layout.vfd[ha]] = t["Efd"][ha]
    return PowerSystem(
        grid=grid,
        flow=flow,
        Y_load=YL,
        Y_net=Y_net,
        layout=layout,
        pss=pss_bank(g),
        x0=x0,
        V0=V.copy(),
        Pm=t["P"].copy(),
        Vfd_ref=t["Efd"].copy(),
        Vabs_ref=np.abs(V[g.bus]),
    )


__all__ = [
    "PSSBank",
    "PowerSystem",
    "StateLayout",
    "current_affine",
    "load_admittances",
    "machine_state",
    "machine_terms",
    "operating_point",
    "pss_bank",
    "pss_realization",
    "real_matrix",
    "state_layout",
]
