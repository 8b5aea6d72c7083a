"""Closed loops of a network with several operators' controllers: stability, T_{z_i d_j} for all
i, j, each operator's cascade (Theorem 3.3), and the maps the claims are about.

Structure (from the proof of Theorem 3.3, eq. coord / sstzd, applied once per operator).  With retrofit
controllers K_i = K̂_i XR_i on a set S of operators, the coordinates ξ̂_i = x_i − x̂_i (i ∈ S) split the loop
into N independent upstream loops (G⁺_i closed with K̂_i, driven by d_i only) feeding the pre-existing
network (every x̂_i in place of x_i).  Hence

* the closed-loop spectrum is ∪_{i∈S} spec(G⁺_i with K̂_i) ∪ spec(pre-existing network): claim A;
* with d_k = 0 an output-rectifying controller never acts (x̂_k = x_k, u_k = 0): u_k does not respond to
  v_k at all (Q_k G_(y,w,v)v = 0, eq. factQ), so the map v_k → w_k is G_k,wv (eq. intinv) and every
  environment Ḡ_i, i ≠ k, is the same transfer function with or without K_k: claim B;
* the disturbance d_i enters only operator i's upstream loop, so the column T_{· d_i} depends on K_i
  alone: T_{z_i d_i} is unchanged when others add retrofit controllers, and so is every cross term
  T_{z_j d_i}.

This module gathers the names of the modules that compute them:

* :mod:`~retrofit_control.analysis.multi_loops` — the one stability verdict (:func:`loop_verdict`), the loop
  of any set of controllers and every T_{z_i d_j} of it (:func:`evaluate_combination`, :func:`evaluate_subsets`),
  G_k with its controller alone (:func:`port_map`);
* :mod:`~retrofit_control.analysis.multi_terms` — each operator's cascade (:func:`operator_performance`),
  claim B's change of Ḡ_i (:func:`environment_change`), the cross-term split (:func:`cross_term`);
* :mod:`~retrofit_control.analysis.responses` — the frequency responses of the identities;
* :mod:`~retrofit_control.analysis.multi_experiments` — identification experiments (:func:`operator_experiment`);
* :mod:`~retrofit_control.linalg.modal_cache` — one eigendecomposition per distinct matrix inside a run.
"""

from __future__ import annotations

from retrofit_control.analysis.multi_experiments import operator_experiment
from retrofit_control.analysis.multi_loops import (
    Combination,
    CombinationVerdict,
    block,
    combination_loop,
    evaluate_combination,
    evaluate_subsets,
    loop_verdict,
    port_map,
    subsets,
)
from retrofit_control.analysis.multi_terms import (
    CrossTerm,
    cross_term,
    environment_change,
    environment_response,
    operator_performance,
)
from retrofit_control.analysis.responses import frequency_response, relative_response_change

__all__ = [
    "Combination",
    "CrossTerm",
    "CombinationVerdict",
    "block",
    "combination_loop",
    "cross_term",
    "environment_change",
    "environment_response",
    "evaluate_combination",
    "evaluate_subsets",
    "frequency_response",
    "loop_verdict",
    "operator_experiment",
    "operator_performance",
    "port_map",
    "relative_response_change",
    "subsets",
]
