"""Predicted performance over an ensemble of environments and the model choice (analysis/prediction.py).

References: ‖T_zd‖∞ of the loop stacked by hand (``strategies.hand_closed_loop``, no package interconnection
code) normed by :func:`~retrofit_control.linalg.norms.hinf_norm` (not the cascade and modal path the
prediction uses); intervals by ``numpy.quantile`` of those per-draw values.
"""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.prediction import (
    NONE,
    STATIC,
    choose_model,
    predict_performance,
)
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ParameterError, SystemTypeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import retrofit_controller
from strategies import cases, hand_closed_loop


def _hand_tzd(G, E, K_lti: LTI | None) -> float:
    """‖T_zd‖∞ of G, E and u = K(y, w, v) (None: no control), stacked by hand and normed by hinf_norm."""
    if K_lti is None:
        m = G.dims.y + G.dims.w + G.dims.v
        K_lti = LTI(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((G.dims.u, 0)), np.zeros((G.dims.u, m)))
    L = hand_closed_loop(G, E, K_lti)
    nz = G.dims.z
    return float(hinf_norm(LTI(L.A, L.B, L.C[:nz], L.D[:nz])))


def _perturbed(E: Environment, rng, eps: float, n: int) -> list[Environment]:
    out = []
    for _ in range(n):
        B = E.B * (1 + eps * rng.standard_normal(E.B.shape))
        D = E.D * (1 + eps * rng.standard_normal(E.D.shape))
        out.append(Environment(E.A, B, E.C, D, name="draw"))
    return out


@pytest.fixture(scope="module")
def paper():
    net = paper_network(4.0)
    G, E = net.subsystem, net.environment
    bt = balanced_truncation(E, 4).model
    return G, E, bt, retrofit_controller(G, design_hinf(G, bt), bt)


def test_one_true_draw_equals_the_directly_evaluated_norm(paper):
    G, E, bt, K = paper
    p = predict_performance(G, K, [E])
    ref, ref0 = _hand_tzd(G, E, K.lti), _hand_tzd(G, E, None)
    for value in (p.median, p.low, p.high):
        assert value == pytest.approx(ref, rel=1e-9)
    assert p.no_control[0] == pytest.approx(ref0, rel=1e-9)
    assert p.ratio_median == pytest.approx(ref / ref0, rel=1e-9)
    assert p.preexisting == {"stable": 1, "unstable": 0, "undecided": 0} and p.n_admissible == 1
    # a model instead of the controller: designed the same way
    q = predict_performance(G, bt, [E])
    assert q.median == pytest.approx(ref, rel=1e-9)
    # no control: the ratio is exactly 1
    n = predict_performance(G, None, [E])
    assert n.median == pytest.approx(ref0, rel=1e-9) and n.ratio_median == 1.0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=cases(max_n=4), seed=st.integers(0, 2**31 - 1), level=st.sampled_from([0.5, 0.8, 0.9]))
def test_interval_is_the_empirical_quantile_of_the_per_draw_values(case, seed, level):
    assume(case is not None)
    K = retrofit_controller(case.G, ModuleController(lti=case.khat, method="test"), case.model)
    draws = [case.env, *_perturbed(case.env, np.random.default_rng(seed), 0.02, 6)]
    # the draws kept by the test: pre-existing loop stable with a margin (the margin of the case is ≥ 0.2)
    keep = []
    for E in draws:
        pre = np.block([[case.G.A + case.G.L @ E.D @ case.G.Gamma, case.G.L @ E.C], [E.B @ case.G.Gamma, E.A]])
        keep.append(np.max(np.linalg.eigvals(pre).real) < -1e-2)
    assume(all(keep))
    p = predict_performance(case.G, K, draws, level=level)
    vals = np.array([_hand_tzd(case.G, E, K.lti) for E in draws])
    nc = np.array([_hand_tzd(case.G, E, None) for E in draws])
    assume(np.all(np.isfinite(vals)))
    a = (1 - level) / 2
    np.testing.assert_allclose(p.samples, vals, rtol=1e-8)
    np.testing.assert_allclose(p.no_control, nc, rtol=1e-8)
    np.testing.assert_allclose([p.low, p.median, p.high], np.quantile(vals, [a, 0.5, 1 - a]), rtol=1e-8)
    r_lo, r_hi = p.ratio_interval
    np.testing.assert_allclose([r_lo, p.ratio_median, r_hi], np.quantile(vals / nc, [a, 0.5, 1 - a]), rtol=1e-8)
    assert p.n_draws == p.n_admissible == len(draws)


def test_non_admissible_draws_are_excluded_and_counted(paper):
    G, E, bt, K = paper
    draws = _perturbed(E, np.random.default_rng(3), 0.0, 3)  # three copies of Ḡ
    # an environment with a mode at +1 that nothing drives or reads: the pre-existing loop is unstable
    hidden = Environment(np.array([[1.0]]), np.zeros((1, E.D.shape[1])), np.zeros((E.D.shape[0], 1)), E.D, name="bad")
    ens = [hidden, draws[0], hidden, draws[1], draws[2]]
    p = predict_performance(G, K, ens)
    assert p.preexisting == {"stable": 3, "unstable": 2, "undecided": 0}
    assert [i for i, _, _ in p.excluded] == [0, 2] and all(s == "unstable" for _, s, _ in p.excluded)
    assert list(p.draws) == [1, 3, 4]
    ref = predict_performance(G, K, draws)
    np.testing.assert_array_equal(p.samples, ref.samples)
    np.testing.assert_array_equal(p.no_control, ref.no_control)
    assert p.as_json()["n_admissible"] == 3 and p.as_json()["preexisting"]["unstable"] == 2
    # nothing admissible: nothing predicted
    empty = predict_performance(G, K, [hidden])
    assert empty.n_admissible == 0 and np.isnan(empty.median) and empty.as_json()["hinf"]["median"] is None


def test_choice_has_the_smallest_predicted_upper_bound(paper):
    G, E, bt, _ = paper
    ens = [E, *_perturbed(E, np.random.default_rng(5), 0.03, 4)]
    cands = {"bt 2": balanced_truncation(E, 2).model, "bt 4": bt, "zero": Environment.static(0 * E.D)}
    # some 3 % perturbations are not admissible; the admissible-fraction rule has its own test
    # (test_prediction_admissible.py), here the ranking among qualifying candidates is checked
    c = choose_model(G, cands, ens, alpha=0.2, min_admissible=0.0)
    rows = {r["label"]: r for r in c.rows}
    assert set(rows) == {"bt 2", "bt 4", "zero", STATIC, NONE}
    qual = [r for r in c.rows if r["qualifies"]]
    assert qual and c.chosen == min(qual, key=lambda r: r["ratio"]["high"])["label"]
    # every row is the prediction of its own model, evaluated independently of the choice
    for lab in ("bt 2", "bt 4"):
        p = predict_performance(G, cands[lab], ens, alpha=0.2)
        assert rows[lab]["ratio"]["high"] == pytest.approx(p.ratio_interval[1], rel=1e-12)
        assert rows[lab]["hinf"]["median"] == pytest.approx(p.median, rel=1e-12)
    assert rows[NONE]["ratio"] == {"median": 1.0, "low": 1.0, "high": 1.0} and not rows[NONE]["qualifies"]
    assert c.controller is c.controllers[c.chosen] and c.controller is not None
    js = c.as_json()
    assert js["chosen"] == c.chosen and js["ensemble"]["n_draws"] == len(ens) and len(js["candidates"]) == 5


def test_choice_falls_back_to_none_when_every_candidate_is_predicted_worse(paper):
    G, E, _, _ = paper
    absurd = Environment.static(-3.0 * E.D, name="absurd")  # the opposite sign of the links' stiffness
    c = choose_model(G, {"absurd": absurd}, [E], alpha=0.2, feedthrough=-1.0 * E.D)
    ratios = {r["label"]: r["ratio"]["high"] for r in c.rows}
    ref = _hand_tzd(G, E, c.controllers["absurd"].lti) / _hand_tzd(G, E, None)
    assert ratios["absurd"] == pytest.approx(ref, rel=1e-9) and ref > 1.01
    assert ratios[STATIC] > 1.01
    assert c.chosen == NONE and c.controller is None and "no candidate is predicted to help" in c.reason
    # the same candidates with a large enough tolerance: the best of them is chosen instead
    loose = choose_model(G, {"absurd": absurd}, [E], alpha=0.2, feedthrough=-1.0 * E.D, tolerance=10.0)
    assert loose.chosen == min(("absurd", STATIC), key=ratios.get)


def test_alpha_grid_labels_and_static_default(paper):
    G, E, bt, _ = paper
    c = choose_model(G, [("bt 4", bt)], [E], alpha=(0.2, 0.05))
    labels = [r["label"] for r in c.rows]
    assert labels == ["bt 4 α=0.2", "bt 4 α=0.05", "static α=0.2", "static α=0.05", NONE]
    assert [r["alpha"] for r in c.rows] == [0.2, 0.05, 0.2, 0.05, None]
    static = next(r for r in c.rows if r["candidate"] == STATIC)
    assert static["model_order"] == 0  # D0 only (the draws' feedthrough)


def test_refusals(paper):
    G, E, bt, K = paper
    with pytest.raises(ParameterError, match="level"):
        predict_performance(G, K, [E], level=1.0)
    with pytest.raises(ParameterError, match="empty"):
        predict_performance(G, K, [])
    with pytest.raises(SystemTypeError, match="sequence"):
        predict_performance(G, K, E)
    with pytest.raises(ParameterError, match="method"):
        predict_performance(G, bt, [E], method="lqr")
    with pytest.raises(ParameterError, match="unique"):
        choose_model(G, [("a", bt), ("a", bt)], [E])
    with pytest.raises(ParameterError, match="tolerance"):
        choose_model(G, {"a": bt}, [E], tolerance=-0.1)
    with pytest.raises(ParameterError, match="feedthrough"):
        choose_model(G, {"a": bt}, [E], feedthrough=np.zeros((1, 1)))
