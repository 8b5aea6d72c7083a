"""Shared test set-up: BLAS on one thread for the whole session (OpenBLAS threading makes the many tiny
solves of these tests much slower; the package pins its own hot paths the same way, parallel.blas_pinned),
and the retrofit problems shared by the analysis and synthesis tests (``problems``)."""

import os

import numpy as np
import pytest
from hypothesis import settings

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from strategies import Problem, make_case, one_blas_thread

# In CI (CI=true) the property tests draw their examples from a fixed seed, so a run is reproducible and its
# verdict does not depend on chance; locally they keep exploring new examples.
settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    with one_blas_thread():
        yield


def _random_problem(seed: int, model_kind: str, env_kind: str = "dynamic") -> Problem:
    rng = np.random.default_rng(seed)
    while True:
        c = make_case(rng, n=4, nu=2, nv=2, nw=2, nd=2, nz=2, ny=1, ne=3, na=2, env_kind=env_kind,
                      model_kind=model_kind, feedthrough=True)
        if c is not None:
            return Problem(c.G, c.env, c.model, c.module_controller, f"random-{seed}-{model_kind}-{env_kind}")


@pytest.fixture(scope="session")
def problems() -> list[Problem]:
    net = paper_network(4.0)
    G, E = net.subsystem, net.environment
    bt = balanced_truncation(E, 4).model
    static = net.static_model()
    out = [
        Problem(G, E, bt, design_hinf(G, bt, alpha=0.2), "paper-bt4"),
        Problem(G, E, static, design_hinf(G, static, alpha=0.2), "paper-static"),
        _random_problem(1, "unstable"),
        _random_problem(2, "unstable", "static"),
        _random_problem(3, "stable", "stabilizer"),
        _random_problem(4, "static"),
    ]
    assert np.max(np.linalg.eigvals(out[2].model.A).real) > 0  # a dynamic unstable Ḡ_apx is covered
    return out
