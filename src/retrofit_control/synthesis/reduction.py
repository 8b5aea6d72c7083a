"""Reduced-order and band-limited module controllers, with the guarantee of Theorem 3.3 intact.

Theorem 3.3 needs only that K̂ stabilizes G⁺ (eq. localstab): any K̂ᵣ that does, of any order, gives a
retrofit controller K = K̂ᵣ ∘ XR that keeps every admissible environment stable.  So K̂ is reduced (never
K itself: ``control.balred(K, r)`` reduces the rectifier with it and breaks the cascade of eq. sstzd) and
every reduced K̂ᵣ is *re-verified* with the proven three-valued verdict on the design loop
(:func:`~retrofit_control.synthesis.stabilization.prove_stabilizing`); the performance lost is reported
as γ̂⁺ = ‖T̂⁺_zd‖∞ (eq. Tul2: the design model's own closed loop, which needs no Ḡ) against the full order.

Methods (:data:`METHODS`):

* ``"weighted"`` (default): closed-loop frequency-weighted balanced *residualization* of K̂'s stable part:
  Enns' (1984) weighted gramians with the two-sided closed-loop weights Wᵢ : (d, e) → (ŷ, ŵ) and
  Wₒ : e → (z, u) of the design loop (e added to u; :func:`closed_loop_weights`), which map a controller
  error ΔK to the closed-loop change Wₒ ΔK Wᵢ (and whose e-column P(I − K̂P)⁻¹ is the stability weight of
  Anderson & Liu 1989), then a singular-perturbation approximation in those coordinates (DC gain kept;
  Liu & Anderson 1989; Obinata & Anderson 2001, ch. 3-4).  Truncating instead was measured worse: on the
  paper's network it lost stability below 9 states, residualizing keeps it from 1.
* ``"balanced"``: balanced truncation of K̂ (SLICOT AB09MD: the unstable part kept, the stable part
  truncated; Zhou, Doyle & Glover 1996, ch. 7), open loop: blind to G⁺.
* ``"spa"``: singular-perturbation approximation (balanced residualization, SLICOT AB09ND): as
  ``"balanced"`` with K̂'s DC gain kept.
* ``"residualize"``: modal residualization of K̂'s fastest modes (the regularization's fast estimator
  poles near −1/ε): K̂ = K̂_slow + K̂_fast, K̂_fast replaced by its DC gain.  Also the bandwidth limit
  (:func:`limit_bandwidth`): the result has no pole faster than the slowest one removed.
* ``"coprime"``: balanced truncation of K̂'s normalized left coprime factors [Ñ M̃] (K̂ = M̃⁻¹Ñ,
  M̃M̃* + ÑÑ* = I; :func:`left_coprime_factors`), K̂ᵣ = M̃ᵣ⁻¹Ñᵣ rebuilt (Meyer 1990; McFarlane & Glover 1990;
  Zhou, Doyle & Glover 1996, §19.4).  The factors are stable even when K̂ is not, so the whole of K̂ is reduced
  (no unstable part kept aside); open loop: blind to G⁺.
* ``"coprime_weighted"``: the same factors, balanced in Enns' gramians with the input weight
  [−P; I](M̃ − ÑP)⁻¹ of the design loop (P : u → (ŷ, ŵ) of G⁺): the loop with K̂ᵣ stays stable while
  ‖[Ñ − Ñᵣ, M̃ − M̃ᵣ] [−P; I](M̃ − ÑP)⁻¹‖∞ < 1 (the stability-preserving controller reduction of Liu, Anderson
  & Ly 1990; Anderson & Liu 1989), then residualized (DC gain kept; :func:`coprime_weight`).

Measured on the paper's network (k_c = 4, bt8) and the 68-bus grid: see ``docs/guide/installable.md``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ParameterError, UnstabilizableError
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    as_module_controller,
    balanced_design_model,
    controller_from_matrices,
    design_key,
    design_loop,
    design_model,
)
from retrofit_control.synthesis.reduction_methods import (  # noqa: F401 - moved there, still importable from here
    METHODS,
    closed_loop_weights,
    coprime_weight,
    left_coprime_factors,
    reduce_realization,
    split_modes,
    weighted_gramians,
)
from retrofit_control.synthesis.stabilization import NOT_STABILIZING, StabilizationProof

#: Default method (measured: the smallest stabilizing order and the smallest γ̂⁺ loss, ``docs/guide/installable.md``).
DEFAULT_METHOD = "weighted"
#: Default relative tolerance of ``order="auto"`` on γ̂⁺ = ‖T̂⁺_zd‖∞.
DEFAULT_TOL = 0.05


@dataclass(frozen=True)
class Reduction:
    """How a module controller was reduced (``ModuleController.info["reduction"]``, ``report.json``).

    Attributes
    ----------
    method : str
        One of :data:`METHODS` (``"bandwidth"`` for :func:`limit_bandwidth`).
    full_order : int
        States of the K̂ reduced.
    order : int
        States of the result.
    gamma_hat_full, gamma_hat : float
        γ̂⁺ = ‖T̂⁺_zd‖∞ of the design loop (G⁺ with K̂, eq. localstab) at full and at the reduced order.
    verdict : str
        The proven verdict that the reduced K̂ stabilizes G⁺ (always ``"stable"`` for a returned controller).
    reason : str
        How it was reached.
    tol : float or None
        The tolerance of ``order="auto"`` (``None`` for a given order).
    fastest_pole_full, fastest_pole : float
        Largest modulus of an eigenvalue of A_K before and after (rad/s; 0 for a static K̂).
    tried : tuple
        ``(order, verdict, γ̂⁺)`` of every order tried (``"auto"``).
    """

    method: str
    full_order: int
    order: int
    gamma_hat_full: float
    gamma_hat: float
    verdict: str
    reason: str
    tol: float | None = None
    fastest_pole_full: float = 0.0
    fastest_pole: float = 0.0
    tried: tuple = ()

    @property
    def loss(self) -> float:
        """Relative rise of γ̂⁺: γ̂⁺ᵣ / γ̂⁺ − 1."""
        return self.gamma_hat / self.gamma_hat_full - 1.0

    def as_json(self) -> dict:
        """JSON-ready dict (non-finite numbers become ``None``)."""
        def f(x):
            return float(x) if x is not None and np.isfinite(x) else None
        return {"method": self.method, "full_order": self.full_order, "order": self.order,
                "gamma_hat_full": f(self.gamma_hat_full), "gamma_hat": f(self.gamma_hat),
                "relative_loss": f(self.loss), "tol": self.tol, "stabilizes": self.verdict,
                "reason": self.reason, "fastest_pole_full": f(self.fastest_pole_full),
                "fastest_pole": f(self.fastest_pole)}


def fastest_pole(K: LTI | ModuleController) -> float:
    """The largest modulus abs(λ) of an eigenvalue of K̂'s state matrix (rad/s; 0 for a static K̂).

    Parameters
    ----------
    K : LTI or ModuleController
        K̂.

    Returns
    -------
    float
    """
    A = (K.lti if isinstance(K, ModuleController) else K).A
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


# ----------------------------------------------------------------------------- public API
def _gamma_hat(plus: Subsystem, K: LTI) -> float:
    """γ̂⁺ = ‖T̂⁺_zd‖∞: d → z of the design loop (inf unless stable)."""
    loop = design_loop(plus, K)
    return float(hinf_norm(loop.select(outputs=list(range(plus.dims.z)))))


def gamma_hat(subsystem: Subsystem, module_controller: ModuleController, model: Environment | None = None) -> float:
    """γ̂⁺ = ‖T̂⁺_zd‖∞ of G⁺ closed with K̂ (eq. Tul2's upstream part; ``inf`` unless stable).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx.

    Returns
    -------
    float
    """
    G = as_subsystem(subsystem)
    M = as_environment(model, argument="model", allow_none=True)
    khat = as_module_controller(module_controller, G)
    plus = balanced_design_model(design_model(G.balanced(), None if M is None else M.balanced()))
    return _gamma_hat(plus, khat.lti)


def _candidate(plus: Subsystem, K: LTI, r: int, method: str, subsystem: Subsystem):
    try:
        A, B, C, D = reduce_realization(K, r, method, plus)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        return None, None, f"the reduction failed ({exc})"
    Kr = controller_from_matrices(A, B, C, D, K.n_inputs, subsystem)
    if not np.all(np.isfinite(Kr.A)) or not np.all(np.isfinite(Kr.D)):
        return None, None, "the reduction returned non-finite matrices"
    return Kr, judge(design_loop(plus, Kr).A), ""


def reduce_module_controller(
    subsystem: Subsystem,
    module_controller: ModuleController,
    model: Environment | None = None,
    *,
    order: int | str = "auto",
    method: str = DEFAULT_METHOD,
    tol: float = DEFAULT_TOL,
) -> ModuleController:
    """A reduced-order K̂ proven to stabilize G⁺, with the performance lost (Theorem 3.3 needs nothing more).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂ : (ŷ, ŵ) → u, stabilizing G⁺ (e.g. from :func:`~retrofit_control.synthesis.hinf.design_hinf`).
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx that K̂ was designed with.
    order : int or "auto"
        The order wanted, or ``"auto"``: the smallest order whose K̂ᵣ is proven to stabilize G⁺ and keeps
        γ̂⁺ = ‖T̂⁺_zd‖∞ within ``tol`` (relative) of the full order's.
    method : str
        One of :data:`METHODS` (default :data:`DEFAULT_METHOD`).
    tol : float
        Relative tolerance of ``order="auto"`` on γ̂⁺ (default :data:`DEFAULT_TOL`).

    Returns
    -------
    ModuleController
        K̂ᵣ with K̂'s method, α and regularization; ``info["reduction"]`` a :class:`Reduction`;
        ``info["stabilization"]`` the proof for (G, Ḡ_apx), so
        :func:`~retrofit_control.synthesis.retrofit.retrofit_controller` does not judge it again.  ``j_alpha`` is
        recomputed for K̂ᵣ (J_α, weighted like K̂'s design); ``gamma`` is ``None`` (no synthesis at K̂ᵣ's order).

    Raises
    ------
    ParameterError
        An unknown method, an order that is not a non-negative integer or ``"auto"``, a tolerance ≤ 0.
    UnstabilizableError
        K̂ itself does not stabilize G⁺, or the reduced K̂ of the order given does not (the message says
        which orders to try).

    References
    ----------
    D. Enns, "Model reduction with balanced realizations: an error bound and a frequency weighted
    generalization", IEEE CDC 1984.  B. D. O. Anderson and Y. Liu, "Controller reduction: concepts and
    approaches", IEEE TAC 34(8), 1989.  D. G. Meyer, "Fractional balanced reduction: model reduction via
    fractional representation", IEEE TAC 35(12), 1990.  Y. Liu, B. D. O. Anderson and U.-L. Ly, "Coprime
    factorization controller reduction with Bezout identity induced frequency weighting", Automatica 26(2),
    1990.  D. McFarlane and K. Glover, *Robust Controller Design Using Normalized Coprime Factor Plant
    Descriptions*, Springer 1990.  K. Zhou, J. C. Doyle and K. Glover, *Robust and Optimal Control*,
    Prentice Hall 1996, ch. 7 and 19.  G. Obinata and B. D. O. Anderson, *Model Reduction for Control
    System Design*, Springer 2001.
    """
    from retrofit_control.synthesis.stabilization import prove_stabilizing

    G = as_subsystem(subsystem)
    M = as_environment(model, argument="model", allow_none=True)
    khat = as_module_controller(module_controller, G)
    if not isinstance(method, str) or method not in METHODS:
        raise ParameterError(f"reduce_module_controller: method = {method!r} is unknown; use one of "
                             f"{', '.join(map(repr, METHODS))}")
    auto = isinstance(order, str)
    if auto and order != "auto" or (not auto and (isinstance(order, bool) or not isinstance(order, int | np.integer)
                                                  or order < 0)):
        raise ParameterError(f"reduce_module_controller: order must be a non-negative integer or 'auto', got {order!r}")
    if isinstance(tol, bool) or not isinstance(tol, int | float) or not (0 < tol < 1e6):
        raise ParameterError(f"reduce_module_controller: tol must be a positive number, got {tol!r}")
    proof = prove_stabilizing(G, khat, M)
    plus = balanced_design_model(design_model(G.balanced(), None if M is None else M.balanced()))
    K = khat.lti
    n = K.n_states
    full_gamma = _gamma_hat(plus, K)
    tried = []
    chosen = None
    orders = range(0, n + 1) if auto else [min(int(order), n)]
    for r in orders:
        if r == n:  # K̂ itself: its proof and its γ̂⁺ already at hand
            Kr, v, g = K, proof, full_gamma
        else:
            Kr, v, why = _candidate(plus, K, r, method, G)
            if Kr is None:
                tried.append((r, "failed", float("nan")))
                continue
            g = _gamma_hat(plus, Kr) if v.status == "stable" else float("inf")
        tried.append((Kr.n_states, v.status, g))
        if v.status == "stable" and (not auto or g <= (1 + tol) * full_gamma):
            chosen = (Kr, v, g)
            break
        if not auto:
            break
    if chosen is None:
        r, status, _ = tried[-1] if tried else (order, "failed", None)
        raise UnstabilizableError(
            f"the module controller reduced to {r} states by {method!r} does not stabilize the design model G⁺ "
            f"(proven {status}): {NOT_STABILIZING.split('; ', 1)[1]}; choose a larger order, another method or "
            "order='auto'"
        )
    Kr, v, g = chosen
    red = Reduction(method, n, Kr.n_states, full_gamma, g, v.status, v.reason, tol if auto else None,
                    fastest_pole(K), fastest_pole(Kr), tuple(tried))
    return _result(khat, Kr, G, M, plus, v, red)


def _result(khat: ModuleController, Kr: LTI, G: Subsystem, M, plus: Subsystem, v, red: Reduction) -> ModuleController:
    from retrofit_control.synthesis.weights import performance_j

    info = {k: val for k, val in khat.info.items() if k not in ("stabilization", "controller_conditioning",
                                                                 "loop_conditioning")}
    info["reduction"] = red
    info["stabilization"] = StabilizationProof(design_key(G, M), v)
    alpha = khat.alpha
    ja = performance_j(plus, Kr, alpha, info.get("weights")) if alpha is not None else None
    return ModuleController(lti=Kr, method=khat.method, gamma=None, j_alpha=ja, alpha=alpha,
                            regularization=khat.regularization, iterations=khat.iterations,
                            gamma_lower=khat.gamma_lower, info=info)


def limit_bandwidth(
    subsystem: Subsystem, module_controller: ModuleController, model: Environment | None = None, *, omega_max: float
) -> ModuleController:
    """K̂ with no pole faster than ``omega_max`` (rad/s): its faster modes residualized, re-verified.

    K̂ = K̂_slow + K̂_fast (modes with abs(λ) ≤ ω_max, the others); K̂_fast is replaced by its DC gain
    (:func:`reduce_realization`, ``"residualize"``), which keeps K̂'s low-frequency behaviour and removes the
    regularization's fast estimator modes.  The result is proven to stabilize G⁺ or refused.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    module_controller : ModuleController, LTI or control.StateSpace
        K̂, stabilizing G⁺.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx.
    omega_max : float
        Largest pole modulus allowed, rad/s.

    Returns
    -------
    ModuleController
        ``info["reduction"]`` a :class:`Reduction` with method ``"bandwidth"`` and both fastest poles.

    Raises
    ------
    ParameterError
        ``omega_max`` not a positive number.
    UnstabilizableError
        The band-limited K̂ does not stabilize G⁺ (or cannot be proven to).
    """
    from retrofit_control.synthesis.stabilization import prove_stabilizing

    if isinstance(omega_max, bool) or not isinstance(omega_max, int | float) or not (0 < omega_max < np.inf):
        raise ParameterError(f"limit_bandwidth: omega_max must be a positive number of rad/s, got {omega_max!r}")
    G = as_subsystem(subsystem)
    M = as_environment(model, argument="model", allow_none=True)
    khat = as_module_controller(module_controller, G)
    proof = prove_stabilizing(G, khat, M)
    plus = balanced_design_model(design_model(G.balanced(), None if M is None else M.balanced()))
    K = khat.lti
    full_gamma = _gamma_hat(plus, K)
    lam = np.abs(np.linalg.eigvals(K.A)) if K.A.size else np.zeros(0)
    fast = float(np.max(lam)) if lam.size else 0.0  # fastest_pole(K)
    r = int(np.sum(lam <= omega_max))
    if r == K.n_states:  # nothing to residualize: K̂ itself, its proof and its γ̂⁺ already at hand
        Kr, v, g, fast_r = K, proof, full_gamma, fast
    else:
        A, B, C, D = reduce_realization(K, r, "residualize")
        Kr = controller_from_matrices(A, B, C, D, K.n_inputs, G)
        v = judge(design_loop(plus, Kr).A)
        if v.status != "stable":
            raise UnstabilizableError(
                f"the module controller without its poles faster than {omega_max:.4g} rad/s (fastest "
                f"{fast:.4g} rad/s) does not stabilize the design model G⁺ (proven {v.status}); raise the "
                "bandwidth, or redesign with a larger regularization eps_n (it slows the estimator poles)"
            )
        g, fast_r = _gamma_hat(plus, Kr), fastest_pole(Kr)
    red = Reduction("bandwidth", K.n_states, Kr.n_states, full_gamma, g, v.status, v.reason, None,
                    fast, fast_r, ((Kr.n_states, v.status, g),))
    return _result(khat, Kr, G, M, plus, v, red)


__all__ = [
    "DEFAULT_METHOD",
    "DEFAULT_TOL",
    "Reduction",
    "fastest_pole",
    "gamma_hat",
    "limit_bandwidth",
    "reduce_module_controller",
]
