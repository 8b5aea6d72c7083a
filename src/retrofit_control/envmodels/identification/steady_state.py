"""Steady state of a model: its DC gain, the momentum residual, and the DC constraint.

The true environment of an oscillator network conserves momentum: Ḡ(0)·1 = 0 and 1ᵀḠ(0) = 0, so a
common angle offset produces no force.  A model whose DC gain violates this "grounds" the network.
``dc_constraint="momentum"`` replaces Ḡ_apx(0) by P Ḡ_apx(0) P (P = I − 11ᵀ/n, the closest matrix in
the Frobenius norm with zero row and column sums) by changing D only; a matrix given as
``dc_constraint`` is matched exactly instead (e.g. a measured DC gain).

A power grid split at a generator does not conserve momentum in w = (δ, E), but its pre-existing network keeps
the common angle as a null mode all the same: a common shift of every angle is an equilibrium. In terms of the
DC gains, I − G_wv(0) Ḡ(0) is singular, with G_wv(0) = Γ(−A)⁻¹L the subsystem's DC gain from v to w and the
null vector w₀ the shift's trace in w. A :class:`NullModeConstraint` as ``dc_constraint`` makes the model keep
that mode: D changes by the least Frobenius-norm amount for which G_wv(0) Ḡ_apx(0) w₀ = w₀
(:func:`null_mode_constraint` finds w₀ from G and a DC gain estimated from data).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import IdentificationError, RetrofitError
from retrofit_control.model.systems import Environment


def dc_gain(env: Environment) -> np.ndarray:
    """Ḡ(0) = D − C A⁻¹ B (raises :class:`IdentificationError` when A is singular).

    Parameters
    ----------
    env : Environment

    Returns
    -------
    numpy.ndarray
        Shape (dim v, dim w).
    """
    if env.n_states == 0:
        return env.D.copy()
    try:
        return env.D - env.C @ np.linalg.solve(env.A, env.B)
    except np.linalg.LinAlgError as exc:
        raise IdentificationError("the model has a pole at s = 0; its DC gain is undefined") from exc


def momentum_residual(env: Environment) -> float:
    """max(‖1ᵀḠ(0)‖∞, ‖Ḡ(0)1‖∞) relative to ‖Ḡ(0)‖: zero for a momentum-conserving environment.

    Parameters
    ----------
    env : Environment

    Returns
    -------
    float
    """
    G0 = dc_gain(env)
    one = np.ones(G0.shape[0])
    res = max(np.abs(one @ G0).max(), np.abs(G0 @ np.ones(G0.shape[1])).max())
    return float(res / max(np.abs(G0).max(), 1e-300))


@dataclass(frozen=True, eq=False)
class NullModeConstraint:
    """The pre-existing network's null mode as a constraint on the model's DC gain (module docstring).

    Attributes
    ----------
    gwv : numpy.ndarray
        G_wv(0) = Γ(−A)⁻¹L, the subsystem's DC gain from v to w (dim w × dim v, full row rank).
    w0 : numpy.ndarray
        The null vector's trace in w (any nonzero scale; :func:`null_mode_constraint` makes it a unit vector).
    """

    gwv: np.ndarray
    w0: np.ndarray

    def __str__(self) -> str:
        return "null mode"


def _equilibrium_map(subsystem) -> np.ndarray | None:
    """X = (−A)⁻¹L, the subsystem's equilibrium state per constant v (u = d = 0); ``None`` when A is singular."""
    A = np.asarray(subsystem.A, dtype=float)
    try:
        X = np.linalg.solve(-A, np.asarray(subsystem.L, dtype=float))
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(X)) or np.linalg.cond(A) > 1e12:
        return None
    return X


def subsystem_dc_gain(subsystem) -> np.ndarray | None:
    """G_wv(0) = Γ(−A)⁻¹L, the subsystem's DC gain from v to w with u = d = 0; ``None`` when A is singular.

    Parameters
    ----------
    subsystem : Subsystem
        G (eq. (G): ẋ = A x + L v + …, w = Γ x).

    Returns
    -------
    numpy.ndarray or None
        dim w × dim v.
    """
    X = _equilibrium_map(subsystem)
    return None if X is None else np.asarray(subsystem.Gamma, dtype=float) @ X


def _why_unavailable(gwv: np.ndarray | None) -> str | None:
    if gwv is None:
        return "the subsystem's A is singular (no DC gain from v to w)"
    if gwv.shape[0] != gwv.shape[1]:
        return f"dim v = {gwv.shape[1]} differs from dim w = {gwv.shape[0]}"
    if np.linalg.matrix_rank(gwv) < gwv.shape[0]:
        return "the subsystem's DC gain from v to w is singular"
    return None


def null_mode_constraint(subsystem, dc_estimate: np.ndarray) -> NullModeConstraint | None:
    """The null-mode constraint of a subsystem, its direction w₀ chosen from G and an estimated DC gain.

    For a subsystem with as many v as w signals and an invertible G_wv(0): a null mode the performance output z does
    not see (what :func:`~retrofit_control.linalg.null_modes.find_null_modes` sets aside) has its G part
    x₀ = (−A)⁻¹L v₀ with v₀ = G_wv(0)⁻¹w₀ and S x₀ = 0, so w₀ lies in the null space N of S(−A)⁻¹L G_wv(0)⁻¹ (rank
    decided relative to its largest singular value). Within N, w₀ is the direction the estimate ``dc_estimate`` of
    Ḡ(0) comes closest to keeping: the smallest right singular vector of (I − G_wv(0) Ḡ(0)) on N. ``None`` when A is
    singular, dim v ≠ dim w (with more v than w the constraint would also have to keep v₀ where z is blind: not
    provided), G_wv(0) is singular, or N is empty (z sees every equilibrium).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    dc_estimate : numpy.ndarray
        An estimate of Ḡ(0) (dim v × dim w), e.g. the posterior mean of an impulse response's sum.

    Returns
    -------
    NullModeConstraint or None
        w₀ of unit norm, signed so that its largest entry is positive.
    """
    X = _equilibrium_map(subsystem)
    gwv = None if X is None else np.asarray(subsystem.Gamma, dtype=float) @ X
    if _why_unavailable(gwv) is not None:
        return None
    nw = gwv.shape[0]
    Z = np.asarray(subsystem.S, dtype=float) @ X @ np.linalg.inv(gwv)  # z of the equilibrium whose trace is w
    N = np.eye(nw)
    if Z.size:
        _, sz, vz = np.linalg.svd(Z)
        rank = int(np.sum(sz > 1e-9 * sz[0])) if sz.size and sz[0] > 0 else 0
        N = vz[rank:].T
    if N.shape[1] == 0:
        return None
    M = np.eye(nw) - gwv @ np.asarray(dc_estimate, dtype=float)
    _, _, vm = np.linalg.svd(M @ N)
    w0 = N @ vm[-1]
    w0 = w0 / np.linalg.norm(w0)
    k = int(np.argmax(np.abs(w0)))
    return NullModeConstraint(gwv=gwv, w0=w0 * np.sign(w0[k]))


def null_mode_unavailable(subsystem) -> str | None:
    """Why a subsystem has no null-mode constraint (:func:`null_mode_constraint`) from its matrices alone, or
    ``None``: A singular, dim v ≠ dim w, or G_wv(0) singular.

    Parameters
    ----------
    subsystem : Subsystem
        G.

    Returns
    -------
    str or None
    """
    return _why_unavailable(subsystem_dc_gain(subsystem))


def impose_dc_constraint(env: Environment, constraint: str | np.ndarray) -> Environment:
    """Change only D so that the DC gain satisfies ``constraint``.

    ``"momentum"``: Ḡ_apx(0) ← P Ḡ_apx(0) P with P = I − 11ᵀ/n (zero row and column sums, the
    Frobenius-closest such matrix); a :class:`NullModeConstraint`: Ḡ_apx(0) ← Ḡ_apx(0) + G_wv(0)⁺ r w₀ᵀ with
    r = w₀ − G_wv(0) Ḡ_apx(0) w₀ (the least change with G_wv(0) Ḡ_apx(0) w₀ = w₀ when G_wv(0) has full row rank);
    a matrix: Ḡ_apx(0) ← that matrix (e.g. a measured DC gain).

    Parameters
    ----------
    env : Environment
        The model; A, B, C are kept.
    constraint : "momentum", NullModeConstraint or array
        The constraint on the DC gain.

    Returns
    -------
    Environment
        Named ``env.name + " (DC constrained)"``.
    """
    G0 = dc_gain(env)
    if isinstance(constraint, NullModeConstraint):
        g, w0 = np.asarray(constraint.gwv, dtype=float), np.asarray(constraint.w0, dtype=float).ravel()
        if g.shape != (G0.shape[1], G0.shape[0]) or w0.shape != (G0.shape[1],) or not np.linalg.norm(w0) > 0:
            raise RetrofitError(f"null-mode constraint of shapes gwv {g.shape}, w0 {w0.shape} does not fit a model "
                                f"with DC gain {G0.shape}; make it with null_mode_constraint(G, Ḡ(0))")
        if np.linalg.matrix_rank(g) < g.shape[0]:
            raise RetrofitError("null-mode constraint with a rank-deficient G_wv(0): it cannot be met by a change of D")
        r = w0 - g @ (G0 @ w0)
        target = G0 + np.outer(np.linalg.pinv(g) @ r, w0) / float(w0 @ w0)
        return Environment(env.A, env.B, env.C, env.D + (target - G0), name=env.name + " (DC constrained)")
    if isinstance(constraint, str):
        if constraint != "momentum":
            raise RetrofitError(f"unknown dc_constraint {constraint!r}; use 'momentum', a matrix, or None")
        if G0.shape[0] != G0.shape[1]:
            raise RetrofitError("dc_constraint='momentum' needs as many v as w signals")
        P = np.eye(G0.shape[0]) - np.ones(G0.shape) / G0.shape[0]
        target = P @ G0 @ P
    else:
        target = np.asarray(constraint, dtype=float)
        if target.shape != G0.shape or not np.all(np.isfinite(target)):
            raise RetrofitError(f"dc_constraint matrix must be finite with shape {G0.shape}")
    return Environment(env.A, env.B, env.C, env.D + (target - G0), name=env.name + " (DC constrained)")
