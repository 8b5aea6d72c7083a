"""The two experiments of ``retrofit operators`` besides its points: the exact-model counterexample
(:func:`exact_model_case`: Δ_1 = 0 removes operator 1's own gap, not its cross terms) and claim B with data
(:func:`identification_check`: a model identified before the others' controllers, and after).
"""

from __future__ import annotations

import itertools
import warnings

import numpy as np

from retrofit_control.analysis.multi_experiments import operator_experiment
from retrofit_control.analysis.multi_loops import evaluate_combination
from retrofit_control.analysis.multi_terms import operator_performance
from retrofit_control.analysis.responses import frequency_response, response_change
from retrofit_control.envmodels.identification import identify_environment, validate_model
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.workflows.operators.config import OMEGA, PLOT_OMEGA
from retrofit_control.workflows.operators.design import design_operator, design_operators
from retrofit_control.workflows.operators.point import cross_terms


# ------------------------------------------------------------------------- counterexample
@blas_pinned
def exact_model_case(n_operators: int = 4, kc: float = 4.0, alpha: float = 0.2, *, rows: int = 6, cols: int = 7) -> dict:
    """Operator 1 uses its exact environment (Δ_1 = 0): its own gap γ̌⁺_1 vanishes, its cross terms do not.

    Parameters
    ----------
    n_operators : int
        Number of operators N of :func:`~retrofit_control.model.multi_oscillators.operators_network`.
    kc : float
        Coupling k_c of each subsystem to the grid.
    alpha : float
        Control weight of operator 1's design.
    rows, cols : int
        The grid of the rest of the network.

    Returns
    -------
    dict
        Operator 1's design numbers, its own ‖T_{z_1 d_1}‖∞ and γ̂⁺, γ̌⁺, and every cross term (split).
    """
    net = operators_network(kc, n_operators, rows=rows, cols=cols)
    env = net.environment_of(0)
    d = design_operator(net.subsystems[0], env, alpha=alpha, name=net.names[0], model_spec="exact")
    with modal_cache():  # the cross terms' series realizations share their state matrix for every observer
        perf = operator_performance(net, 0, {0: d.retrofit})
        base = evaluate_combination(net, {})
        terms = cross_terms(net, {0: d.retrofit}, base.norms, split=False, alone={0: perf})
    own = {"hinf": finite_or_none(perf.hinf), "gamma_hat": finite_or_none(perf.gamma_hat),
           "gamma_check": finite_or_none(perf.gamma_check), "bounds_hold": perf.bounds_hold}
    return {"n_operators": n_operators, "kc": kc, "alpha": alpha, "operator": net.names[0],
            "model_order": env.n_states, "own": own, "cross_terms": terms}


# ----------------------------------------------------------------------- identification (B)
def _ident(ex, feedthrough, order):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=feedthrough).model


@blas_pinned
def identification_check(
    n_operators: int = 4,
    kc: float = 4.0,
    alpha: float = 0.2,
    model: str = "bt8",
    *,
    operator: int = 0,
    durations: tuple = (300.0,),
    ambient: tuple = (0.0, 0.5),
    seeds: tuple = (1, 2),
    order: int = 8,
    snr_db: float = 40.0,
    rows: int = 6,
    cols: int = 7,
) -> dict:
    """Claim B with data: operator i identifies Ḡ_i from (w_i, v_i) before and after the others install controllers.

    The others' controllers are designed first (``model``, ``alpha``); "after" means all of them, retrofit,
    or — for contrast — the largest set of their simple controllers that keeps the network stable.  Each
    experiment excites u_i and d_i (white, unit variance) for ``duration`` seconds, optionally with the
    others' disturbances as unmeasured white noise of standard deviation ``ambient``, and identifies an
    ``order``-state model by ERA with the feedthrough known.  Models are compared on :data:`OMEGA`
    (:func:`~retrofit_control.analysis.multi.relative_response_change`, well defined for unstable models too):
    the model identified *before* against the one identified *after*, against one identified before from
    another seed (the statistical spread), and against the true environment before and after; its NRMSE fit
    is measured on noise-free 100 s validation records taken before and after.

    Parameters
    ----------
    n_operators : int
        Number of operators N of :func:`~retrofit_control.model.multi_oscillators.operators_network`.
    kc : float
        Coupling k_c of each subsystem to the grid.
    alpha : float
        Control weight of the others' designs.
    model : str
        :func:`~retrofit_control.workflows.operators.design.operator_model` spec of the others' designs.
    operator : int
        i, the operator that identifies (0-based).
    durations : tuple of float
        Record lengths (s) of the experiments.
    ambient : tuple of float
        Standard deviations of the others' disturbances during the experiments (0: none).
    seeds : tuple of int
        Experiment seeds: the first for the comparison before/after, the last for the seed spread.
    order : int
        State dimension of the identified models.
    snr_db : float
        Measurement signal-to-noise ratio of w_i and v_i (dB).
    rows, cols : int
        The grid of the rest of the network.

    Returns
    -------
    dict
        ``rows`` (one per duration, ambient level and "after" scenario) and ``spectra`` (σ̄ on :data:`OMEGA`
        of the true and identified models of the first duration without ambient noise, for the figure).
    """
    net = operators_network(kc, n_operators, rows=rows, cols=cols)
    designs = design_operators(net, model, alpha=alpha)
    i = operator
    others = [k for k in range(n_operators) if k != i]
    scenarios = {"retrofit": {k: designs[k].retrofit for k in others}}
    best: tuple = ()
    for r in range(len(others), 0, -1):
        for sub in itertools.combinations(others, r):
            if evaluate_combination(net, {k: designs[k].simple for k in sub}, blocks=False, norm=False).stable:
                best = sub
                break
        if best:
            break
    if best:
        scenarios["simple"] = {k: designs[k].simple for k in best}
    true_before = net.environment_of(i)
    D = true_before.D

    def response(sys):
        return frequency_response(sys.as_lti(), OMEGA)

    # the true environments and their responses (and the validation records) do not depend on T or the ambient level
    ref_before = response(true_before)
    val_before = operator_experiment(net, i, {}, 100.0, seed=10_001, snr_db=None)
    after = {}
    for label, ctrl in scenarios.items():
        true_after = net.environment_of(i, ctrl)
        after[label] = (true_after, response(true_after),
                        operator_experiment(net, i, ctrl, 100.0, seed=10_001, snr_db=None))
    s1, s2 = seeds[0], seeds[-1]
    rows_, spectra = [], {}
    for T in durations:
        for amb in ambient:
            ex_b = operator_experiment(net, i, {}, T, seed=s1, snr_db=snr_db, ambient=amb)
            m_b = _ident(ex_b, D, order)
            m_b2 = _ident(operator_experiment(net, i, {}, T, seed=s2, snr_db=snr_db, ambient=amb), D, order)
            r_b = response(m_b)
            for label, ctrl in scenarios.items():
                ex_a = operator_experiment(net, i, ctrl, T, seed=s1, snr_db=snr_db, ambient=amb)
                m_a = _ident(ex_a, D, order)
                true_after, ref_after, val_after = after[label]
                rec = max(float(np.max(np.abs(ex_a.w - ex_b.w)) / np.max(np.abs(ex_b.w))),
                          float(np.max(np.abs(ex_a.v - ex_b.v)) / np.max(np.abs(ex_b.v))))
                rows_.append({
                    "duration": T, "ambient": amb, "after": label,
                    "others": [net.names[k] for k in ctrl],
                    "true_change": response_change(ref_after, ref_before),
                    "record_change": rec,
                    "model_change": response_change(response(m_a), r_b),
                    "seed_spread": response_change(response(m_b2), r_b),
                    "error_before": response_change(r_b, ref_before),
                    "error_after": response_change(r_b, ref_after),
                    "fit_before_model_before": float(validate_model(m_b, val_before.w, val_before.v, 0.1)["fit_mean"]),
                    "fit_before_model_after": float(validate_model(m_b, val_after.w, val_after.v, 0.1)["fit_mean"]),
                })
                if T == durations[0] and amb == ambient[0]:
                    def sig(sys):
                        return [float(np.linalg.norm(x, 2)) for x in sys.as_lti().freqresp(PLOT_OMEGA)]

                    spectra.setdefault("true before", sig(true_before))
                    spectra.setdefault("identified before", sig(m_b))
                    spectra[f"true after ({label} others)"] = sig(true_after)
                    spectra[f"identified after ({label} others)"] = sig(m_a)
    return {"operator": net.names[i], "n_operators": n_operators, "kc": kc, "alpha": alpha, "model": model,
            "order": order, "snr_db": snr_db, "seeds": list(seeds), "omega": PLOT_OMEGA.tolist(), "rows": rows_,
            "spectra": spectra, "simple_others": [net.names[k] for k in best]}


__all__ = ["exact_model_case", "identification_check"]
