"""Identification of environment models from data (issue 6)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control import cli
from retrofit_control.analysis.evaluation import evaluate_retrofit
from retrofit_control.envmodels.identification import (
    arx_markov,
    continuous_to_discrete,
    dc_gain,
    discrete_to_continuous,
    generate_data,
    identify_environment,
    impose_dc_constraint,
    momentum_residual,
    select_order,
    validate_model,
)
from retrofit_control.errors import (
    DataError,
    IdentificationError,
    IdentificationWarning,
    SynthesisError,
    UnstabilizableError,
    UnstableModelWarning,
)
from retrofit_control.files.identification import identified_model_from_file, load_identification_data, load_model
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller

OMEGA = np.logspace(-2, 1.5, 60)


def _random_env(seed: int, n: int = 4, m: int = 3, q: int = 3, shift: float = 0.3) -> Environment:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + shift) * np.eye(n)
    return Environment(A, rng.standard_normal((n, m)), rng.standard_normal((q, n)), rng.standard_normal((q, m)))


def _sampled_response(env: Environment, w: np.ndarray, dt: float, hold: str) -> np.ndarray:
    """v sampled from env driven by w with the given hold (exact sampled model), from rest."""
    Ad, Bd, C, Dd = continuous_to_discrete(env, dt, hold)
    x = np.zeros(env.n_states)
    out = np.empty((w.shape[0], env.n_v))
    for k in range(w.shape[0]):
        out[k] = C @ x + Dd @ w[k]
        x = Ad @ x + Bd @ w[k]
    return out


def _tf_rel_error(a: Environment, b: Environment) -> float:
    Ga, Gb = a.as_lti().freqresp(OMEGA), b.as_lti().freqresp(OMEGA)
    return float(np.max(np.abs(Ga - Gb)) / np.max(np.abs(Ga)))


# ------------------------------------------------------------------------------------ exactness
@pytest.mark.parametrize("method", ["era", "n4sid"])
@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_noise_free_recovery_is_exact(method, hold):
    env = _random_env(0)
    rng = np.random.default_rng(1)
    w = rng.standard_normal((1500, 3))
    v = _sampled_response(env, w, 0.1, hold)
    ident = identify_environment(w, v, 0.1, order=4, method=method, hold=hold, rcond=1e-10)
    assert ident.order == 4 and ident.stable
    assert _tf_rel_error(env, ident.model) < 1e-6
    assert np.allclose(ident.fit, 1.0, atol=1e-8)


@pytest.mark.parametrize("method", ["era", "n4sid"])
def test_order_chosen_from_singular_values_and_several_experiments(method):
    env = _random_env(3, n=3, m=2, q=2)
    rng = np.random.default_rng(4)
    ws = [rng.standard_normal((600, 2)), rng.standard_normal((500, 2))]
    vs = [_sampled_response(env, w, 0.05, "foh") for w in ws]
    ident = identify_environment(ws, vs, 0.05, method=method, rcond=1e-10)
    assert ident.chosen_order == 3 and ident.order_rule.startswith("σ gap")
    assert ident.singular_values[3] < 1e-8 * ident.singular_values[0]
    assert _tf_rel_error(env, ident.model) < 1e-6


def test_select_order_rule():
    assert select_order([10, 5, 0.2, 0.05, 0.001], sv_rtol=1e-2) == 3  # no gap ≥ 100: σ ≥ 0.1
    assert select_order([10, 5, 0.2, 0.05, 0.001], sv_rtol=1e-2, max_order=2) == 2
    assert select_order([1.0, 1e-9]) == 1
    assert select_order([1.0, 0.5, 0.4, 1e-6, 1e-7]) == 3  # clear gap wins over the threshold


def test_arx_markov_matches_control_markov():
    import control

    env = _random_env(5, n=2, m=1, q=1, shift=3.0)  # fast decay: a short FIR suffices
    rng = np.random.default_rng(6)
    w = rng.standard_normal((800, 1))
    v = _sampled_response(env, w, 0.2, "zoh")
    ours = arx_markov([(w, v)], 6, 15, rcond=1e-12)[0, 0]
    ref = np.asarray(control.markov(v.T, w.T, 15)).ravel()
    assert np.allclose(ours, ref, atol=1e-6)


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_continuous_discrete_round_trip(hold):
    env = _random_env(7)
    back = Environment(*discrete_to_continuous(*continuous_to_discrete(env, 0.2, hold), 0.2, hold=hold)[:4])
    assert np.allclose(back.A, env.A, atol=1e-9) and np.allclose(back.B, env.B, atol=1e-9)
    assert np.allclose(back.D, env.D, atol=1e-9)


def test_negative_real_eigenvalue_is_dropped_or_refused():
    Ad = np.diag([0.9, -0.5])
    Bd, C, Dd = np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1))
    A, B, C2, D, dropped = discrete_to_continuous(Ad, Bd, C, Dd, 0.1, hold="zoh")
    assert dropped == 1 and A.shape == (1, 1)
    assert A[0, 0] == pytest.approx(np.log(0.9) / 0.1)
    with pytest.raises(IdentificationError):
        discrete_to_continuous(Ad, Bd, C, Dd, 0.1, on_negative_real="error")


# ------------------------------------------------------------------------------------ noise
def test_error_grows_gracefully_with_noise():
    env = _random_env(8)
    rng = np.random.default_rng(9)
    w0 = rng.standard_normal((3000, 3))
    v0 = _sampled_response(env, w0, 0.1, "foh")
    errs = []
    for snr in (80, 60, 40, 20):
        nr = np.random.default_rng(snr)
        w = w0 + nr.standard_normal(w0.shape) * w0.std(0) * 10 ** (-snr / 20)
        v = v0 + nr.standard_normal(v0.shape) * v0.std(0) * 10 ** (-snr / 20)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            ident = identify_environment(w, v, 0.1, order=4, rcond=1e-8)
        errs.append(_tf_rel_error(env, ident.model))
    assert errs[0] < 1e-3
    assert errs[-1] < 0.5
    assert all(a < b * 1.5 for a, b in zip(errs, errs[1:]))  # grows (up to randomness), never jumps


def test_unstable_model_warns_and_is_returned():
    env = _random_env(10, n=2, m=1, q=1, shift=-0.2)  # unstable "environment"
    assert np.max(np.linalg.eigvals(env.A).real) > 0
    rng = np.random.default_rng(11)
    w = rng.standard_normal((300, 1))
    v = _sampled_response(env, w, 0.05, "foh")
    with pytest.warns(UnstableModelWarning):
        ident = identify_environment(w, v, 0.05, order=2, rcond=1e-10)
    assert not ident.stable and any("unstable" in m for m in ident.warnings)
    assert _tf_rel_error(env, ident.model) < 1e-5


# ------------------------------------------------------------------------------ DC constraint
def test_momentum_constraint_changes_only_d():
    env = _random_env(12)
    c = impose_dc_constraint(env, "momentum")
    assert momentum_residual(env) > 0.01 and momentum_residual(c) < 1e-12
    assert np.array_equal(c.A, env.A) and np.array_equal(c.B, env.B) and np.array_equal(c.C, env.C)
    target = np.arange(9.0).reshape(3, 3)
    assert np.allclose(dc_gain(impose_dc_constraint(env, target)), target)


def test_true_environment_conserves_momentum():
    net = paper_network(4.0)
    assert momentum_residual(net.environment) < 1e-12


# --------------------------------------------------------------------------- experiments
def test_generate_data_is_seeded_and_noisy():
    net = paper_network(1.0, rows=2, cols=3)
    a = generate_data(net, 20.0, 0.1, seed=3, snr_db=20)
    b = generate_data(net, 20.0, 0.1, seed=3, snr_db=20)
    c = generate_data(net, 20.0, 0.1, seed=4, snr_db=20)
    assert a.w.shape == (200, 3) and a.v.shape == (200, 3)
    assert np.array_equal(a.w, b.w) and not np.array_equal(a.w, c.w)
    noise = a.v - a.v_clean
    assert 0.03 < noise.std() / a.v_clean.std() < 0.3
    m = generate_data(net, 20.0, 0.1, seed=3, signal="multisine", excite=("u",))
    assert np.all(np.isfinite(m.w)) and m.excitation.shape[1] == 3


def test_network_identification_and_validation():
    net = paper_network(1.0, rows=2, cols=3)
    ex = generate_data(net, 200.0, 0.1, seed=1)
    va = generate_data(net, 60.0, 0.1, seed=2)
    ident = identify_environment(ex.w, ex.v, ex.dt, order=6, feedthrough=net.environment.D, dc_constraint="momentum")
    res = validate_model(ident.model, va.w, va.v, va.dt, truth=net.environment)
    # measured, not exact: the ARX path is regularized for the nearly collinear angle regressors
    assert res["fit_mean"] > 0.6
    assert res["hinf_error"] is not None and np.isfinite(res["hinf_error"])
    assert momentum_residual(ident.model) < 1e-10
    truth = validate_model(net.environment, va.w, va.v, va.dt)
    assert truth["fit_mean"] > 0.99  # FOH conversion of the smooth angle signal


def _retrofit_stable(net, model) -> bool:
    K = design_hinf(net.subsystem, model, alpha=0.2)
    return evaluate_retrofit(net.subsystem, net.environment, retrofit_controller(net.subsystem, K, model)).stable


_SMALL = {}


def _small_net(kc):
    if kc not in _SMALL:
        _SMALL[kc] = paper_network(kc, rows=2, cols=3)
    return _SMALL[kc]


@settings(max_examples=20, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    length=st.sampled_from([8.0, 20.0, 60.0]),
    order=st.integers(1, 10),
    snr=st.sampled_from([None, 30.0, 10.0, 0.0]),
    kc=st.sampled_from([1.0, 10.0]),
    known_d=st.booleans(),
)
def test_every_identified_retrofit_loop_is_stable_small(seed, length, order, snr, kc, known_d):
    net = _small_net(kc)
    ex = generate_data(net, length, 0.1, seed=seed, snr_db=snr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=net.environment.D if known_d else None)
    try:
        assert _retrofit_stable(net, ident.model)
    except (SynthesisError, UnstabilizableError):  # no K̂ stabilizes G⁺: no retrofit controller to check
        pass


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 10_000),
    length=st.sampled_from([10.0, 30.0, 100.0, 300.0]),
    order=st.integers(1, 14),
    snr=st.sampled_from([None, 40.0, 20.0, 0.0]),
    kc=st.sampled_from([1.0, 4.0, 10.0]),
    known_d=st.booleans(),
)
def test_every_identified_retrofit_loop_is_stable_paper(seed, length, order, snr, kc, known_d):
    """The ERA path (the default).  PO-MOESP models of these closed-loop records can make G⁺ unstabilizable
    (design refused) or give γ ≈ 2·10⁴ designs whose exact zero mode is perturbed to −1e-4 in the loop
    matrix, beyond the core's marginal-mode tolerance: see the report of issue 6."""
    net = paper_network(kc)
    ex = generate_data(net, length, 0.1, seed=seed, snr_db=snr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)
        try:
            ident = identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=net.environment.D if known_d else None)
        except DataError:  # a record too short for this order: refused, nothing to design
            return
    try:
        K = design_hinf(net.subsystem, ident.model, alpha=0.2)
    except (SynthesisError, UnstabilizableError):  # no K̂ stabilizes G⁺: no retrofit controller exists to check
        return
    loop = retrofit_controller(net.subsystem, K, ident.model)
    assert evaluate_retrofit(net.subsystem, net.environment, loop).stable


@pytest.mark.slow
def test_quick_study_and_report(tmp_path):
    from retrofit_control.reporting.identification_figures import identification_figures, identification_report_section
    from retrofit_control.workflows.identification_study import run_identification_study

    study = run_identification_study(quick=True)
    assert study["stress"]["all_retrofit_stable"]
    assert all(r["retrofit_stable"] for r in study["record_length"]["rows"])
    names = identification_figures(study, tmp_path)
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)
    md = identification_report_section(study, names)
    assert md.startswith("## Environment models from data") and "Stress cases" in md


# ----------------------------------------------------------------------------------- CLI
def _write_data(path, **arrays):
    np.savez(path, **arrays)
    return str(path)


def test_cli_round_trip(tmp_path, capsys):
    env = _random_env(13)
    rng = np.random.default_rng(14)
    w = rng.standard_normal((1000, 3))
    v = _sampled_response(env, w, 0.1, "foh")
    data = _write_data(tmp_path / "data.npz", w=w, v=v, dt=0.1)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "4", "--rcond", "1e-10", "--out", str(out)]) == 0
    assert "order 4" in capsys.readouterr().out
    model = load_model(out)
    assert _tf_rel_error(env, model) < 1e-6
    with np.load(out) as f:
        assert {"A", "B", "C", "D", "singular_values", "order", "method"} <= set(f.files)
    assert cli.main(["identify", data, "--order", "4", "--method", "n4sid", "--out", str(out)]) == 0
    assert _tf_rel_error(env, load_model(out)) < 1e-6
    assert _tf_rel_error(env, identified_model_from_file(data, 4, "era", rcond=1e-10)) < 1e-6
    assert load_identification_data(data)[2] == 0.1


@pytest.mark.parametrize(
    ("arrays", "needle"),
    [
        ({"w": np.full((100, 3), np.nan), "v": np.zeros((100, 3)), "dt": 0.1}, "NaN"),
        ({"w": np.zeros((5, 3)), "v": np.zeros((5, 3)), "dt": 0.1}, "too short"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((90, 3)), "dt": 0.1}, "samples"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((100, 3)), "dt": 0.0}, "dt"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((100, 3)), "dt": -1.0}, "dt"),
        ({"w": np.zeros((100, 3)), "dt": 0.1}, "missing"),
    ],
)
def test_cli_refuses_bad_data(tmp_path, capsys, arrays, needle):
    data = _write_data(tmp_path / "bad.npz", **arrays)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("retrofit: error:") and err.count("\n") == 1 and needle in err
    assert not out.exists()


def test_cli_uses_known_feedthrough_from_file(tmp_path):
    env = _random_env(15)
    rng = np.random.default_rng(16)
    w = rng.standard_normal((800, 3))
    v = _sampled_response(env, w, 0.1, "foh")
    data = _write_data(tmp_path / "d.npz", w=w, v=v, dt=0.1, feedthrough=env.D)
    out = tmp_path / "m.npz"
    assert cli.main(["identify", data, "--order", "4", "--rcond", "1e-10", "--out", str(out)]) == 0
    model = load_model(out)
    assert np.array_equal(model.D, env.D) and _tf_rel_error(env, model) < 1e-5
    bad = _write_data(tmp_path / "b.npz", w=w, v=v, dt=0.1, feedthrough=np.zeros((2, 3)))
    assert cli.main(["identify", bad, "--out", str(out)]) == 2


def test_cli_missing_file_and_bad_order(tmp_path, capsys):
    assert cli.main(["identify", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "m.npz")]) == 2
    assert "not found" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["identify", "x.npz", "--order", "0", "--out", "m.npz"])
    assert exc.value.code == 2


def test_api_refuses_bad_data():
    with pytest.raises(DataError, match="NaN"):
        identify_environment(np.array([[np.nan]] * 50), np.zeros((50, 1)), 0.1)
    with pytest.raises(DataError, match="dt"):
        identify_environment(np.zeros((50, 1)), np.zeros((50, 1)), float("nan"))
    with pytest.raises(DataError, match="samples"):
        identify_environment([np.zeros((50, 1))], [np.zeros((40, 1))], 0.1)
