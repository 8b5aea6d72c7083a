"""The scenarios and the response of the nonlinear grid simulation
(:mod:`retrofit_control.analysis.grid_simulation`), and how its controller measures v.

:class:`FaultScenario` (a fault cleared by tripping a branch: d = 0, a grid-side event) and
:class:`MechanicalPowerScenario` (the machine's own ΔP_m,k, d of the exported case) say what happens;
:class:`FaultResponse` holds the trajectories of a run.

**The interface measurement v.**  The exported case's v is (Re, Im) of V_k − V_k*: rectangular, absolute
coordinates.  After a trip, or under a ΔP_m step without governors, the whole grid rotates (all angles
drift together) and V_k − V_k* grows although nothing changed locally.  ``interface="polar"`` (the
default) reads v through the magnitude and the bus angle, mapped by the same first-order map,

    v = Δabs(V_k) · e^{jθ₀} + j V₀ Δθ,    Δθ = Δδ_k + wrap(∠V_k − δ_k − (θ₀ − δ_k*)),

with V₀ = V_k* = abs(V₀) e^{jθ₀} and wrap to (−π, π]: Δθ is measured continuously through the machine angle
(the internal angle δ_k − ∠V_k stays well inside ±π while the machine keeps synchronism), so it never
wraps.  Since V_k = (abs(V₀) + Δabs(V)) e^{j(θ₀ + Δθ)} = V₀ + Δabs(V) e^{jθ₀} + j V₀ Δθ + O(Δ²), the polar v equals the
rectangular one to first order: the linearization, the exported case and Theorem 3.3 are unchanged.  It
is exact under a common rotation φ of every angle (δ_j → δ_j + φ, V → V e^{jφ}): then w = (φ, 0) and
v = j V₀ φ, which is what the linearization's own rotation mode reads, for any φ; the rectangular v reads
V₀(e^{jφ} − 1) instead.  ``interface="rectangular"`` keeps the exported case's literal deviation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.linearize import MACHINE_STATES

#: The interface measurements of v (module docstring).
INTERFACES = ("polar", "rectangular")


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


@dataclass(frozen=True)
class MechanicalPowerScenario:
    """The machine's own disturbance: ΔP_m of one generator, a step or a ramp (d of the exported case).

    ΔP_m(t) = 0 before ``t_start``, rises linearly to ``size`` over ``ramp`` seconds (``ramp = 0``: a step)
    and stays there until ``t_end``.

    Attributes
    ----------
    generator : int
        Machine index (0-based).
    size : float
        ΔP_m in per unit of the system base (e.g. 5 % of the machine's P_m: ``0.05 * system.Pm[k]``).
    t_start : float
        Start of the step or ramp (s).
    ramp : float
        Duration of the ramp (s); 0 for a step.
    t_end : float
        End of the simulation (s).
    """

    generator: int
    size: float
    t_start: float = 1.0
    ramp: float = 0.0
    t_end: float = 20.0

    @property
    def kind(self) -> str:
        """``"step"`` or ``"ramp"``."""
        return "step" if self.ramp == 0 else "ramp"

    def delta_pm(self, t: float) -> float:
        """ΔP_m at time ``t`` (per unit).

        Parameters
        ----------
        t : float
            Seconds.
        """
        if t < self.t_start:
            return 0.0
        if self.ramp > 0 and t < self.t_start + self.ramp:
            return self.size * (t - self.t_start) / self.ramp
        return float(self.size)


@dataclass(frozen=True, eq=False)
class FaultResponse:
    """The simulated trajectories (of a fault or of a ΔP_m scenario).

    Attributes
    ----------
    t : numpy.ndarray (N,)
    omega : numpy.ndarray (N, n_gen)
        Δω of every machine (per unit).
    delta : numpy.ndarray (N, n_gen)
        δ of every machine (rad).
    vabs : numpy.ndarray (N, n_gen)
        Terminal voltage magnitudes abs(V) of every machine bus (per unit).
    u : numpy.ndarray (N,)
        The applied input u_avr of the controlled machine (zeros without controller).
    controlled : int or None
        Index of the controlled machine.
    evaluations : int
        Right-hand-side evaluations.
    u_raw : numpy.ndarray (N,)
        The controller's command before the limit and the hold (= ``u`` for an unlimited linear controller).
    held : numpy.ndarray of bool (N,)
        The ride-through hold was active.
    efd : numpy.ndarray (N, n_gen)
        Field voltage E_fd = (X_d/X'_d) E − (X_d/X'_d − 1) v_c of every machine (per unit, physical).
    delta_pm : numpy.ndarray (N, n_gen)
        The ΔP_m applied to every machine (per unit).
    interface : str
        How v was measured (``"polar"`` or ``"rectangular"``).
    limit : float
        The limit on abs(u) (``inf``: none).
    """

    t: np.ndarray
    omega: np.ndarray
    delta: np.ndarray
    vabs: np.ndarray
    u: np.ndarray
    controlled: int | None
    evaluations: int
    u_raw: np.ndarray | None = None
    held: np.ndarray | None = None
    efd: np.ndarray | None = None
    delta_pm: np.ndarray | None = None
    interface: str = "polar"
    limit: float = float("inf")

    @property
    def time_saturated(self) -> float:
        """Seconds during which the command was clipped or held (sample count × sample time)."""
        if self.t.size < 2 or self.u_raw is None:
            return 0.0
        sat = np.abs(self.u_raw - self.u) > 1e-12 * max(1.0, float(np.max(np.abs(self.u_raw))))
        if self.held is not None:
            sat = sat | self.held
        return float(np.sum(sat) * (self.t[1] - self.t[0]))


def measurement_matrix(ps: PowerSystem, k: int, y_states: Sequence[str]) -> np.ndarray:
    """Selection matrix of the controller's (y, w) from the grid's state x, with two zero rows where v
    (:func:`interface_measurement`) goes.

    Parameters
    ----------
    ps : PowerSystem
        The grid at its operating point.
    k : int
        Machine index of the controlled generator.
    y_states : sequence of str
        The machine's states y measures (names of :data:`~retrofit_control.model.power.linearize.MACHINE_STATES`).
    """
    L = ps.layout
    sk = L.machine_states(k)
    names = list(MACHINE_STATES[: sk.size]) if ps.generators.has_pss[k] else list(MACHINE_STATES[:4])
    rows = [sk[names.index(s)] for s in y_states] + [sk[names.index("delta")], sk[names.index("E")]]
    Mx = np.zeros((len(rows) + 2, L.n))
    Mx[np.arange(len(rows)), rows] = 1.0
    return Mx


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def interface_measurement(
    V: complex, delta: float, V0: complex, delta0: float, interface: str = "polar"
) -> tuple[np.ndarray, np.ndarray]:
    """The interface measurement v (Re, Im) of a bus voltage and its derivative with respect to (Re V, Im V).

    Polar (module docstring): v = Δabs(V)·e^{jθ₀} + jV₀·Δθ with Δθ = Δδ + wrap(∠V − δ − (θ₀ − δ*)), identical
    to first order to the rectangular V − V₀ (the first-order map of V = abs(V) e^{jθ} at V₀) and exact under a
    common rotation of all angles.  The machine angle enters Δθ only to unwrap it (∂Δθ/∂δ = 0).

    Parameters
    ----------
    V : complex
        The bus voltage V_k.
    delta : float
        The machine angle δ_k (rad).
    V0 : complex
        The bus voltage at the operating point, V_k* = abs(V₀) e^{jθ₀}.
    delta0 : float
        The machine angle at the operating point, δ_k*.
    interface : str
        ``"polar"`` or ``"rectangular"`` (v = V − V₀).

    Returns
    -------
    v : numpy.ndarray, (2,)
        (Re, Im) of the measured deviation.
    dv_dV : numpy.ndarray, (2, 2)
        ∂v/∂(Re V, Im V) (the identity for ``"rectangular"``, and at V = V₀ for ``"polar"``).
    """
    if interface == "rectangular":
        dv = complex(V) - complex(V0)
        return np.array([dv.real, dv.imag]), np.eye(2)
    a0, th0 = abs(V0), np.angle(V0)
    mag = abs(V)
    dth = (delta - delta0) + float(_wrap(np.angle(V) - delta - (th0 - delta0)))
    e0 = np.array([np.cos(th0), np.sin(th0)])
    jv0 = a0 * np.array([-np.sin(th0), np.cos(th0)])  # j V₀ as (Re, Im)
    v = (mag - a0) * e0 + dth * jv0
    d_mag = np.array([V.real, V.imag]) / mag
    d_ang = np.array([-V.imag, V.real]) / (mag * mag)
    return v, np.outer(e0, d_mag) + np.outer(jv0, d_ang)


__all__ = [
    "INTERFACES",
    "FaultResponse",
    "FaultScenario",
    "MechanicalPowerScenario",
    "interface_measurement",
    "measurement_matrix",
]
