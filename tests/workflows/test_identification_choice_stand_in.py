"""The nonparametric stand-in of the kernel posterior (workflows/posterior_ensemble.py) and its coverage on a
tiny simulated case (workflows/identification_choice.py).

References: the stand-in's frequency responses against the z-transform of the same posterior draws summed
term by term (and the basis continuation summed lag by lag far past the FIR window, not in closed form), and
the true ‖T_zd‖∞ of the simulated case (only in the validation, never in the predictor).
"""

import numpy as np
import pytest

from identification_cases import Net, noisy_siso_records
from retrofit_control.envmodels.identification.kernel import kernel_impulse_response
from retrofit_control.workflows.identification_choice import kernel_ensemble, summarize_validation, validation_case
from strategies import make_case


@pytest.fixture(scope="module")
def records():
    env, w, v = noisy_siso_records()
    est = kernel_impulse_response(w, v, 0.1, n_lags=40, feedthrough=env.D)
    ens = kernel_ensemble(w, v, 0.1, feedthrough=env.D, basis_orders=(4, 3), dc_constraint=None, estimate=est)
    return env, est, ens, (w, v)


def _tiny_case(**options):
    """validation_case on a 2-state environment (the seeded case of rng 11), 200 s at 40 dB, with ``options``."""
    rng = np.random.default_rng(11)
    c = None
    while c is None:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    return validation_case(Net(c.G, c.env), 200.0, 0.1, 40.0, 2, orders=(2,), n_draws=20, draw_order=6,
                           fir_seconds=6.0, dc_constraint=None, **options)  # fmt: skip


def test_stand_in_is_the_z_transform_of_the_unprojected_draws(records):
    env, est, ens, _ = records
    om = np.array([0.01, 0.3, 1.0, 4.0, 20.0])
    si = ens.stand_in(3, 7, om)
    H = est.sample_markov(3, 7)  # the same draws (same seed)
    L, dt = est.n_lags, est.dt
    hold = np.sinc(om * dt / 2 / np.pi) ** 2
    assert si.responses.shape == (6, om.size, 1, 1) and si.point.shape == (2, om.size, 1, 1)
    assert list(si.point_index) == [0, 0, 0, 1, 1, 1]  # truncated draws around point 0, continued around 1
    bs = ens.bases[0]
    M = np.hstack([np.linalg.matrix_power(bs.Ad, i) @ bs.Bd for i in range(L)])
    for j, Hi in enumerate([est.markov, *H]):  # the point (the posterior mean), then the draws
        trunc, cont = (si.point[0], si.point[1]) if j == 0 else (si.responses[j - 1], si.responses[2 + j])
        for f, w in enumerate(om):
            z = np.exp(1j * w * dt)
            ref = env.D + sum(Hi[k] * z ** (-k) for k in range(1, L + 1)) / hold[f]
            np.testing.assert_allclose(trunc[f], ref, rtol=1e-10, atol=1e-12)
            # continued by the projection's own Markov parameters C Ad^(k-1) Bd, k > L (summed far out)
            C = np.linalg.lstsq(M.T, np.concatenate([Hi[k] for k in range(1, L + 1)], axis=1).T, rcond=None)[0].T
            X, tail = np.linalg.matrix_power(bs.Ad, L) @ bs.Bd, 0.0
            for k in range(L + 1, 40 * L):
                tail = tail + (C @ X) * z ** (-k)
                X = bs.Ad @ X
            np.testing.assert_allclose(cont[f], ref + tail / hold[f], rtol=1e-6,
                                       atol=1e-8 * np.abs(ref).max())  # fmt: skip
    assert ens.stand_in(2, 0, om, tail=False).responses.shape[0] == 2


@pytest.mark.slow
def test_coverage_on_a_tiny_simulated_case():
    """A 2-state environment, 200 s at 40 dB: the envelope contains both stand-ins' intervals, covers at least
    what the ensemble alone covers, and misses the true ‖T_zd‖∞ of no candidate by more than 3 % (measured:
    the candidates' intervals sit about 1 % above the truth, the bias of the sampled-data FIR, which neither
    stand-in's spread contains; the no-control row is covered)."""
    case = _tiny_case()
    rows = [r for r in case["candidates"] if r["label"] != "none"]
    assert rows
    for r in rows:
        assert r["low"] <= r["ensemble_low"] and r["high"] >= r["ensemble_high"]
        assert r["low"] <= r["stand_in_low"] and r["high"] >= r["stand_in_high"]
        miss = max(r["low"] - r["true_hinf"], r["true_hinf"] - r["high"], 0.0) / r["true_hinf"]
        assert miss <= 0.03, r
    none = next(r for r in case["candidates"] if r["label"] == "none")
    assert none["covered"]
    s = summarize_validation([case])
    assert s["coverage_all_candidates"] >= s["coverage_all_candidates_ensemble"]
    assert s["never_worse"]


def test_without_a_basis_the_stand_in_is_the_truncated_fir(records):
    from retrofit_control.workflows.posterior_ensemble import KernelEnsemble

    env, est, ens, _ = records
    bare = KernelEnsemble(estimate=est, bases=(), feedthrough=ens.feedthrough, dc_constraint=None, dc_test={},
                          tried=[])  # fmt: skip
    om = np.array([0.1, 1.0])
    a, b = bare.stand_in(3, 4, om), ens.stand_in(3, 4, om, tail=False)
    assert a.responses.shape[0] == 3
    np.testing.assert_array_equal(a.responses, b.responses)


def test_the_least_squares_stand_in_draws_from_the_least_squares_fir(records):
    """``stand_in="least-squares"``: the stand-in's responses are the z-transform of draws of the least-squares FIR
    of the same lags (the same seed gives the same draws), continued on the kernel ensemble's basis; its
    description says so."""
    from dataclasses import replace

    from retrofit_control.envmodels.identification.fir import least_squares_impulse_response

    env, est, ens, (w, v) = records
    ls = least_squares_impulse_response(w, v, 0.1, n_lags=est.n_lags, feedthrough=env.D)
    om = np.array([0.05, 1.0, 10.0])
    si = replace(ens, estimate=ls).stand_in(4, 9, om, tail=False)
    H = ls.sample_markov(4, 9)
    hold = np.sinc(om * 0.1 / 2 / np.pi) ** 2
    for i in range(4):
        for f, x in enumerate(om):
            z = np.exp(1j * x * 0.1)
            ref = env.D + sum(H[i, k] * z ** (-k) for k in range(1, ls.n_lags + 1)) / hold[f]
            np.testing.assert_allclose(si.responses[i, f], ref, rtol=1e-10, atol=1e-12)
    assert si.description.startswith("4 least-squares FIR (sampling distribution) draws")
    np.testing.assert_allclose(si.point[0], replace(ens, estimate=ls).fir_responses(ls.markov[None], om)[0], rtol=1e-12)
    assert ens.stand_in(2, 0, om).description.startswith("2 kernel FIR posterior draws")


def test_the_choice_with_the_least_squares_stand_in_on_a_tiny_case(monkeypatch):
    """End to end on a 2-state environment, 200 s at 40 dB: the posterior names the least-squares stand-in, and the
    envelope still contains both parts of every candidate's prediction; where the least-squares FIR cannot be made
    (here: refused for memory), the stand-in is the kernel posterior's."""
    from retrofit_control.errors import ResourceLimitError
    from retrofit_control.workflows import identification_choice as ic
    case = _tiny_case(stand_in="least-squares")
    assert "least-squares FIR" in case["posterior"]["stand_in"]["description"]
    for r in (r for r in case["candidates"] if r["label"] != "none"):
        assert r["low"] <= r["stand_in_low"] and r["high"] >= r["stand_in_high"]

    def refuse(*a, **k):
        raise ResourceLimitError("the least-squares FIR needs 9 GB")

    monkeypatch.setattr(ic, "least_squares_impulse_response", refuse)
    case = _tiny_case(stand_in="least-squares")
    assert case["posterior"]["stand_in"]["description"].startswith("20 kernel FIR posterior draws")
