"""Approximate environment models Ḡ_apx built from a known environment (Section 4).

The paper stands balanced truncation in for "an ideally identified model".  Here:

* :func:`static_model` — the feedthrough of Ḡ (n̄_apx = 0);
* :func:`balanced_truncation` — SLICOT AB09AD (square-root balance & truncate), D kept;
  unstable environments use AB09MD, which keeps the unstable part;
* :func:`dc_matched_reduction` — singular-perturbation approximation, SLICOT AB09ND (the method of
  AB09BD, whose slycot 0.7.1 wrapper segfaults), which matches
  Ḡ(0) exactly.  A truncated model of a momentum-conserving environment (1ᵀḠ(0) = 0, the oscillator
  network) "grounds" it; the DC-matched model does not.

Every builder returns :class:`ReducedModel`: the model as an :class:`Environment` plus the Hankel
singular values and any warning (e.g. a truncation order that cuts between nearly equal values).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import NumericalError, ParameterError, TruncationWarning
from retrofit_control.linalg import slicot
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.linalg.stability import is_hurwitz
from retrofit_control.model.convert import as_environment
from retrofit_control.model.interconnect import modeling_error
from retrofit_control.model.systems import Environment

#: Relative gap below which two neighbouring Hankel singular values count as "nearly equal".
HSV_TIE_RTOL = 0.01


@dataclass(frozen=True, eq=False)
class ReducedModel:
    """An approximate environment model and how it was obtained.

    Attributes
    ----------
    model : Environment
        Ḡ_apx.
    kind : str
        ``"static"``, ``"balanced_truncation"`` or ``"dc_matched"``.
    order : int
        State dimension n̄_apx.
    hsv : numpy.ndarray
        Hankel singular values of the (stable part of the) environment, decreasing.
    warnings : list of str
    """

    model: Environment
    kind: str
    order: int
    hsv: np.ndarray = field(default_factory=lambda: np.zeros(0))
    warnings: list[str] = field(default_factory=list)


def static_model(environment: Environment) -> ReducedModel:
    """The static model v = D̄ w: the feedthrough of Ḡ (n̄_apx = 0, Section 4).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    ReducedModel
        ``.model`` is Ḡ_apx.
    """
    environment = as_environment(environment)
    D = environment.D
    model = Environment(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D, name="static model",
                        labels=environment.labels)
    return ReducedModel(model, "static", 0)


def _check_order(environment: Environment, order: int) -> int:
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 0:
        raise ParameterError(f"model order must be a non-negative integer, got {order!r}")
    if order > environment.n_states:
        raise ParameterError(
            f"model order {order} exceeds the environment's {environment.n_states} states; "
            f"choose an order from 0 to {environment.n_states}"
        )
    return int(order)


def _tie_warning(hsv: np.ndarray, order: int) -> list[str]:
    if 0 < order < hsv.size and hsv[order - 1] > 0:
        rel = (hsv[order - 1] - hsv[order]) / hsv[order - 1]
        if rel < HSV_TIE_RTOL:
            msg = (
                f"order {order} cuts between nearly equal Hankel singular values "
                f"σ{order} = {hsv[order - 1]:.6g} and σ{order + 1} = {hsv[order]:.6g} (relative gap {rel:.2%}); "
                "the truncated model is sensitive to rounding, consider order "
                f"{order - 1} or {order + 1}"
            )
            warnings.warn(msg, TruncationWarning, stacklevel=3)
            return [msg]
    return []


def balanced_truncation(environment: Environment, order: int) -> ReducedModel:
    """Balanced truncation of Ḡ to ``order`` states, D kept (SLICOT AB09AD; AB09MD if Ḡ is unstable).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    order : int
        n̄_apx, from 0 (the static model) to the states of Ḡ.

    Returns
    -------
    ReducedModel
        ``.model`` is Ḡ_apx; with the Hankel singular values and warnings (e.g. an order that cuts between
        nearly equal values, :class:`~retrofit_control.errors.TruncationWarning`).

    Raises
    ------
    ParameterError
        ``order`` is negative or larger than the environment's state dimension.
    SystemTypeError
        ``environment`` is not a system w → v.
    """
    environment = as_environment(environment)
    order = _check_order(environment, order)
    E = environment
    if order == 0:
        rm = static_model(E)
        return ReducedModel(rm.model, "balanced_truncation", 0, _hsv(E), [])
    try:
        nr, Ar, Br, Cr, hsv = slicot.ab09_balanced_truncation(E.A, E.B, E.C, order, stable=is_hurwitz(E.A))
    except Exception as exc:
        raise NumericalError(f"balanced truncation (SLICOT) failed: {exc}") from exc
    model = Environment(
        Ar[:nr, :nr], Br[:nr], Cr[:, :nr], E.D.copy(), name=f"balanced truncation, order {nr}", labels=E.labels
    )
    warn = _tie_warning(hsv, order)
    if nr < order:
        warn.append(f"the environment's minimal order is {nr}; the model has {nr} states, not {order}")
    return ReducedModel(model, "balanced_truncation", nr, hsv, warn)


def dc_matched_reduction(environment: Environment, order: int) -> ReducedModel:
    """Singular-perturbation approximation of Ḡ (SLICOT AB09ND): matches Ḡ(0) exactly.

    For a momentum-conserving environment (1ᵀḠ(0) = 0) the model conserves momentum too, which removes
    the steady-state effect of truncated models (see the reproduction report).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        A stable Ḡ : w → v.
    order : int
        n̄_apx.

    Returns
    -------
    ReducedModel

    Raises
    ------
    ParameterError
        A bad order, or an unstable environment.
    """
    environment = as_environment(environment)
    order = _check_order(environment, order)
    E = environment
    if not is_hurwitz(E.A):
        raise ParameterError("DC-matched reduction needs a stable environment; use balanced_truncation instead")
    if order == 0:
        D0 = E.D - E.C @ np.linalg.solve(E.A, E.B)
        return ReducedModel(Environment.static(D0, name="DC gain"), "dc_matched", 0, _hsv(E), [])
    try:
        nr, Ar, Br, Cr, Dr, hsv = slicot.ab09nd_singular_perturbation(E.A, E.B, E.C, E.D, order)
    except Exception as exc:
        raise NumericalError(f"singular-perturbation reduction (SLICOT AB09ND) failed: {exc}") from exc
    name = f"DC-matched reduction, order {nr}"
    model = Environment(Ar[:nr, :nr], Br[:nr], Cr[:, :nr], Dr, name=name, labels=E.labels)
    return ReducedModel(model, "dc_matched", nr, hsv, _tie_warning(hsv, order))


def _hsv(environment: Environment) -> np.ndarray:
    E = as_environment(environment)
    if E.n_states == 0 or not is_hurwitz(E.A):
        return np.zeros(0)
    import scipy.linalg as sla

    P = sla.solve_continuous_lyapunov(E.A, -E.B @ E.B.T)
    Q = sla.solve_continuous_lyapunov(E.A.T, -E.C.T @ E.C)
    ev = np.sort(np.abs(np.linalg.eigvals(P @ Q)))[::-1]
    return np.sqrt(ev)


def hankel_singular_values(environment: Environment) -> np.ndarray:
    """Hankel singular values of a stable Ḡ, decreasing (empty for a static or unstable Ḡ).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    numpy.ndarray
    """
    return _hsv(as_environment(environment))


def modeling_error_hinf(environment: Environment, model: Environment) -> float:
    """‖Ḡ − Ḡ_apx‖∞ (eq. modeler); ``inf`` when the difference is unstable.

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ.
    model : Environment, LTI or control.StateSpace
        Ḡ_apx.

    Returns
    -------
    float
    """
    return hinf_norm(modeling_error(environment, model).as_lti())
