"""Random admissible environments with the ports of a subsystem, for the empirical check of Definition 2.1.

A retrofit controller must keep the network stable under *every* environment Ḡ for which the
pre-existing network is stable (Definition 2.1, Theorem 3.3).  :func:`random_environments` draws
diverse candidates Ḡ : w → v and keeps only the admissible ones
(:func:`~retrofit_control.model.interconnect.check_admissible`):

* ``static``     v = D w with a random D of random size (log-uniform scale), symmetric negative
  semidefinite ("grounding") or a plain Gaussian matrix;
* ``scaled``     c·Ḡ_ref(s/σ): the reference environment (the true one, when known) with its gain scaled
  by c and its time scale by σ (log-uniform; large gains included);
* ``perturbed``  Ḡ_ref plus a random stable system of random order and gain;
* ``random_stable`` a random stable system of random order (1 … ``max_order``) with random feedthrough
  and a large range of gains;
* ``random``     a random system, possibly unstable itself, kept when the loop with G is stable.

All randomness comes from one seeded :class:`numpy.random.Generator`, so a seed fixes the list.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.defaults import RANGES
from retrofit_control.errors import ParameterError
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.systems import Environment, Subsystem

FAMILIES = ("static", "scaled", "perturbed", "random_stable", "random")


@dataclass(frozen=True, eq=False)
class RandomEnvironment:
    """One admissible random environment.

    Attributes
    ----------
    environment : Environment
        Ḡ (its ``name`` says how it was drawn).
    family : str
        One of :data:`FAMILIES`.
    order : int
        State dimension (of ``environment``).
    """

    environment: Environment
    family: str

    @property
    def order(self) -> int:
        """State dimension of :attr:`environment`."""
        return self.environment.n_states


def _loguniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _stable_matrix(rng: np.random.Generator, n: int) -> np.ndarray:
    """A random Hurwitz matrix with eigenvalues spread over several decades, some lightly damped."""
    blocks = []
    k = 0
    while k < n:
        rate = _loguniform(rng, 0.02, 20.0)
        if k + 1 < n and rng.random() < 0.6:
            freq = _loguniform(rng, 0.05, 20.0)
            blocks.append(np.array([[-rate, freq], [-freq, -rate]]))
            k += 2
        else:
            blocks.append(np.array([[-rate]]))
            k += 1
    J = np.zeros((n, n))
    r = 0
    for b in blocks:
        J[r : r + b.shape[0], r : r + b.shape[0]] = b
        r += b.shape[0]
    T = rng.standard_normal((n, n)) + 3.0 * np.eye(n)  # well-conditioned random similarity
    return T @ J @ np.linalg.inv(T)


def _gain(rng: np.random.Generator) -> float:
    return _loguniform(rng, 0.03, 30.0)


def _static(rng, nv, nw):
    g = _gain(rng)
    if rng.random() < 0.5 and nv == nw:
        X = rng.standard_normal((nv, nw))
        D = -g * (X @ X.T) / nv
        how = f"grounding D, gain {g:.3g}"
    else:
        D = g * rng.standard_normal((nv, nw))
        how = f"Gaussian D, gain {g:.3g}"
    return Environment.static(D, name=f"static ({how})")


def _scaled(rng, ref):
    c = _loguniform(rng, 0.05, 20.0)
    sigma = _loguniform(rng, 0.2, 5.0)
    return Environment(
        sigma * ref.A, sigma * ref.B, c * ref.C, c * ref.D, name=f"scaled reference (gain {c:.3g}, time scale {sigma:.3g})"
    )


def _stable_system(rng, nv, nw, n, g):
    A = _stable_matrix(rng, n)
    B = rng.standard_normal((n, nw))
    C = rng.standard_normal((nv, n)) * g * np.sqrt(np.max(np.abs(np.linalg.eigvals(A))))
    return A, B, C


def _perturbed(rng, nv, nw, ref, max_order):
    n = int(rng.integers(1, max_order + 1))
    g = _gain(rng) / 3.0
    A, B, C = _stable_system(rng, nv, nw, n, g)
    ne = ref.n_states
    Ap = np.block([[ref.A, np.zeros((ne, n))], [np.zeros((n, ne)), A]])
    return Environment(
        Ap,
        np.vstack([ref.B, B]),
        np.hstack([ref.C, C]),
        ref.D + g * 0.1 * rng.standard_normal((nv, nw)),
        name=f"reference + random stable, order {n}, gain {g:.3g}",
    )


def _random_stable(rng, nv, nw, ref, max_order):
    n = int(rng.integers(1, max_order + 1))
    g = _gain(rng)
    A, B, C = _stable_system(rng, nv, nw, n, g)
    D = g * rng.standard_normal((nv, nw)) if rng.random() < 0.7 else np.zeros((nv, nw))
    if ref is not None and rng.random() < 0.5:
        D = D + ref.D  # keep the reference's grounding so more candidates are admissible
    return Environment(A, B, C, D, name=f"random stable, order {n}, gain {g:.3g}")


def _random(rng, nv, nw, ref, max_order):
    n = int(rng.integers(1, max_order + 1))
    g = _gain(rng)
    A = rng.standard_normal((n, n)) / np.sqrt(n) - rng.uniform(0.0, 1.0) * np.eye(n)
    B = rng.standard_normal((n, nw))
    C = g * rng.standard_normal((nv, n))
    D = g * rng.standard_normal((nv, nw)) + (ref.D if ref is not None else 0.0)
    return Environment(A, B, C, D, name=f"random, order {n}, gain {g:.3g}")


def random_environments(
    subsystem: Subsystem,
    n: int,
    *,
    seed: int | np.random.Generator | None = 0,
    reference: Environment | None = None,
    max_order: int = 8,
    max_tries: int | None = None,
    margin: float = 1e-6,
) -> list[RandomEnvironment]:
    """Draw ``n`` random admissible environments Ḡ : w → v for G (Definition 2.1).

    Families rotate in the order of :data:`FAMILIES` (``scaled`` and ``perturbed`` need ``reference``);
    a candidate is kept only when the pre-existing system G ∘ Ḡ is stable
    (:func:`~retrofit_control.model.interconnect.check_admissible` with ``raise_error=False``).

    Parameters
    ----------
    subsystem : Subsystem
        G; the environments map its w to its v.
    n : int
        Number of admissible environments wanted.
    seed : int or numpy.random.Generator or None
        Seed of the generator.
    reference : Environment, LTI or control.StateSpace, optional
        A known admissible environment (the true one) that the ``scaled`` and ``perturbed`` families vary.
    max_order : int
        Largest order of the random dynamic environments.
    max_tries : int, optional
        Candidates drawn at most (default ``200 n + 50``); fewer than ``n`` are returned when exhausted.
    margin : float
        Keep a candidate only when the pre-existing system's visible eigenvalues have real part below
        ``-margin``, so that rounding in the larger closed loop cannot flip the verdict.

    Returns
    -------
    list of RandomEnvironment
    """
    subsystem = as_subsystem(subsystem)
    reference = as_environment(reference, argument="reference", allow_none=True)
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
        raise ParameterError(f"n must be a non-negative integer, got {n!r}")
    number_in_range(int(n), "n", RANGES["environments"], integer=True)
    if seed is not None and not isinstance(seed, np.random.Generator):
        number_in_range(seed, "seed", RANGES["seed"], integer=True)
    number_in_range(max_order, "max_order", (1, 100), integer=True)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    d = subsystem.dims
    nv, nw = d.v, d.w
    families = [f for f in FAMILIES if reference is not None or f not in ("scaled", "perturbed")]
    builders = {
        "static": lambda: _static(rng, nv, nw),
        "scaled": lambda: _scaled(rng, reference),
        "perturbed": lambda: _perturbed(rng, nv, nw, reference, max_order),
        "random_stable": lambda: _random_stable(rng, nv, nw, reference, max_order),
        "random": lambda: _random(rng, nv, nw, reference, max_order),
    }
    out: list[RandomEnvironment] = []
    tries = 0
    limit = max_tries if max_tries is not None else 200 * n + 50
    k = 0
    while len(out) < n and tries < limit:
        family = families[k % len(families)]
        tries += 1
        env = builders[family]()  # Environment refuses NaN/inf itself
        adm = check_admissible(subsystem, env, raise_error=False)
        if adm.admissible and adm.max_real < -margin:
            out.append(RandomEnvironment(env, family))
            k += 1  # next family only after a success: every family gets its share
        elif tries % 25 == 0:
            k += 1  # a family that rarely succeeds must not starve the others
    return out
