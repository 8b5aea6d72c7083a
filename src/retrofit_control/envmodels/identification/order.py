"""Order selection from singular values, shared by the ERA and MOESP paths.

Both methods expose singular values σ₁ ≥ σ₂ ≥ … (of the Hankel matrix for ERA, of the projected data
matrix for MOESP).  Unless ``order`` is given (:func:`select_order`): the r ≤ ``max_order`` (default 12)
with the largest drop σ_r/σ_{r+1} if that drop is at least 100 (a clear gap); otherwise the number of
σᵢ ≥ ``sv_rtol``·σ₁ (default 1e-2), capped at ``max_order``; at least 1.  :func:`choose_order` applies
that rule (or checks a given order) under the limit of what a method's data matrices support.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.errors import RetrofitError

#: A drop σ_r/σ_{r+1} at least this large marks a clear order (noise-free data of a low-order system).
GAP_RATIO = 100.0


def select_order(singular_values, *, sv_rtol: float = 1e-2, max_order: int = 12, gap_ratio: float = GAP_RATIO) -> int:
    """The documented order rule.

    1. If some r ≤ ``max_order`` has σ_r/σ_{r+1} ≥ ``gap_ratio`` (default 100), take the r with the largest
       such ratio (a clear gap: the data come from an r-th order system).
    2. Otherwise take the number of σᵢ ≥ ``sv_rtol``·σ₁ (default 1e-2), capped at ``max_order``.

    The result is at least 1.

    Parameters
    ----------
    singular_values : array_like
        σ₁ ≥ σ₂ ≥ … ≥ 0.
    sv_rtol, max_order, gap_ratio : float, int, float
        The thresholds of the rule.

    Returns
    -------
    int
    """
    S = np.asarray(singular_values, dtype=float)
    if S.size == 0 or S[0] <= 0:
        return 1
    k = min(max_order, S.size - 1)
    if k >= 1:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = S[:k] / np.maximum(S[1 : k + 1], 1e-300 * S[0])
        best = int(np.argmax(ratio))
        if ratio[best] >= gap_ratio:
            return best + 1
    r = int(np.sum(S >= sv_rtol * S[0]))
    return int(min(max(r, 1), max_order, S.size))


def choose_order(S: np.ndarray, order: int | None, max_order: int, sv_rtol: float, limit: int) -> int:
    """The model order of an identification: ``order`` checked, or :func:`select_order` on ``S``.

    Parameters
    ----------
    S : numpy.ndarray
        Singular values of the method's data matrix.
    order : int or None
        A given order (a positive integer), or None for the rule of :func:`select_order`.
    max_order, sv_rtol : int, float
        Settings of the rule.
    limit : int
        Largest order the data matrices support; the rule's choice is capped there.

    Returns
    -------
    int

    Raises
    ------
    RetrofitError
        ``order`` is not a positive integer or exceeds ``limit``.
    """
    if order is None:
        return min(select_order(S, sv_rtol=sv_rtol, max_order=max_order), limit)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
        raise RetrofitError(f"model order must be a positive integer, got {order!r}")
    if order > limit:
        raise RetrofitError(
            f"order {order} exceeds what the data matrices support ({limit}); lower it or raise "
            "horizon ([model] horizon, --horizon)"
        )
    return int(order)
