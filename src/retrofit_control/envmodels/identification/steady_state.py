"""Steady state of a model: its DC gain, the momentum residual, and the DC constraint.

The true environment of an oscillator network conserves momentum: Ḡ(0)·1 = 0 and 1ᵀḠ(0) = 0, so a
common angle offset produces no force.  A model whose DC gain violates this "grounds" the network.
``dc_constraint="momentum"`` replaces Ḡ_apx(0) by P Ḡ_apx(0) P (P = I − 11ᵀ/n, the closest matrix in
the Frobenius norm with zero row and column sums) by changing D only; a matrix given as
``dc_constraint`` is matched exactly instead (e.g. a measured DC gain).
"""

from __future__ import annotations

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


def impose_dc_constraint(env: Environment, constraint: str | np.ndarray) -> Environment:
    """Change only D so that the DC gain satisfies ``constraint``.

    ``"momentum"``: Ḡ_apx(0) ← P Ḡ_apx(0) P with P = I − 11ᵀ/n (zero row and column sums, the
    Frobenius-closest such matrix); a matrix: Ḡ_apx(0) ← that matrix (e.g. a measured DC gain).

    Parameters
    ----------
    env : Environment
        The model; A, B, C are kept.
    constraint : "momentum" or array
        The constraint on the DC gain.

    Returns
    -------
    Environment
        Named ``env.name + " (DC constrained)"``.
    """
    G0 = dc_gain(env)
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
