"""Where no basis is accepted: the pre-existing network predicted by the least-squares stand-in alone
(workflows/posterior_ensemble.no_control_prediction), carried by the choice's NoBasisError.

Reference: every draw's loop closed by hand, T_zd(jω) = S (jωI − A − L Ḡᵢ(jω) Γ)⁻¹ W (eq. timesys with v = Ḡ w and
u = 0), with Ḡᵢ(jω) the z-transform of the same least-squares draw summed term by term; not the module's
linear fractional transformation.
"""

import numpy as np
import pytest

from identification_cases import Net
from retrofit_control.analysis.ensemble_table import frequency_grid
from retrofit_control.envmodels.identification import generate_data
from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
from retrofit_control.errors import DataError, IdentificationError, NoBasisError
from retrofit_control.workflows import identification_choice as ic
from retrofit_control.workflows.posterior_ensemble import no_control_prediction
from strategies import make_case


@pytest.fixture(scope="module")
def tiny():
    rng = np.random.default_rng(11)
    c = None
    while c is None:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    net = Net(c.G, c.env)
    return net, generate_data(net, 200.0, 0.1, snr_db=40.0, seed=2)


def test_the_prediction_is_the_hand_closed_loop_of_each_least_squares_draw(tiny):
    net, ex = tiny
    G, E = net.subsystem, net.environment
    p = no_control_prediction(ex.w, ex.v, ex.dt, G, feedthrough=E.D, n_lags=40, n_draws=5, seed=3)
    ls = least_squares_impulse_response(ex.w, ex.v, ex.dt, n_lags=40, feedthrough=E.D)
    H = ls.sample_markov(5, np.random.default_rng(4))  # seed + 1, as the choice's stand-in
    om = frequency_grid(ex.dt)
    hold = np.sinc(om * ex.dt / 2 / np.pi) ** 2
    z = np.exp(1j * om * ex.dt)
    ref = []
    for Hi in [ls.markov, *H]:  # the point estimate first: the pivot of the basic bootstrap interval
        Gbar = E.D[None] + sum(Hi[k][None] * z[:, None, None] ** (-k) for k in range(1, 41)) / hold[:, None, None]
        peak = 0.0
        for f, w in enumerate(om):
            M = 1j * w * np.eye(G.n) - G.A - G.L @ Gbar[f] @ G.Gamma
            peak = max(peak, np.linalg.svd(G.S @ np.linalg.solve(M, G.W), compute_uv=False)[0])
        ref.append(peak)
    point, ref = ref[0], np.array(ref[1:])
    np.testing.assert_allclose(p.stand_in, ref, rtol=1e-9)
    np.testing.assert_allclose(p.stand_in_point, np.full(5, point), rtol=1e-9)
    again = no_control_prediction(ex.w, ex.v, ex.dt, G, feedthrough=E.D, n_draws=5, seed=3, estimate=ls)
    np.testing.assert_array_equal(again.stand_in, p.stand_in)  # the FIR given is the one drawn from
    pct = np.quantile(ref, [0.05, 0.95])
    basic = np.quantile(np.maximum(2 * point - ref, 0.0), [0.05, 0.95])  # Davison & Hinkley, eq. 5.6
    np.testing.assert_allclose(p.stand_in_percentile_interval, pct, rtol=1e-9)
    np.testing.assert_allclose(p.stand_in_basic_interval, basic, rtol=1e-9)
    np.testing.assert_allclose(p.stand_in_interval, [min(pct[0], basic[0]), max(pct[1], basic[1])], rtol=1e-9)
    assert p.samples.size == 0 and p.label == "none"


def test_no_least_squares_fir_gives_no_prediction(tiny):
    net, ex = tiny
    # 2000 samples cannot carry 1500 lags at 1.5 equations per parameter
    assert no_control_prediction(ex.w, ex.v, ex.dt, net.subsystem, n_lags=1500) is None


def test_the_choice_without_a_basis_raises_no_basis_error_with_the_prediction(tiny, monkeypatch):
    net, ex = tiny
    G, E = net.subsystem, net.environment

    def no_basis(*a, **k):
        raise IdentificationError("no basis order gives a stable and admissible posterior mean (test)")

    monkeypatch.setattr(ic, "kernel_ensemble", no_basis)
    kw = dict(feedthrough=E.D, orders=(2,), n_draws=6, fir_seconds=4.0, seed=5)
    with pytest.raises(NoBasisError, match="no basis order") as err:
        ic.identification_choice(ex.w, ex.v, ex.dt, G, **kw)
    direct = no_control_prediction(ex.w, ex.v, ex.dt, G, feedthrough=E.D, n_lags=40, n_draws=6, seed=5)
    np.testing.assert_array_equal(err.value.no_control.stand_in, direct.stand_in)
    assert isinstance(err.value, IdentificationError)
    with pytest.raises(NoBasisError) as err:
        ic.identification_choice(ex.w, ex.v, ex.dt, G, stand_in=False, **kw)
    assert err.value.no_control is None
    # the validation reports that interval for "none", against the true pre-existing network
    case = ic.validation_case(net, 200.0, 0.1, 40.0, 2, orders=(2,), n_draws=6, fir_seconds=4.0, dc_constraint=None)
    t = case["chosen_truth"]
    assert case["chosen"] == "none" and np.isfinite(t["low"]) and t["low"] <= t["high"]
    assert t["covered"] == (t["low"] <= t["true_hinf"] <= t["high"])


def test_a_feedthrough_of_the_wrong_shape_is_refused_by_name(tiny):
    net, ex = tiny
    G = net.subsystem
    bad = np.zeros((G.dims.v + 1, G.dims.w))
    for call in (lambda: no_control_prediction(ex.w, ex.v, ex.dt, G, feedthrough=bad),
                 lambda: ic.identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=bad)):  # fmt: skip
        with pytest.raises(DataError, match="feedthrough must be a finite array of shape"):
            call()
