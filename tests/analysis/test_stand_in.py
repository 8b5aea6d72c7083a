"""The stand-in's basic bootstrap interval (analysis/stand_in.py, ensemble_table.py, prediction.py).

References: the reflection 2θ̂ − θ* element by element; the basic interval's ends against 2θ̂ minus
``numpy.quantile`` of the draws (Davison & Hinkley 1997, eq. 5.6); its coverage of a peak over frequency that
the noise raises, by simulation (the estimate and its draws made here, with numpy only); the prediction's
envelope against the stand-in's point closed by :func:`response_table` separately.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.prediction import predict_performance
from retrofit_control.analysis.stand_in import StandIn, basic_interval_samples, frequency_grid, response_table
from retrofit_control.errors import ParameterError
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import retrofit_controller
from strategies import fr_env, make_case

_value = st.one_of(st.floats(0.0, 1e6), st.just(np.inf))


@settings(max_examples=60, deadline=None)
@given(pairs=st.lists(st.tuples(_value, _value), min_size=1, max_size=30))
def test_the_draws_are_reflected_about_their_point_and_never_negative(pairs):
    p, x = (np.array(a, dtype=float) for a in zip(*pairs, strict=True))
    r = basic_interval_samples(p, x)
    for pi, xi, ri in zip(p, x, r, strict=True):
        if not np.isfinite(pi):
            assert ri == np.inf
        elif not np.isfinite(xi):
            assert ri == 0.0  # a draw without a finite loop says nothing about how low the truth can be
        else:
            assert ri == max(2 * pi - xi, 0.0)
    assert np.all(r >= 0)


@settings(max_examples=60, deadline=None)
@given(point=st.floats(1.0, 10.0), spread=st.lists(st.floats(-0.9, 0.9), min_size=2, max_size=40),
       level=st.sampled_from([0.5, 0.8, 0.9]))  # fmt: skip
def test_the_basic_interval_is_twice_the_point_less_the_draws_quantiles(point, spread, level):
    """Without clipping, the quantiles of the reflected draws are 2θ̂ − q₁₋ₐ and 2θ̂ − qₐ (eq. 5.6)."""
    x = point * (1 + np.array(spread))
    a = (1 - level) / 2
    lo, hi = np.quantile(basic_interval_samples(np.full(x.size, point), x), [a, 1 - a])
    q_lo, q_hi = np.quantile(x, [a, 1 - a])
    assert lo == pytest.approx(2 * point - q_hi, rel=1e-12, abs=1e-12)
    assert hi == pytest.approx(2 * point - q_lo, rel=1e-12, abs=1e-12)


def test_the_basic_interval_covers_a_peak_the_noise_raises_where_the_percentile_interval_does_not():
    """A peak over frequency of a noisy FIR, and draws of the same noise around it: the percentile interval
    lies above the truth (the noise raises every peak twice); the reflected one covers it near its level."""
    rng = np.random.default_rng(0)
    L = 30
    Z = np.exp(-1j * np.outer(np.linspace(0, np.pi, 200), np.arange(1, L + 1)))
    h = 0.8 ** np.arange(1, L + 1) * np.cos(0.7 * np.arange(1, L + 1))

    def peak(H):
        return np.max(np.abs(H @ Z.T), axis=-1)

    truth, cover_pct, cover_basic, runs = peak(h), 0, 0, 200
    for _ in range(runs):
        est = h + 0.2 * rng.standard_normal(L)
        draws = peak(est + 0.2 * rng.standard_normal((200, L)))
        lo, hi = np.quantile(draws, [0.05, 0.95])
        cover_pct += lo <= truth <= hi
        lo, hi = np.quantile(basic_interval_samples(np.full(200, peak(est)), draws), [0.05, 0.95])
        cover_basic += lo <= truth <= hi
    assert cover_pct / runs < 0.1  # measured 0.0
    assert cover_basic / runs >= 0.7  # measured 0.80 (nominal 0.9; the bias is corrected to first order)


def test_the_prediction_adds_the_basic_interval_about_the_stand_ins_point():
    rng = np.random.default_rng(4)
    c = None
    while c is None:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    G, E = c.G, c.env
    K = retrofit_controller(G, ModuleController(lti=c.khat, method="test"), c.model)
    om = frequency_grid(0.05, 300)
    truth = np.array([fr_env(E, x) for x in om])
    point = truth * 1.3  # an estimate whose peak is raised; draws around it raised further
    resp = np.array([point * (1.3 + 0.1 * rng.standard_normal()) for _ in range(8)])
    si = StandIn(om, resp, point=np.stack([point, point]))  # two blocks of four draws
    p = predict_performance(G, K, [E], stand_in=si)
    nc, vals = response_table(G, [K], si)
    _, pvals = response_table(G, [K], StandIn(om, point[None]))
    np.testing.assert_array_equal(p.stand_in_point, np.full(8, pvals[0, 0]))
    basic = np.maximum(2 * pvals[0, 0] - vals[:, 0], 0)
    pct = np.quantile(vals[:, 0], [0.05, 0.95])
    b = np.quantile(basic, [0.05, 0.95])
    np.testing.assert_allclose(p.stand_in_basic_interval, b, rtol=1e-12)
    np.testing.assert_allclose(p.stand_in_interval, [min(pct[0], b[0]), max(pct[1], b[1])], rtol=1e-12)
    e = p.ensemble_interval
    np.testing.assert_allclose(p.interval, [min(e[0], pct[0], b[0]), max(e[1], pct[1], b[1])], rtol=1e-12)
    # the rule's ratio interval is not reflected: the ensemble's and the stand-in's percentile intervals
    r_e, r_s = np.quantile(p.ratios, [0.05, 0.95]), np.quantile(vals[:, 0] / nc, [0.05, 0.95])
    np.testing.assert_allclose(p.ratio_interval, [min(r_e[0], r_s[0]), max(r_e[1], r_s[1])], rtol=1e-12)
    js = p.as_json()["stand_in"]
    assert js["basic"]["hinf"]["low"] == pytest.approx(b[0]) and js["percentile"]["hinf"]["high"] == pytest.approx(pct[1])
    assert js["hinf"]["low"] == pytest.approx(p.stand_in_interval[0])
    with pytest.raises(ParameterError, match="point"):
        predict_performance(G, K, [E], stand_in=StandIn(om, resp, point=np.stack([point] * 3)))  # 3 does not divide 8
