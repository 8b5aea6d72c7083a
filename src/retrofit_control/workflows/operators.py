"""Several operators, several retrofit controllers: per-operator design and one study point.

Each operator i designs alone, from its own subsystem G_i and its own approximate model Ḡ_apx,i of its
environment (:func:`operator_model`, :func:`design_operator`: the library's reduction / identification and
H∞ / H2 synthesis, nothing of the other operators).  :func:`operators_point` then evaluates the network
with every subset of the retrofit controllers and of the simple controllers u_i = K̂_i(y_i, w_i) (eq.
worec) and measures the claims of :mod:`retrofit_control.workflows.operators_study`:

* A — every subset of retrofit controllers is stable; mixed with simple controllers, a retrofit
  controller never changes the verdict of the network it is added to;
* B — Ḡ_i is the same transfer function whatever retrofit controllers the others install
  (:func:`~retrofit_control.analysis.multi.environment_change`), and each v_i → w_i map is G_i,wv;
* C — T_{z_j d_i} (every j, the own term j = i included) depends on K_i only; the cross terms T_{z_j d_i},
  j ≠ i, are split like Theorem 3.2 (:func:`~retrofit_control.analysis.multi.cross_term`) and compared with
  the network without control.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass

import numpy as np

from retrofit_control import defaults
from retrofit_control.analysis.multi import (
    block,
    cross_term,
    environment_change,
    evaluate_combination,
    evaluate_subsets,
    frequency_response,
    operator_performance,
    port_map,
    relative_response_change,
)
from retrofit_control.envmodels.identification import generate_data, identify_environment
from retrofit_control.envmodels.reduction import balanced_truncation, dc_matched_reduction, modeling_error_hinf
from retrofit_control.errors import ParameterError, RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.multi_oscillators import operators_network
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

#: Frequencies (rad/s) of the transfer-function identities of claims B and C.
OMEGA = np.geomspace(1e-2, 30.0, 41)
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


# ------------------------------------------------------------------------------ measurements
def _comb_json(c, names) -> dict:
    return {"members": [names[k] for k in c.members], "stable": bool(c.stable), "verdict": c.status,
            "max_real": finite_or_none(c.max_real),
            "hinf": finite_or_none(c.hinf) if c.stable else None,
            "norms": [[finite_or_none(x) for x in row] for row in c.norms] if np.all(np.isfinite(c.norms)) else None,
            "row_norms": [finite_or_none(x) for x in c.row_norms] if np.all(np.isfinite(c.row_norms)) else None}


def simple_counts(net: MultiNetwork, simple: dict[int, SimpleController], combos: list | None = None) -> dict:
    """How often simple controllers that are each stable alone destabilize in combination.

    Parameters
    ----------
    net : MultiNetwork
    simple : dict
        ``{operator: SimpleController}``.
    combos : list of Combination, optional
        :func:`~retrofit_control.analysis.multi.evaluate_subsets` of ``simple`` if already computed.

    Returns
    -------
    dict
        ``alone`` (verdict per operator), ``eligible`` (subsets of ≥ 2 operators whose members are each stable
        alone), ``unstable`` (how many of those are unstable) and ``examples`` (up to 5 of them).
    """
    combos = combos if combos is not None else evaluate_subsets(net, simple, blocks=False)
    alone = {c.members[0]: c.stable for c in combos if len(c.members) == 1}
    elig = [c for c in combos if len(c.members) >= 2 and all(alone[k] for k in c.members)]
    bad = [c for c in elig if not c.stable]
    return {"alone": [bool(alone[k]) for k in sorted(alone)], "eligible": len(elig), "unstable": len(bad),
            "examples": [{"members": [net.names[k] for k in c.members], "max_real": float(c.max_real)} for c in bad[:5]]}


def mixed_assignments(net: MultiNetwork, designs: list[OperatorDesign]) -> dict:
    """Every assignment of {no controller, retrofit, simple} to the operators: does adding the retrofit
    controllers ever change the verdict of the network with the simple ones alone?

    By the cascade (Theorem 3.3 applied per operator) the spectrum is that of the simple-only network plus
    the retrofit upstream loops, so the verdicts must agree.

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    designs : list of OperatorDesign
        Every operator's design, in operator order.

    Returns
    -------
    dict
        ``assignments`` (with at least one retrofit controller), ``agree`` and ``disagreements`` (examples).
    """
    N = net.n_operators
    simple_verdict: dict[tuple, bool] = {}
    agree, total, bad = 0, 0, []
    for assign in itertools.product((None, "retrofit", "simple"), repeat=N):
        simple_set = tuple(k for k in range(N) if assign[k] == "simple")
        if simple_set not in simple_verdict:
            simple_verdict[simple_set] = evaluate_combination(
                net, {k: designs[k].simple for k in simple_set}, blocks=False, norm=False).stable
        if "retrofit" not in assign:
            continue
        ctrl = {k: (designs[k].retrofit if a == "retrofit" else designs[k].simple) for k, a in enumerate(assign) if a}
        v = evaluate_combination(net, ctrl, blocks=False, norm=False).stable
        total += 1
        if v == simple_verdict[simple_set]:
            agree += 1
        elif len(bad) < 5:
            bad.append({"assignment": [a or "none" for a in assign], "stable": v,
                        "simple_only_stable": simple_verdict[simple_set]})
    return {"assignments": total, "agree": agree, "disagreements": bad}


def claim_b(net: MultiNetwork, designs: list[OperatorDesign], omega: np.ndarray = OMEGA) -> dict:
    """Claim B and eq. (intinv), measured on frequency responses.

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    designs : list of OperatorDesign
        Every operator's design, in operator order.
    omega : numpy.ndarray
        Frequencies (rad/s) of the comparisons.

    Returns
    -------
    dict
        ``retrofit_env_change``: max over i and over every set of the others' retrofit controllers of the
        relative change of Ḡ_i; ``simple_env_change``: per operator, the change when all others install
        simple controllers; ``intinv``: per operator, the relative change of v_i → w_i (G_i,wv against G_i
        with K_i) and max σ̄ of v_i → u_i, for the retrofit and the simple controller.
    """
    N = net.n_operators
    worst = 0.0
    for i in range(N):
        others = [k for k in range(N) if k != i]
        for r in range(1, len(others) + 1):
            for sub in itertools.combinations(others, r):
                worst = max(worst, environment_change(net, i, {k: designs[k].retrofit for k in sub}, omega))
    simple = [environment_change(net, i, {k: designs[k].simple for k in range(N) if k != i}, omega) for i in range(N)]
    intinv = []
    for i, G in enumerate(net.subsystems):
        d = G.dims
        gwv = G.transfer("w", "v")
        row = {}
        for kind in ("retrofit", "simple"):
            pm = port_map(G, getattr(designs[i], kind))
            w = LTI(pm.A, pm.B, pm.C[: d.w], pm.D[: d.w])
            u = LTI(pm.A, pm.B, pm.C[-d.u:], pm.D[-d.u:])
            row[kind] = {"wv_change": relative_response_change(w, gwv, omega),
                         "vu_peak": max(float(np.linalg.norm(R, 2)) for R in frequency_response(u, omega))}
        intinv.append(row)
    return {"retrofit_env_change": worst, "simple_env_change": simple, "intinv": intinv}


def claim_c(net: MultiNetwork, designs: list[OperatorDesign], combos: list, omega: np.ndarray = OMEGA) -> dict:
    """Claim C, measured: does T_{z_j d_i} depend on anything but K_i?

    For every subset S of retrofit controllers and every block (j, i), the frequency response of
    T_{z_j d_i} with S is compared with T_{z_j d_i} with {i} ∩ S (K_i alone, or no control).

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    designs : list of OperatorDesign
        Every operator's design, in operator order.
    combos : list of Combination
        :func:`~retrofit_control.analysis.multi.evaluate_subsets` of the retrofit controllers (block norms at
        least for the empty set, each singleton and the full set).
    omega : numpy.ndarray
        Frequencies (rad/s) of the comparisons.

    Returns
    -------
    dict
        ``own_change`` (max over the own terms j = i), ``cross_change`` (max over j ≠ i) and ``own`` (per
        operator: ‖T_{z_i d_i}‖∞ and ‖T_{z_i d}‖∞ without control, alone, together; the Theorem 3.2 numbers
        alone and together).
    """
    N = net.n_operators
    by_members = {c.members: c for c in combos}
    resp = {c.members: frequency_response(c.loop, omega) for c in combos}
    zs, ds = net.slices("z"), net.slices("d")
    own_change = cross_change = 0.0
    for c in combos:
        for i in range(N):
            ref = (i,) if i in c.members else ()
            for j in range(N):
                a = resp[c.members][:, zs[j], ds[i]]
                b = resp[ref][:, zs[j], ds[i]]
                scale = max(1.0, max(float(np.linalg.norm(x, 2)) for x in b))
                ch = max(float(np.linalg.norm(x - y, 2)) for x, y in zip(a, b)) / scale
                if i == j:
                    own_change = max(own_change, ch)
                else:
                    cross_change = max(cross_change, ch)
    full = tuple(range(N))
    everyone = {k: designs[k].retrofit for k in range(N)}
    own = []
    for i in range(N):
        alone = operator_performance(net, i, {i: designs[i].retrofit})
        together = operator_performance(net, i, everyone)
        own.append({
            "no_control": finite_or_none(by_members[()].norms[i, i]),
            "alone": finite_or_none(by_members[(i,)].norms[i, i]),
            "together": finite_or_none(by_members[full].norms[i, i]),
            "gamma_hat_alone": finite_or_none(alone.gamma_hat), "gamma_check_alone": finite_or_none(alone.gamma_check),
            "gamma_hat_together": finite_or_none(together.gamma_hat),
            "gamma_check_together": finite_or_none(together.gamma_check),
            "cascade_hinf_together": finite_or_none(together.hinf),
            "bounds_hold": bool(alone.bounds_hold and together.bounds_hold),
            "row_no_control": finite_or_none(by_members[()].row_norms[i]),
            "row_alone": finite_or_none(by_members[(i,)].row_norms[i]),
            "row_together": finite_or_none(by_members[full].row_norms[i]),
        })
    return {"own_change": own_change, "cross_change": cross_change, "own": own}


def cross_terms(
    net: MultiNetwork, retrofit: dict[int, RetrofitController], no_control: np.ndarray, *, split: bool = True
) -> list[dict]:
    """Every cross term T_{z_j d_i}, j ≠ i, of each given K_i: split (:func:`~retrofit_control.analysis.multi.cross_term`),
    against the network without control, and against operator i's own gap γ̌⁺_i.

    Parameters
    ----------
    net : MultiNetwork
    retrofit : dict
        ``{i: K_i}``, the operators whose cross terms are wanted.
    no_control : numpy.ndarray
        ‖T_{z_j d_i}‖∞ of the network without control (``Combination.norms`` of the empty set).
    split : bool
        Compute the Δ-driven part (see :func:`~retrofit_control.analysis.multi.cross_term`).

    Returns
    -------
    list of dict
        ``from``, ``to``, ``total``, ``hat``, ``check``, ``bounds_hold``, ``no_control``, ``own_gap``.
    """
    out = []
    for i, K in sorted(retrofit.items()):
        gap = operator_performance(net, i, {i: K}).gamma_check
        for j in range(net.n_operators):
            if j == i:
                continue
            ct = cross_term(net, i, j, K, split=split, omega=OMEGA)
            out.append({"from": net.names[i], "to": net.names[j], "total": finite_or_none(ct.total),
                        "hat": finite_or_none(ct.hat), "check": finite_or_none(ct.check) if split else None,
                        "bounds_hold": ct.bounds_hold if split else None, "hat_difference": ct.hat_difference,
                        "no_control": finite_or_none(no_control[j, i]), "own_gap": finite_or_none(gap)})
    return out


@blas_pinned
def operators_point(task: dict) -> dict:
    """One point of the study: design every operator's controllers and measure claims A, B, C and the contrast.

    Parameters
    ----------
    task : dict
        ``n_operators``, ``kc``, ``alpha``, ``model`` (an :func:`operator_model` spec), ``rows``, ``cols``,
        optional ``method`` (``"hinf"``), ``cross`` (compute the cross-term splits, default true).

    Returns
    -------
    dict
        JSON-ready: the task, the designs, ``retrofit`` and ``simple`` (every subset), ``simple_counts``,
        ``mixed``, ``claim_b``, ``claim_c``, ``cross_terms``; ``error`` instead when a design failed.
    """
    net = operators_network(task["kc"], task["n_operators"], rows=task["rows"], cols=task["cols"])
    return network_point(net, task)


def network_point(net: MultiNetwork, task: dict, designs: list[OperatorDesign] | None = None) -> dict:
    """:func:`operators_point` on a given network of several operators (e.g. a grid split at several generators).

    Parameters
    ----------
    net : MultiNetwork
        The network.
    task : dict
        ``alpha``, ``model`` (an :func:`operator_model` spec), optional ``method`` (``"hinf"``) and ``cross``
        (default true); the other keys are copied to the result.
    designs : list of OperatorDesign, optional
        The operators' designs, when already made (default: :func:`design_operators` with the task's settings).

    Returns
    -------
    dict
        As :func:`operators_point`.
    """
    out: dict = {"task": dict(task), "operators": list(net.names)}
    try:
        if designs is None:
            designs = design_operators(net, task["model"], method=task.get("method", "hinf"), alpha=task["alpha"])
    except RetrofitError as exc:
        out["error"] = str(exc)
        return out
    out["designs"] = [{
        "name": d.name, "model": d.model_spec, "model_order": d.model.n_states,
        "model_stable": bool(d.model.n_states == 0 or np.max(np.linalg.eigvals(d.model.A).real) < 0),
        "modeling_error": finite_or_none(modeling_error_hinf(net.environment_of(k), d.model)),
        "gamma": finite_or_none(d.module_controller.gamma), "j_alpha": finite_or_none(d.module_controller.j_alpha),
        "controller_states": d.retrofit.n_states,
    } for k, d in enumerate(designs)]
    N = net.n_operators
    with_blocks = [(), tuple(range(N))] + [(k,) for k in range(N)]  # the others follow by claim C (checked)
    retro = evaluate_subsets(net, {k: d.retrofit for k, d in enumerate(designs)}, blocks=with_blocks)
    simple = evaluate_subsets(net, {k: d.simple for k, d in enumerate(designs)}, blocks=False)
    out["retrofit"] = [_comb_json(c, net.names) for c in retro]
    out["simple"] = [_comb_json(c, net.names) for c in simple]
    out["simple_counts"] = simple_counts(net, {k: d.simple for k, d in enumerate(designs)}, simple)
    out["mixed"] = mixed_assignments(net, designs)
    out["claim_b"] = claim_b(net, designs)
    out["claim_c"] = claim_c(net, designs, retro)
    if task.get("cross", True):
        out["cross_terms"] = cross_terms(net, {k: d.retrofit for k, d in enumerate(designs)}, retro[0].norms)
    return out


def block_response(net: MultiNetwork, controllers: dict, i: int, j: int, omega: np.ndarray) -> np.ndarray:
    """σ̄(T_{z_i d_j}(jω)) on ``omega`` for the network with ``controllers`` (for figures).

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    controllers : dict
        ``{operator: controller}`` in place.
    i : int
        Operator whose performance output z_i is observed.
    j : int
        Operator whose disturbance d_j drives the block.
    omega : numpy.ndarray
        Frequencies (rad/s).

    Returns
    -------
    numpy.ndarray
        σ̄ at each frequency.
    """
    from retrofit_control.analysis.multi import combination_loop

    R = block(combination_loop(net, controllers), net, i, j).freqresp(omega)
    return np.array([float(np.linalg.norm(x, 2)) for x in R])


__all__ = [
    "MODEL_SPECS",
    "OMEGA",
    "OperatorDesign",
    "block_response",
    "claim_b",
    "claim_c",
    "cross_terms",
    "design_operator",
    "design_operators",
    "mixed_assignments",
    "operator_model",
    "network_point",
    "operators_point",
    "simple_counts",
]
