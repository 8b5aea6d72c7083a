"""analysis.multi_terms: the cross-term split and claim B's change with the reused loop and reference response
equal the ones computed from scratch (random networks of 2–3 operators, tests/multi_strategies.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from multi_strategies import draws, make_network
from retrofit_control.analysis.modal_cache import modal_cache
from retrofit_control.analysis.multi_loops import evaluate_combination
from retrofit_control.analysis.multi_terms import cross_term, environment_change, environment_response

OMEGA = np.geomspace(1e-2, 30.0, 9)
SETTINGS = settings(max_examples=8, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _check_cross_terms(d):
    net, K = d.net, d.retrofit[0]
    with modal_cache() as cache:
        alone = evaluate_combination(net, {0: K}, omega=OMEGA)
        if not (alone.stable and np.all(np.isfinite(alone.norms))):
            return False
        reused = [cross_term(net, 0, j, K, omega=OMEGA, alone=alone) for j in range(1, net.n_operators)]
    fresh = [cross_term(net, 0, j, K, omega=OMEGA) for j in range(1, net.n_operators)]
    for a, b in zip(reused, fresh):
        assert np.isclose(a.total, b.total, rtol=1e-9, atol=1e-12)
        assert a.hat == b.hat and (a.check == b.check or (np.isnan(a.check) and np.isnan(b.check)))
        assert a.bounds_hold == b.bounds_hold
        assert np.isclose(a.hat_difference, b.hat_difference, rtol=1e-8, atol=1e-10)
    # one form per state matrix: the loop, the network without control (its verdict's null mode), and the hat
    # and check series shared by every observer j
    assert cache.misses == 4
    return True


def test_cross_term_from_the_evaluated_loop_equals_the_one_from_scratch_seeded():
    """A seeded network of two operators: the reused loop's norms and response give the same split."""
    assert _check_cross_terms(make_network(np.random.default_rng(3), 2))


@pytest.mark.slow
@SETTINGS
@given(draws(max_operators=3))
def test_cross_term_from_the_evaluated_loop_equals_the_one_from_scratch(d):
    assume(d is not None)
    assume(_check_cross_terms(d))


@SETTINGS
@given(draws(max_operators=3))
def test_environment_change_with_the_reference_response_is_the_same_number(d):
    assume(d is not None)
    net = d.net
    others = {k: d.retrofit[k] for k in range(1, net.n_operators)}
    ref = environment_response(net, 0, OMEGA)
    assert environment_change(net, 0, others, OMEGA, reference=ref) == environment_change(net, 0, others, OMEGA)
    simple = {k: d.simple[k] for k in range(1, net.n_operators)}
    assert environment_change(net, 0, simple, OMEGA, reference=ref) == environment_change(net, 0, simple, OMEGA)
