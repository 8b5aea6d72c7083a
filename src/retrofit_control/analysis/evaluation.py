"""Evaluation: closed loops, the cascade of Theorem 3.3, norms and bounds (Theorem 3.2), responses.

All closed loops are built here from the matrices of G, Ḡ and the controller; the cascade
coordinates (eq. coord, sstzd) give the upstream part (G⁺ closed with K̂, producing ẑ and ŵ) and the
downstream part (the pre-existing system driven by the modeling error, producing ž).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ShapeError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI, block_diag
from retrofit_control.linalg.modal import (
    ModalForm,
    block_lower_triangular_modal_form,
    cached_modal_form,
    matrix_scale,
    modal_form,
)
from retrofit_control.linalg.norms import (
    hinf_norm,
    hinf_norm_from_modal_form,
    stability_from_modal_form,
    stability_up_to_hidden_modes,
)
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.systems import Environment, Subsystem, loop_matrices
from retrofit_control.synthesis.module_controller import design_loop
from retrofit_control.synthesis.retrofit import RetrofitController, controller_lti


def closed_loop(subsystem: Subsystem, environment: Environment, controller=None) -> LTI:
    """The network with a controller u = K(y, w, v): d → (z, u), state (x, x_e, x_K).

    Parameters
    ----------
    subsystem, environment : Subsystem, Environment
        G and Ḡ.
    controller : RetrofitController or LTI or None
        Any controller with inputs ordered (y, w, v); ``None`` for the network without control
        (then the output is z only... and u = 0 rows are kept for a uniform shape).
    """
    G, E = subsystem, environment
    d = G.dims
    A0 = loop_matrices(G, E)
    ne = E.n_states
    n0 = G.n + ne
    K = controller_lti(controller)
    # measurement (y, w, v) as a function of (x, x_e)
    Mx = np.vstack([G.C, G.Gamma, E.D @ G.Gamma])
    Me = np.vstack([np.zeros((d.y + d.w, ne)), E.C])
    M = np.hstack([Mx, Me])
    Bu = np.vstack([G.B, np.zeros((ne, d.u))])
    Bd = np.vstack([G.W, np.zeros((ne, d.d))])
    Cz = np.hstack([G.S, np.zeros((d.z, ne))])
    if K is None:
        A, B = A0, Bd
        C = np.vstack([Cz, np.zeros((d.u, n0))])
    else:
        G.check_controller(K)
        nk = K.n_states
        A = np.block([[A0 + Bu @ K.D @ M, Bu @ K.C], [K.B @ M, K.A]])
        B = np.vstack([Bd, np.zeros((nk, d.d))])
        C = np.vstack([np.hstack([Cz, np.zeros((d.z, nk))]), np.hstack([K.D @ M, K.C])])
    names_out = tuple(f"z[{i}]" for i in range(d.z)) + tuple(f"u[{i}]" for i in range(d.u))
    return LTI(
        A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=tuple(f"d[{i}]" for i in range(d.d)), outputs=names_out
    )


def t_zd(loop: LTI, subsystem: Subsystem) -> LTI:
    """The d → z part of a :func:`closed_loop` result."""
    return loop.select(outputs=list(range(subsystem.dims.z)))


@dataclass(frozen=True, eq=False)
class Cascade:
    """The cascade realization of the retrofit loop (Theorem 3.3, eq. sstzd, Fig. fignewsigflow).

    Attributes
    ----------
    upstream : LTI
        d → (ẑ, ŵ, v̂, u): G⁺ closed with K̂; state (ξ̂, x_a, x_K).  Its d → ẑ part is T̂⁺_zd.
    downstream : LTI
        (ŵ, v̂) → ž: the pre-existing system driven by v − v̂ = Ḡ(ŵ + Γx̂) − v̂; state (x̂, x_e).
        Its state matrix is that of the pre-existing system.
    zhat, zcheck : LTI
        d → ẑ and d → ž (the latter the series of both parts).
    """

    upstream: LTI
    downstream: LTI
    zhat: LTI
    zcheck: LTI
    sizes: dict

    def t_zd(self) -> LTI:
        """d → z = ẑ + ž as one realization, state (upstream, downstream)."""
        up, zc = self.zhat, self.zcheck
        nu = self.upstream.n_states
        # zcheck's state is (upstream, downstream); share the upstream state with zhat.
        C = zc.C.copy()
        C[:, :nu] += up.C
        return LTI(zc.A, zc.B, C, zc.D + up.D)

    def hinf_norm(self) -> float:
        """‖T_zd‖∞ of the retrofit loop from :attr:`modal_forms` (AB13DD where unavailable); ``inf`` if unstable.

        Stability here is up to marginal modes hidden from d or z (the rule of
        :func:`~retrofit_control.norms.hinf_norm`); :func:`evaluate_retrofit` also reports the verdict.
        """
        return _norm(self.modal_forms[1], self.t_zd())

    @cached_property
    def modal_forms(self) -> tuple[ModalForm | None, ModalForm | None]:
        """Modal forms of the upstream state matrix and of the whole cascade's (``None`` where unavailable).

        The cascade's state matrix is block lower triangular (eq. sstzd); its modal form is assembled from
        the upstream's (small, one per design) and the downstream's, which is the pre-existing system's and
        is computed once per environment (:func:`retrofit_control.modal.cached_modal_form`).
        """
        up = modal_form(self.upstream.A)
        dn = cached_modal_form(self.downstream.A)
        if up is None or dn is None:
            return up, None
        A = self.zcheck.A
        nu = self.upstream.n_states
        return up, block_lower_triangular_modal_form(up, dn, A[nu:, :nu], matrix_scale(A))


def cascade(subsystem: Subsystem, environment: Environment, controller: RetrofitController) -> Cascade:
    """Cascade coordinates ξ̂ = x − x̂, ξ̌ = x̂ (eq. coord) of the retrofit loop (eq. sstzd).

    Works for dynamic K̂, Ḡ_apx and Ḡ.
    """
    G, E, Mdl = subsystem, environment, controller.model
    d = G.dims
    plus = plus_subsystem(G, Mdl)
    K = controller.module_controller.lti
    up_loop = design_loop(plus, K)  # outputs (z, u, ŵ), state (ξ̂, x_a, x_K)
    nk = K.n_states
    # v̂ = C_a x_a + D_a ŵ, read from the upstream state
    Cvhat = np.hstack([Mdl.D @ G.Gamma, Mdl.C, np.zeros((d.v, nk))])
    pz, pu, pw = d.z, d.u, d.w
    Cz, Cu, Cw = up_loop.C[:pz], up_loop.C[pz : pz + pu], up_loop.C[pz + pu :]
    upstream = LTI(up_loop.A, up_loop.B, np.vstack([Cz, Cw, Cvhat, Cu]), np.zeros((pz + pw + d.v + pu, d.d)))
    # downstream: x̂' = A x̂ + L (C_e x_e + D_e (ŵ + Γ x̂) − v̂),  x_e' = A_e x_e + B_e (ŵ + Γ x̂)
    ne = E.n_states
    A_dn = loop_matrices(G, E)
    B_dn = np.block([[G.L @ E.D, -G.L], [E.B, np.zeros((ne, d.v))]])
    C_dn = np.hstack([G.S, np.zeros((pz, ne))])
    downstream = LTI(A_dn, B_dn, C_dn, np.zeros((pz, pw + d.v)))
    zhat = LTI(upstream.A, upstream.B, Cz, np.zeros((pz, d.d)))
    # series upstream(ŵ, v̂) → downstream
    drive = upstream.C[pz : pz + pw + d.v]
    nu_, nd_ = upstream.n_states, downstream.n_states
    A = np.block([[upstream.A, np.zeros((nu_, nd_))], [downstream.B @ drive, downstream.A]])
    B = np.vstack([upstream.B, np.zeros((nd_, d.d))])
    C = np.hstack([np.zeros((pz, nu_)), downstream.C])
    zcheck = LTI(A, B, C, np.zeros((pz, d.d)))
    return Cascade(
        upstream=upstream,
        downstream=downstream,
        zhat=zhat,
        zcheck=zcheck,
        sizes={"z": pz, "w": pw, "v": d.v, "u": pu},
    )


@dataclass(frozen=True)
class Performance:
    """Numbers of one retrofit design under one environment (Theorem 3.2).

    Attributes
    ----------
    stable : bool
        The closed loop is internally stable (marginal modes unobservable from z allowed).
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    gamma_hat : float
        γ̂⁺ = ‖T̂⁺_zd‖∞, the assumed performance level.
    gamma_check : float
        γ̌⁺ = ‖G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd‖∞, the gap.
    bounds_hold : bool
        |γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺ (eq. Tul2), to a relative tolerance.
    max_real : float
        Largest real part of the closed-loop eigenvalues that z can see.
    """

    stable: bool
    hinf: float
    gamma_hat: float
    gamma_check: float
    bounds_hold: bool
    max_real: float


def loop_stability(A: np.ndarray, Cz: np.ndarray, mf: ModalForm | None = None) -> tuple[bool, float]:
    """Internal stability of a closed loop, up to marginal modes unobservable from z.

    Judged on ``mf``, a modal form of ``A``, when one is given and can decide
    (:func:`~retrofit_control.norms.stability_from_modal_form`), otherwise on the ordered Schur form
    (:func:`~retrofit_control.norms.stability_up_to_hidden_modes`); the rule is the same.

    Returns ``(stable, largest real part of the remaining eigenvalues)``.
    """
    verdict = stability_from_modal_form(mf, Cz)
    if verdict is not None:
        return verdict
    stable, mr, _ = stability_up_to_hidden_modes(A, Cz)
    return stable, mr


def bounds_hold(hinf: float, gamma_hat: float, gamma_check: float, rtol: float = 1e-6) -> bool:
    """Check eq. (Tul2): |γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺, with a relative tolerance."""
    if not np.isfinite(hinf):
        return False
    slack = rtol * max(1.0, gamma_hat + gamma_check)
    return bool(abs(gamma_check - gamma_hat) - slack <= hinf <= gamma_hat + gamma_check + slack)


def _norm(mf: ModalForm | None, system: LTI) -> float:
    """‖system‖∞ from a modal form of its state matrix, by AB13DD where that cannot be certified."""
    out = hinf_norm_from_modal_form(mf, system.B, system.C, system.D, A=system.A)
    return float(out[0]) if out is not None else hinf_norm(system, method="ab13dd")


@blas_pinned
def evaluate_retrofit(
    subsystem: Subsystem, environment: Environment, controller: RetrofitController, cas: Cascade | None = None
) -> Performance:
    """‖T_zd‖∞, γ̂⁺, γ̌⁺ and the check of Theorem 3.2 for one retrofit loop.

    Everything is computed on the cascade realization (eq. sstzd; same transfer function and eigenvalues
    as the direct loop, whose identity is tested), from one modal form of its state matrix
    (:attr:`Cascade.modal_forms`, the pre-existing block's part cached per environment).  Where the modal
    form is unavailable, stability is judged on the Schur form and the norms by AB13DD.  ``cas``, the
    loop's :func:`cascade` when the caller already has it, is used instead of building it again.
    """
    if cas is None:
        cas = cascade(subsystem, environment, controller)
    T = cas.t_zd()
    up_mf, mf = cas.modal_forms
    stable, mr = loop_stability(T.A, T.C, mf)
    g_hat = _norm(up_mf, cas.zhat)
    g_check = _norm(mf, cas.zcheck)
    hinf = _norm(mf, T) if stable else np.inf
    return Performance(
        stable=stable,
        hinf=hinf,
        gamma_hat=g_hat,
        gamma_check=g_check,
        bounds_hold=bounds_hold(hinf, g_hat, g_check),
        max_real=mr,
    )


@dataclass(frozen=True)
class LoopVerdict:
    """Stability and performance of one closed loop (:func:`evaluate_loop`).

    Attributes
    ----------
    stable : bool
        Internally stable up to marginal modes hidden from z.
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    max_real : float
        Largest real part of the eigenvalues that z can see.
    worst_eigenvalue : complex
        An eigenvalue with that real part (nan when there is none).
    """

    stable: bool
    hinf: float
    max_real: float
    worst_eigenvalue: complex


@blas_pinned
def evaluate_loop(subsystem: Subsystem, environment: Environment, controller=None) -> LoopVerdict:
    """Stability, ‖T_zd‖∞ and the worst visible eigenvalue of the loop of G, Ḡ and any controller.

    One modal form of the loop's state matrix serves the verdict, the norm and the eigenvalue (the
    pre-existing system's, ``controller=None``, is cached per environment); Schur form and AB13DD where it
    is unavailable.
    """
    loop = closed_loop(subsystem, environment, controller)
    dz = subsystem.dims.z
    mf = cached_modal_form(loop.A) if controller is None else modal_form(loop.A)
    stable, mr = loop_stability(loop.A, loop.C[:dz], mf)
    hinf = _norm(mf, t_zd(loop, subsystem)) if stable else np.inf
    lam = mf.lam if mf is not None else np.linalg.eigvals(loop.A)
    worst = complex(lam[np.argmin(np.abs(lam.real - mr))]) if lam.size and np.isfinite(mr) else complex("nan")
    return LoopVerdict(stable=stable, hinf=hinf, max_real=mr, worst_eigenvalue=worst)


def evaluate_controller(subsystem: Subsystem, environment: Environment, controller=None) -> tuple[bool, float, float]:
    """``(stable, ‖T_zd‖∞, max_real)`` of :func:`evaluate_loop`, for any controller (``None``: no control)."""
    v = evaluate_loop(subsystem, environment, controller)
    return v.stable, v.hinf, v.max_real


def no_control_hinf(subsystem: Subsystem, environment: Environment) -> float:
    """‖T_zd‖∞ of the pre-existing network without control."""
    return evaluate_controller(subsystem, environment, None)[1]


def interconnection_map(subsystem: Subsystem, controller) -> LTI:
    """G′_wv : v → w of G with the controller, environment removed (eq. intinv).

    For a retrofit controller it equals G_wv (Prop. 2.1, eq. gengqg).  State (x, x_K).
    """
    G = subsystem
    d = G.dims
    K = controller_lti(controller)
    G.check_controller(K)
    My = np.vstack([G.C, G.Gamma, np.zeros((d.v, G.n))])
    Kv = K.D[:, d.y + d.w :]
    Bkv = K.B[:, d.y + d.w :]
    A = np.block([[G.A + G.B @ K.D @ My, G.B @ K.C], [K.B @ My, K.A]])
    B = np.vstack([G.L + G.B @ Kv, Bkv])
    C = np.hstack([G.Gamma, np.zeros((d.w, K.n_states))])
    return LTI(A, B, C, np.zeros((d.w, d.v)))


def cascade_formula(
    subsystem: Subsystem, environment: Environment, controller: RetrofitController, omega: np.ndarray
) -> np.ndarray:
    """T_zd(jω) from the matrix formula of Theorem 3.1, eq. (casTzd):

    T̂⁺_zd + G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd, each factor from its own frequency response.
    Returns an array ``(len(omega), dim z, dim d)``.
    """
    G, E = subsystem, environment
    up = cascade(G, E, controller).upstream
    d = G.dims
    pz, pw = d.z, d.w
    Gzv, Gwv = G.transfer("z", "v"), G.transfer("w", "v")
    M = controller.model
    out = np.empty((len(omega), pz, d.d), dtype=complex)
    for k, w in enumerate(omega):
        Up = up.freqresp(w)
        That_zd, That_wd = Up[:pz], Up[pz : pz + pw]
        Eb = E.as_lti().freqresp(w)
        Delta = Eb - M.as_lti().freqresp(w)
        inner = np.linalg.solve(np.eye(d.v) - Eb @ Gwv.freqresp(w), Delta @ That_wd)
        out[k] = That_zd + Gzv.freqresp(w) @ inner
    return out


# ------------------------------------------------------------------------------ responses
@dataclass(frozen=True)
class Response:
    """Time response of a retrofit loop: ``t`` (N,), and ``z, zhat, zcheck`` (N, dim z), ``u`` (N, dim u)."""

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
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or t[1] <= t[0] or not np.allclose(np.diff(t), t[1] - t[0]):
        raise ShapeError("t must be an increasing uniform time grid with at least two points")
    G = subsystem
    dims = G.dims
    loop = closed_loop(G, environment, controller)
    n_loop = loop.n_states
    n0 = G.n + environment.n_states
    state0 = np.zeros(n_loop)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).ravel()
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
        d = np.asarray(d, dtype=float)
        if d.ndim == 1 and dims.d == 1:
            d = d.reshape(-1, 1)
        if d.shape != (len(t), dims.d) or not np.all(np.isfinite(d)):
            raise ShapeError(
                f"d must be finite disturbance samples of shape (len(t), dim d) = ({len(t)}, {dims.d}), "
                f"got shape {d.shape}"
            )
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


__all__ = [
    "Cascade",
    "LoopVerdict",
    "Performance",
    "Response",
    "block_diag",
    "bounds_hold",
    "cascade",
    "cascade_formula",
    "closed_loop",
    "evaluate_controller",
    "evaluate_loop",
    "evaluate_retrofit",
    "interconnection_map",
    "loop_stability",
    "no_control_hinf",
    "simulate",
    "t_zd",
]
