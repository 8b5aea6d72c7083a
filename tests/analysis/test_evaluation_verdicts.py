"""Regression cases of the stability verdicts at large controller scale, and evaluate_loop ≡ evaluate_retrofit.

1. A correct controller at ‖A_K‖₁ ≥ 4e5 with a slow genuine mode: the rule Re λ < −1e-10·‖A‖₁ called it
   unstable; it is stable, and its ‖T_zd‖∞ is that of the same controller without the extra states.
2. A controller file with an appended state at +1 that nothing drives or reads (‖A‖₁ = 2.1e8): unstable.
3. A nearly unstable pre-existing network (max Re λ = −1e-6, −1e-8, admissible): every retrofit loop stable.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import block_diag

from retrofit_control.analysis.cascade import cascade, cascade_verdict
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.evaluation import evaluate_loop, evaluate_retrofit
from retrofit_control.linalg import verdicts as V
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import stability_up_to_hidden_modes
from retrofit_control.model.interconnect import check_admissible, loop_matrices
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import retrofit_controller
from verdict_networks import MODEL_KINDS, environments, model, random_network, slow_environment


def augmented(lti: LTI, eigs, read: float = 0.0) -> LTI:
    """``lti`` with extra states ``x' = λ x`` that nothing drives; the first is read into the outputs by ``read``
    (the transfer function is unchanged)."""
    k = len(eigs)
    C = np.zeros((lti.C.shape[0], k))
    C[:, 0] = read
    return LTI(block_diag(lti.A, np.diag(eigs)), np.vstack([lti.B, np.zeros((k, lti.B.shape[1]))]),
               np.hstack([lti.C, C]), lti.D, inputs=lti.inputs, outputs=lti.outputs)


@pytest.fixture(scope="module")
def design():
    """An H∞ design at α = 0.01 for a wrong (sign-flipped static) model of a momentum-conserving network."""
    rng = np.random.default_rng(3)
    net = random_network(rng, momentum=True)
    M = model(rng, "flipped_static", net.E)
    K = design_hinf(net.G, M, alpha=0.01)
    envs = environments(rng, net, 4, 1)
    return net, M, K, envs


def test_correct_controller_at_large_scale_is_stable(design):
    net, M, K, envs = design
    G = net.G
    big = ModuleController(lti=augmented(K.lti, [-0.0029, -4.5e7], read=1.0), method=K.method)
    assert np.linalg.norm(big.lti.A, 1) >= 4e5
    R, Rbig = retrofit_controller(G, K, M), retrofit_controller(G, big, M)
    for _, E in envs:
        ref = evaluate_retrofit(G, E, R)
        perf = evaluate_retrofit(G, E, Rbig)
        loop = evaluate_loop(G, E, Rbig)
        assert perf.status == loop.status == "stable", perf.reason
        assert perf.hinf == pytest.approx(ref.hinf, rel=1e-7)
        assert loop.hinf == perf.hinf
        # the whole loop as a controller file: the same verdict
        assert evaluate_loop(G, E, Rbig.lti).status == "stable"
    # the rule it replaces called it unstable (−0.0029 against −1e-10·‖A‖₁ ≈ −0.0045)
    lp = closed_loop(G.balanced(), net.E.balanced(), Rbig.lti.balanced())
    assert not stability_up_to_hidden_modes(lp.A, lp.C[: G.dims.z])[0]
    # the certified path on the upstream block agrees
    cas = cascade(G, net.E, Rbig)
    assert V.certified_verdict(cas.upstream.A).status == "stable"


def test_hidden_unstable_controller_state_is_unstable(design):
    net, M, K, envs = design
    G = net.G
    R = retrofit_controller(G, K, M)
    bad = augmented(R.lti, [1.0, -2.1e8])
    ok = augmented(R.lti, [-2.1e8])
    for _, E in envs:
        v = evaluate_loop(G, E, bad)
        assert v.status == "unstable" and not v.stable and v.hinf == np.inf, v.reason
        assert "1+0j" in v.reason
        good = evaluate_loop(G, E, ok)
        assert good.status == "stable"
        assert good.hinf == pytest.approx(evaluate_retrofit(G, E, R).hinf, rel=1e-7)


@pytest.mark.parametrize("rate", [1e-6, 1e-8])
def test_nearly_unstable_preexisting_network_keeps_retrofit_loops_stable(design, rate):
    net, M, K, _ = design
    G = net.G
    E = slow_environment(net.E, rate)
    adm = check_admissible(G, E, raise_error=False)
    assert adm.admissible and adm.max_real == pytest.approx(-rate, rel=1e-6)
    A0 = loop_matrices(G, E)
    Cz = np.hstack([G.S, np.zeros((G.dims.z, E.n_states))])
    modes = V.find_null_modes(A0, Cz)
    assert V.certified_verdict(A0, null_mode=modes).status == "stable"
    rng = np.random.default_rng(11)
    controllers = [K]
    for kind in ("static", "none"):
        Mk = model(rng, kind, net.E)
        controllers.append((Mk, design_h2(G, Mk, alpha=0.2)))
    count = 0
    for item in controllers:
        Mk, Kk = (M, item) if isinstance(item, ModuleController) else item
        R = retrofit_controller(G, Kk, Mk)
        perf = evaluate_retrofit(G, E, R)
        assert perf.status == "stable" and np.isfinite(perf.hinf), perf.reason
        assert evaluate_loop(G, E, R.lti).status == "stable"
        count += 1
    assert count == 3


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(seed=st.integers(0, 2**31 - 1), kind=st.sampled_from(MODEL_KINDS))
def test_evaluate_loop_and_evaluate_retrofit_agree(seed, kind):
    rng = np.random.default_rng(seed)
    net = random_network(rng)
    M = model(rng, kind, net.E)
    try:
        K = design_h2(net.G, M, alpha=0.2)
    except Exception:  # noqa: BLE001 - an unstabilizable model: nothing to compare
        return
    R = retrofit_controller(net.G, K, M)
    for _, E in environments(rng, net, 3, 1):
        perf = evaluate_retrofit(net.G, E, R)
        loop = evaluate_loop(net.G, E, R)
        assert perf.status == loop.status == "stable"  # Theorem 3.3, judged on the cascade
        assert perf.hinf == loop.hinf
        assert cascade_verdict(cascade(net.G, E, R)).status == "stable"
        # the same controller as a file (the whole loop): never proven unstable, the same norm when stable
        whole = evaluate_loop(net.G, E, R.lti)
        assert whole.status != "unstable", whole.reason
        if whole.stable:
            assert whole.hinf == pytest.approx(perf.hinf, rel=1e-6)
