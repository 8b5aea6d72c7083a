"""identify_environment (envmodels/identification/identify.py): exact recovery from noise-free data,
order selection, graceful degradation with noise, warnings and refusals (issue 6)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from identification_cases import random_env, sampled_response, tf_rel_error
from retrofit_control.envmodels.identification import (
    identify_environment,
)
from retrofit_control.errors import (
    DataError,
    IdentificationWarning,
    UnstableModelWarning,
)


@pytest.mark.parametrize("method", ["era", "n4sid"])
@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_noise_free_recovery_is_exact(method, hold):
    env = random_env(0)
    rng = np.random.default_rng(1)
    w = rng.standard_normal((1500, 3))
    v = sampled_response(env, w, 0.1, hold)
    ident = identify_environment(w, v, 0.1, order=4, method=method, hold=hold, rcond=1e-10)
    assert ident.order == 4 and ident.stable
    assert tf_rel_error(env, ident.model) < 1e-6
    assert np.allclose(ident.fit, 1.0, atol=1e-8)


@pytest.mark.parametrize("method", ["era", "n4sid"])
def test_order_chosen_from_singular_values_and_several_experiments(method):
    env = random_env(3, n=3, m=2, q=2)
    rng = np.random.default_rng(4)
    ws = [rng.standard_normal((600, 2)), rng.standard_normal((500, 2))]
    vs = [sampled_response(env, w, 0.05, "foh") for w in ws]
    ident = identify_environment(ws, vs, 0.05, method=method, rcond=1e-10)
    assert ident.chosen_order == 3 and ident.order_rule.startswith("σ gap")
    assert ident.singular_values[3] < 1e-8 * ident.singular_values[0]
    assert tf_rel_error(env, ident.model) < 1e-6


def test_error_grows_gracefully_with_noise():
    env = random_env(8)
    rng = np.random.default_rng(9)
    w0 = rng.standard_normal((3000, 3))
    v0 = sampled_response(env, w0, 0.1, "foh")
    errs = []
    for snr in (80, 60, 40, 20):
        nr = np.random.default_rng(snr)
        w = w0 + nr.standard_normal(w0.shape) * w0.std(0) * 10 ** (-snr / 20)
        v = v0 + nr.standard_normal(v0.shape) * v0.std(0) * 10 ** (-snr / 20)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IdentificationWarning)
            ident = identify_environment(w, v, 0.1, order=4, rcond=1e-8)
        errs.append(tf_rel_error(env, ident.model))
    assert errs[0] < 1e-3
    assert errs[-1] < 0.5
    assert all(a < b * 1.5 for a, b in zip(errs, errs[1:]))  # grows (up to randomness), never jumps


def test_unstable_model_warns_and_is_returned():
    env = random_env(10, n=2, m=1, q=1, shift=-0.2)  # unstable "environment"
    assert np.max(np.linalg.eigvals(env.A).real) > 0
    rng = np.random.default_rng(11)
    w = rng.standard_normal((300, 1))
    v = sampled_response(env, w, 0.05, "foh")
    with pytest.warns(UnstableModelWarning):
        ident = identify_environment(w, v, 0.05, order=2, rcond=1e-10)
    assert not ident.stable and any("unstable" in m for m in ident.warnings)
    assert tf_rel_error(env, ident.model) < 1e-5


def test_api_refuses_bad_data():
    with pytest.raises(DataError, match="NaN"):
        identify_environment(np.array([[np.nan]] * 50), np.zeros((50, 1)), 0.1)
    with pytest.raises(DataError, match="dt"):
        identify_environment(np.zeros((50, 1)), np.zeros((50, 1)), float("nan"))
    with pytest.raises(DataError, match="samples"):
        identify_environment([np.zeros((50, 1))], [np.zeros((40, 1))], 0.1)
