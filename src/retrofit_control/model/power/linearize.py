"""Analytic linearization of the grid DAE with the network eliminated, and the split at one generator.

With x' = f(x, V, u), 0 = g(x, V) (g: real and imaginary parts of I_dev − Y_net V per bus, V in
rectangular coordinates interleaved (V_r, V_i) per bus), the linearization at an operating point is

    A = f_x − f_V g_V⁻¹ g_x,   B = f_u,   V = −g_V⁻¹ g_x x   (:func:`linearize`).

The split at generator k (:func:`split_at_generator`) cuts the same equations in two:

* the subsystem G (eq. timesys): machine k with its AVR and PSS, driven by its bus voltage
  v = (Re V_k, Im V_k) (L = ∂f_k/∂V_k), with w = (δ_k, E_k), u = u_avr,k, d = ΔP_m,k, z = Δω_k and y
  = its states (or a chosen subset);
* the environment Ḡ : w → v (eq. envsys): every other machine and the whole network, generator k's own
  stator-current equation I_k(δ_k, E_k, V_k) = (Y_net V)_k included, so that v is its output.

Closing G with Ḡ (eq. presys) gives back A up to the state order and a diagonal scaling, eigenvalue
for eigenvalue.  The scaling (``balance=True``, the default) is LAPACK's balancing of the whole A (powers
of 2, exact): it brings ‖A‖₁ from 1.2e6 (the PSS path K_a/T_e·K_pss·T_L1p T_L2p/(T_pss T_L1 T_L2) into
V_fd) to about 260, which the stability tolerances (relative to ‖A‖) and the H∞ synthesis need.  Only
internal states are scaled: y, w, z still read the physical states, and u, d, v are unscaled.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ShapeError
from retrofit_control.model.power.dynamics import PowerSystem, machine_terms, real_matrix
from retrofit_control.model.systems import Environment, Subsystem


@dataclass(frozen=True, eq=False)
class Jacobians:
    """Partial derivatives of the DAE at one point (real matrices).

    Attributes
    ----------
    f_x : (n, n)
    f_V : (n, 2 n_bus)
        Columns interleaved (V_r, V_i) per bus.
    g_x : (2 n_bus, n)
    g_V : (2 n_bus, 2 n_bus)
    f_u : (n, n_gen)
        Column k: u_avr of machine k (zero for a machine without AVR).
    f_Pm : (n, n_gen)
        Column k: P_m of machine k.
    """

    f_x: np.ndarray
    f_V: np.ndarray
    g_x: np.ndarray
    g_V: np.ndarray
    f_u: np.ndarray
    f_Pm: np.ndarray


def jacobians(system: PowerSystem, x: np.ndarray | None = None, V: np.ndarray | None = None) -> Jacobians:
    """The analytic partial derivatives of f and g at (x, V) (default: the equilibrium).

    Parameters
    ----------
    system : PowerSystem
    x : numpy.ndarray, optional
    V : numpy.ndarray, optional
        Complex bus voltages.

    Returns
    -------
    Jacobians
    """
    ps = system
    g, L, pb = ps.generators, ps.layout, ps.pss
    x = ps.x0 if x is None else x
    V = ps.V0 if V is None else V
    n, nb, ng = L.n, ps.grid.n_buses, len(g)
    delta, E = x[L.delta], x[L.E]
    Vg = V[g.bus]
    t = machine_terms(g, delta, E, Vg)
    s, c, vc, vs = t["sin"], t["cos"], t["vc"], t["vs"]
    a, b = 1.0 / g.Xd_p, 1.0 / g.Xq
    r = g.Xd / g.Xd_p
    # P_out and E_fd
    dP_dd = a * E * vc - (a - b) * (vc * vc - vs * vs)
    dP_dE = a * vs
    dP_dVr = a * E * s - (a - b) * (s * vc + vs * c)
    dP_dVi = -a * E * c - (a - b) * (-c * vc + vs * s)
    dEfd_dd = (r - 1) * vs
    dEfd_dVr = -(r - 1) * c
    dEfd_dVi = -(r - 1) * s
    Vabs = np.abs(Vg)
    # currents
    dIr_dd = vs * s * a + (E - vc) * c * a + vc * c * b - vs * s * b
    dIi_dd = -vs * c * a + (E - vc) * s * a + vc * s * b + vs * c * b
    dIr_dE, dIi_dE = a * s, -a * c
    f_x = np.zeros((n, n))
    f_V = np.zeros((n, 2 * nb))
    g_x = np.zeros((2 * nb, n))
    f_u = np.zeros((n, ng))
    f_Pm = np.zeros((n, ng))
    w0 = ps.grid.omega0
    cr, ci = 2 * g.bus, 2 * g.bus + 1
    for k in range(ng):
        d_, o_, e_ = L.delta[k], L.omega[k], L.E[k]
        f_x[d_, o_] = w0
        f_x[o_, d_] = -dP_dd[k] / g.M[k]
        f_x[o_, o_] = -g.D[k] / g.M[k]
        f_x[o_, e_] = -dP_dE[k] / g.M[k]
        f_V[o_, cr[k]] = -dP_dVr[k] / g.M[k]
        f_V[o_, ci[k]] = -dP_dVi[k] / g.M[k]
        f_Pm[o_, k] = 1.0 / g.M[k]
        f_x[e_, d_] = -dEfd_dd[k] / g.Td_p[k]
        f_x[e_, e_] = -r[k] / g.Td_p[k]
        f_V[e_, cr[k]] = -dEfd_dVr[k] / g.Td_p[k]
        f_V[e_, ci[k]] = -dEfd_dVi[k] / g.Td_p[k]
        if g.has_avr[k]:
            v_ = L.vfd[k]
            f_x[e_, v_] = 1.0 / g.Td_p[k]
            ka_te = g.Ka[k] / g.Te[k]
            f_x[v_, v_] = -1.0 / g.Te[k]
            f_V[v_, cr[k]] = -ka_te * Vg[k].real / Vabs[k]
            f_V[v_, ci[k]] = -ka_te * Vg[k].imag / Vabs[k]
            f_u[v_, k] = -ka_te
            if g.has_pss[k]:
                p_ = L.pss[k]
                f_x[v_, o_] = ka_te * pb.D[k]
                f_x[v_, p_] = ka_te * pb.C[k]
                f_x[np.ix_(p_, p_)] = pb.A[k]
                f_x[p_, o_] = pb.B[k]
        g_x[cr[k], d_], g_x[ci[k], d_] = dIr_dd[k], dIi_dd[k]
        g_x[cr[k], e_], g_x[ci[k], e_] = dIr_dE[k], dIi_dE[k]
    g_V = -real_matrix(ps.Y_net)
    # ∂I/∂V of each machine (M(δ) of current_affine)
    g_V[cr, cr] += (b - a) * s * c
    g_V[cr, ci] += -(a * s * s + b * c * c)
    g_V[ci, cr] += a * c * c + b * s * s
    g_V[ci, ci] += (a - b) * s * c
    return Jacobians(f_x, f_V, g_x, g_V, f_u, f_Pm)


@dataclass(frozen=True, eq=False)
class LinearGrid:
    """The whole grid linearized with the network eliminated.

    Attributes
    ----------
    A : numpy.ndarray
        f_x − f_V g_V⁻¹ g_x, states in :attr:`names` order.
    B_u, B_Pm : numpy.ndarray
        Inputs u_avr and P_m of every machine (one column per machine).
    C_V : numpy.ndarray
        −g_V⁻¹ g_x: the bus voltages (interleaved V_r, V_i per bus) as functions of the state.
    names : tuple of str
    system : PowerSystem
    """

    A: np.ndarray
    B_u: np.ndarray
    B_Pm: np.ndarray
    C_V: np.ndarray
    names: tuple
    system: PowerSystem


def linearize(system: PowerSystem) -> LinearGrid:
    """Linearize the grid DAE at its equilibrium with the network eliminated (module docstring).

    Parameters
    ----------
    system : PowerSystem
        From :func:`~retrofit_control.model.power.dynamics.operating_point`.

    Returns
    -------
    LinearGrid
    """
    J = jacobians(system)
    C_V = -np.linalg.solve(J.g_V, J.g_x)
    return LinearGrid(
        A=J.f_x + J.f_V @ C_V, B_u=J.f_u, B_Pm=J.f_Pm, C_V=C_V, names=system.layout.names, system=system
    )


@dataclass(frozen=True, eq=False)
class GridSplit:
    """The grid split at one generator: G (the machine with AVR and PSS) and its environment Ḡ.

    Attributes
    ----------
    subsystem : Subsystem
        G of eq. (timesys): v = (Re V_k, Im V_k), w = (δ_k, E_k), u = u_avr, d = ΔP_m, z and y as chosen.
    environment : Environment
        Ḡ : w → v of eq. (envsys), states: the other machines' states in order.
    generator : int
        Machine index k (0-based).
    bus_number : int
        Its bus number.
    subsystem_states : numpy.ndarray of int
        Positions of G's states in the whole state (:attr:`LinearGrid.names`).
    environment_states : numpy.ndarray of int
        Positions of Ḡ's states in the whole state.
    state_names : tuple of str
        Names of G's states.
    y_states, z_states : tuple of str
        What y and z measure.
    system : PowerSystem
    scaling : numpy.ndarray
        Physical state = scaling × realization state, for (x_G, x_Ḡ) in :meth:`permutation` order (all
        ones with ``balance=False``).
    """

    subsystem: Subsystem
    environment: Environment
    generator: int
    bus_number: int
    subsystem_states: np.ndarray
    environment_states: np.ndarray
    state_names: tuple
    y_states: tuple
    z_states: tuple
    system: PowerSystem
    scaling: np.ndarray

    def permutation(self) -> np.ndarray:
        """Whole-state positions of the closed loop's state (x_G, x_Ḡ) of eq. (timepre)."""
        return np.concatenate([self.subsystem_states, self.environment_states])

    @property
    def state_scale(self) -> np.ndarray:
        """The scaling in the whole state's (layout) order, for ``split_at_generator(scale=...)``."""
        out = np.empty(self.scaling.size)
        out[self.permutation()] = self.scaling
        return out


#: State names of a machine with AVR and PSS, as accepted by ``y`` and ``z`` of :func:`split_at_generator`.
MACHINE_STATES = ("delta", "omega", "E", "Vfd", "pss1", "pss2", "pss3")
#: Symbol and unit of each machine state in signal labels (deviations from the operating point; per unit (pu) on the
#: system base, angles in rad).
STATE_LABELS = {"delta": ("Δδ", "rad"), "omega": ("Δω", "pu"), "E": ("ΔE", "pu"), "Vfd": ("ΔV_fd", "pu"),
                "pss1": ("Δx_pss1", "pu"), "pss2": ("Δx_pss2", "pu"), "pss3": ("Δx_pss3", "pu")}


def signal_labels(bus_number: int, y_states: Sequence[str], z_states: Sequence[str]) -> dict[str, tuple[str, ...]]:
    """Physical names, with units, of the signals of the subsystem split at the generator of ``bus_number``.

    Parameters
    ----------
    bus_number : int
        Bus number of the machine (e.g. 13).
    y_states, z_states : sequence of str
        Machine states measured by y and weighted in z (names of :data:`MACHINE_STATES`).

    Returns
    -------
    dict
        Group (v, d, u, w, z, y) → labels such as ``"Δω13 [pu]"`` (z) or ``"Δδ13 (w) [rad]"`` (w and y
        name the same states as z, so they carry their role), for :class:`~retrofit_control.model.systems.Subsystem`.
    """
    n = int(bus_number)

    def state(name: str, role: str = "") -> str:
        sym, unit = STATE_LABELS[name]
        return f"{sym}{',' if sym[-1].isdigit() else ''}{n}{role} [{unit}]"

    return {"v": (f"ΔRe V{n} [pu]", f"ΔIm V{n} [pu]"), "d": (f"ΔP_m{n} [pu]",), "u": (f"u_avr{n} [pu]",),
            "w": (state("delta", " (w)"), state("E", " (w)")), "z": tuple(state(s) for s in z_states),
            "y": tuple(state(s, " (y)") for s in y_states)}


def _resolve(names: Sequence[str] | None, available: tuple[str, ...], what: str, default: tuple[str, ...]) -> list[int]:
    chosen = default if names is None else tuple(names)
    idx = []
    for nm in chosen:
        if nm not in available:
            raise ShapeError(f"{what}: unknown state {nm!r}; the generator's states are {', '.join(available)}")
        if available.index(nm) in idx:
            raise ShapeError(f"{what}: state {nm!r} is given twice; name each state once")
        idx.append(available.index(nm))
    if not idx and what == "z":
        raise ShapeError("z: give at least one state (default omega)")
    return idx


def split_at_generator(
    system: PowerSystem,
    generator: int,
    *,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    jac: Jacobians | None = None,
    balance: bool = True,
    scale: np.ndarray | None = None,
) -> GridSplit:
    """Split the linearized grid at machine ``generator`` into G and Ḡ (module docstring).

    Parameters
    ----------
    system : PowerSystem
    generator : int
        Machine index (0-based; machine k sits at bus ``grid.generator_bus_number(k)``).
    y : sequence of str, optional
        G's states measured by y (of :data:`MACHINE_STATES` that the machine has); default all.
    z : sequence of str, optional
        G's states in z; default ``("omega",)``: z = Δω_k.
    jac : Jacobians, optional
        Precomputed :func:`jacobians` of ``system``.
    balance : bool
        Realize G and Ḡ in the balanced coordinates of the whole A (module docstring); physical
        coordinates with ``False``.
    scale : numpy.ndarray, optional
        The state scaling to use instead (physical = scale × realization, whole state in layout order,
        :attr:`GridSplit.state_scale`), e.g. the nominal split's, so that a post-contingency split at the
        same operating point of machine k has exactly the same G.

    Returns
    -------
    GridSplit

    Raises
    ------
    ShapeError
        ``generator`` out of range, the machine has no AVR (no input u), or an unknown state name.
    """
    ps = system
    grid, g, L = ps.grid, ps.generators, ps.layout
    ng = len(g)
    if not (isinstance(generator, int | np.integer) and 0 <= generator < ng):
        raise ShapeError(f"generator index {generator!r} out of range: the grid has machines 0..{ng - 1}")
    k = int(generator)
    if not g.has_avr[k]:
        raise ShapeError(f"the machine at bus {grid.generator_bus_number(k)} has no AVR, so no input u_avr to retrofit")
    J = jacobians(ps) if jac is None else jac
    sk = L.machine_states(k)
    so = np.setdiff1d(np.arange(L.n), sk)
    available = tuple(MACHINE_STATES[: len(sk)]) if g.has_pss[k] else MACHINE_STATES[:4]
    bus = int(g.bus[k])
    vcols = np.array([2 * bus, 2 * bus + 1])
    # G: machine k with V_k as input
    A = J.f_x[np.ix_(sk, sk)]
    Lm = J.f_V[np.ix_(sk, vcols)]
    B = J.f_u[sk, k : k + 1]
    W = J.f_Pm[sk, k : k + 1]
    wrows = [available.index("delta"), available.index("E")]
    iz = _resolve(z, available, "z", ("omega",))
    iy = _resolve(y, available, "y", available)
    # environment: V = H (g_xo x_o + g_w w), H = −g_V⁻¹
    H_gx = -np.linalg.solve(J.g_V, np.hstack([J.g_x[:, so], J.g_x[:, sk[wrows]]]))
    Hxo, Hw = H_gx[:, : so.size], H_gx[:, so.size :]
    fVo = J.f_V[so]
    Ae = J.f_x[np.ix_(so, so)] + fVo @ Hxo
    Be = fVo @ Hw
    Ce = Hxo[vcols]
    De = Hw[vcols]
    if scale is not None:
        scale = np.asarray(scale, dtype=float)
    elif balance:
        A_full = J.f_x + J.f_V @ (-np.linalg.solve(J.g_V, J.g_x))
        scale = sla.matrix_balance(A_full, permute=False, separate=True)[1][0]
    else:
        scale = np.ones(L.n)
    tg, te = scale[sk], scale[so]
    A, B, Lm, W = A * tg[None, :] / tg[:, None], B / tg[:, None], Lm / tg[:, None], W / tg[:, None]
    Ae, Be, Ce = Ae * te[None, :] / te[:, None], Be / te[:, None], Ce * te[None, :]
    eye = np.diag(tg)
    G = Subsystem(
        A=A, B=B, L=Lm, W=W, Gamma=eye[wrows], S=eye[iz], C=eye[iy],
        name=f"generator {grid.generator_bus_number(k)}",
        labels=signal_labels(grid.generator_bus_number(k), [available[i] for i in iy], [available[i] for i in iz]),
    )  # fmt: skip
    env = Environment(Ae, Be, Ce, De, name=f"{grid.name} seen from generator {grid.generator_bus_number(k)}")
    names = tuple(L.names[i] for i in sk)
    return GridSplit(
        subsystem=G,
        environment=env,
        generator=k,
        bus_number=grid.generator_bus_number(k),
        subsystem_states=sk,
        environment_states=so,
        state_names=names,
        y_states=tuple(available[i] for i in iy),
        z_states=tuple(available[i] for i in iz),
        system=ps,
        scaling=np.concatenate([tg, te]),
    )


__all__ = [
    "GridSplit",
    "Jacobians",
    "LinearGrid",
    "MACHINE_STATES",
    "STATE_LABELS",
    "jacobians",
    "linearize",
    "signal_labels",
    "split_at_generator",
]
