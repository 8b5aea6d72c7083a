"""Identification experiments of one operator in a network of several (claim B with data) and the cross terms
of Theorem 3.2 (claim C), on a small oscillator network of two operators."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from retrofit_control.analysis.multi import (
    block,
    combination_loop,
    cross_term,
    operator_experiment,
    operator_performance,
    relative_response_change,
)
from retrofit_control.envmodels.identification import generate_data, identify_environment
from retrofit_control.errors import DataError, ParameterError
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.workflows.operators import design_operator, design_operators

OMEGA = np.geomspace(0.05, 20.0, 25)


@pytest.fixture(scope="module")
def small():
    net = operators_network(4.0, 2, rows=3, cols=3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        designs = design_operators(net, "bt4")
    return net, designs


def test_experiment_is_generate_data_on_the_operator_view(small):
    net, _ = small
    a = operator_experiment(net, 0, {}, 40.0, seed=3, snr_db=30.0)
    b = generate_data(net.operator_view(0), 40.0, 0.1, seed=3, snr_db=30.0)
    np.testing.assert_allclose(a.w, b.w, rtol=0, atol=1e-9 * np.abs(b.w).max())
    np.testing.assert_allclose(a.v, b.v, rtol=0, atol=1e-9 * np.abs(b.v).max())
    np.testing.assert_allclose(a.z, b.z, rtol=0, atol=1e-9 * np.abs(b.z).max())
    for ref in ("windowed",):  # a record longer than the SNR window: the noise scale of each channel agrees too
        a = operator_experiment(net, 0, {}, 450.0, seed=3, snr_db=30.0, snr_reference=ref)
        b = generate_data(net.operator_view(0), 450.0, 0.1, seed=3, snr_db=30.0, snr_reference=ref)
        for x, y in ((a.w, b.w), (a.v, b.v), (a.z, b.z)):
            np.testing.assert_allclose(x, y, rtol=0, atol=1e-9 * np.abs(y).max())
    with pytest.raises(ParameterError, match="snr_reference 'sensor'"):
        operator_experiment(net, 0, {}, 40.0, snr_db=30.0, snr_reference="sensor")


def test_records_and_models_unchanged_by_the_others_retrofit_controllers(small):
    """Claim B with data: the same excitation gives the same (w_0, v_0) records, to 1e-9, whether or not the other
    operator has installed its retrofit controller, so the identified models agree; a simple controller
    changes the records."""
    net, designs = small
    before = operator_experiment(net, 0, {}, 60.0, seed=1, snr_db=40.0)
    after = operator_experiment(net, 0, {1: designs[1].retrofit}, 60.0, seed=1, snr_db=40.0)
    simple = operator_experiment(net, 0, {1: designs[1].simple}, 60.0, seed=1, snr_db=40.0)
    scale = np.abs(before.v).max()
    assert np.abs(after.v - before.v).max() <= 1e-9 * scale
    assert np.abs(after.w - before.w).max() <= 1e-9 * np.abs(before.w).max()
    assert np.abs(simple.v - before.v).max() > 1e-3 * scale
    D = net.environment_of(0).D
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m0 = identify_environment(before.w, before.v, 0.1, order=4, feedthrough=D).model
        m1 = identify_environment(after.w, after.v, 0.1, order=4, feedthrough=D).model
    assert relative_response_change(m1.as_lti(), m0.as_lti(), OMEGA) <= 1e-6


def test_ambient_disturbances_enter_the_records(small):
    net, designs = small
    a = operator_experiment(net, 0, {}, 30.0, seed=1, ambient=0.0)
    b = operator_experiment(net, 0, {}, 30.0, seed=1, ambient=1.0)
    assert np.abs(a.v - b.v).max() > 1e-3 * np.abs(a.v).max()
    assert b.info["ambient"] == 1.0 and b.info["operator"] == "west"
    with pytest.raises(DataError, match="ambient"):
        operator_experiment(net, 0, {}, 30.0, ambient=-1.0)
    with pytest.raises(DataError, match="duration"):
        operator_experiment(net, 0, {}, -1.0)


def test_cross_term_split_and_bounds(small):
    """T_{z_1 d_0} = Δ-free part + Δ-driven part (|γ̌ − γ̂| ≤ ‖T‖ ≤ γ̂ + γ̌); the total is the loop's block."""
    net, designs = small
    ct = cross_term(net, 0, 1, designs[0].retrofit)
    assert ct.bounds_hold and ct.hat > 0 and ct.check > 0
    loop = combination_loop(net, {0: designs[0].retrofit, 1: designs[1].retrofit})
    from retrofit_control.linalg.norms import hinf_norm

    assert hinf_norm(block(loop, net, 1, 0)) == pytest.approx(ct.total, rel=1e-6)  # claim C: K_1 does not matter


def test_exact_model_removes_the_own_gap_but_not_the_cross_term():
    """With Δ_0 = 0 operator 0's ‖T_{z_0 d_0}‖∞ = γ̂⁺ (γ̌⁺ = 0), yet its disturbance still reaches operator 1:
    T_{z_1 d_0} equals its Δ-free part E_{z_1 w_0} T̂⁺_{w_0 d_0} ≠ 0."""
    net = operators_network(4.0, 2, rows=3, cols=3)
    env = net.environment_of(0)
    d = design_operator(net.subsystems[0], env, model_spec="exact")
    perf = operator_performance(net, 0, {0: d.retrofit})
    assert perf.gamma_check <= 1e-8 * perf.gamma_hat and perf.hinf == pytest.approx(perf.gamma_hat, rel=1e-6)
    ct = cross_term(net, 0, 1, d.retrofit, split=False)
    assert ct.hat_difference <= 1e-9 and ct.total > 0.05 > perf.gamma_check
