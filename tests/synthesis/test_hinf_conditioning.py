"""Well-conditioned H∞ designs (synthesis/hinf.py, ``gamma_margin``; eq. Jalp): backed off a stiff optimum by
:data:`~retrofit_control.defaults.GAMMA_MARGIN`, α = 0.01 designs on random problems keep ‖A_K‖₁ bounded,
still stabilize G⁺, and lose at most the margin.  Every loop here is built by hand from raw matrices
(``strategies.plus_matrices``, ``strategies.loop_with_controller``), and its norms come from a dense sweep.
"""

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from retrofit_control import defaults
from retrofit_control.errors import IllConditionedDesignWarning
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.scaling import balanced
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import conditioning_warning, controller_conditioning
from strategies import cases, loop_with_controller, plus_matrices, sweep_peak

#: Bounds met by α = 0.01 designs with the default margin on random problems of ``strategies.cases``.
#: Measured (100 problems, NumPy seed 7): ‖A_K‖₁ ≤ 2.1e6 and ‖A_K‖₁ / max(1, ‖A⁺‖₁) (balanced) ≤ 1.7e5 backed
#: off; at the optimum 1.8e7 and 3.5e6.
AK_BOUND = 1e7
STIFFNESS_BOUND = 1e6


def _gamma_hat(G, model, K: LTI) -> float:
    """γ̂⁺ = ‖d → z‖∞ of G⁺ closed with K̂, from the hand-built loop (a dense sweep: a lower bound)."""
    Ap, Bp, Cm = plus_matrices(G, model)
    Acl = loop_with_controller(Ap, Bp, Cm, K)
    na = Ap.shape[0] - G.n
    B = np.vstack([G.W, np.zeros((na + K.n_states, G.W.shape[1]))])
    C = np.hstack([G.S, np.zeros((G.S.shape[0], na + K.n_states))])
    return sweep_peak(LTI(Acl, B, C, np.zeros((C.shape[0], B.shape[1]))), num=400)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=cases(max_n=5))
def test_alpha_001_designs_stay_well_conditioned_and_stabilize(case):
    assume(case is not None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedDesignWarning)
        try:
            K = design_hinf(case.G, case.model, alpha=0.01)
        except Exception as exc:  # noqa: BLE001 - an unstabilizable draw is not this test's subject
            assume(False, f"{type(exc).__name__}")
            raise AssertionError from exc
    Ap, Bp, Cm = plus_matrices(case.G, case.model)
    Acl = loop_with_controller(Ap, Bp, Cm, K.lti)
    assert np.max(np.linalg.eigvals(Acl).real) < 0  # K̂ stabilizes G⁺ (eq. localstab), by hand
    a_k = float(np.linalg.norm(K.lti.A, 1)) if K.n_states else 0.0
    assert K.a_k_norm == pytest.approx(a_k)
    assert a_k <= AK_BOUND
    plus_scale = max(1.0, float(np.linalg.norm(balanced(Ap)[0], 1)))
    k_scale = float(np.linalg.norm(balanced(K.lti.A)[0], 1)) if K.n_states else 0.0
    assert k_scale / plus_scale <= STIFFNESS_BOUND
    # backed off exactly when the optimum was stiff; the margin's cost: γ (certified) within (1 + margin) of
    # the optimum, and γ̂⁺ ≤ J_α ≤ γ
    assert K.info["gamma_margin_applied"] == (K.info["stiffness_optimal"] > defaults.BACKOFF_STIFFNESS)
    margin = K.info["gamma_margin"]
    assert margin == defaults.GAMMA_MARGIN
    assert K.gamma <= (1 + margin) * K.gamma_optimal * (1 + 1e-5)
    assert _gamma_hat(case.G, case.model, K.lti) <= (1 + margin) * K.gamma_optimal * (1 + 1e-5)


def test_margin_zero_designs_at_the_optimum_and_the_margin_shrinks_the_controller(net):
    """Paper network at α = 0.01 without a model: not stiff, so the default returns the optimal controller
    (the same as gamma_margin=0, γ within the gap of gamma_lower); forced (backoff_stiffness=0), the back-off
    returns one with a smaller ‖A_K‖₁ and γ at most 1 % higher."""
    G = net.subsystem
    opt = design_hinf(G, None, alpha=0.01, gamma_margin=0.0)
    dflt = design_hinf(G, None, alpha=0.01)
    backed = design_hinf(G, None, alpha=0.01, backoff_stiffness=0.0)
    assert opt.gamma == opt.gamma_optimal and not opt.info["gamma_margin_applied"]
    assert (opt.gamma - opt.gamma_lower) / opt.gamma <= defaults.GAP * (1 + 1e-9)
    assert opt.info["stiffness_optimal"] < defaults.BACKOFF_STIFFNESS and not dflt.info["gamma_margin_applied"]
    assert dflt.gamma == opt.gamma and np.array_equal(dflt.lti.A, opt.lti.A)
    assert backed.info["gamma_margin_applied"]
    # backed off from the iteration's smallest norm: a gain attained near the peak of the optimal loop
    assert opt.gamma * (1 - 1e-6) <= backed.gamma_optimal <= opt.gamma
    assert opt.gamma < backed.gamma <= (1 + defaults.GAMMA_MARGIN) * opt.gamma * (1 + 1e-5)
    assert backed.a_k_norm < opt.a_k_norm
    c = backed.conditioning
    assert {"a_k_norm1", "a_k_eigenvalue_condition", "a_k_eigenvector_condition", "loop_eigenvalue_condition",
            "loop_eigenvector_condition", "stiffness"} <= set(c)
    lam, V = np.linalg.eig(backed.lti.A)
    assert c["a_k_eigenvector_condition"] == pytest.approx(np.linalg.cond(V), rel=1e-6)


def test_conditioning_warning_names_the_reason():
    A = np.array([[-1.0, 1e9], [0.0, -1.0 - 1e-9]])  # nearly defective: eigenvalue condition ~1e18
    c = controller_conditioning(A)
    assert c["a_k_eigenvalue_condition"] > 1e8
    msg = conditioning_warning(c)
    assert msg is not None and "eigenvalue condition" in msg and "gamma_margin" in msg
    assert conditioning_warning(controller_conditioning(-np.eye(3))) is None
    assert "times the design model" in conditioning_warning({"stiffness": 1e9})
