"""The Python API refuses what the files refuse, with retrofit_control.errors classes (issue 12, class 8), and
its verdicts do not depend on how a realization scales its states (class 7)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from case_files import small_case, small_network, subsystem_arrays
from retrofit_control.errors import ArgumentError, NonFiniteError, RetrofitError, ShapeError
from retrofit_control.files.matrices import load_matrices
from retrofit_control.linalg.checks import as_matrix, real_array
from strategies import cases

BAD_MATRICES = {
    "ragged": ([[1.0, 2.0], [3.0]], "not a rectangular array"),
    "bool": (np.eye(2, dtype=bool), "boolean"),
    "strings": (np.array([["1", "0"], ["0", "1"]]), "not numeric"),
    "complex, zero imaginary part": (np.eye(2) + 0j, "complex"),
    "complex": (np.eye(2) * 1j, "complex"),
    "None": (None, "not numeric"),
    "objects": (np.array([[object(), 1.0]], dtype=object), "not numeric"),
    "three dimensions": (np.ones((2, 2, 1)), "3 dimensions"),
    "huge integer": ([[10**400]], "not numeric"),
}


@pytest.mark.parametrize("kind", list(BAD_MATRICES))
def test_the_api_and_the_file_loader_refuse_the_same_matrices(tmp_path, kind):
    value, words = BAD_MATRICES[kind]
    with pytest.raises(ShapeError, match=words):
        as_matrix(value, "A", owner="G")
    G = small_network().subsystem
    arrays = {k: getattr(G, k) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}
    with pytest.raises(ShapeError, match=words):
        rc.Subsystem(**{**arrays, "A": value})
    with pytest.raises(ShapeError, match=words):
        rc.Environment(value, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ShapeError, match=words):
        rc.LTI(value, np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 1)))
    if kind in ("ragged", "None", "objects", "huge integer"):
        return  # not storable in a .npz without pickling
    np.savez(tmp_path / "m.npz", A=np.asarray(value))
    with pytest.raises(ShapeError, match=words):
        load_matrices(tmp_path / "m.npz", ("A",))


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_are_refused_alike(tmp_path, bad):
    M = np.eye(2)
    M[1, 0] = bad
    with pytest.raises(NonFiniteError, match=r"index \(1, 0\)"):
        real_array(M, "A", owner="x")
    np.savez(tmp_path / "m.npz", A=M)
    with pytest.raises(NonFiniteError, match=r"m.npz: matrix A contains NaN or inf \(first at index \(1, 0\)\)"):
        load_matrices(tmp_path / "m.npz", ("A",))


def test_ragged_subsystem_is_a_shape_error():
    with pytest.raises(ShapeError, match="matrix A is not a rectangular array"):
        rc.Subsystem(A=[[1, 2], [3]], B=[[1], [1]], L=[[1], [1]], W=[[1], [1]], Gamma=[[1, 1]], S=[[1, 1]], C=[[1, 1]])


@pytest.fixture(scope="module")
def objects():
    net = small_network()
    G, E = net.subsystem, net.environment
    khat = rc.design_hinf(G, None)
    return G, E, khat, rc.retrofit_controller(G, khat)


def _calls(G, E, khat, K):
    bad = "not a system"
    t = np.linspace(0, 1, 5)
    return {
        "load_case(None)": (lambda: rc.load_case(None), "path"),
        "load_case(3)": (lambda: rc.load_case(3), "path"),
        "design_hinf(subsystem=str)": (lambda: rc.design_hinf(bad), "subsystem"),
        "design_hinf(model=str)": (lambda: rc.design_hinf(G, bad), "model"),
        "design_hinf(regularization=float)": (lambda: rc.design_hinf(G, None, regularization=0.1), "regularization"),
        "design_h2(subsystem=str)": (lambda: rc.design_h2(bad), "subsystem"),
        "check_admissible(subsystem=str)": (lambda: rc.check_admissible(bad, E), "subsystem"),
        "check_admissible(environment=str)": (lambda: rc.check_admissible(G, bad), "environment"),
        "preexisting_system(environment=dict)": (lambda: rc.preexisting_system(G, {}), "environment"),
        "plus_subsystem(subsystem=None)": (lambda: rc.plus_subsystem(None, E), "subsystem"),
        "static_model(str)": (lambda: rc.static_model(bad), "environment"),
        "balanced_truncation(str)": (lambda: rc.balanced_truncation(bad, 2), "environment"),
        "modeling_error_hinf(model=str)": (lambda: rc.modeling_error_hinf(E, bad), "model"),
        "retrofit_controller(module_controller=str)": (lambda: rc.retrofit_controller(G, bad), "module_controller"),
        "retrofit_controller(subsystem=str)": (lambda: rc.retrofit_controller(bad, khat), "subsystem"),
        "simple_controller(module_controller=str)": (lambda: rc.simple_controller(G, bad), "module_controller"),
        "closed_loop(controller=str)": (lambda: rc.closed_loop(G, E, bad), "controller"),
        "closed_loop(environment=str)": (lambda: rc.closed_loop(G, bad, K), "environment"),
        "cascade(controller=LTI)": (lambda: rc.cascade(G, E, K.lti), "controller"),
        "evaluate_retrofit(controller=str)": (lambda: rc.evaluate_retrofit(G, E, bad), "controller"),
        "evaluate_loop(environment=str)": (lambda: rc.evaluate_loop(G, bad, K), "environment"),
        "simulate(controller=str)": (lambda: rc.simulate(G, E, bad, t), "controller"),
        "design_case(str)": (lambda: rc.design_case(bad), "case"),
        "check_controller(case=str)": (lambda: rc.check_controller(bad, K), "case"),
        "random_environments(subsystem=str)": (lambda: rc.random_environments(bad, 2), "subsystem"),
        "ModuleController(lti=str)": (lambda: rc.ModuleController(lti=bad, method="x"), "lti"),
        "Subsystem(name=int)": (lambda: rc.Subsystem(**subsystem_arrays(G), name=5), "name"),
    }


CALL_NAMES = list(_calls(None, None, None, None))


@pytest.mark.parametrize("name", CALL_NAMES)
def test_wrong_object_types_name_the_argument(objects, name):
    call, argument = _calls(*objects)[name]
    with pytest.raises(ArgumentError) as info:  # SystemTypeError (a system of the wrong type) is one
        call()
    msg = str(info.value)
    assert re.search(rf"\b{argument}\b", msg.split(" got ")[0]), msg
    assert any(w in msg for w in (" must be a", " expected ", " needs ")), msg
    assert isinstance(info.value, RetrofitError) and isinstance(info.value, TypeError)


@pytest.mark.parametrize(
    ("call", "exc"),
    [
        (lambda G: rc.simulate(G, small_network().environment, None, "soon"), ShapeError),
        (lambda G: rc.random_environments(G, 2, seed=-1), RetrofitError),
        (lambda G: rc.random_environments(G, 10**9), RetrofitError),
        (lambda G: rc.paper_network(kc="x"), ShapeError),
        (lambda G: rc.design_hinf(G, None, alpha=1e-320), RetrofitError),
        (lambda G: rc.design_hinf(G, None, gap=0.0), RetrofitError),
        (lambda G: rc.design_hinf(G, None, max_iter=0), RetrofitError),
        (lambda G: rc.design_hinf(G, None, regularization=rc.Regularization(1e-300, 1e-3)), RetrofitError),
        (lambda G: rc.identify_environment(np.ones((50, 1)), np.random.default_rng(0).random((50, 1)), 0.1), RetrofitError),
        (lambda G: rc.identify_environment(np.random.default_rng(0).random((50, 1)), np.ones((50, 1)), 0.1,
                                           rcond=float("nan")), RetrofitError),
    ],
)
def test_other_bad_values_raise_package_errors(call, exc):
    with pytest.raises(exc):
        call(small_network().subsystem)


def test_the_case_api_refuses_what_the_cli_refuses(tmp_path):
    case = small_case(tmp_path, 'kind = "none"', 'method = "hinf"\nalpha = 1e-320', env=False)
    with pytest.raises(RetrofitError, match=r"\[module_controller\] alpha must be a positive finite number from 1e-06"):
        rc.load_case(case)


# --------------------------------------------------------------- verdicts vs. state scaling
def _scaled_subsystem(G: rc.Subsystem, t: np.ndarray) -> rc.Subsystem:
    r, c = 1.0 / t[:, None], t[None, :]
    return rc.Subsystem(G.A * (c * r), G.B * r, G.L * r, G.W * r, G.Gamma * c, G.S * c, G.C * c, name=G.name)


def _scaled_environment(E: rc.Environment, t: np.ndarray) -> rc.Environment:
    if E.n_states == 0:
        return E
    r, c = 1.0 / t[:, None], t[None, :]
    return rc.Environment(E.A * (c * r), E.B * r, E.C * c, E.D, name=E.name)


# A random run once found a counterexample (a G⁺ with an unstable model, states scaled by ~3e5, judged not
# detectable): check_stabilizable now always balances; the case is kept in tests/synthesis/test_module_controller_scaling.py.
@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(case=cases(), spread=st.sampled_from([1e10, 1e60, 1e150]), seed=st.integers(0, 2**16))
def test_verdicts_do_not_depend_on_state_scaling(case, spread, seed):
    """Random admissible problems (strategies.cases) with their states scaled by factors up to ``spread``:
    admissibility, stabilizability of G⁺, closed-loop stability and ‖T_zd‖∞ are those of the original."""
    from retrofit_control.synthesis.module_controller import check_stabilizable, design_model

    assume(case is not None)
    rng = np.random.default_rng(seed)
    G, E = case.G, case.env
    tG = spread ** rng.uniform(-1, 1, G.n)
    tE = spread ** rng.uniform(-1, 1, E.n_states)
    Gs, Es = _scaled_subsystem(G, tG), _scaled_environment(E, tE)
    a, b = rc.check_admissible(G, E, raise_error=False), rc.check_admissible(Gs, Es, raise_error=False)
    assert a.admissible == b.admissible
    assert b.max_real == pytest.approx(a.max_real, rel=1e-6, abs=1e-8)

    def stabilizable(g, m):
        try:
            check_stabilizable(design_model(g, m))
            return True
        except RetrofitError:
            return False

    assert stabilizable(G, case.model) == stabilizable(Gs, case.model)
    K = rc.retrofit_controller(G, rc.ModuleController(lti=case.khat, method="x"), case.model)
    Ks = rc.retrofit_controller(Gs, rc.ModuleController(lti=case.khat, method="x"), case.model)
    v, vs = rc.evaluate_loop(G, E, K), rc.evaluate_loop(Gs, Es, Ks)
    assert v.stable == vs.stable
    if v.stable:
        assert vs.hinf == pytest.approx(v.hinf, rel=1e-5)


def test_an_environment_rescaled_by_1e150_is_the_same_environment():
    net = rc.paper_network(kc=4.0)
    G, E = net.subsystem, net.environment
    for k in (50, 150):
        Es = rc.Environment(E.A, E.B * 10.0**k, E.C * 10.0**-k, E.D)
        assert rc.check_admissible(G, Es).admissible
        assert rc.evaluate_loop(G, Es, None).hinf == pytest.approx(rc.evaluate_loop(G, E, None).hinf, rel=1e-9)


@pytest.mark.parametrize("spread", [10.0, 50.0, 100.0, 150.0])
def test_a_badly_scaled_subsystem_is_stabilizable_and_designs(spread):
    from retrofit_control.synthesis.module_controller import check_stabilizable, design_model

    net = rc.paper_network(kc=4.0)
    G, E = net.subsystem, net.environment
    t = 10.0 ** np.random.default_rng(0).uniform(-spread, spread, G.n)
    Gs = _scaled_subsystem(G, t)
    check_stabilizable(design_model(Gs, None))  # a stable eigenvalue is never called "not stabilizable"
    assert rc.check_admissible(Gs, E).admissible
    khat = rc.design_hinf(Gs, None)
    perf = rc.evaluate_retrofit(Gs, E, rc.retrofit_controller(Gs, khat))
    assert perf.stable and perf.bounds_hold
