"""ARX Markov parameters for ERA (envmodels/identification/era.py)."""

from __future__ import annotations

import numpy as np

from identification_cases import random_env, sampled_response
from retrofit_control.envmodels.identification import (
    arx_markov,
)


def test_arx_markov_matches_control_markov():
    import control

    env = random_env(5, n=2, m=1, q=1, shift=3.0)  # fast decay: a short FIR suffices
    rng = np.random.default_rng(6)
    w = rng.standard_normal((800, 1))
    v = sampled_response(env, w, 0.2, "zoh")
    ours = arx_markov([(w, v)], 6, 15, rcond=1e-12)[0, 0]
    ref = np.asarray(control.markov(v.T, w.T, 15)).ravel()
    assert np.allclose(ours, ref, atol=1e-6)
