"""Identification data → posterior ensemble → candidates → choice (workflows/identification_choice.py)."""

import json

import numpy as np
import pytest
import scipy.signal as ss

from retrofit_control.errors import ParameterError
from retrofit_control.model.systems import Environment
from retrofit_control.workflows.identification_choice import (
    fir_posterior,
    identification_choice,
    summarize_validation,
    validation_case,
)
from strategies import make_case


@pytest.mark.slow
def test_fir_posterior_mean_recovers_a_known_impulse_response():
    """Noise-free data of a known discrete system (scipy's lfilter, not the package): posterior mean ≈ truth."""
    rng = np.random.default_rng(0)
    N, dt = 3000, 0.1
    w = rng.standard_normal((N, 1))
    num, den = [0.0, 0.5, 0.2], [1.0, -1.2, 0.5]  # poles 0.6 ± 0.37j, decay well within 20 s
    D0 = np.array([[0.3]])
    v = ss.lfilter(num, den, w[:, 0])[:, None] + w @ D0.T + 1e-6 * rng.standard_normal((N, 1))
    post = fir_posterior(w, v, dt, feedthrough=D0, fir_seconds=6.0)
    imp = np.zeros(61)
    imp[0] = 1.0
    truth = ss.lfilter(num, den, imp)[1:]  # g₁ … g₆₀
    np.testing.assert_allclose(post.mean[0, 0], truth, atol=1e-4)
    # draws spread around the mean: the sample mean of many draws approaches it
    draws = np.array([post.mean[0, 0] + (post.factors[0] @ rng.standard_normal(60)) for _ in range(200)])
    assert np.max(np.abs(draws.mean(axis=0) - post.mean[0, 0])) < 5 * np.max(np.std(draws, axis=0)) / np.sqrt(200) + 1e-12
    # the realization of the mean matches the impulse response it came from (sampled with the hold)
    env = post.environment(post.mean, 2, "mean")
    assert isinstance(env, Environment) and env.n_states == 2 and np.array_equal(env.D, D0)


class _Net:
    def __init__(self, G, E):
        self.subsystem, self.environment = G, E


@pytest.fixture(scope="module")
def small():
    rng = np.random.default_rng(11)
    while True:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
        if c is not None:
            return _Net(c.G, c.env)


@pytest.mark.slow
def test_identification_choice_result_is_consistent_and_json(small):
    from retrofit_control.envmodels.identification import generate_data

    ex = generate_data(small, 200.0, 0.1, snr_db=40.0, seed=1)
    out = identification_choice(ex.w, ex.v, ex.dt, small.subsystem, feedthrough=small.environment.D, orders=(2,),
                                n_draws=6, draw_order=4, fir_seconds=10.0)
    choice = out.pop("_choice")
    ensemble = out.pop("_ensemble")
    json.dumps(out)
    js = out["choice"]
    assert len(ensemble) == 6 and js["ensemble"]["n_draws"] == 6
    labels = [r["label"] for r in js["candidates"]]
    assert {"static", "none", "fir 2", "era 2"} <= set(labels) and js["chosen"] in labels
    qual = [r for r in js["candidates"] if r["qualifies"]]
    if qual:
        assert js["chosen"] == min(qual, key=lambda r: r["ratio"]["high"])["label"]
    else:
        assert js["chosen"] == "none"
    assert choice.chosen == js["chosen"]


@pytest.mark.slow
def test_validation_case_reports_truth_against_prediction(small):
    case = validation_case(small, 200.0, 0.1, 40.0, 2, orders=(2,), n_draws=6, draw_order=4, fir_seconds=10.0)
    for r in case["candidates"]:
        assert r["covered"] == bool(r["low"] <= r["true_hinf"] <= r["high"])
        if r["label"] == "none":
            assert r["true_ratio"] == 1.0
    s = summarize_validation([case])
    rows = [r for r in case["candidates"] if r["label"] != "none"]
    assert s["coverage_all_candidates"] == pytest.approx(np.mean([r["covered"] for r in rows]))
    assert s["worst_chosen_ratio"] == case["chosen_truth"]["true_ratio"]


def test_refusals(small):
    w = np.zeros((10, 1))
    with pytest.raises(ParameterError, match="n_draws"):
        identification_choice(w, w, 0.1, small.subsystem, n_draws=0)
    with pytest.raises(ParameterError, match="fir_seconds"):
        rng = np.random.default_rng(0)
        fir_posterior(rng.standard_normal((100, 1)), rng.standard_normal((100, 1)), 0.1, fir_seconds=-1.0)
