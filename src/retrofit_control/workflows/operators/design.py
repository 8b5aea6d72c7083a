"""Several operators, several retrofit controllers: each operator's design from its own G_i and Ḡ_apx,i.

Each operator i designs alone, from its own subsystem G_i and its own approximate model Ḡ_apx,i of its
environment (:func:`operator_model`, :func:`design_operator`: the library's reduction / identification and
H∞ / H2 synthesis, nothing of the other operators).  The study point of
:mod:`retrofit_control.workflows.operators.point` then evaluates the network with every subset of the
retrofit controllers and of the simple controllers u_i = K̂_i(y_i, w_i) (eq. worec).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

from retrofit_control import defaults
from retrofit_control.envmodels.identification import generate_data, identify_environment
from retrofit_control.envmodels.reduction import balanced_truncation, dc_matched_reduction
from retrofit_control.errors import ParameterError
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import ModuleController, Regularization
from retrofit_control.synthesis.retrofit import (
    RetrofitController,
    SimpleController,
    retrofit_controller,
    simple_controller,
)

#: Model specifications of :func:`operator_model`, besides ``"bt<k>"`` and ``"dc<k>"``.
MODEL_SPECS = ("none", "static", "exact", "identified")


@dataclass(frozen=True, eq=False)
class OperatorDesign:
    """One operator's design, made from G_i and Ḡ_apx,i only.

    Attributes
    ----------
    name : str
    model : Environment
        Ḡ_apx,i.
    model_spec : str
    module_controller : ModuleController
    retrofit : RetrofitController
        K_i = K̂_i XR_i (Theorem 3.3).
    simple : SimpleController
        u_i = K̂_i(y_i, w_i) (eq. worec).
    """

    name: str
    model: Environment
    model_spec: str
    module_controller: ModuleController
    retrofit: RetrofitController
    simple: SimpleController


def operator_model(net: MultiNetwork, operator: int | str, spec: str, *, seed: int = 1) -> Environment:
    """Operator i's approximate environment model Ḡ_apx,i, built from its own environment Ḡ_i only.

    Parameters
    ----------
    net : MultiNetwork
    operator : int or str
    spec : str
        ``"none"`` (Ḡ_apx = 0), ``"static"`` (the feedthrough of Ḡ_i: the stiffness of the operator's own
        links), ``"bt<k>"`` / ``"dc<k>"`` (balanced truncation / DC-matched reduction of Ḡ_i to k states,
        the paper's stand-in for an ideally identified model), ``"exact"`` (Ḡ_i itself: Δ_i = 0) or
        ``"identified"`` (ERA, order 8, from 300 s of (w_i, v_i) simulated in the network without control,
        40 dB SNR, feedthrough known).
    seed : int
        Seed of the identification experiment.

    Returns
    -------
    Environment

    Raises
    ------
    ParameterError
        Unknown ``spec``.
    """
    i = net.index(operator)
    env = net.environment_of(i)
    G = net.subsystems[i]
    if spec == "none":
        return Environment.zero(G.dims.v, G.dims.w)
    if spec == "static":
        return Environment.static(env.D, name="static model")
    if spec == "exact":
        return Environment(env.A, env.B, env.C, env.D, name="exact model (Δ = 0)")
    if spec == "identified":
        ex = generate_data(net.operator_view(i), 300.0, 0.1, seed=seed, snr_db=40.0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return identify_environment(ex.w, ex.v, ex.dt, order=8, feedthrough=env.D).model
    for prefix, build in (("bt", balanced_truncation), ("dc", dc_matched_reduction)):
        if spec.startswith(prefix) and spec[len(prefix):].isdigit():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return build(env, int(spec[len(prefix):])).model
    raise ParameterError(f"unknown model {spec!r}; use one of {', '.join(MODEL_SPECS)}, 'bt<k>' or 'dc<k>'")


def design_operator(
    subsystem: Subsystem,
    model: Environment | None,
    *,
    method: str = "hinf",
    alpha: float = defaults.ALPHA,
    regularization: Regularization | None = None,
    name: str = "operator",
    model_spec: str = "given",
) -> OperatorDesign:
    """One operator's retrofit and simple controllers from G_i and Ḡ_apx,i alone (eq. Jalp, Theorem 3.3).

    Parameters
    ----------
    subsystem : Subsystem
        G_i.
    model : Environment or None
        Ḡ_apx,i (``None``: no model).
    method : {"hinf", "h2"}
    alpha : float
        Control weight of eq. (Jalp).
    regularization : Regularization, optional
    name, model_spec : str
        Labels.

    Returns
    -------
    OperatorDesign

    Raises
    ------
    ParameterError
        Unknown method.
    UnstabilizableError, SynthesisError
        As the synthesis.
    """
    if method not in ("hinf", "h2"):
        raise ParameterError(f"unknown design method {method!r}; use 'hinf' or 'h2'")
    design = design_hinf if method == "hinf" else design_h2
    d = subsystem.dims
    M = model if model is not None else Environment.zero(d.v, d.w)
    khat = design(subsystem, M, alpha=alpha, regularization=regularization)
    return OperatorDesign(name, M, model_spec, khat, retrofit_controller(subsystem, khat, M),
                          simple_controller(subsystem, khat))


def design_operators(net: MultiNetwork, spec: str, *, method: str = "hinf", alpha: float = defaults.ALPHA,
                     seed: int = 1) -> list[OperatorDesign]:
    """:func:`design_operator` for every operator, each with :func:`operator_model` ``spec`` of its own environment.

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    spec : str
        The :func:`operator_model` spec every operator uses.
    method : {"hinf", "h2"}
        Synthesis of the module controllers.
    alpha : float
        Control weight of eq. (Jalp).
    seed : int
        Seed of operator 0's identification experiment (operator i uses ``seed + i``).

    Returns
    -------
    list of OperatorDesign
        In operator order.
    """
    out = []
    for i, G in enumerate(net.subsystems):
        model = operator_model(net, i, spec, seed=seed + i)
        out.append(design_operator(G, model, method=method, alpha=alpha, name=net.names[i], model_spec=spec))
    return out


__all__ = [
    "MODEL_SPECS",
    "OperatorDesign",
    "design_operator",
    "design_operators",
    "operator_model",
]
