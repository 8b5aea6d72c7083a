"""Random stable environments and their exactly sampled responses, shared by the identification tests
(tests/envmodels/identification/, tests/workflows/) and the ``retrofit identify`` CLI tests (tests/system/)."""

from __future__ import annotations

import numpy as np

from retrofit_control.envmodels.identification import continuous_to_discrete
from retrofit_control.model.systems import Environment


def random_env(seed: int, n: int = 4, m: int = 3, q: int = 3, shift: float = 0.3) -> Environment:
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + shift) * np.eye(n)
    return Environment(A, rng.standard_normal((n, m)), rng.standard_normal((q, n)), rng.standard_normal((q, m)))


def sampled_response(env: Environment, w: np.ndarray, dt: float, hold: str) -> np.ndarray:
    """v sampled from env driven by w with the given hold (exact sampled model), from rest."""
    Ad, Bd, C, Dd = continuous_to_discrete(env, dt, hold)
    x = np.zeros(env.n_states)
    out = np.empty((w.shape[0], env.n_v))
    for k in range(w.shape[0]):
        out[k] = C @ x + Dd @ w[k]
        x = Ad @ x + Bd @ w[k]
    return out


OMEGA = np.logspace(-2, 1.5, 60)


def tf_rel_error(a: Environment, b: Environment) -> float:
    Ga, Gb = a.as_lti().freqresp(OMEGA), b.as_lti().freqresp(OMEGA)
    return float(np.max(np.abs(Ga - Gb)) / np.max(np.abs(Ga)))


class Net:
    """A network as the data generators take it: a subsystem and its true environment."""

    def __init__(self, G, E):
        self.subsystem, self.environment = G, E


def noisy_siso_records(seed: int = 5, noise_seed: int = 6, n_samples: int = 600, dt: float = 0.1):
    """A stable 4-state environment (1 w, 1 v) driven by white noise, sampled with a first-order hold, v with
    noise of 1e-3 of its standard deviation: ``(env, w, v)``."""
    env = random_env(seed, n=4, m=1, q=1, shift=0.5)
    rng = np.random.default_rng(noise_seed)
    w = rng.standard_normal((n_samples, 1))
    v = sampled_response(env, w, dt, "foh")
    return env, w, v + 1e-3 * v.std() * rng.standard_normal(v.shape)
