"""Experiment design and data advice (envmodels/identification/experiment.py): the advice appears on records that
are deliberately too short, too noisy, not persistently exciting or drifting, and not on good records."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from identification_cases import random_env, sampled_response
from retrofit_control.envmodels.identification import identify_environment
from retrofit_control.envmodels.identification.experiment import (
    CREST_FACTOR,
    NYQUIST_FACTOR,
    TIME_CONSTANTS,
    advise,
    design_experiment,
    spectral_snr_db,
)
from retrofit_control.errors import ParameterError

DT = 0.1


def _smooth(rng, N, m, pole=0.9):
    """White noise through two first-order low-pass filters (a smooth, band-limited w, like an angle record)."""
    x = rng.standard_normal((N + 200, m))
    for _ in range(2):
        for k in range(1, len(x)):
            x[k] = pole * x[k - 1] + x[k]
    return x[200:]


def _kinds(advice):
    return {a.kind for a in advice}


def _ident(w, v, order=4, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify_environment(w, v, DT, order=order, **kw)


@settings(max_examples=3, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_good_record_gets_no_advice(seed):
    """White w, long enough, 40 dB on v: nothing to advise (with and without the model)."""
    env = random_env(seed, shift=0.5)
    rng = np.random.default_rng(seed)
    w = rng.standard_normal((1500, env.n_w))
    v = sampled_response(env, w, DT, "foh")
    v = v + 0.01 * v.std(axis=0) * rng.standard_normal(v.shape)
    ident = _ident(w, v, feedthrough=env.D)
    assert advise(w, v, DT, ident) == []
    assert advise(w, v, DT) == []


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_too_short_record_is_advised(seed):
    env = random_env(seed, shift=0.3)
    tau = 1 / np.min(-np.linalg.eigvals(env.A).real)
    rng = np.random.default_rng(seed)
    N = int(5 * tau / DT)  # five time constants
    w = rng.standard_normal((N, env.n_w))
    v = sampled_response(env, w, DT, "foh")
    ident = _ident(w, v, rcond=1e-10, feedthrough=env.D)
    (a,) = [a for a in advise(w, v, DT, ident) if a.kind == "too_short"]
    assert a.value == pytest.approx(N * DT / (1 / np.min(-np.linalg.eigvals(ident.model.A).real)))
    assert f"{TIME_CONSTANTS:g}·τ" in a.message and "record at least" in a.message
    # the same system recorded for 40 time constants: no length advice
    w2 = rng.standard_normal((int(40 * tau / DT), env.n_w))
    v2 = sampled_response(env, w2, DT, "foh")
    assert "too_short" not in _kinds(advise(w2, v2, DT, _ident(w2, v2, rcond=1e-10, feedthrough=env.D)))


@pytest.mark.parametrize("snr_db", [0.0, 5.0, 10.0])
def test_too_noisy_record_is_advised_with_its_snr(snr_db):
    """A smooth w and its response with white noise at a known SNR: the estimate is within 2 dB of it."""
    env = random_env(4, shift=0.5)
    rng = np.random.default_rng(5)
    w = _smooth(rng, 3000, env.n_w)
    v = sampled_response(env, w, DT, "foh")
    for x in (w, v):
        x += x.std(axis=0) * 10 ** (-snr_db / 20) * rng.standard_normal(x.shape)
    est = spectral_snr_db(w, DT)
    np.testing.assert_allclose(est, snr_db, atol=2.0)
    (a,) = [a for a in advise(w, v, DT) if a.kind == "too_noisy"]
    assert a.value < 20 and "dB" in a.message and "longer" in a.message
    clean_w = _smooth(np.random.default_rng(5), 3000, env.n_w)
    clean_v = sampled_response(env, clean_w, DT, "foh")
    clean_v = clean_v + 0.01 * clean_v.std(axis=0) * rng.standard_normal(clean_v.shape)
    assert "too_noisy" not in _kinds(advise(clean_w, clean_v, DT))


def test_a_few_sines_are_not_persistently_exciting():
    env = random_env(6, shift=0.5)
    t = np.arange(2000) * DT
    rng = np.random.default_rng(7)
    w = np.column_stack([np.sin(0.7 * t), np.sin(1.3 * t + 1), np.sin(2.1 * t + 2)])
    w = w + 1e-3 * rng.standard_normal(w.shape)
    v = sampled_response(env, w, DT, "foh")
    (a,) = [a for a in advise(w, v, DT, order=4) if a.kind == "not_persistently_exciting"]
    assert a.value == 6  # two directions per sinusoid
    assert "2n = 8" in a.message
    assert "not_persistently_exciting" not in _kinds(advise(w, v, DT, order=3))  # 6 directions suffice for n = 3


def test_drift_is_advised_without_a_model_and_when_the_fit_is_poor():
    env = random_env(8, shift=0.5)
    rng = np.random.default_rng(9)
    w = rng.standard_normal((1500, env.n_w))
    v = sampled_response(env, w, DT, "foh")
    w_drift = w + np.linspace(0, 20, len(w))[:, None] * np.array([1.0, 0.0, 0.0])
    (a,) = [a for a in advise(w_drift, v, DT) if a.kind == "drift"]
    assert a.value > 3 and "w channel 0" in a.message
    assert "drift" not in _kinds(advise(w, v, DT))
    good = _ident(w, v, rcond=1e-10, feedthrough=env.D)
    assert "drift" not in _kinds(advise(w_drift, sampled_response(env, w_drift, DT, "foh"), DT, good))


def test_design_follows_the_slowest_and_fastest_modes():
    env = random_env(10, shift=0.2)
    lam = np.linalg.eigvals(env.A)
    tau, fast = 1 / np.min(-lam.real), np.max(np.abs(lam))
    d = design_experiment(model=env, limit=[0.3, 0.6])
    assert TIME_CONSTANTS * tau <= d.duration <= 1.1 * TIME_CONSTANTS * tau
    assert NYQUIST_FACTOR * fast <= np.pi / d.dt < 2.5 * NYQUIST_FACTOR * fast
    assert d.amplitude == pytest.approx(0.3 / CREST_FACTOR)
    assert d.samples == round(d.duration / d.dt) and set(d.generate_kwargs()) == {"duration", "dt", "signal",
                                                                                  "amplitude", "excite"}  # fmt: skip
    slow = design_experiment(model=env, dt=10 * d.dt)
    assert slow.dt == pytest.approx(10 * d.dt) and "is slow" in slow.reasons[0]
    assert design_experiment(slowest_time_constant=5.0, bandwidth=2.0).duration == pytest.approx(100.0)
    with pytest.raises(ParameterError):
        design_experiment()
    with pytest.raises(ParameterError, match="signal"):
        design_experiment(model=env, signal="chirp")


def test_designed_network_experiment_is_long_and_fast_enough():
    """The paper network (k_c = 4): the design's record, identified at order 8, gets no length or noise advice."""
    from retrofit_control.envmodels.identification import generate_data
    from retrofit_control.model.oscillators import paper_network

    net = paper_network(4.0)
    d = design_experiment(model=net.environment, subsystem=net.subsystem, limit=0.3)
    assert d.dt == pytest.approx(0.1)  # π/0.1 = 31 rad/s ≥ 5 × 6.07 rad/s
    ex = generate_data(net, snr_db=40.0, seed=1, **d.generate_kwargs())
    assert np.max(np.abs(ex.excitation)) < 0.3 * 1.5
    ident = _ident(ex.w, ex.v, order=8, feedthrough=net.environment.D)
    assert not _kinds(advise(ex.w, ex.v, ex.dt, ident)) & {"too_short", "too_noisy"}
