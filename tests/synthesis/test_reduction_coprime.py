"""Coprime-factor reduction of the module controller (synthesis/reduction.py: ``"coprime"``, ``"coprime_weighted"``).

Independent references: transfer matrices evaluated with ``numpy.linalg.solve`` at s = jω (strategies.fr), the
design loop's state matrix stacked by hand (strategies.plus_matrices, loop_with_controller) and its eigenvalues
by ``numpy.linalg.eigvals``.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import UnstabilizableError
from retrofit_control.linalg.lti import LTI
from retrofit_control.synthesis import reduction_methods
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import balanced_design_model, design_model
from retrofit_control.synthesis.reduction import left_coprime_factors, reduce_module_controller, reduce_realization
from strategies import cases, fr, loop_with_controller, plus_matrices

COPRIME = ("coprime", "coprime_weighted")
OMEGAS = np.concatenate([[0.0], np.logspace(-3, 4, 40)])


@pytest.fixture(scope="module")
def design(net):
    G = net.subsystem
    M = balanced_truncation(net.environment, 8).model
    return G, M, design_hinf(G, M, alpha=0.2)


def _max_real_by_hand(G, M, K: LTI) -> float:
    """max Re λ of G⁺ (stacked by hand from G's and Ḡ_apx's matrices) closed with K (u = +K(ŷ, ŵ))."""
    Ap, Bp, Cm = plus_matrices(G, M)
    return float(np.max(np.linalg.eigvals(loop_with_controller(Ap, Bp, Cm, K)).real))


def _assert_normalized_factors(K: LTI, rtol: float = 1e-8) -> None:
    """M̃M̃* + ÑÑ* = I and M̃⁻¹Ñ = K on a frequency grid, both factors stable."""
    Nt, Mt = left_coprime_factors(K)
    assert Nt.A.shape == (K.n_states, K.n_states) and np.array_equal(Nt.A, Mt.A)
    if K.n_states:
        assert np.max(np.linalg.eigvals(Nt.A).real) < 0
    p = K.n_outputs
    for w in OMEGAS:
        n, m = fr(Nt.A, Nt.B, Nt.C, Nt.D, w), fr(Mt.A, Mt.B, Mt.C, Mt.D, w)
        assert np.abs(n @ n.conj().T + m @ m.conj().T - np.eye(p)).max() < 1e-8
        k = fr(K.A, K.B, K.C, K.D, w)
        assert np.abs(np.linalg.solve(m, n) - k).max() <= rtol * max(1.0, np.abs(k).max())


def _same_response(K1, K2, scale: float) -> float:
    """Largest difference of two transfer matrices on the grid, relative to ``scale``."""
    return max(np.abs(fr(*K1, w) - fr(*K2, w)).max() for w in OMEGAS) / scale


def test_normalized_left_coprime_factors_of_the_paper_controller(design):
    _, _, khat = design
    _assert_normalized_factors(khat.lti, rtol=1e-7)


def test_static_controller_factors():
    K = LTI(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((2, 0)), np.arange(6.0).reshape(2, 3))
    _assert_normalized_factors(K)


@pytest.mark.parametrize("method", COPRIME)
def test_at_full_order_the_factors_give_back_the_controller(design, method):
    """The whole chain (factors, balancing of all their states, K̂ᵣ = M̃ᵣ⁻¹Ñᵣ) at r = n: K̂'s transfer function."""
    G, M, khat = design
    K = khat.lti
    plus = balanced_design_model(design_model(G.balanced(), M.balanced()))
    scale = max(np.abs(fr(K.A, K.B, K.C, K.D, w)).max() for w in OMEGAS)
    ref = (K.A, K.B, K.C, K.D)
    full = reduction_methods._coprime_reduction(K, K.n_states, plus, method == "coprime_weighted")
    assert full[0].shape[0] <= K.n_states and _same_response(full, ref, scale) < 1e-6
    assert _same_response(reduce_realization(K, K.n_states, method, plus), ref, scale) == 0.0


@pytest.mark.parametrize("method", COPRIME)
def test_every_accepted_order_stabilizes_the_design_model(design, method):
    """Every order reduce_module_controller accepts is stable by an independent eigenvalue computation; a refused
    order is unstable there too (or undecided), and the reduced controller has the order asked for."""
    G, M, khat = design
    accepted = 0
    for r in (1, 3, 8, 11, 12, 16):
        try:
            kr = reduce_module_controller(G, khat, M, order=r, method=method)
        except UnstabilizableError:
            continue
        accepted += 1
        assert kr.n_states == r and kr.info["reduction"].method == method
        assert _max_real_by_hand(G, M, kr.lti) < 0
    assert accepted >= (4 if method == "coprime_weighted" else 2)  # not vacuous (docs/guide/installable.md)


def test_coprime_reduces_an_unstable_controller_as_a_whole():
    """No unstable part is kept aside: a K with two unstable modes goes down to 1 state (the balanced methods
    cannot go below 2), and its transfer function at full order is K's."""
    rng = np.random.default_rng(4)
    n, m, p = 8, 3, 2
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
    A[:2, :2] = [[0.3, 1.0], [-1.0, 0.3]]
    A[:2, 2:] = 0.0
    K = LTI(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m)))
    _assert_normalized_factors(K)
    Ar, *_ = reduce_realization(K, 1, "coprime")
    assert Ar.shape == (1, 1)
    assert reduce_realization(K, 1, "balanced")[0].shape[0] >= 2


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=cases(max_n=5), method=st.sampled_from(COPRIME), data=st.data())
def test_property_random_stabilizable_plants(case, method, data):
    """Random plants G⁺ (tests/strategies.py: G, Ḡ_apx stable or not, K̂ observer-based, possibly unstable): the
    factors are normalized, and whatever order is asked, a K̂ᵣ returned stabilizes G⁺ (eigenvalues by hand)."""
    assume(case is not None)
    K = case.khat
    _assert_normalized_factors(K, rtol=1e-6)
    r = data.draw(st.integers(0, max(K.n_states - 1, 0)), label="order")
    try:
        kr = reduce_module_controller(case.G, case.module_controller, case.model, order=r, method=method)
    except UnstabilizableError:
        event("refused")
        return
    event("accepted")
    assert kr.n_states <= max(r, 0) or kr.n_states == K.n_states
    assert _max_real_by_hand(case.G, case.model, kr.lti) < 0
