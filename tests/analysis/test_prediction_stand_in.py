"""The model-error term of the prediction: a nonparametric stand-in (analysis/ensemble_table.py, prediction.py).

References: the frequency-grid norm of the loop with a stand-in equal to the realized environment's frequency
response against ‖T_zd‖∞ of the loop stacked by hand (``strategies.hand_closed_loop``) normed by
:func:`~retrofit_control.linalg.norms.hinf_norm` (an independent state-space computation); the envelope
against ``numpy.quantile`` of the two stand-ins' per-draw values; the predictor's signatures against the
data-only arguments (it must never read the true environment).
"""

import inspect

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.ensemble_table import StandIn, frequency_grid, response_table
from retrofit_control.analysis.prediction import choose_model, predict_performance
from retrofit_control.errors import ParameterError, SystemTypeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import retrofit_controller
from strategies import cases, fr_env, hand_closed_loop


def _hand_tzd(G, E, K_lti: LTI | None) -> float:
    if K_lti is None:
        m = G.dims.y + G.dims.w + G.dims.v
        K_lti = LTI(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((G.dims.u, 0)), np.zeros((G.dims.u, m)))
    L = hand_closed_loop(G, E, K_lti)
    nz = G.dims.z
    return float(hinf_norm(LTI(L.A, L.B, L.C[:nz], L.D[:nz])))


def _responses(envs, om) -> np.ndarray:
    return np.array([[fr_env(E, w) for w in om] for E in envs])


def _perturbed(E: Environment, rng, eps: float, n: int) -> list[Environment]:
    return [Environment(E.A, E.B * (1 + eps * rng.standard_normal(E.B.shape)), E.C,
                        E.D * (1 + eps * rng.standard_normal(E.D.shape)), name="draw") for _ in range(n)]  # fmt: skip


def _dense_grid(*systems) -> np.ndarray:
    """A log grid with extra points at the imaginary parts of every pole given (the peaks are there or between)."""
    poles = np.concatenate([np.abs(np.linalg.eigvals(A).imag) for A in systems if A.size])
    extra = np.concatenate([p * np.linspace(0.97, 1.03, 61) for p in poles if p > 1e-6] or [np.zeros(0)])
    return np.unique(np.concatenate([np.logspace(-4, 3, 1500), extra, [0.0]]))


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=cases(max_n=4))
def test_grid_norm_with_the_true_response_is_the_state_space_norm(case):
    """One stand-in draw equal to Ḡ(jω): the grid norm is ‖T_zd‖∞ of the realized loop (from below, to 2 %)."""
    assume(case is not None)
    G, E = case.G, case.env
    K = retrofit_controller(G, ModuleController(lti=case.khat, method="test"), case.model)
    ref, ref0 = _hand_tzd(G, E, K.lti), _hand_tzd(G, E, None)
    assume(np.isfinite(ref) and np.isfinite(ref0) and ref < 1e4)
    om = _dense_grid(G.A, E.A, hand_closed_loop(G, E, K.lti).A)
    nc, vals = response_table(G, [None, K], StandIn(om, _responses([E], om)))
    assert vals[0, 0] == nc[0]
    assert nc[0] <= ref0 * (1 + 1e-6) and nc[0] >= 0.98 * ref0
    assert vals[0, 1] <= ref * (1 + 1e-6) and vals[0, 1] >= 0.98 * ref


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=cases(max_n=4), seed=st.integers(0, 2**31 - 1), level=st.sampled_from([0.5, 0.8, 0.9]))
def test_interval_contains_the_stand_in_quantiles_and_the_ensemble_interval(case, seed, level):
    """Internal consistency: the reported interval is the envelope of the ensemble's and the stand-in's."""
    assume(case is not None)
    G, E = case.G, case.env
    K = retrofit_controller(G, ModuleController(lti=case.khat, method="test"), case.model)
    rng = np.random.default_rng(seed)
    draws = [E, *_perturbed(E, rng, 0.02, 5)]
    om = frequency_grid(0.05, 400)
    si = StandIn(om, _responses(_perturbed(E, rng, 0.2, 7), om))
    p = predict_performance(G, K, draws, level=level, stand_in=si)
    assume(p.n_admissible >= 2 and np.all(np.isfinite(p.samples)) and np.all(np.isfinite(p.stand_in)))
    a = (1 - level) / 2
    nc_si, vals_si = response_table(G, [K], si)
    np.testing.assert_allclose(p.stand_in, vals_si[:, 0], rtol=1e-12)
    s_lo, s_hi = np.quantile(vals_si[:, 0], [a, 1 - a])
    e_lo, e_hi = np.quantile(p.samples, [a, 1 - a])
    lo, hi = p.interval
    assert lo == pytest.approx(min(s_lo, e_lo), rel=1e-12) and hi == pytest.approx(max(s_hi, e_hi), rel=1e-12)
    assert lo <= s_lo and hi >= s_hi and lo <= e_lo and hi >= e_hi
    r_lo, r_hi = np.quantile(vals_si[:, 0] / nc_si, [a, 1 - a])
    assert p.ratio_interval[0] <= r_lo * (1 + 1e-12) and p.ratio_interval[1] >= r_hi * (1 - 1e-12)
    assert p.ensemble_interval == pytest.approx(tuple(np.quantile(p.samples, [a, 1 - a])), rel=1e-12)
    js = p.as_json()
    assert js["hinf"]["high"] == pytest.approx(hi) and js["stand_in"]["hinf"]["high"] == pytest.approx(s_hi)


def _small_case(seed: int):
    from strategies import make_case

    rng = np.random.default_rng(seed)
    case = None
    while case is None:
        case = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    return case


def test_the_rule_reads_the_envelope():
    """A candidate qualifies only when the stand-in's upper bound of the ratio is within 1 + tolerance too."""
    case = _small_case(5)
    G, E = case.G, case.env
    rng = np.random.default_rng(1)
    draws = [E, *_perturbed(E, rng, 0.02, 3)]
    om = frequency_grid(0.05, 300)
    for eps in (0.02, 0.5):
        si = StandIn(om, _responses(_perturbed(E, rng, eps, 5), om))
        ch = choose_model(G, {"model": case.model}, draws, stand_in=si)
        for row in ch.rows:
            if row["ratio"] is None or row["ratio"]["high"] is None or "stand_in" not in row:
                continue
            assert row["ratio"]["high"] >= row["stand_in"]["ratio"]["high"] * (1 - 1e-12)
            assert row["ratio"]["high"] >= row["ensemble"]["ratio"]["high"] * (1 - 1e-12)
            assert row["qualifies"] == (row["candidate"] != "none" and row["ratio"]["high"] <= 1 + ch.tolerance)
        assert ch.ensemble["stand_in"]["n_draws"] == 5


def test_without_a_stand_in_nothing_changes():
    case = _small_case(3)
    K = retrofit_controller(case.G, ModuleController(lti=case.khat, method="test"), case.model)
    p = predict_performance(case.G, K, [case.env])
    assert p.stand_in is None and p.interval == p.ensemble_interval and "stand_in" not in p.as_json()
    with pytest.raises(SystemTypeError, match="StandIn"):
        predict_performance(case.G, K, [case.env], stand_in=np.zeros(3))
    with pytest.raises(ParameterError, match="shape"):
        predict_performance(case.G, K, [case.env], stand_in=StandIn(np.ones(3), np.zeros((1, 2, 7, 7))))


def test_the_predictor_never_reads_the_true_environment():
    """Structure: the predictor's entry points take data, G, candidate models and stand-ins only."""
    from retrofit_control.workflows.identification_choice import identification_choice
    from retrofit_control.workflows.posterior_ensemble import KernelEnsemble, kernel_ensemble

    truthy = {"environment", "truth", "true_environment", "network", "true"}
    for f in (identification_choice, kernel_ensemble, KernelEnsemble.stand_in, KernelEnsemble.environments,
              choose_model, predict_performance, response_table):  # fmt: skip
        assert not truthy & set(inspect.signature(f).parameters), f.__qualname__
    data = ["w", "v", "dt", "subsystem"]
    assert list(inspect.signature(identification_choice).parameters)[:4] == data
    assert list(inspect.signature(kernel_ensemble).parameters)[:3] == data[:3]
