"""Reduced-order and band-limited module controllers, with the guarantee of Theorem 3.3 intact.

Theorem 3.3 needs only that K̂ stabilizes G⁺ (eq. localstab): any K̂ᵣ that does, of any order, gives a
retrofit controller K = K̂ᵣ ∘ XR that keeps every admissible environment stable.  So K̂ is reduced (never
K itself: ``control.balred(K, r)`` reduces the rectifier with it and breaks the cascade of eq. sstzd) and
every reduced K̂ᵣ is *re-verified* with the proven three-valued verdict on the design loop
(:func:`~retrofit_control.synthesis.module_controller.prove_stabilizing`); the performance lost is reported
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
import scipy.linalg as sla

from retrofit_control.errors import ParameterError, UnstabilizableError
from retrofit_control.linalg import slicot
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import (
    NOT_STABILIZING,
    ModuleController,
    StabilizationProof,
    as_module_controller,
    balanced_design_model,
    controller_from_matrices,
    design_key,
    design_loop,
    design_model,
)

#: Reduction methods of :func:`reduce_module_controller`.
METHODS = ("weighted", "balanced", "spa", "residualize", "coprime", "coprime_weighted")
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


# ----------------------------------------------------------------------------- decompositions
def split_modes(A: np.ndarray, B: np.ndarray, C: np.ndarray, first) -> tuple[tuple, tuple]:
    """Block-diagonalize (A, B, C) into the modes selected by ``first`` and the rest.

    Ordered real Schur form A = Z T Zᵀ with the selected eigenvalues leading, then the Sylvester equation
    T₁₁X − XT₂₂ = −T₁₂ removes the coupling (Zhou, Doyle & Glover 1996, §3.x; the spectra must be disjoint).

    Parameters
    ----------
    A, B, C : numpy.ndarray
        A realization.
    first : callable
        ``first(re, im) -> bool`` selects an eigenvalue for the first block (conjugate pairs together).

    Returns
    -------
    ((A1, B1, C1), (A2, B2, C2))
        The two parts; the transfer function is C1(sI − A1)⁻¹B1 + C2(sI − A2)⁻¹B2.
    """
    n = A.shape[0]
    T, Z, k = sla.schur(A, output="real", sort=first)
    if k in (0, n):
        full = (A, B, C)
        empty = (np.zeros((0, 0)), np.zeros((0, B.shape[1])), np.zeros((C.shape[0], 0)))
        return (full, empty) if k == n else (empty, full)
    X = sla.solve_sylvester(T[:k, :k], -T[k:, k:], -T[:k, k:])
    Bz, Cz = Z.T @ B, C @ Z
    B1 = Bz[:k] - X @ Bz[k:]
    C2 = Cz[:, k:] + Cz[:, :k] @ X
    return (T[:k, :k], B1, Cz[:, :k]), (T[k:, k:], Bz[k:], C2)


def _stable_split(K: LTI) -> tuple[tuple, tuple]:
    """(stable part, the rest) of K̂'s strictly proper part (Re λ < 0 against Re λ ≥ 0)."""
    return split_modes(K.A, K.B, K.C, lambda re, im: re < 0)


def _join(parts, D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The parallel connection of strictly proper parts (empty ones allowed) with feedthrough D."""
    parts = [p for p in parts if p[0].shape[0]]
    if not parts:
        return np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D
    A = sla.block_diag(*[p[0] for p in parts])
    B = np.vstack([p[1] for p in parts])
    C = np.hstack([p[2] for p in parts])
    return A, B, C, D


def _gramian_factor(P: np.ndarray) -> np.ndarray:
    """R with R Rᵀ = P for a symmetric positive semidefinite P (negative rounding clipped)."""
    w, V = np.linalg.eigh(0.5 * (P + P.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def closed_loop_weights(plus: Subsystem, K: LTI) -> tuple[LTI, LTI]:
    """The two closed-loop weights of K̂'s reduction: (Wᵢ, Wₒ), both with the design loop's state (x⁺, x_K).

    With u = K̂(ŷ, ŵ) + e, Wᵢ : (d, e) → (ŷ, ŵ) and Wₒ : e → (z, u).  A controller error ΔK (between the
    measurement and u) changes the closed loop (d, e) → (z, u) by Wₒ ΔK Wᵢ to first order, and the loop with
    K̂ + ΔK stays stable while ‖ΔK · Wᵢ|ₑ‖∞ < 1 (small gain, ΔK stable; Anderson & Liu 1989).  The e-column of
    Wᵢ is P(I − K̂P)⁻¹, P : u → (ŷ, ŵ) of G⁺.

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂, stabilizing G⁺.

    Returns
    -------
    (LTI, LTI)
        Wᵢ and Wₒ.
    """
    loop = design_loop(plus, K)
    nk = K.n_states
    C2 = np.vstack([plus.C, plus.Gamma])
    nu, nd, nm = plus.B.shape[1], plus.W.shape[1], C2.shape[0]
    Be = np.vstack([plus.B, np.zeros((nk, nu))])
    Bd = np.vstack([plus.W, np.zeros((nk, nd))])
    Cm = np.hstack([C2, np.zeros((nm, nk))])
    Cz = np.hstack([plus.S, np.zeros((plus.S.shape[0], nk))])
    Cu = np.hstack([K.D @ C2, K.C])
    Wi = LTI(loop.A, np.hstack([Bd, Be]), Cm, np.zeros((nm, nd + nu)))
    Wo = LTI(loop.A, Be, np.vstack([Cz, Cu]), np.vstack([np.zeros((plus.S.shape[0], nu)), np.eye(nu)]))
    return Wi, Wo


def weighted_gramians(stable: tuple, Wi: LTI, Wo: LTI) -> tuple[np.ndarray, np.ndarray]:
    """Enns' frequency-weighted gramians (P, Q) of a stable (A, B, C): P of K·Wᵢ, Q of Wₒ·K, K's block.

    Parameters
    ----------
    stable : tuple
        (A, B, C), A Hurwitz.
    Wi, Wo : LTI
        Stable input and output weights.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
    """
    A, B, C = stable
    n, ni, no = A.shape[0], Wi.n_states, Wo.n_states
    # K·Wᵢ: state (x_Wi, x_K), x_K' = A x_K + B (C_Wi x_Wi + D_Wi e)
    Aa = np.block([[Wi.A, np.zeros((ni, n))], [B @ Wi.C, A]])
    Ba = np.vstack([Wi.B, B @ Wi.D])
    P = sla.solve_continuous_lyapunov(Aa, -Ba @ Ba.T)[ni:, ni:]
    # Wₒ·K: state (x_K, x_Wo), x_Wo' = A_Wo x_Wo + B_Wo C x_K, out = C_Wo x_Wo + D_Wo C x_K
    Ao = np.block([[A, np.zeros((n, no))], [Wo.B @ C, Wo.A]])
    Co = np.hstack([Wo.D @ C, Wo.C])
    Q = sla.solve_continuous_lyapunov(Ao.T, -Co.T @ Co)[:n, :n]
    return P, Q


def _balanced_residualization(stable: tuple, D: np.ndarray, P: np.ndarray, Q: np.ndarray, r: int,
                              truncate: bool = False):
    """Singular-perturbation approximation of (A, B, C, D) in the coordinates balancing P and Q: the r leading
    states kept, the others residualized (x₂' = 0), so the DC gain is kept (Liu & Anderson 1989); with
    ``truncate`` the others are dropped instead (Enns 1984)."""
    A, B, C = stable
    R, L = _gramian_factor(P), _gramian_factor(Q)
    U, s, Vt = np.linalg.svd(L.T @ R)
    k = int(np.sum(s > s[0] * 1e-13)) if s.size and s[0] > 0 else 0
    r = min(r, k)
    S = np.diag(1.0 / np.sqrt(s[:k]))
    Tl, Tr = S @ U[:, :k].T @ L.T, R @ Vt[:k].T @ S  # the minimal part (Hankel values above 1e-13 of the largest)
    Ab, Bb, Cb = Tl @ A @ Tr, Tl @ B, C @ Tr
    if r == k:
        return Ab, Bb, Cb, D
    if truncate:
        return Ab[:r, :r], Bb[:r], Cb[:, :r], D
    A12, A21, A22 = Ab[:r, r:], Ab[r:, :r], Ab[r:, r:]
    X = np.linalg.solve(A22, np.hstack([A21, Bb[r:]]))
    return (Ab[:r, :r] - A12 @ X[:, :r], Bb[:r] - A12 @ X[:, r:], Cb[:, :r] - Cb[:, r:] @ X[:, :r],
            D - Cb[:, r:] @ X[:, r:])


def _residualize(parts_fast, D: np.ndarray) -> np.ndarray:
    """D plus the DC gain −C_f A_f⁻¹ B_f of the fast part."""
    Af, Bf, Cf = parts_fast
    if Af.size == 0:
        return D
    return D - Cf @ np.linalg.solve(Af, Bf)


def _select_slowest(A: np.ndarray, r: int):
    """A Schur selector keeping the r slowest modes by modulus (a conjugate pair is never split: one fewer)."""
    lam = np.linalg.eigvals(A)
    mod = np.sort(np.abs(lam))
    if r <= 0:
        return None
    if r >= mod.size:
        return lambda re, im: True
    while r > 0 and np.isclose(mod[r - 1], mod[r], rtol=1e-9, atol=0):
        r -= 1  # the r-th and (r+1)-th belong together (a conjugate pair or a repeated mode)
    if r == 0:
        return None
    cut = 0.5 * (mod[r - 1] + mod[r])
    return lambda re, im: np.hypot(re, im) < cut


def _inverse_sqrt(R: np.ndarray) -> np.ndarray:
    """R^(-1/2) of a symmetric positive definite R."""
    w, V = np.linalg.eigh(0.5 * (R + R.T))
    return (V / np.sqrt(w)) @ V.T


def left_coprime_factors(K: LTI) -> tuple[LTI, LTI]:
    """K̂'s normalized left coprime factors (Ñ, M̃): K̂ = M̃⁻¹Ñ, both stable, M̃M̃* + ÑÑ* = I on the jω axis.

    With R̃ = I + DDᵀ and Y ≥ 0 the stabilizing solution of the filter Riccati equation
    AY + YAᵀ − (YCᵀ + BDᵀ)R̃⁻¹(CY + DBᵀ) + BBᵀ = 0 (``scipy.linalg.solve_continuous_are``) and
    L = −(YCᵀ + BDᵀ)R̃⁻¹: Ñ = (A + LC, B + LD, R̃^(-1/2)C, R̃^(-1/2)D) and M̃ = (A + LC, L, R̃^(-1/2)C, R̃^(-1/2))
    (Zhou, Doyle & Glover 1996, §13.8; McFarlane & Glover 1990).  They share the state matrix A + LC, which is
    Hurwitz whenever K̂ has no unobservable mode with Re λ ≥ 0 and no uncontrollable mode on the axis.

    Parameters
    ----------
    K : LTI
        K̂ (any, stable or not).

    Returns
    -------
    (LTI, LTI)
        Ñ and M̃.

    Raises
    ------
    numpy.linalg.LinAlgError
        The Riccati equation has no stabilizing solution (a hidden mode on the axis or unstable and unobservable).
    """
    A, B, C, D = K.A, K.B, K.C, K.D
    p = D.shape[0]
    Rt = np.eye(p) + D @ D.T
    Rh = _inverse_sqrt(Rt)
    if A.shape[0] == 0:
        z = np.zeros((0, 0))
        return (LTI(z, np.zeros((0, D.shape[1])), np.zeros((p, 0)), Rh @ D),
                LTI(z, np.zeros((0, p)), np.zeros((p, 0)), Rh))
    Y = sla.solve_continuous_are(A.T, C.T, B @ B.T, Rt, s=B @ D.T)
    L = -np.linalg.solve(Rt, C @ Y + D @ B.T).T
    AL = A + L @ C
    return LTI(AL, B + L @ D, Rh @ C, Rh @ D), LTI(AL, L, Rh @ C, Rh)


def coprime_weight(plus: Subsystem, Nt: LTI, Mt: LTI) -> LTI:
    """The stability weight W = [−P; I](M̃ − ÑP)⁻¹ of K̂'s left coprime factors in the design loop.

    P : u → (ŷ, ŵ) of G⁺.  With K̂ = M̃⁻¹Ñ (u = +K̂(ŷ, ŵ)) the loop is stable iff (M̃ − ÑP)⁻¹ is, and a
    controller (M̃ + ΔM̃)⁻¹(Ñ + ΔÑ) keeps it stable while ‖[ΔÑ ΔM̃] W‖∞ < 1 (small gain; Liu, Anderson & Ly 1990).
    W has the design loop's poles: its state (x_f, x⁺).

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    Nt, Mt : LTI
        Ñ and M̃ (:func:`left_coprime_factors`), with their common state matrix, of a K̂ stabilizing G⁺.

    Returns
    -------
    LTI
        W : (dim u) → (dim ŷ + dim ŵ + dim u).
    """
    Cp = np.vstack([plus.C, plus.Gamma])
    Ap, Bp = plus.A, plus.B
    nf, nm, nu = Nt.n_states, Cp.shape[0], Bp.shape[1]
    Mi = np.linalg.inv(Mt.D)
    # H = M̃ − ÑP, state (x_f, x⁺): x_f' = A_L x_f + B_M u − B_N C_p x⁺, out = C_L x_f + D_M u − D_N C_p x⁺; W = [−P; I] H⁻¹
    A = np.block([[Nt.A - Mt.B @ Mi @ Nt.C, (Mt.B @ Mi @ Nt.D - Nt.B) @ Cp],
                  [-Bp @ Mi @ Nt.C, Ap + Bp @ Mi @ Nt.D @ Cp]])
    B = np.vstack([Mt.B @ Mi, Bp @ Mi])
    Cu = np.hstack([-Mi @ Nt.C, Mi @ Nt.D @ Cp])
    C = np.vstack([np.hstack([np.zeros((nm, nf)), -Cp]), Cu])
    return LTI(A, B, C, np.vstack([np.zeros((nm, nu)), Mi]))


def _from_left_factors(Af, Bf, Cf, Df, m: int):
    """K̂ᵣ = M̃ᵣ⁻¹Ñᵣ from a realization of [Ñᵣ M̃ᵣ] (inputs: K̂'s m, then its p): Ñᵣu = M̃ᵣy solved for y."""
    Bn, Bm, Dn, Dm = Bf[:, :m], Bf[:, m:], Df[:, :m], Df[:, m:]
    Mi = np.linalg.inv(Dm)
    return Af - Bm @ Mi @ Cf, Bn - Bm @ Mi @ Dn, Mi @ Cf, Mi @ Dn


def _coprime_reduction(K: LTI, r: int, plus: Subsystem | None, weighted: bool, truncate: bool = False):
    """K̂ reduced through its normalized left coprime factors (``"coprime"``, ``"coprime_weighted"``; the
    weighted one residualized, or truncated with ``truncate``: measured worse, ``benchmarks/coprime_reduction.py``)."""
    Nt, Mt = left_coprime_factors(K)
    m = K.n_inputs
    Af, Bf, Cf, Df = Nt.A, np.hstack([Nt.B, Mt.B]), Nt.C, np.hstack([Nt.D, Mt.D])
    if weighted:
        if plus is None:
            raise ParameterError("reduce_realization: method 'coprime_weighted' needs the design model G⁺ (plus)")
        W = coprime_weight(plus, Nt, Mt)
        nw = W.n_states
        Aa = np.block([[W.A, np.zeros((nw, Af.shape[0]))], [Bf @ W.C, Af]])
        Ba = np.vstack([W.B, Bf @ W.D])
        P = sla.solve_continuous_lyapunov(Aa, -Ba @ Ba.T)[nw:, nw:]
        Q = sla.solve_continuous_lyapunov(Af.T, -Cf.T @ Cf)
        Ar, Br, Cr, Dr = _balanced_residualization((Af, Bf, Cf), Df, P, Q, r, truncate=truncate)
    elif r == 0:
        Ar, Br, Cr, Dr = np.zeros((0, 0)), np.zeros((0, Bf.shape[1])), np.zeros((Cf.shape[0], 0)), Df
    else:
        nr, Ar, Br, Cr, _ = slicot.ab09_balanced_truncation(Af, Bf, Cf, r, stable=True)
        Ar, Br, Cr, Dr = Ar[:nr, :nr], Br[:nr], Cr[:, :nr], Df
    return _from_left_factors(Ar, Br, Cr, Dr, m)


def reduce_realization(K: LTI, r: int, method: str, plus: Subsystem | None = None) -> tuple[np.ndarray, ...]:
    """K̂ reduced to (at most) ``r`` states by ``method`` (:data:`METHODS`): ``(A, B, C, D)``.

    The unstable part of K̂ (Re λ ≥ 0) is kept exactly by ``"weighted"``, ``"balanced"`` and ``"spa"`` (so
    the order reached is at least its size); ``"residualize"`` keeps the ``r`` slowest modes, stable or not;
    ``"coprime"`` and ``"coprime_weighted"`` reduce K̂'s stable coprime factors, so all of K̂ (at full order
    they return K̂ itself).

    Parameters
    ----------
    K : LTI
        K̂.
    r : int
        Wanted order.
    method : str
        One of :data:`METHODS`.
    plus : Subsystem, optional
        G⁺ (needed by ``"weighted"`` and ``"coprime_weighted"``).

    Returns
    -------
    tuple of numpy.ndarray
    """
    A, B, C, D = K.A, K.B, K.C, K.D
    n = A.shape[0]
    if r >= n:
        return A, B, C, D
    if method in ("coprime", "coprime_weighted"):
        return _coprime_reduction(K, r, plus, method == "coprime_weighted")
    if method == "residualize":
        sel = _select_slowest(A, r)
        if sel is None:
            return _join([], _residualize((A, B, C), D))
        slow, fast = split_modes(A, B, C, sel)
        return _join([slow], _residualize(fast, D))
    stable, unstable = _stable_split(K)
    ns = stable[0].shape[0]
    rs = max(r - unstable[0].shape[0], 0)
    if ns == 0:
        return A, B, C, D
    if method == "weighted":
        if plus is None:
            raise ParameterError("reduce_realization: method 'weighted' needs the design model G⁺ (plus)")
        P, Q = weighted_gramians(stable, *closed_loop_weights(plus, K))
        Ar, Br, Cr, Dr = _balanced_residualization(stable, D, P, Q, rs)
        return _join([unstable, (Ar, Br, Cr)], Dr)
    As, Bs, Cs = stable
    if method == "balanced":
        if rs == 0:
            return _join([unstable], D)
        nr, Ar, Br, Cr, _ = slicot.ab09_balanced_truncation(As, Bs, Cs, rs, stable=True)
        return _join([unstable, (Ar[:nr, :nr], Br[:nr], Cr[:, :nr])], D)
    if method == "spa":
        if rs == 0:
            return _join([unstable], _residualize(stable, D))
        nr, Ar, Br, Cr, Dr, _ = slicot.ab09nd_singular_perturbation(As, Bs, Cs, D, rs)
        return _join([unstable, (Ar[:nr, :nr], Br[:nr], Cr[:, :nr])], Dr)
    raise ParameterError(f"reduce_module_controller: method = {method!r} is unknown; use one of "
                         f"{', '.join(map(repr, METHODS))}")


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
    from retrofit_control.synthesis.module_controller import prove_stabilizing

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
    from retrofit_control.synthesis.module_controller import prove_stabilizing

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
    "METHODS",
    "Reduction",
    "fastest_pole",
    "gamma_hat",
    "limit_bandwidth",
    "reduce_module_controller",
    "reduce_realization",
    "closed_loop_weights",
    "coprime_weight",
    "left_coprime_factors",
    "split_modes",
    "weighted_gramians",
]
