"""Every identified environment model gives a stable retrofit loop (Theorem 3.3 with models from data,
issue 6): identification, design and evaluation together."""

from __future__ import annotations

import warnings

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.evaluation import evaluate_retrofit
from retrofit_control.envmodels.identification import (
    generate_data,
    identify_environment,
)
from retrofit_control.errors import (
    DataError,
    IdentificationWarning,
    SynthesisError,
    UnstabilizableError,
)
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller


def _retrofit_stable(net, model) -> bool:
    K = design_hinf(net.subsystem, model, alpha=0.2)
    return evaluate_retrofit(net.subsystem, net.environment, retrofit_controller(net.subsystem, K, model)).stable


_SMALL = {}


def _small_net(kc):
    if kc not in _SMALL:
        _SMALL[kc] = paper_network(kc, rows=2, cols=3)
    return _SMALL[kc]


@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    length=st.sampled_from([8.0, 20.0, 60.0]),
    order=st.integers(1, 10),
    snr=st.sampled_from([None, 30.0, 10.0, 0.0]),
    kc=st.sampled_from([1.0, 10.0]),
    known_d=st.booleans(),
)
def test_every_identified_retrofit_loop_is_stable_small(seed, length, order, snr, kc, known_d):
    net = _small_net(kc)
    ex = generate_data(net, length, 0.1, seed=seed, snr_db=snr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=net.environment.D if known_d else None)
    try:
        assert _retrofit_stable(net, ident.model)
    except (SynthesisError, UnstabilizableError):  # no K̂ stabilizes G⁺: no retrofit controller to check
        pass


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    length=st.sampled_from([10.0, 30.0, 100.0, 300.0]),
    order=st.integers(1, 14),
    snr=st.sampled_from([None, 40.0, 20.0, 0.0]),
    kc=st.sampled_from([1.0, 4.0, 10.0]),
    known_d=st.booleans(),
)
def test_every_identified_retrofit_loop_is_stable_paper(seed, length, order, snr, kc, known_d):
    """The ERA path (the default).  PO-MOESP models of these closed-loop records can make G⁺ unstabilizable
    (design refused) or give γ ≈ 2·10⁴ designs whose exact zero mode is perturbed to −1e-4 in the loop
    matrix, beyond the core's marginal-mode tolerance: see the report of issue 6."""
    net = paper_network(kc)
    ex = generate_data(net, length, 0.1, seed=seed, snr_db=snr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        try:
            ident = identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=net.environment.D if known_d else None)
        except DataError:  # a record too short for this order: refused, nothing to design
            return
    try:
        K = design_hinf(net.subsystem, ident.model, alpha=0.2)
    except (SynthesisError, UnstabilizableError):  # no K̂ stabilizes G⁺: no retrofit controller exists to check
        return
    loop = retrofit_controller(net.subsystem, K, ident.model)
    assert evaluate_retrofit(net.subsystem, net.environment, loop).stable
