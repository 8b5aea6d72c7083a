"""One rule for every retrofit controller (a K̂ proven to stabilize G⁺) and reduced-order module controllers
(synthesis/reduction.py).  The paper's network at k_c = 4 with its bt8 model, α = 0.2."""

import control as ct
import numpy as np
import pytest

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import UnstabilizableError
from retrofit_control.linalg import verdicts
from retrofit_control.linalg.verdicts import StabilityVerdict
from retrofit_control.synthesis import module_controller as mcmod
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import NOT_STABILIZING, design_model, module_controller_from_matrices
from retrofit_control.synthesis.reduction import (
    METHODS,
    fastest_pole,
    gamma_hat,
    limit_bandwidth,
    reduce_module_controller,
    reduce_realization,
)
from retrofit_control.synthesis.retrofit import retrofit_controller


@pytest.fixture(scope="module")
def design(net):
    G = net.subsystem
    M = balanced_truncation(net.environment, 8).model
    return G, M, design_hinf(G, M, alpha=0.2)


def _independent_max_real(G, M, khat) -> float:
    """max Re λ of G⁺ closed with K̂ by python-control (u = +K̂(ŷ, ŵ): feedback sign +1), from G⁺'s matrices."""
    plus = design_model(G, M)
    P = ct.ss(plus.A, plus.B, np.vstack([plus.C, plus.Gamma]), 0)
    K = khat.lti
    cl = ct.feedback(P, ct.ss(K.A, K.B, K.C, K.D) if K.n_states else ct.ss(K.D), sign=1)
    return float(np.max(np.linalg.eigvals(cl.A).real))


def test_retrofit_controller_refuses_a_reduced_khat_that_does_not_stabilize(design):
    """Issue 21: K̂ balanced-truncated to 2 states (as ct.balred would) does not stabilize G⁺: the API now raises
    the CLI's error, word for word."""
    G, M, khat = design
    A, B, C, D = reduce_realization(khat.lti, 2, "balanced")
    assert _independent_max_real(G, M, type(khat)(mcmod.controller_from_matrices(A, B, C, D, 9, G), "given")) > 0
    with pytest.raises(UnstabilizableError) as err:
        retrofit_controller(G, ct.ss(A, B, C, D), M)
    assert str(err.value) == NOT_STABILIZING
    with pytest.raises(UnstabilizableError, match="does not stabilize"):
        module_controller_from_matrices(G, A, B, C, D, model=M)


def test_the_proof_of_the_synthesis_is_reused(design, monkeypatch):
    """design_hinf proved K̂ stabilizes G⁺: retrofit_controller does not judge again (for the same G, Ḡ_apx);
    another model is judged."""
    G, M, khat = design
    assert khat.info["stabilization"].verdict.status == "stable"

    def boom(*a, **k):
        raise AssertionError("judged twice")

    monkeypatch.setattr(verdicts, "judge", boom)
    K = retrofit_controller(G, khat, M)
    assert K.stabilization.status == "stable"
    with pytest.raises(AssertionError, match="judged twice"):
        retrofit_controller(G, khat, None)


def test_undecided_is_refused_saying_so(design, monkeypatch):
    G, M, khat = design
    monkeypatch.setattr(verdicts, "judge", lambda A, mf=None: StabilityVerdict("undecided", 0.0, reason="on the axis"))
    with pytest.raises(UnstabilizableError, match="could not be decided.*on the axis"):
        retrofit_controller(G, khat.lti, M)
    K = retrofit_controller(G, khat.lti, M, require_stabilizing=False)  # the explicit opt-out
    assert K.stabilization is None


@pytest.mark.parametrize("method", METHODS)
def test_auto_reduction_stabilizes_and_keeps_gamma_hat(design, method):
    """Every accepted reduced K̂ stabilizes G⁺ (independent eigenvalue check) within tol of the full γ̂⁺."""
    G, M, khat = design
    kr = reduce_module_controller(G, khat, M, order="auto", method=method, tol=0.05)
    red = kr.info["reduction"]
    assert red.full_order == khat.n_states and red.order == kr.n_states <= khat.n_states
    assert red.verdict == "stable" and _independent_max_real(G, M, kr) < 0
    assert red.gamma_hat <= 1.05 * red.gamma_hat_full
    if method == "weighted":  # the default: 20 → 7 states on this network (docs/guide/installable.md)
        assert kr.n_states <= 8
    retrofit_controller(G, kr, M)  # accepted with its own proof


def test_fixed_order_that_does_not_stabilize_is_refused(design):
    G, M, khat = design
    with pytest.raises(UnstabilizableError, match="reduced to 2 states by 'balanced'"):
        reduce_module_controller(G, khat, M, order=2, method="balanced")
    kr = reduce_module_controller(G, khat, M, order=2, method="weighted")
    assert kr.n_states == 2 and _independent_max_real(G, M, kr) < 0


def test_bandwidth_residualizes_the_fast_modes(design):
    G, M, khat = design
    assert fastest_pole(khat) > 500
    kb = limit_bandwidth(G, khat, M, omega_max=100.0)
    assert fastest_pole(kb) <= 100.0 and _independent_max_real(G, M, kb) < 0
    assert kb.info["reduction"].fastest_pole_full == pytest.approx(fastest_pole(khat))


def test_band_limited_design_takes_the_cheapest_candidate(design):
    from retrofit_control.synthesis.bandwidth import band_limited_module_controller

    G, M, khat = design
    kb = band_limited_module_controller(G, M, omega_max=50.0, alpha=0.2, designed=khat)
    cands = kb.info["bandwidth_candidates"]
    assert len(cands) == 4 and cands[0]["roll_off"] is None
    red = kb.info["reduction"]
    assert fastest_pole(kb) <= 50.0 and _independent_max_real(G, M, kb) < 0
    assert red.gamma_hat == min(c["gamma_hat"] for c in cands if c["gamma_hat"] is not None)
    assert red.full_order == khat.n_states and red.gamma_hat_full == pytest.approx(gamma_hat(G, khat, M))
    retrofit_controller(G, kb, M)


@pytest.mark.slow
def test_grid_design_no_faster_than_20_hz():
    """IEEE 68-bus, generator 13, BT 8, α = 0.05: K̂'s poles reach 2678 rad/s; residualizing them above 2π·20 rad/s
    costs 160× in γ̂⁺, the roll-off design residualized about 1.5×; the result is proven to stabilize G⁺."""
    from retrofit_control.synthesis.bandwidth import band_limited_module_controller
    from retrofit_control.workflows.grid.export import grid_split, nominal_system

    sp = grid_split(nominal_system(), 13)
    G, M = sp.subsystem, balanced_truncation(sp.environment, 8).model
    k0 = design_hinf(G, M, alpha=0.05)
    w = 2 * np.pi * 20
    kb = band_limited_module_controller(G, M, omega_max=w, alpha=0.05, designed=k0)
    red = kb.info["reduction"]
    assert fastest_pole(kb) <= w < fastest_pole(k0) and _independent_max_real(G, M, kb) < 0
    plain = limit_bandwidth(G, k0, M, omega_max=w).info["reduction"]
    assert red.gamma_hat < 0.1 * plain.gamma_hat and red.gamma_hat < 3 * red.gamma_hat_full


@pytest.mark.parametrize("method", ["balanced", "spa"])
def test_an_unstable_khat_keeps_its_unstable_part_exactly(method):
    """AB09MD-like split: the modes with Re λ ≥ 0 survive the reduction unchanged, the stable part is reduced."""
    from retrofit_control.linalg.lti import LTI

    rng = np.random.default_rng(3)
    n, m, p = 12, 3, 2
    A = rng.standard_normal((n, n))
    A = A - (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)  # stable ...
    A[:2, :2] = [[0.3, 1.0], [-1.0, 0.3]]  # ... plus an unstable pair 0.3 ± 1j
    A[:2, 2:] = 0.0
    K = LTI(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m)))
    Ar, Br, Cr, Dr = reduce_realization(K, 6, method)
    assert Ar.shape == (6, 6)
    lam = np.linalg.eigvals(Ar)
    unstable = np.sort_complex(lam[lam.real >= 0])
    assert np.allclose(unstable, np.sort_complex(np.array([0.3 - 1j, 0.3 + 1j])), atol=1e-9)
