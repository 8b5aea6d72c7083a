"""Discrete ↔ continuous conversion of identified models (envmodels/identification/continuous.py)."""

from __future__ import annotations

import numpy as np
import pytest

from identification_cases import random_env
from retrofit_control.envmodels.identification import (
    continuous_to_discrete,
    discrete_to_continuous,
)
from retrofit_control.errors import (
    IdentificationError,
)
from retrofit_control.model.systems import Environment


@pytest.mark.parametrize("hold", ["zoh", "foh"])
def test_continuous_discrete_round_trip(hold):
    env = random_env(7)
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
