"""Time responses of a linear network under a saturated retrofit controller (limits, holds, anti-windup).

The plant G (eq. timesys) and the environment Ḡ are linear; only the controller is not: u = sat(u_c) or 0
during a hold (:mod:`retrofit_control.synthesis.antiwindup`).  The responses carry the cascade's upstream
state (ξ, x_a, x_K) = (x − x̂, x_a, x_K) (eq. coord), so the claim "the saturated upstream never sees the
environment" can be checked on any environment: the same d gives the same upstream trajectory.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.integrate import solve_ivp

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.errors import NumericalError, ShapeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.antiwindup import SaturatedRetrofitController, upstream_state


@dataclass(frozen=True, eq=False)
class SaturatedResponse:
    """Trajectories of :func:`simulate_saturated`.

    Attributes
    ----------
    t : numpy.ndarray, (N,)
    x : numpy.ndarray, (N, n)
        G's state.
    x_environment : numpy.ndarray, (N, n_e)
        Ḡ's state.
    x_controller : numpy.ndarray, (N, n_c)
        The controller's state (x̂, x_a, x_K, x_aw).
    z : numpy.ndarray, (N, dim z)
    u : numpy.ndarray, (N, dim u)
        Applied input.
    u_raw : numpy.ndarray, (N, dim u)
        The controller's command before the limit.
    upstream : numpy.ndarray, (N, n + n_a + n_K)
        (ξ, x_a, x_K) of the cascade (eq. coord, sstzd).
    held : numpy.ndarray of bool, (N,)
        The hold was active.
    """

    t: np.ndarray
    x: np.ndarray
    x_environment: np.ndarray
    x_controller: np.ndarray
    z: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    upstream: np.ndarray
    held: np.ndarray

    @property
    def time_saturated(self) -> float:
        """Seconds during which some channel was at its limit or held (sample count × sample time)."""
        if self.t.size < 2:
            return 0.0
        sat = np.any(np.abs(self.u - self.u_raw) > 0, axis=1) | self.held
        return float(np.sum(sat) * (self.t[1] - self.t[0]))


def _closed_loop_matrices(G: Subsystem, E: Environment, c: SaturatedRetrofitController):
    """The loop as a linear system driven by the dead-zone δ = u − u_c: state s = (x, x_e, x_c).

    The linear part is :func:`~retrofit_control.analysis.closed_loop.closed_loop` with the controller's
    (F, G_m, H, J).  Returns (A_s, B_δ, B_d, K_u): s' = A_s s + B_δ δ + B_d d, u_c = K_u s.
    """
    loop = closed_loop(G, E, LTI(c.F, c.G_m, c.H, c.J))
    B_delta = np.vstack([G.B, np.zeros((E.n_states, G.B.shape[1])), c.G_delta])
    return loop.A, B_delta, loop.B, loop.C[G.dims.z:]


def simulate_saturated(
    subsystem: Subsystem,
    environment: Environment,
    controller: SaturatedRetrofitController,
    t: np.ndarray,
    *,
    x0: np.ndarray | None = None,
    impulse: int | None = None,
    d: Callable[[float], np.ndarray] | None = None,
    hold: Callable[[float], bool] | None = None,
    x_environment0: np.ndarray | None = None,
    max_step: float = 0.005,
    method: str = "zoh",
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> SaturatedResponse:
    """Integrate G, Ḡ and the saturated controller (module docstring).

    The default ``method="zoh"`` is exact for the linear part (matrix exponential of the whole loop over
    steps of at most ``max_step``) and holds the dead-zone δ = u − u_c and d constant over each step at
    their values at the step's midpoint (δ from a predictor step: explicit midpoint); the other methods
    hand the nonlinear right-hand side to SciPy's ``solve_ivp`` (slow on stiff loops, a cross-check).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : SaturatedRetrofitController
        From :func:`~retrofit_control.synthesis.antiwindup.saturated_controller`.
    t : numpy.ndarray
        Increasing, uniformly spaced output times (uniform spacing needed by ``"zoh"`` only).
    x0 : numpy.ndarray, optional
        G's initial state (Ḡ and the controller start at rest).
    impulse : int, optional
        A unit impulse on disturbance channel ``impulse`` at t = 0 (x(0) = W e_i).
    d : callable, optional
        d(t), the disturbance (dim d).
    hold : callable, optional
        hold(t) → bool: the ride-through hold is active (the grid simulations decide it from abs(V_k)).
    x_environment0 : numpy.ndarray, optional
        Ḡ's initial state (default at rest).
    max_step : float
        Largest step of ``"zoh"`` (s).
    method : str
        ``"zoh"`` or a SciPy ``solve_ivp`` method (``"RK45"``, ``"BDF"``, …).
    rtol, atol : float
        Tolerances of the ``solve_ivp`` methods.

    Returns
    -------
    SaturatedResponse

    Raises
    ------
    ShapeError
        Sizes that do not fit, or a non-uniform ``t`` with ``"zoh"``.
    NumericalError
        The integration failed.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment)
    G.check_environment(E)
    c = controller
    if not isinstance(c, SaturatedRetrofitController):
        raise ShapeError(
            f"controller must be a SaturatedRetrofitController (rc.saturated_controller), got {type(c).__name__}"
        )
    dims = G.dims
    if c.n_inputs != dims.y + dims.w + dims.v or c.n_outputs != dims.u:
        raise ShapeError(f"the controller maps {c.n_inputs} inputs to {c.n_outputs}; G needs (y, w, v) → u of sizes "
                         f"{dims.y + dims.w + dims.v} → {dims.u}")  # fmt: skip
    t = np.asarray(t, dtype=float)
    n, ne, nc = G.n, E.n_states, c.n_states
    x_init = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
    if impulse is not None:
        x_init = x_init + G.W[:, int(impulse)]
    A_s, B_delta, B_d, K_u = _closed_loop_matrices(G, E, c)
    xe_init = np.zeros(ne) if x_environment0 is None else np.asarray(x_environment0, dtype=float).reshape(ne)
    s0 = np.concatenate([x_init, xe_init, np.zeros(nc)])

    def held_at(tt):
        return bool(hold(tt)) if hold is not None else False

    def dist(tt):
        return np.asarray(d(tt), dtype=float).reshape(-1) if d is not None else np.zeros(dims.d)

    if method == "zoh":
        dt = np.diff(t)
        if t.size < 2 or np.any(dt <= 0) or np.ptp(dt) > 1e-9 * max(abs(dt[0]), 1e-300):
            raise ShapeError("method 'zoh' needs at least two uniformly spaced, increasing times t")
        sub = max(1, int(np.ceil(dt[0] / max_step - 1e-9)))
        h = float(dt[0]) / sub
        ns, m_delta, m_d = A_s.shape[0], B_delta.shape[1], B_d.shape[1]
        big = np.zeros((ns + m_delta + m_d, ns + m_delta + m_d))
        big[:ns, :ns], big[:ns, ns:ns + m_delta], big[:ns, ns + m_delta:] = A_s, B_delta, B_d
        Phi = sla.expm(big * h)
        Ad, Bdel, Bdd = Phi[:ns, :ns], Phi[:ns, ns:ns + m_delta], Phi[:ns, ns + m_delta:]
        half = sla.expm(big * (h / 2))
        # the dead-zone at the step's midpoint, predicted with it held at the step's start (explicit midpoint)
        Kh_A, Kh_B, Kh_D = K_u @ half[:ns, :ns], K_u @ half[:ns, ns:ns + m_delta], K_u @ half[:ns, ns + m_delta:]
        S = np.empty((t.size, ns))
        s = s0.copy()
        for i in range(t.size):
            S[i] = s
            if i == t.size - 1:
                break
            for j in range(sub):
                tt = t[i] + j * h
                u_c = K_u @ s
                dd = dist(tt + h / 2) if d is not None else None
                delta = c.applied(u_c, held_at(tt)) - u_c
                u_mid = Kh_A @ s + Kh_B @ delta + (Kh_D @ dd if d is not None else 0.0)
                delta = c.applied(u_mid, held_at(tt + h / 2)) - u_mid
                s = Ad @ s + Bdel @ delta + (Bdd @ dd if d is not None else 0.0)
            if not np.all(np.isfinite(s)):
                raise NumericalError(f"the saturated simulation diverged to non-finite values by t = {t[i + 1]:.3g}")
    else:

        def rhs(tt, s):
            u_c = K_u @ s
            return A_s @ s + B_delta @ (c.applied(u_c, held_at(tt)) - u_c) + B_d @ dist(tt)

        sol = solve_ivp(rhs, (float(t[0]), float(t[-1])), s0, t_eval=t, rtol=rtol, atol=atol, method=method)
        if sol.status != 0:
            raise NumericalError(f"the saturated simulation failed at t = {sol.t[-1]:.3g}: {sol.message}")
        S = sol.y.T
    X, XE, XC = S[:, :n], S[:, n:n + ne], S[:, n + ne:]
    UC = S @ K_u.T
    held = np.array([held_at(tt) for tt in t], dtype=bool)
    U = np.array([c.applied(UC[i], held[i]) for i in range(t.size)]).reshape(t.size, dims.u)
    return SaturatedResponse(t=t, x=X, x_environment=XE, x_controller=XC, z=X @ G.S.T, u=U, u_raw=UC,
                             upstream=upstream_state(G, c, X, XC), held=held)  # fmt: skip


__all__ = ["SaturatedResponse", "simulate_saturated"]
