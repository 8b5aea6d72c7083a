"""One point of the several-operators study: every subset of the operators' controllers, claims A, B, C.

:func:`network_point` evaluates a network of several operators with every subset of the retrofit
controllers and of the simple controllers u_i = K̂_i(y_i, w_i) (eq. worec) and measures the claims judged by
:mod:`retrofit_control.workflows.operators.claims`:

* A — every subset of retrofit controllers is stable; mixed with simple controllers, a retrofit
  controller never changes the verdict of the network it is added to;
* B — Ḡ_i is the same transfer function whatever retrofit controllers the others install
  (:func:`~retrofit_control.analysis.multi_terms.environment_change`), and each v_i → w_i map is G_i,wv;
* C — T_{z_j d_i} (every j, the own term j = i included) depends on K_i only; the cross terms T_{z_j d_i},
  j ≠ i, are split like Theorem 3.2 (:func:`~retrofit_control.analysis.multi_terms.cross_term`) and compared
  with the network without control.

Each loop is judged once: the mixed assignments take the verdicts of the retrofit-only and simple-only
subsets from those subsets, the cross terms take the loop of K_i alone (its block norms and its response)
from the subsets, operator i's cascade alone is evaluated once, and every eigendecomposition goes through
the point's :func:`~retrofit_control.linalg.modal_cache.modal_cache`.
"""

from __future__ import annotations

import itertools

import numpy as np

from retrofit_control.analysis.evaluation import Performance
from retrofit_control.analysis.multi_loops import (
    Combination,
    block,
    combination_loop,
    evaluate_combination,
    evaluate_subsets,
    port_map,
)
from retrofit_control.analysis.multi_terms import (
    cross_term,
    environment_change,
    environment_response,
    operator_performance,
)
from retrofit_control.analysis.responses import (
    frequency_response,
    peak_gain,
    relative_response_change,
    response_change,
)
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController
from retrofit_control.workflows.operators.config import OMEGA
from retrofit_control.workflows.operators.design import OperatorDesign, design_operators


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


def mixed_assignments(
    net: MultiNetwork,
    designs: list[OperatorDesign],
    *,
    retrofit: list[Combination] | None = None,
    simple: list[Combination] | None = None,
) -> dict:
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
    retrofit, simple : list of Combination, optional
        :func:`~retrofit_control.analysis.multi_loops.evaluate_subsets` of the retrofit and of the simple
        controllers, when computed already: their verdicts are used for the assignments of one kind only
        (each loop is judged once).

    Returns
    -------
    dict
        ``assignments`` (with at least one retrofit controller), ``agree`` and ``disagreements`` (examples).
    """
    N = net.n_operators
    simple_verdict: dict[tuple, bool] = {c.members: c.stable for c in simple or ()}
    retrofit_verdict: dict[tuple, bool] = {c.members: c.stable for c in retrofit or ()}
    agree, total, bad = 0, 0, []
    for assign in itertools.product((None, "retrofit", "simple"), repeat=N):
        simple_set = tuple(k for k in range(N) if assign[k] == "simple")
        if simple_set not in simple_verdict:
            simple_verdict[simple_set] = evaluate_combination(
                net, {k: designs[k].simple for k in simple_set}, blocks=False, norm=False).stable
        if "retrofit" not in assign:
            continue
        retro_set = tuple(k for k in range(N) if assign[k] == "retrofit")
        if not simple_set and retro_set in retrofit_verdict:
            v = retrofit_verdict[retro_set]
        else:
            ctrl = {k: (designs[k].retrofit if a == "retrofit" else designs[k].simple)
                    for k, a in enumerate(assign) if a}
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
    refs = [environment_response(net, i, omega) for i in range(N)]  # Ḡ_i without control: once per operator
    for i in range(N):
        others = [k for k in range(N) if k != i]
        for r in range(1, len(others) + 1):
            for sub in itertools.combinations(others, r):
                worst = max(worst, environment_change(net, i, {k: designs[k].retrofit for k in sub}, omega,
                                                      reference=refs[i]))
    simple = [environment_change(net, i, {k: designs[k].simple for k in range(N) if k != i}, omega, reference=refs[i])
              for i in range(N)]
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
                         "vu_peak": peak_gain(frequency_response(u, omega))}
        intinv.append(row)
    return {"retrofit_env_change": worst, "simple_env_change": simple, "intinv": intinv}


def claim_c(
    net: MultiNetwork,
    designs: list[OperatorDesign],
    combos: list,
    omega: np.ndarray = OMEGA,
    *,
    alone: dict[int, Performance] | None = None,
) -> dict:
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
        Frequencies (rad/s) of the comparisons (a combination's ``response`` on them is used where present).
    alone : dict, optional
        ``{i: operator_performance(net, i, {i: K_i})}`` when computed already.

    Returns
    -------
    dict
        ``own_change`` (max over the own terms j = i), ``cross_change`` (max over j ≠ i) and ``own`` (per
        operator: ‖T_{z_i d_i}‖∞ and ‖T_{z_i d}‖∞ without control, alone, together; the Theorem 3.2 numbers
        alone and together).
    """
    N = net.n_operators
    by_members = {c.members: c for c in combos}
    resp = {c.members: c.response if c.response is not None and c.response.shape[0] == np.size(omega)
            else frequency_response(c.loop, omega) for c in combos}
    zs, ds = net.slices("z"), net.slices("d")
    own_change = cross_change = 0.0
    for c in combos:
        for i in range(N):
            ref = (i,) if i in c.members else ()
            for j in range(N):
                a = resp[c.members][:, zs[j], ds[i]]
                b = resp[ref][:, zs[j], ds[i]]
                ch = response_change(a, b)
                if i == j:
                    own_change = max(own_change, ch)
                else:
                    cross_change = max(cross_change, ch)
    full = tuple(range(N))
    everyone = {k: designs[k].retrofit for k in range(N)}
    own = []
    for i in range(N):
        one = (alone or {}).get(i) or operator_performance(net, i, {i: designs[i].retrofit})
        together = operator_performance(net, i, everyone)
        own.append({
            "no_control": finite_or_none(by_members[()].norms[i, i]),
            "alone": finite_or_none(by_members[(i,)].norms[i, i]),
            "together": finite_or_none(by_members[full].norms[i, i]),
            "gamma_hat_alone": finite_or_none(one.gamma_hat), "gamma_check_alone": finite_or_none(one.gamma_check),
            "gamma_hat_together": finite_or_none(together.gamma_hat),
            "gamma_check_together": finite_or_none(together.gamma_check),
            "cascade_hinf_together": finite_or_none(together.hinf),
            "bounds_hold": bool(one.bounds_hold and together.bounds_hold),
            "row_no_control": finite_or_none(by_members[()].row_norms[i]),
            "row_alone": finite_or_none(by_members[(i,)].row_norms[i]),
            "row_together": finite_or_none(by_members[full].row_norms[i]),
        })
    return {"own_change": own_change, "cross_change": cross_change, "own": own}


def cross_terms(
    net: MultiNetwork,
    retrofit: dict[int, RetrofitController],
    no_control: np.ndarray,
    *,
    split: bool = True,
    combos: list[Combination] | None = None,
    alone: dict[int, Performance] | None = None,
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
    combos : list of Combination, optional
        Evaluated subsets of the same controllers: the one of ``{i}`` gives the total norms and the response
        (:func:`~retrofit_control.analysis.multi_terms.cross_term`'s ``alone``).
    alone : dict, optional
        ``{i: operator_performance(net, i, {i: K_i})}`` when computed already (the own gap γ̌⁺_i).

    Returns
    -------
    list of dict
        ``from``, ``to``, ``total``, ``hat``, ``check``, ``bounds_hold``, ``no_control``, ``own_gap``.
    """
    out = []
    by_members = {c.members: c for c in combos or ()}
    for i, K in sorted(retrofit.items()):
        gap = ((alone or {}).get(i) or operator_performance(net, i, {i: K})).gamma_check
        for j in range(net.n_operators):
            if j == i:
                continue
            ct = cross_term(net, i, j, K, split=split, omega=OMEGA, alone=by_members.get((i,)))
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
    with modal_cache():  # every loop of the point decomposed once
        return _network_point(net, task, designs)


def _network_point(net: MultiNetwork, task: dict, designs: list[OperatorDesign] | None) -> dict:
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
    retro = evaluate_subsets(net, {k: d.retrofit for k, d in enumerate(designs)}, blocks=with_blocks, omega=OMEGA)
    simple = evaluate_subsets(net, {k: d.simple for k, d in enumerate(designs)}, blocks=False)
    out["retrofit"] = [_comb_json(c, net.names) for c in retro]
    out["simple"] = [_comb_json(c, net.names) for c in simple]
    out["simple_counts"] = simple_counts(net, {k: d.simple for k, d in enumerate(designs)}, simple)
    out["mixed"] = mixed_assignments(net, designs, retrofit=retro, simple=simple)
    out["claim_b"] = claim_b(net, designs)
    alone = {k: operator_performance(net, k, {k: d.retrofit}) for k, d in enumerate(designs)}
    out["claim_c"] = claim_c(net, designs, retro, alone=alone)
    if task.get("cross", True):
        out["cross_terms"] = cross_terms(net, {k: d.retrofit for k, d in enumerate(designs)}, retro[0].norms,
                                         combos=retro, alone=alone)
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
    R = block(combination_loop(net, controllers), net, i, j).freqresp(omega)
    return np.array([float(np.linalg.norm(x, 2)) for x in R])


__all__ = [
    "block_response",
    "claim_b",
    "claim_c",
    "cross_terms",
    "mixed_assignments",
    "network_point",
    "operators_point",
    "simple_counts",
]
