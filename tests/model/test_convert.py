"""The API boundary (model.convert): python-control systems accepted wherever a system is taken, converted
once; anything else refused with SystemTypeError naming the argument; from_statespace's refusals."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import retrofit_control as rc
from chain_network import G_INPUTS, G_OUTPUTS, environment_ss, subsystem, subsystem_ss
from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop, interconnection_map
from retrofit_control.envmodels.reduction import hankel_singular_values, modeling_error_hinf, static_model
from retrofit_control.errors import ShapeError, SystemTypeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.interconnect import modeling_error, preexisting_system
from retrofit_control.model.systems import Environment, Subsystem


@pytest.fixture(scope="module")
def design():
    G, E_ss = subsystem(), environment_ss()
    model_ss = rc.balanced_truncation(E_ss, 2).model.to_statespace()
    khat = rc.design_hinf(G, model_ss)
    return G, E_ss, model_ss, khat, rc.retrofit_controller(G, khat, model_ss)


def test_statespace_equals_native_everywhere(design):
    """Each entry point gives the same numbers for a control.StateSpace, an LTI and an Environment."""
    G, E_ss, model_ss, khat, K = design
    E, M = Environment.from_statespace(E_ss), Environment.from_statespace(model_ss)
    variants = (E_ss, LTI.from_statespace(E_ss), E)
    assert len({rc.check_admissible(G, e).admissible for e in variants}) == 1
    for e in variants:
        np.testing.assert_array_equal(preexisting_system(G, e).A, preexisting_system(G, E).A)
        assert rc.evaluate_retrofit(G, e, K).hinf == pytest.approx(rc.evaluate_retrofit(G, E, K).hinf, rel=1e-12)
        assert rc.evaluate_loop(G, e, K).hinf == pytest.approx(rc.evaluate_loop(G, E, K).hinf, rel=1e-12)
        np.testing.assert_array_equal(closed_loop(G, e, K).A, closed_loop(G, E, K).A)
        np.testing.assert_array_equal(cascade(G, e, K).zcheck.A, cascade(G, E, K).zcheck.A)
        assert rc.hinf_norm(e) == pytest.approx(rc.hinf_norm(E.as_lti()), rel=1e-12)
        assert modeling_error_hinf(e, model_ss) == pytest.approx(modeling_error_hinf(E, M), rel=1e-12)
        np.testing.assert_allclose(hankel_singular_values(e), hankel_singular_values(E), rtol=1e-12)
        np.testing.assert_array_equal(static_model(e).model.D, E.D)
        np.testing.assert_array_equal(modeling_error(e, model_ss).A, modeling_error(E, M).A)
    # the model argument of design, retrofit_controller and plus_subsystem
    np.testing.assert_array_equal(rc.plus_subsystem(G, model_ss).A, rc.plus_subsystem(G, M).A)
    k2 = rc.design_hinf(G, M)
    assert k2.gamma == pytest.approx(khat.gamma, rel=1e-12)
    assert rc.design_h2(G, model_ss).j_alpha == pytest.approx(rc.design_h2(G, M).j_alpha, rel=1e-12)
    np.testing.assert_array_equal(rc.retrofit_controller(G, khat, M).A, K.A)
    # the controller argument: a package controller, its StateSpace copy, its LTI
    for k in (K, K.to_statespace(), K.lti):
        assert rc.evaluate_loop(G, E_ss, k).hinf == pytest.approx(rc.evaluate_loop(G, E, K).hinf, rel=1e-12)
        np.testing.assert_array_equal(interconnection_map(G, k).A, interconnection_map(G, K).A)
    # a module controller given as a StateSpace gives the same retrofit controller
    K3 = rc.retrofit_controller(G, khat.to_statespace(), model_ss)
    np.testing.assert_array_equal(K3.A, K.A)
    assert K3.module_controller.method == "given"


@pytest.mark.parametrize(
    "call, argument",
    [
        (lambda G, E, K: rc.design_hinf(G, "model"), "model"),
        (lambda G, E, K: rc.design_hinf(subsystem_ss(), None), "subsystem"),
        (lambda G, E, K: rc.retrofit_controller(G, K.module_controller, ct.tf([1], [1, 1])), "model"),
        (lambda G, E, K: rc.retrofit_controller(G, K), "module_controller"),
        (lambda G, E, K: rc.evaluate_retrofit(G, np.eye(1), K), "environment"),
        (lambda G, E, K: rc.evaluate_retrofit(G, E, K.to_statespace()), "controller"),
        (lambda G, E, K: rc.evaluate_loop(G, E, "K"), "controller"),
        (lambda G, E, K: rc.closed_loop(G, K, K), "environment"),
        (lambda G, E, K: rc.cascade(G, E, K.lti), "controller"),
        (lambda G, E, K: rc.check_admissible(G, None), "environment"),
        (lambda G, E, K: rc.preexisting_system(E, E), "subsystem"),
        (lambda G, E, K: rc.plus_subsystem(G, [[1.0]]), "model"),
        (lambda G, E, K: rc.balanced_truncation(ct.tf([1], [1, 1]), 1), "environment"),
        (lambda G, E, K: rc.hinf_norm("sys"), "system"),
        (lambda G, E, K: rc.simulate(G, E, 3, np.linspace(0, 1, 5)), "controller"),
    ],
)
def test_wrong_types_are_refused_with_the_argument_named(design, call, argument):
    G, E_ss, _, _, K = design
    with pytest.raises(SystemTypeError, match=rf"^{argument}: ") as info:
        call(G, E_ss, K)
    assert isinstance(info.value, TypeError)  # also a TypeError, as Python code expects


def test_refusal_messages_point_to_the_fix(design):
    G, E_ss, _, _, K = design
    with pytest.raises(SystemTypeError, match=r"Subsystem\.from_statespace\(sys, inputs="):
        as_subsystem(subsystem_ss())
    with pytest.raises(SystemTypeError, match=r"control\.ss\(\.\.\.\)"):
        as_environment(ct.tf([1], [1, 1]))
    with pytest.raises(SystemTypeError, match=r"pass its model: ReducedModel\.model"):
        as_environment(rc.balanced_truncation(E_ss, 2))
    with pytest.raises(SystemTypeError, match=r"pass its subsystem: OscillatorNetwork\.subsystem"):
        as_subsystem(rc.paper_network(1.0))
    with pytest.raises(SystemTypeError, match=r"a controller; expected the environment"):
        as_environment(K)
    with pytest.raises(SystemTypeError, match=r"use evaluate_loop or closed_loop"):
        rc.evaluate_retrofit(G, E_ss, rc.simple_controller(G, K.module_controller))
    with pytest.raises(ShapeError, match=r"continuous-time"):
        as_controller(ct.ss(0.5, 1, 1, 0, 0.1), argument="K")
    assert as_environment(None, allow_none=True) is None and as_controller(None) is None


def test_from_statespace_keeps_names_and_refuses_bad_splits():
    G = subsystem()
    assert G.labels["u"] == ("u1", "u2") and G.labels["y"] == ("th1", "th2") and G.labels["v"] == ("v",)
    ss = G.to_statespace()
    assert list(ss.input_labels) == ["v", "d", "u1", "u2"]
    assert list(ss.output_labels) == ["w", "om0", "om1", "om2", "th1", "th2"]
    sys = subsystem_ss()
    cases = [
        ({**G_INPUTS, "v": []}, G_OUTPUTS, r"inputs group\(s\) \['v'\] are missing or empty"),
        ({"d": ["d"], "u": ["u1", "u2", "v"]}, G_OUTPUTS, r"inputs group\(s\) \['v'\] are missing or empty"),
        (G_INPUTS, {**G_OUTPUTS, "w": []}, r"outputs group\(s\) \['w'\] are missing or empty"),
        ({**G_INPUTS, "u": []}, G_OUTPUTS, r"\['u'\] are missing or empty"),
        ({**G_INPUTS, "d": ["d", "u1"]}, G_OUTPUTS, r"inputs signal 'u1' \(index 2\) is in groups 'd' and 'u'"),
        ({**G_INPUTS, "u": ["u1", "u1", "u2"]}, G_OUTPUTS, r"inputs signal 'u1' \(index 2\) is in group 'u' twice"),
        ({**G_INPUTS, "d": []}, G_OUTPUTS, r"inputs \['d'\] are in no group"),
        (G_INPUTS, {**G_OUTPUTS, "z": ["om0"]}, r"outputs \['om1', 'om2'\] are in no group"),
    ]
    for inputs, outputs, message in cases:
        with pytest.raises(ShapeError, match=message):
            Subsystem.from_statespace(sys, inputs=inputs, outputs=outputs)


def test_labels_are_checked():
    G = subsystem()
    mats = {k: getattr(G, k) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}
    with pytest.raises(ShapeError, match=r"labels\['u'\] must be 2 non-empty names"):
        Subsystem(**mats, labels={"u": ["only one"]})
    with pytest.raises(ShapeError, match=r"input name\(s\) \['x'\] used twice"):
        Subsystem(**mats, labels={"u": ["x", "x"]})
    with pytest.raises(ShapeError, match=r"unknown group\(s\) \['q'\]"):
        Subsystem(**mats, labels={"q": ["a"]})
    assert Subsystem(**mats).labels["u"] == ("u[0]", "u[1]")  # defaults
