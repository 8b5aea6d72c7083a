"""The validation report of an identified model (envmodels/identification/report.py), against independent
computations: the error profile by direct resolvent solves and the certified ‖Ḡ − Ḡ_apx‖∞, the held-out fit by
scipy's own FOH simulation and a least-squares initial state."""

from __future__ import annotations

import json
import warnings
from dataclasses import replace

import numpy as np
import pytest
import scipy.signal as ss
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from identification_cases import random_env, sampled_response
from retrofit_control.envmodels.identification import identify_environment
from retrofit_control.envmodels.identification.report import frequency_grid, validation_report
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import DataError, ParameterError

DT = 0.1


def _record(seed: int, N: int = 600, noise: float = 0.0, n: int = 4):
    env = random_env(seed, n=n)
    rng = np.random.default_rng(seed + 1000)
    w = rng.standard_normal((N, env.n_w))
    v = sampled_response(env, w, DT, "foh")
    v = v + noise * v.std(axis=0) * rng.standard_normal(v.shape)
    return env, w, v


def _sigma_direct(env, om):
    """σ_max(C (jωI − A)⁻¹ B + D) by one dense solve per frequency."""
    n = env.A.shape[0]
    return np.array([np.linalg.svd(env.C @ np.linalg.solve(1j * x * np.eye(n) - env.A, env.B) + env.D,
                                   compute_uv=False)[0] for x in om])  # fmt: skip


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), order=st.integers(1, 3))
def test_error_profile_peak_is_the_certified_modeling_error(seed, order):
    """A reduced-order model of a random environment: the profile is σ_max(Ḡ − Ḡ_apx) and its peak ‖Ḡ − Ḡ_apx‖∞."""
    env, w, v = _record(seed, N=400)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = identify_environment(w, v, DT, order=order, rcond=1e-10)
    rep = validation_report(ident, w, v, DT, holdout=0.0, truth=env)
    om = rep.frequencies
    assert om[0] == pytest.approx(0.1 * 2 * np.pi / (len(w) * DT)) and om[-1] == pytest.approx(np.pi / DT)
    delta_direct = _sigma_direct(type(env)(np.block([[env.A, np.zeros((env.n_states, ident.order))],
                                                     [np.zeros((ident.order, env.n_states)), ident.model.A]]),
                                           np.vstack([env.B, ident.model.B]), np.hstack([env.C, -ident.model.C]),
                                           env.D - ident.model.D), om)  # fmt: skip
    np.testing.assert_allclose(rep.sigma_error, delta_direct, rtol=1e-7)
    np.testing.assert_allclose(rep.sigma_truth, _sigma_direct(env, om), rtol=1e-7)
    np.testing.assert_allclose(rep.sigma_model, _sigma_direct(ident.model, om), rtol=1e-7)
    if ident.stable:
        ref = modeling_error_hinf(env, ident.model)
        assert rep.error["hinf"] == pytest.approx(ref, rel=1e-9)
        if om[0] < rep.error["hinf_frequency"] < om[-1]:  # the peak lies in the band: the grid reaches it
            assert rep.error["peak"] == pytest.approx(ref, rel=1e-6)
        else:
            assert rep.error["peak"] <= ref * (1 + 1e-9)
    # a dense grid of the user's own, without the peak inserted, approaches it from below
    dense = np.logspace(-3, np.log10(np.pi / DT), 1500)
    rep2 = validation_report(ident, w, v, DT, holdout=0.0, truth=env, frequencies=dense)
    assert rep2.frequencies.size == dense.size
    if ident.stable and dense[0] < rep.error["hinf_frequency"] < dense[-1]:
        assert rep2.error["peak"] == pytest.approx(modeling_error_hinf(env, ident.model), rel=2e-2)


def _independent_fit(model, w, v, dt):
    """NRMSE fit of ``model`` on (w, v): scipy's FOH simulation (lsim, linear interpolation) + LS initial state."""
    t = np.arange(len(w)) * dt
    sysc = (model.A, model.B, model.C, model.D)
    _, forced, _ = ss.lsim(sysc, w, t, interp=True)
    forced = forced.reshape(len(w), -1)
    n = model.A.shape[0]
    free = np.stack([ss.lsim((model.A, model.B, model.C, model.D), np.zeros_like(w), t, X0=np.eye(n)[i],
                             interp=True)[1].reshape(len(w), -1) for i in range(n)], axis=-1)  # fmt: skip
    x0 = np.linalg.lstsq(free.reshape(-1, n), (v - forced).reshape(-1), rcond=None)[0]
    vh = forced + free @ x0
    return 1 - np.linalg.norm(v - vh, axis=0) / np.linalg.norm(v - v.mean(axis=0), axis=0)


@pytest.mark.parametrize(("seed", "holdout"), [(3, 0.3), (11, 0.5), (29, 0.2)])
def test_heldout_fit_is_the_nrmse_of_an_independent_simulation(seed, holdout):
    env, w, v = _record(seed, N=500, noise=0.05)
    ident = identify_environment(w, v, DT, order=3, feedthrough=env.D)
    rep = validation_report(ident, w, v, DT, holdout=holdout, options={"feedthrough": env.D})
    k = len(w) - int(round(holdout * len(w)))
    assert rep.holdout["samples_identification"] == k and rep.holdout["samples_validation"] == len(w) - k
    head = identify_environment(w[:k], v[:k], DT, order=ident.chosen_order, feedthrough=env.D)
    np.testing.assert_allclose(rep.holdout["fit"], _independent_fit(head.model, w[k:], v[k:], DT), atol=1e-6)
    # the tail's score is not the identification fit of the whole record
    assert not np.allclose(rep.holdout["fit"], ident.fit)


def test_separate_validation_record_scores_the_model_itself():
    env, w, v = _record(5, N=500, noise=0.02)
    _, w2, v2 = _record(5, N=300, noise=0.02)
    w2 = np.random.default_rng(99).standard_normal(w2.shape)
    v2 = sampled_response(env, w2, DT, "foh")
    ident = identify_environment(w, v, DT, order=4, feedthrough=env.D)
    rep = validation_report(ident, w, v, DT, holdout=0.0, validation=(w2, v2))
    assert rep.holdout is None
    np.testing.assert_allclose(rep.validation["fit"], _independent_fit(ident.model, w2, v2, DT), atol=1e-6)


def test_json_is_strict_and_names_the_contract_keys():
    env, w, v = _record(7, N=300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = identify_environment(w, v, DT, order=2, rcond=1e-10)
    doc = validation_report(ident, w, v, DT, truth=env).as_json()
    text = json.dumps(doc, allow_nan=False)  # NaN and inf became null
    assert json.loads(text) == doc
    assert {"version", "method", "order", "chosen_order", "order_rule", "singular_values", "singular_value_gap",
            "dropped_modes", "stable", "spectral_abscissa", "slowest_time_constant", "dt", "hold", "samples",
            "duration", "fit", "fit_mean", "holdout", "validation", "frequency_response", "error",
            "hyperparameters", "warnings"} == set(doc)  # fmt: skip
    assert set(doc["frequency_response"]) == {"frequencies", "sigma_max_model", "sigma_max_truth", "sigma_max_error",
                                              "nyquist", "record_frequency"}  # fmt: skip
    assert doc["hyperparameters"] is None and doc["singular_value_gap"]["ratio"] > 1


def test_no_clear_gap_is_warned_and_a_given_order_is_not():
    env, w, v = _record(8, N=300)
    ident = identify_environment(w, v, DT, order=3)
    flat = replace(ident, singular_values=np.geomspace(1.0, 1e-3, 20), order_rule="σ gap ≥ 100 or σᵢ ≥ 0.01·σ₁")
    gap = replace(flat, singular_values=np.r_[np.geomspace(1.0, 0.5, 3), np.geomspace(1e-3, 1e-4, 17)])
    assert any("no clear gap" in m for m in validation_report(flat, w, v, DT, holdout=0).warnings)
    assert not any("no clear gap" in m for m in validation_report(gap, w, v, DT, holdout=0).warnings)
    assert not any("no clear gap" in m for m in validation_report(replace(flat, order_rule="given"), w, v, DT,
                                                                  holdout=0).warnings)  # fmt: skip
    rep = validation_report(gap, w, v, DT, holdout=0)
    assert (rep.gap_order, rep.gap_ratio) == (3, pytest.approx(500.0))


def test_refusals():
    env, w, v = _record(9, N=200)
    ident = identify_environment(w, v, DT, order=2)
    with pytest.raises(ParameterError, match="holdout"):
        validation_report(ident, w, v, DT, holdout=1.5)
    with pytest.raises(DataError, match="truth"):
        validation_report(ident, w, v, DT, truth=random_env(1, m=2), holdout=0)
    with pytest.raises(ParameterError, match="frequencies"):
        validation_report(ident, w, v, DT, frequencies=[np.nan], holdout=0)
    assert frequency_grid(0.05, 200.0)[-1] == pytest.approx(np.pi / 0.05)
