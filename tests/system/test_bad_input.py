"""Bad input raises the specific exception of ``retrofit_control.errors`` with a message saying what to fix."""

import numpy as np
import pytest

from retrofit_control.analysis.closed_loop import closed_loop, interconnection_map
from retrofit_control.analysis.simulation import simulate
from retrofit_control.errors import (
    InadmissibleEnvironmentError,
    NonFiniteError,
    ParameterError,
    RetrofitError,
    ShapeError,
    UnstabilizableError,
)
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.interconnect import check_admissible, plus_subsystem, preexisting_system
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    module_controller_from_matrices,
)
from retrofit_control.synthesis.retrofit import extended_rectifier, retrofit_controller, simple_controller

OK = {
    "A": -np.eye(3),
    "B": np.ones((3, 1)),
    "L": np.ones((3, 1)),
    "W": np.ones((3, 1)),
    "Gamma": np.ones((1, 3)),
    "S": np.ones((1, 3)),
    "C": np.ones((2, 3)),
}


def _sub(**changes):
    return Subsystem(**{**OK, **changes})


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"B": np.ones((2, 1))}, ["matrix B", "(2, 1)", "n = 3 rows"]),
        ({"L": np.ones((4, 2))}, ["matrix L", "n = 3 rows"]),
        ({"W": np.ones((1, 3))}, ["matrix W", "n = 3 rows"]),
        ({"Gamma": np.ones((3, 1))}, ["matrix Gamma", "transpose"]),
        ({"S": np.ones((1, 2))}, ["matrix S", "n = 3 columns"]),
        ({"C": np.ones((3, 2))}, ["matrix C", "transpose"]),
        ({"A": np.ones((3, 2))}, ["matrix A", "square"]),
        ({"A": np.zeros((0, 0))}, ["matrix A", "non-empty"]),
        ({"A": np.ones((3, 3, 1))}, ["matrix A", "3 dimensions", "2-D"]),
        ({"A": [["a", "b"], ["c", "d"]]}, ["matrix A", "not numeric"]),
        ({"S": np.ones((1, 3)) * 1j}, ["matrix S", "complex", "real"]),
    ],
)
def test_subsystem_wrong_shapes(changes, words):
    with pytest.raises(ShapeError) as info:
        _sub(**changes)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("name", list(OK))
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_subsystem_non_finite(name, bad):
    M = np.array(OK[name], dtype=float)
    M.flat[-1] = bad
    with pytest.raises(NonFiniteError, match=rf"matrix {name} contains NaN or inf .*replace it with finite numbers"):
        _sub(**{name: M})


def test_named_subsystem_in_message():
    with pytest.raises(ShapeError, match="^plant 7: matrix B"):
        Subsystem(**{**OK, "B": np.ones((2, 1))}, name="plant 7")


def test_environment_wrong_shapes_and_values():
    with pytest.raises(ShapeError, match=r"matrix B has shape \(3, 1\), expected \(2, 1\).*rows of A"):
        Environment(-np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(ShapeError, match=r"matrix C has shape \(1, 3\), expected \(1, 2\)"):
        Environment(-np.eye(2), np.ones((2, 1)), np.ones((1, 3)), np.zeros((1, 1)))
    with pytest.raises(ShapeError, match="matrix A .*square"):
        Environment(np.ones((2, 3)), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    with pytest.raises(NonFiniteError, match="matrix D contains NaN"):
        Environment.static(np.array([[np.nan]]))
    with pytest.raises(NonFiniteError, match="matrix A contains NaN or inf"):
        Environment(np.array([[np.inf]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
    G = _sub()
    wrong = Environment.static(np.ones((2, 1)), name="my model")
    for call in (check_admissible, preexisting_system, plus_subsystem, extended_rectifier):
        with pytest.raises(ShapeError, match=r"my model: maps 1 w signals to 2 v signals.*D must have shape \(1, 1\)"):
            call(G, wrong)


def test_lti_wrong_shapes():
    with pytest.raises(ShapeError, match=r"matrix B has shape \(2, 1\), expected \(1, 1\)"):
        LTI([[-1.0]], np.ones((2, 1)), [[1.0]], [[0.0]])
    with pytest.raises(NonFiniteError):
        LTI([[-1.0]], [[1.0]], [[np.nan]], [[0.0]])
    with pytest.raises(ShapeError, match="names given"):
        LTI([[-1.0]], [[1.0]], [[1.0]], [[0.0]], inputs=("a", "b"))


def test_inadmissible_environment():
    G = _sub()
    with pytest.raises(InadmissibleEnvironmentError) as info:
        check_admissible(G, Environment.static(np.array([[5.0]]), name="wrong-sign environment"))
    msg = str(info.value)
    assert "wrong-sign environment makes the pre-existing network unstable" in msg
    assert "14" in msg and "Definition 2.1" in msg and "sign convention" in msg
    res = check_admissible(G, Environment.static(np.array([[5.0]])), raise_error=False)
    assert not res.admissible and res.max_real == pytest.approx(14.0)
    # the paper network with the environment's sign flipped
    net = paper_network(1.0)
    E = net.environment
    with pytest.raises(InadmissibleEnvironmentError, match="Re λ ≥ 0"):
        check_admissible(net.subsystem, Environment(E.A, E.B, -E.C, -E.D))
    assert issubclass(InadmissibleEnvironmentError, RetrofitError)


def test_unstabilizable_plus():
    # unstable mode that u cannot reach
    Gu = _sub(A=np.diag([1.0, -1.0, -1.0]), B=np.array([[0.0], [1.0], [1.0]]))
    for design in (design_hinf, design_h2):
        with pytest.raises(UnstabilizableError, match=r"eigenvalue \(1\+0j\) that u cannot reach.*stabilizable"):
            design(Gu, None)
    # unstable mode that (y, w) cannot see
    Gd = _sub(A=np.diag([1.0, -1.0, -1.0]), C=np.array([[0.0, 1.0, 1.0]]), Gamma=np.array([[0.0, 1.0, 0.0]]))
    with pytest.raises(UnstabilizableError, match=r"that \(y, w\) cannot see.*measure that mode"):
        design_hinf(Gd, None)
    # G itself is fine, but the approximate model makes G⁺ unstabilizable: an unstable model mode that
    # neither u reaches nor (y, w) sees (Ḡ_apx's state is driven by w and drives v through C_a = 0).
    G = _sub()
    M = Environment(np.array([[2.0]]), np.zeros((1, 1)), np.zeros((1, 1)), np.zeros((1, 1)), name="bad model")
    with pytest.raises(UnstabilizableError, match="choose another approximate environment model"):
        design_hinf(G, M)


@pytest.mark.parametrize("alpha", [0, -1.0, np.nan, np.inf, True, "0.2"])
def test_alpha_must_be_positive(alpha):
    G = _sub()
    for design in (design_hinf, design_h2):
        with pytest.raises(ParameterError, match="alpha must be a positive finite number"):
            design(G, None, alpha=alpha)


@pytest.mark.parametrize("field", ["eps_n", "eps_x"])
@pytest.mark.parametrize("value", [0.0, -1e-3, np.nan])
def test_regularization_must_be_positive(field, value):
    with pytest.raises(ParameterError, match=f"regularization {field} must be a positive finite number"):
        Regularization(**{field: value})


def test_module_controller_of_wrong_size():
    G = _sub()  # dim y = 2, dim w = 1, dim u = 1
    with pytest.raises(ShapeError, match=r"must map \(ŷ, ŵ\) of size 2 \+ 1 = 3 to u of size 1"):
        module_controller_from_matrices(G, np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2)))
    with pytest.raises(ShapeError, match=r"to u of size 1"):
        module_controller_from_matrices(G, np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((2, 0)), np.zeros((2, 3)))
    bad = ModuleController(lti=LTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2))), method="x")
    for build in (retrofit_controller, simple_controller):
        with pytest.raises(ShapeError, match=r"must map \(ŷ, ŵ\) of size 2 \+ 1 = 3 to u of size 1.*D must be 1 × 3"):
            build(G, bad)
    E = Environment.static(np.zeros((1, 1)))
    for call in (lambda K: closed_loop(G, E, K), lambda K: simulate(G, E, K, np.linspace(0, 1, 5))):
        with pytest.raises(ShapeError, match=r"must map \(y, w, v\) of size 2 \+ 1 \+ 1 = 4 to u of size 1"):
            call(bad.lti)
    with pytest.raises(ShapeError, match=r"matrix B has shape \(2, 1\), expected \(1, 3\)"):
        module_controller_from_matrices(G, [[-1.0]], np.zeros((2, 1)), [[1.0]], np.zeros((1, 3)))
    with pytest.raises(NonFiniteError):
        module_controller_from_matrices(G, [[np.nan]], np.zeros((1, 3)), [[1.0]], np.zeros((1, 3)))


def test_simulate_bad_arguments():
    G = _sub()
    E = Environment(-np.eye(2), np.ones((2, 1)), np.ones((1, 2)), np.zeros((1, 1)))
    K = retrofit_controller(
        G, ModuleController(lti=LTI(np.zeros((0, 0)), np.zeros((0, 3)), np.zeros((1, 0)), np.zeros((1, 3))), method="x")
    )
    t = np.linspace(0, 1, 11)
    with pytest.raises(ShapeError, match=r"x0 .*\(x, x_e\).*3 \+ 2 = 5, got 3"):
        simulate(G, E, K, t, x0=np.ones(3))
    with pytest.raises(ShapeError, match="x0 must be a finite"):
        simulate(G, E, K, t, x0=np.array([np.nan, 0, 0, 0, 0]))
    with pytest.raises(ShapeError, match=r"d must be finite disturbance samples of shape \(len\(t\), dim d\) = \(11, 1\)"):
        simulate(G, E, K, t, d=np.ones((5, 1)))
    with pytest.raises(ShapeError, match=r"impulse must be a disturbance channel index in 0\.\.0"):
        simulate(G, E, K, t, impulse=1)
    for bad_t in (np.array([0.0]), np.array([0.0, 1.0, 3.0]), np.array([1.0, 0.0, -1.0])):
        with pytest.raises(ShapeError, match="uniform time grid"):
            simulate(G, E, K, bad_t)
    # a 1-D d is accepted for a single disturbance channel
    assert simulate(G, E, K, t, d=np.ones(11)).z.shape == (11, 1)


def test_other_bad_calls():
    G = _sub()
    with pytest.raises(ShapeError, match="unknown block G_qv; outputs are w, z, y and inputs are v, d, u"):
        G.transfer("q", "v")
    import control

    with pytest.raises(ShapeError, match="nonzero D"):
        Subsystem.from_statespace(control.ss(-1, 1, 1, 1), inputs={"u": [0]}, outputs={"y": [0]})
    with pytest.raises(ShapeError, match=r"unknown inputs group\(s\) \['x'\]"):
        Subsystem.from_statespace(control.ss(-1, 1, 1, 0), inputs={"x": [0]}, outputs={"y": [0]})
    with pytest.raises(ShapeError, match="inputs index 3 out of range 0..0"):
        Subsystem.from_statespace(control.ss(-1, 1, 1, 0), inputs={"u": [3]}, outputs={"y": [0]})
    with pytest.raises(ShapeError, match="outputs name 'nope' not found"):
        Subsystem.from_statespace(control.ss(-1, 1, 1, 0), inputs={"u": [0]}, outputs={"y": ["nope"]})
    with pytest.raises(ShapeError, match="continuous-time"):
        LTI.from_statespace(control.ss(0.5, 1, 1, 0, 0.1))
    with pytest.raises(ShapeError, match="must map"):
        interconnection_map(G, LTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2))))
