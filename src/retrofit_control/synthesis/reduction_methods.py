"""The reduction methods on a realization of K̂: balanced, SPA, modal residualization, closed-loop weighted
and coprime-factor reduction (:data:`METHODS`).

:func:`reduce_realization` reduces K̂ to ``r`` states by one method; what the methods are, and the sources,
is the docstring of :mod:`retrofit_control.synthesis.reduction`, which re-verifies every reduced K̂ᵣ
(Theorem 3.3, eq. localstab) and chooses the order.  The pieces: the stable/unstable split
(:func:`split_modes`), the two-sided closed-loop weights of the design loop (:func:`closed_loop_weights`) and
Enns' (1984) weighted gramians (:func:`weighted_gramians`), the normalized left coprime factors
(:func:`left_coprime_factors`, Meyer 1990) and their stability-preserving weight (:func:`coprime_weight`,
Liu, Anderson & Ly 1990).  The names are also importable from :mod:`retrofit_control.synthesis.reduction`,
where they were first.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ParameterError
from retrofit_control.linalg import slicot
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.module_controller import design_loop

#: Reduction methods of :func:`~retrofit_control.synthesis.reduction.reduce_module_controller`.
METHODS = ("weighted", "balanced", "spa", "residualize", "coprime", "coprime_weighted")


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


__all__ = [
    "METHODS",
    "closed_loop_weights",
    "coprime_weight",
    "left_coprime_factors",
    "reduce_realization",
    "split_modes",
    "weighted_gramians",
]
