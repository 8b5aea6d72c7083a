"""DC gain and the momentum constraint (envmodels/identification/steady_state.py)."""

from __future__ import annotations

import numpy as np

from identification_cases import random_env
from retrofit_control.envmodels.identification import (
    dc_gain,
    impose_dc_constraint,
    momentum_residual,
)
from retrofit_control.model.oscillators import paper_network


def test_momentum_constraint_changes_only_d():
    env = random_env(12)
    c = impose_dc_constraint(env, "momentum")
    assert momentum_residual(env) > 0.01 and momentum_residual(c) < 1e-12
    assert np.array_equal(c.A, env.A) and np.array_equal(c.B, env.B) and np.array_equal(c.C, env.C)
    target = np.arange(9.0).reshape(3, 3)
    assert np.allclose(dc_gain(impose_dc_constraint(env, target)), target)


def test_true_environment_conserves_momentum():
    net = paper_network(4.0)
    assert momentum_residual(net.environment) < 1e-12
