"""Time responses of the closed loop: z, u and, for a retrofit controller, the cascade parts ẑ and ž (Fig. 4, Fig. 9)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.saturation import simulate_saturated
from retrofit_control.errors import ShapeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.antiwindup import SaturatedRetrofitController
from retrofit_control.synthesis.retrofit import RetrofitController


@dataclass(frozen=True)
class Response:
    """Time response of a closed loop (:func:`simulate`).

    Attributes
    ----------
    t : numpy.ndarray, (N,)
        Time grid (s).
    z : numpy.ndarray, (N, dim z)
        Performance output.
    zhat, zcheck : numpy.ndarray or None, (N, dim z)
        ẑ and ž of the cascade (eq. sstzd), z = ẑ + ž; ``None`` unless the controller is a retrofit controller.
    u : numpy.ndarray, (N, dim u)
        Control input.
    """

    t: np.ndarray
    z: np.ndarray
    zhat: np.ndarray | None
    zcheck: np.ndarray | None
    u: np.ndarray


def _simulate(A, B, C, x0, t, inputs=None):
    """Exact ZOH simulation of x' = A x + B f, y = C x on a uniform grid (f piecewise constant)."""
    dt = t[1] - t[0]
    n = A.shape[0]
    if inputs is None:
        Ad = sla.expm(A * dt)
        Bd = np.zeros((n, 0))
        inputs = np.zeros((len(t), 0))
    else:
        m = B.shape[1]
        Mx = sla.expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
        Ad, Bd = Mx[:n, :n], Mx[:n, n:]
    X = np.empty((len(t), n))
    x = x0.astype(float).copy()
    for k in range(len(t)):
        X[k] = x
        x = Ad @ x + Bd @ inputs[k]
    return X @ C.T


def _saturated_response(G, E, controller, t, impulse, x0, d) -> Response:
    """:func:`simulate` for a controller behind a limit (``analysis.saturation.simulate_saturated``)."""
    n = G.n
    d_fn = None
    if d is not None:
        dt = t[1] - t[0]
        d_fn = lambda tt: d[min(int((tt - t[0]) / dt + 1e-9), len(t) - 1)]  # noqa: E731  held between samples
    r = simulate_saturated(G, E, controller, t, impulse=impulse, d=d_fn, x0=None if x0 is None else x0[:n],
                           x_environment0=None if x0 is None else x0[n:])  # fmt: skip
    xhat = r.x_controller[:, :n]
    return Response(t=t, z=r.z, zhat=(r.x - xhat) @ G.S.T, zcheck=xhat @ G.S.T, u=r.u)


def simulate(
    subsystem: Subsystem,
    environment: Environment,
    controller: RetrofitController | LTI | None,
    t: np.ndarray,
    *,
    impulse: int | None = None,
    x0: np.ndarray | None = None,
    d: np.ndarray | None = None,
) -> Response:
    """Impulse, initial-condition or forced response of the closed loop.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SaturatedRetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v); ``None``: no control.  ẑ and ž are computed for a RetrofitController only, and for
        a SaturatedRetrofitController (behind its limit, :func:`~retrofit_control.analysis.saturation.simulate_saturated`;
        ẑ = Sξ and ž = Sx̂ of the cascade, eq. coord; ``u`` is the applied input).
    t : numpy.ndarray
        Uniform time grid starting at 0.
    impulse : int, optional
        Index of the disturbance channel that receives a unit impulse at t = 0.
    x0 : numpy.ndarray, optional
        Initial state (x, x_e) of the network (the controller starts at rest).
    d : numpy.ndarray, optional
        Disturbance samples (len(t), dim d), held constant between samples.

    Returns
    -------
    Response
        z and u from the direct loop; ẑ and ž from the cascade (for a retrofit controller), so that
        z = ẑ + ž can be checked.
    """
    try:
        t = np.asarray(t, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"t must be an increasing uniform time grid of numbers, got {type(t).__name__} {t!r:.40}") from exc
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or t[1] <= t[0] or not np.allclose(np.diff(t), t[1] - t[0]):
        raise ShapeError("t must be an increasing uniform time grid with at least two points")
    G = as_subsystem(subsystem)
    environment = as_environment(environment, subsystem=G)
    dims = G.dims
    linear = controller.linear if isinstance(controller, SaturatedRetrofitController) else controller
    loop = closed_loop(G, environment, linear)
    n_loop = loop.n_states
    n0 = G.n + environment.n_states
    state0 = np.zeros(n_loop)
    if x0 is not None:
        try:
            x0 = np.asarray(x0, dtype=float).ravel()
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"x0 must be a finite initial state of numbers, got {x0!r:.40}") from exc
        if x0.size != n0 or not np.all(np.isfinite(x0)):
            raise ShapeError(
                f"x0 must be a finite initial state (x, x_e) of the network of size {G.n} + {environment.n_states} = "
                f"{n0}, got {x0.size} values (the controller always starts at rest)"
            )
        state0[:n0] = x0
    if impulse is not None:
        if isinstance(impulse, bool) or not 0 <= int(impulse) < dims.d:
            raise ShapeError(f"impulse must be a disturbance channel index in 0..{dims.d - 1}, got {impulse!r}")
        state0 += loop.B[:, impulse]
    if d is not None:
        try:
            d = np.asarray(d, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(f"d must be finite disturbance samples (numbers), got {d!r:.40}") from exc
        if d.ndim == 1 and dims.d == 1:
            d = d.reshape(-1, 1)
        if d.shape != (len(t), dims.d) or not np.all(np.isfinite(d)):
            raise ShapeError(
                f"d must be finite disturbance samples of shape (len(t), dim d) = ({len(t)}, {dims.d}), "
                f"got shape {d.shape}"
            )
    if isinstance(controller, SaturatedRetrofitController):
        return _saturated_response(G, environment, controller, t, impulse, x0, d)
    Y = _simulate(loop.A, loop.B, loop.C, state0, t, d)
    z, u = Y[:, : dims.z], Y[:, dims.z :]
    zhat = zcheck = None
    if isinstance(controller, RetrofitController):
        cas = cascade(G, environment, controller)
        full = cas.zcheck  # state (upstream, downstream), outputs ž
        nu_ = cas.upstream.n_states
        s0 = np.zeros(full.n_states)
        if impulse is not None:
            s0 += full.B[:, impulse]
        if x0 is not None:
            # ξ̂(0) = x(0) − x̂(0) = x(0) (x̂ = 0); ξ̌ = (x̂, x_e) = (0, x_e(0)); x_a(0) = 0
            s0[: G.n] += x0[: G.n]
            s0[nu_ + G.n : nu_ + n0] += x0[G.n :]
        C2 = np.vstack([np.hstack([cas.zhat.C, np.zeros((dims.z, cas.downstream.n_states))]), full.C])
        Y2 = _simulate(full.A, full.B, C2, s0, t, d)
        zhat, zcheck = Y2[:, : dims.z], Y2[:, dims.z :]
    return Response(t=t, z=z, zhat=zhat, zcheck=zcheck, u=u)
