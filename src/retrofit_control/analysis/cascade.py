"""The cascade of Theorem 3.3 (eq. coord, sstzd) and the bounds of Theorem 3.2.

The cascade coordinates give the upstream part (G⁺ closed with K̂, producing ẑ and ŵ) and the downstream
part (the pre-existing system driven by the modeling error, producing ž); :func:`cascade_formula` is the
frequency-domain identity (eq. casTzd) it realizes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import (
    ModalForm,
    block_lower_triangular_modal_form,
    cached_modal_form,
    matrix_scale,
    modal_form,
)
from retrofit_control.linalg.norms import modal_or_ab13dd_norm
from retrofit_control.linalg.verdicts import StabilityVerdict, cached_judge, combine, network_verdict
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.interconnect import loop_matrices, plus_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import design_loop
from retrofit_control.synthesis.retrofit import RetrofitController, as_retrofit_controller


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
    sizes : dict
        ``{"z", "w", "v", "u"}``: the signal sizes.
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
        :func:`~retrofit_control.linalg.norms.hinf_norm`); :func:`evaluate_retrofit` also reports the verdict.
        """
        return modal_or_ab13dd_norm(self.modal_forms[1], self.t_zd())

    @cached_property
    def modal_forms(self) -> tuple[ModalForm | None, ModalForm | None]:
        """Modal forms of the upstream state matrix and of the whole cascade's (``None`` where unavailable).

        The cascade's state matrix is block lower triangular (eq. sstzd); its modal form is assembled from
        the upstream's (small, one per design) and the downstream's, which is the pre-existing system's and
        is computed once per environment (:func:`retrofit_control.linalg.modal.cached_modal_form`).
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

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController
        From :func:`~retrofit_control.synthesis.retrofit.retrofit_controller`.

    Returns
    -------
    Cascade

    Raises
    ------
    SystemTypeError
        ``controller`` is not a RetrofitController, or another argument of the wrong type.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    controller = as_retrofit_controller(controller, caller="cascade")
    Mdl = controller.model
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


def cascade_verdict(cas: Cascade) -> StabilityVerdict:
    """Internal stability of the retrofit loop from its cascade (Theorem 3.3, eq. sstzd), block by block.

    The cascade's state matrix is block lower triangular, so its spectrum is the union of the upstream
    block's (G⁺ closed with K̂) and the pre-existing network's.  Each is judged at its own scale
    (:func:`retrofit_control.linalg.verdicts.judge`): a slow genuine mode of the upstream block is not
    measured against the controller's ‖A_K‖₁ and the pre-existing block's modes not against it at all.
    The pre-existing block is judged once per environment, with its proven null mode (the common angle)
    set aside (:func:`retrofit_control.linalg.verdicts.network_verdict`); no other mode is set aside.

    Parameters
    ----------
    cas : Cascade
        The retrofit loop's cascade (:func:`cascade`).

    Returns
    -------
    StabilityVerdict
    """
    known = cas.__dict__.get("modal_forms")  # the modal forms when already computed (a cached_property)
    up = cached_judge(cas.upstream.A, known[0] if known is not None else None)
    pre, _ = network_verdict(cas.downstream.A, cas.downstream.C, cached_modal_form(cas.downstream.A))
    return combine([up, pre], ["upstream block (G⁺ with K̂)", "pre-existing network"])


def cascade_formula(
    subsystem: Subsystem, environment: Environment, controller: RetrofitController, omega: np.ndarray
) -> np.ndarray:
    """T_zd(jω) from the matrix formula of Theorem 3.1, eq. (casTzd):

    T̂⁺_zd + G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd, each factor from its own frequency response.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController
        The retrofit controller.
    omega : numpy.ndarray
        Frequencies (rad/s).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(omega), dim z, dim d)``.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    controller = as_retrofit_controller(controller, caller="cascade_formula")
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


def bounds_hold(hinf: float, gamma_hat: float, gamma_check: float, rtol: float = 1e-6) -> bool:
    """Check eq. (Tul2): ``|γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺``, with a relative tolerance.

    Parameters
    ----------
    hinf : float
        ‖T_zd‖∞.
    gamma_hat : float
        γ̂⁺.
    gamma_check : float
        γ̌⁺.
    rtol : float
        Relative slack (times ``max(1, γ̂⁺ + γ̌⁺)``).

    Returns
    -------
    bool
        False for a non-finite ``hinf``.
    """
    if not np.isfinite(hinf):
        return False
    slack = rtol * max(1.0, gamma_hat + gamma_check)
    return bool(abs(gamma_check - gamma_hat) - slack <= hinf <= gamma_hat + gamma_check + slack)
