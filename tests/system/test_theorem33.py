"""Theorem 3.3 as a property: the retrofit loop is stable for random G, Ḡ, Ḡ_apx and stabilizing K̂.

Random subsystems G (eq. timesys, A possibly unstable), environments Ḡ with a stable pre-existing
system (eq. timepre), approximate models Ḡ_apx (zero, static, stable, unstable, near Ḡ) and module
controllers K̂ that stabilize G⁺ (eq. localstab, built by hand in ``strategies``).  The retrofit loop
u = K̂ XR(y, w, v) (eq. ssK) must be internally stable, its spectrum must be the union of the
spectra of the upstream system (G⁺ with K̂) and of the pre-existing system (eq. sstzd), while the
same K̂ used as the simple controller u = K̂(y, w) (eq. worec) destabilizes some of the networks.
"""

import numpy as np
from hypothesis import HealthCheck, assume, event, given, settings

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.evaluation import evaluate_controller
from retrofit_control.synthesis.module_controller import ModuleController, stabilizes
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from strategies import cases, make_case, observer_controller, plus_matrices, random_case_kwargs


def _pre_matrix(case) -> np.ndarray:
    G, E = case.G, case.env
    return np.block([[G.A + G.L @ E.D @ G.Gamma, G.L @ E.C], [E.B @ G.Gamma, E.A]])


def _charpoly_ratio_error(A: np.ndarray, blocks: list[np.ndarray]) -> float:
    """max |det(sI − A) / Π det(sI − A_i) − 1| over points s on a circle outside the spectra.

    Equal characteristic polynomials, tested without computing (ill-conditioned, repeated) eigenvalues.
    """
    radius = 2.0 * max(1.0, max(np.linalg.norm(M, 2) for M in [A, *blocks] if M.size))
    err = 0.0
    for theta in np.linspace(0.1, np.pi - 0.1, 7):
        s = radius * np.exp(1j * theta)
        sign, logdet = np.linalg.slogdet(s * np.eye(A.shape[0]) - A)
        for M in blocks:
            sm, lm = np.linalg.slogdet(s * np.eye(M.shape[0]) - M)
            sign, logdet = sign / sm, logdet - lm
        err = max(err, abs(sign * np.exp(logdet) - 1.0))
    return err


def _check_retrofit(case) -> None:
    K = retrofit_controller(case.G, case.module_controller, case.model)
    loop = closed_loop(case.G, case.env, K)
    eig = np.linalg.eigvals(loop.A)
    assert np.max(eig.real) < 0, f"retrofit loop unstable: max Re λ = {np.max(eig.real)}"
    stable, _, _ = evaluate_controller(case.G, case.env, K)
    assert stable
    # eq. (sstzd): the loop is the cascade of the upstream (G⁺, K̂) and downstream (pre-existing) systems.
    pre = _pre_matrix(case)
    assert eig.size == case.plus_A.shape[0] + pre.shape[0]
    assert _charpoly_ratio_error(loop.A, [case.plus_A, pre]) <= 1e-9


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(case=cases())
def test_theorem33_retrofit_loop_is_stable(case):
    assume(case is not None)
    event(f"environment {case.env_kind}")
    event(f"model {case.model_kind}")
    event("G unstable" if case.g_unstable else "G stable")
    assert stabilizes(case.G, case.module_controller, case.model)
    _check_retrofit(case)


def test_simple_controller_destabilizes_some_networks_retrofit_never():
    """A seeded draw of 150 problems: every retrofit loop is stable, some simple-controller loops are not."""
    rng = np.random.default_rng(20240601)
    n_cases = n_simple_unstable = n_g_unstable = 0
    while n_cases < 150:
        case = make_case(rng, **random_case_kwargs(rng))
        if case is None:
            continue
        n_cases += 1
        n_g_unstable += case.g_unstable
        _check_retrofit(case)
        simple = simple_controller(case.G, case.module_controller)
        eig = np.linalg.eigvals(closed_loop(case.G, case.env, simple).A)
        unstable = np.max(eig.real) >= 0
        n_simple_unstable += unstable
        assert evaluate_controller(case.G, case.env, simple)[0] == (not unstable)
    assert n_simple_unstable >= 15, f"only {n_simple_unstable} of 150 simple-controller loops are unstable"
    assert n_g_unstable >= 15, "the draw should contain unstable subsystems G"


def test_simple_controller_stable_when_model_is_exact():
    """Control experiment: with Ḡ_apx = Ḡ (static), G⁺ is the pre-existing loop, so a K̂ that stabilizes
    G⁺ also stabilizes the network as a simple controller; the instability above comes from Δ ≠ 0."""
    rng = np.random.default_rng(7)
    found = 0
    while found < 20:
        case = make_case(rng, n=3, env_kind="static", model_kind="zero")
        if case is None:
            continue
        Ap, Bp, Cm = plus_matrices(case.G, case.env)
        K = ModuleController(lti=observer_controller(Ap, Bp, Cm), method="test")
        simple = simple_controller(case.G, K)
        assert np.max(np.linalg.eigvals(closed_loop(case.G, case.env, simple).A).real) < 0
        retro = retrofit_controller(case.G, K, case.env)
        assert np.max(np.linalg.eigvals(closed_loop(case.G, case.env, retro).A).real) < 0
        found += 1
