"""evaluate_retrofit / evaluate_controller (analysis/evaluation.py) on the paper network: the modal fast
path gives AB13DD's norms on the cascade and the Schur rule's stability verdict."""

import numpy as np
import pytest

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop, loop_stability, t_zd
from retrofit_control.analysis.evaluation import evaluate_controller, evaluate_retrofit
from retrofit_control.envmodels.reduction import balanced_truncation, static_model
from retrofit_control.linalg import modal
from retrofit_control.linalg.norms import (
    hinf_norm,
    stability_from_modal_form,
)
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from strategies import match_eigenvalues

KCS = (1.0, 4.0, 10.0)


MODELS = ("bt4", "static", "none")


def _model(env, kind):
    if kind == "bt4":
        return balanced_truncation(env, 4).model
    if kind == "static":
        return static_model(env).model
    return None


@pytest.fixture(scope="module")
def paper_designs():
    """(k_c, model kind) → (G, Ḡ, model, module controller), designed once."""
    out = {}
    for kc in KCS:
        net = paper_network(kc)
        G, E = net.subsystem, net.environment
        for kind in MODELS:
            mdl = _model(E, kind)
            out[kc, kind] = (G, E, mdl, design_hinf(G, mdl, alpha=0.2))
    return out


@pytest.mark.parametrize("kc", KCS)
@pytest.mark.parametrize("kind", MODELS)
def test_evaluate_retrofit_matches_ab13dd_on_paper_network(paper_designs, kc, kind):
    """evaluate_retrofit (modal fast path, cached pre-existing block) gives ‖T_zd‖∞, γ̂⁺ and γ̌⁺ equal to
    AB13DD on the cascade's realizations (rel 1e-7), and the stability verdict of the Schur rule on the
    direct closed loop."""
    G, E, mdl, mc = paper_designs[kc, kind]
    K = retrofit_controller(G, mc, mdl)
    perf = evaluate_retrofit(G, E, K)
    cas = cascade(G, E, K)
    up_mf, mf = cas.modal_forms
    assert up_mf is not None and mf is not None, "the modal fast path was not used"
    loop = closed_loop(G, E, K)
    stable, mr = loop_stability(loop.A, loop.C[: G.dims.z])
    assert perf.stable == stable
    assert perf.max_real == pytest.approx(mr, rel=1e-6, abs=1e-9)
    assert perf.gamma_hat == pytest.approx(hinf_norm(cas.zhat, method="ab13dd"), rel=1e-7)
    assert perf.gamma_check == pytest.approx(hinf_norm(cas.zcheck, method="ab13dd"), rel=1e-7)
    ref = hinf_norm(cas.t_zd(), method="ab13dd")
    assert perf.hinf == pytest.approx(ref, rel=1e-7)
    assert perf.hinf == pytest.approx(hinf_norm(t_zd(loop, G), method="ab13dd"), rel=1e-7)
    assert cas.hinf_norm() == pytest.approx(ref, rel=1e-7)
    # the assembled cascade form has the eigenvalues of the direct loop's state matrix
    assert match_eigenvalues(mf.lam, np.linalg.eigvals(loop.A)) <= 1e-6 * mf.scale
    assert perf.bounds_hold


@pytest.mark.parametrize("kc", KCS)
@pytest.mark.parametrize("controller", ["simple-bt4", "simple-static", "simple-none", "none"])
def test_evaluate_controller_matches_ab13dd_on_paper_network(paper_designs, kc, controller):
    """evaluate_controller with the simple controller u = K̂(y, w) (which may destabilize) and with no
    controller: same verdict and largest visible real part as the Schur rule on the closed loop, and the
    norm equals AB13DD of its d → z part (inf when unstable)."""
    if controller == "none":
        G, E = paper_designs[kc, "none"][:2]
        K = None
    else:
        G, E, _, mc = paper_designs[kc, controller.split("-")[1]]
        K = simple_controller(G, mc)
    stable, val, mr = evaluate_controller(G, E, K)
    loop = closed_loop(G, E, K)
    mf = modal.modal_form(loop.A)
    assert mf is not None and stability_from_modal_form(mf, loop.C[: G.dims.z]) is not None, "no fast path"
    ref_stable, ref_mr = loop_stability(loop.A, loop.C[: G.dims.z])
    assert stable == ref_stable
    assert mr == pytest.approx(ref_mr, rel=1e-6, abs=1e-9)
    ref = hinf_norm(t_zd(loop, G), method="ab13dd")
    if stable:
        assert val == pytest.approx(ref, rel=1e-7)
    else:
        assert val == np.inf and ref == np.inf


def test_unstable_simple_controller_is_detected(paper_designs):
    """k_c = 4 and 10, static model: the simple controller destabilizes the network (Section 2.3), so the
    unstable branch above is exercised; the modal verdict says so, like the Schur rule."""
    for kc in (4.0, 10.0):
        G, E, _, mc = paper_designs[kc, "static"]
        K = simple_controller(G, mc)
        stable, val, mr = evaluate_controller(G, E, K)
        loop = closed_loop(G, E, K)
        assert not stable and val == np.inf and mr > 0
        assert not loop_stability(loop.A, loop.C[: G.dims.z])[0]
