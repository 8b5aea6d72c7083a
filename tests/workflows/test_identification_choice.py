"""Identification data → kernel posterior ensemble → candidates → choice (workflows/identification_choice.py).

References: numpy least squares for the projection of a draw on a basis (independent of the module's pseudo
inverse), the eigenvalues of the hand-stacked pre-existing loop (``strategies.hand_closed_loop``) for the
admissibility of an accepted basis, and the rule of choose_model recomputed from the JSON rows.
"""

import json

import numpy as np
import pytest

from identification_cases import Net, noisy_siso_records
from retrofit_control.envmodels.identification.continuous import discrete_to_continuous
from retrofit_control.envmodels.identification.kernel import kernel_impulse_response
from retrofit_control.errors import ParameterError
from retrofit_control.linalg.lti import LTI
from retrofit_control.workflows.identification_choice import (
    identification_choice,
    kernel_ensemble,
    summarize_validation,
    validation_case,
)
from strategies import hand_closed_loop, make_case


@pytest.fixture(scope="module")
def records():
    """A stable 4-state environment (1 w, 1 v) driven by white noise, sampled with a first-order hold."""
    env, w, v = noisy_siso_records()
    est = kernel_impulse_response(w, v, 0.1, n_lags=40, feedthrough=env.D)
    return env, w, v, est


def test_draws_are_least_squares_projections_on_the_basis(records):
    env, w, v, est = records
    ens = kernel_ensemble(w, v, 0.1, feedthrough=env.D, basis_orders=(4, 3), dc_constraint=None, estimate=est)
    assert ens.bases and all(np.max(np.linalg.eigvals(b.A).real) < 0 for b in ens.bases)
    H = est.sample_markov(3, 7)
    for k, bs in enumerate(ens.bases):
        L = est.n_lags
        M = np.hstack([np.linalg.matrix_power(bs.Ad, i) @ bs.Bd for i in range(L)])
        for Hi in H:
            Hd = np.concatenate([Hi[i] for i in range(1, L + 1)], axis=1)
            C_ref = np.linalg.lstsq(M.T, Hd.T, rcond=None)[0].T
            E = ens.environment(Hi, "draw", k)
            np.testing.assert_allclose(E.C, C_ref @ bs.T, rtol=1e-6, atol=1e-9 * np.abs(C_ref).max())
            np.testing.assert_array_equal(E.D, env.D)
            # the continuous basis is the exact equivalent of the discrete one under the hold
            A, B, _, _, _ = discrete_to_continuous(bs.Ad, bs.Bd, np.eye(bs.order), np.zeros((bs.order, 1)), 0.1)
            np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(E.A)), np.sort_complex(np.linalg.eigvals(A)))
    draws = ens.environments(4, 0)
    assert len(draws) == 4 and [d.n_states for d in draws[: len(ens.bases)]] == [b.A.shape[0] for b in ens.bases]


@pytest.fixture(scope="module")
def small():
    rng = np.random.default_rng(11)
    while True:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
        if c is not None:
            return Net(c.G, c.env)


@pytest.mark.slow
def test_accepted_bases_give_an_admissible_preexisting_network(small):
    from retrofit_control.envmodels.identification import generate_data

    G, E = small.subsystem, small.environment
    ex = generate_data(small, 200.0, 0.1, snr_db=40.0, seed=1)
    ens = kernel_ensemble(ex.w, ex.v, ex.dt, feedthrough=E.D, subsystem=G, basis_orders=(6, 4), n_lags=60,
                          dc_constraint=None)
    zero = np.zeros((G.dims.u, G.dims.y + G.dims.w + G.dims.v))
    for k in range(len(ens.bases)):
        L = hand_closed_loop(G, ens.environment(ens.estimate.markov, "mean", k), LTI(np.zeros((0, 0)),
                             np.zeros((0, zero.shape[1])), np.zeros((G.dims.u, 0)), zero))  # fmt: skip
        assert np.max(np.linalg.eigvals(L.A).real) < 0
    accepted = [t["order"] for t in ens.tried if t["accepted"]]
    assert accepted == [b.order for b in ens.bases]


@pytest.mark.slow
def test_identification_choice_result_is_consistent_and_json(small):
    from retrofit_control.envmodels.identification import generate_data

    ex = generate_data(small, 200.0, 0.1, snr_db=40.0, seed=1)
    out = identification_choice(ex.w, ex.v, ex.dt, small.subsystem, feedthrough=small.environment.D, orders=(2,),
                                n_draws=6, draw_order=6, fir_seconds=6.0, dc_constraint=None)
    choice = out.pop("_choice")
    ensemble = out.pop("_ensemble")
    cands = out.pop("_candidates")
    json.dumps(out)
    js = out["choice"]
    assert len(ensemble) == 6 and js["ensemble"]["n_draws"] == 6
    assert out["posterior"]["admissible_fraction"] == js["ensemble"]["n_admissible"] / 6
    labels = [r["label"] for r in js["candidates"]]
    assert {"static", "none", "kernel 2", "era 2"} <= set(labels) and js["chosen"] in labels
    assert set(cands) <= set(labels)
    qual = [r for r in js["candidates"] if r["qualifies"]]
    if qual:
        assert js["chosen"] == min(qual, key=lambda r: r["ratio"]["high"])["label"]
    else:
        assert js["chosen"] == "none"
    assert choice.chosen == js["chosen"]


@pytest.mark.slow
def test_validation_case_reports_truth_against_prediction(small):
    case = validation_case(small, 200.0, 0.1, 40.0, 2, orders=(2,), n_draws=6, draw_order=6, fir_seconds=6.0,
                           dc_constraint=None)  # fmt: skip
    for r in case["candidates"]:
        if r["label"] != "none" or np.isfinite(r["low"]):
            assert r["covered"] == bool(r["low"] <= r["true_hinf"] <= r["high"])
        if r["label"] == "none":
            assert r["true_ratio"] == 1.0
    s = summarize_validation([case])
    rows = [r for r in case["candidates"] if r["label"] != "none"]
    if rows:
        assert s["coverage_all_candidates"] == pytest.approx(np.mean([r["covered"] for r in rows]))
    assert s["worst_chosen_ratio"] == case["chosen_truth"]["true_ratio"]


def test_refusals(small):
    rng = np.random.default_rng(0)
    w = rng.standard_normal((100, 1))
    with pytest.raises(ParameterError, match="n_draws"):
        identification_choice(w, w, 0.1, small.subsystem, n_draws=0)
    with pytest.raises(ParameterError, match="fir_seconds"):
        identification_choice(w, w, 0.1, small.subsystem, fir_seconds=-1.0)
    with pytest.raises(ParameterError, match="dim w"):
        identification_choice(rng.standard_normal((100, 3)), w, 0.1, small.subsystem)
    with pytest.raises(ParameterError, match="dc_constraint"):
        kernel_ensemble(w, w, 0.1, dc_constraint="sometimes")
    with pytest.raises(ParameterError, match="stand_in must be one of"):
        identification_choice(w, w, 0.1, small.subsystem, stand_in="ols")
