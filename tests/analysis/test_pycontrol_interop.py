"""What users get back works in python-control: labelled StateSpace objects for ct.bode, ct.forced_response
and ct.interconnect; the sign u = +K(y, w, v); the loop of interconnect_controller equals closed_loop."""

from __future__ import annotations

import copy
import pickle

import control as ct
import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import retrofit_control as rc  # noqa: E402
from chain_network import environment_ss, network_ss, subsystem  # noqa: E402
from retrofit_control.analysis.pycontrol import interconnect_controller  # noqa: E402
from retrofit_control.errors import ShapeError, SystemTypeError  # noqa: E402
from retrofit_control.linalg.stability import spectral_abscissa  # noqa: E402

OMEGA = np.array([0.0, 0.05, 0.3, 1.0, 2.7, 10.0])


@pytest.fixture(scope="module")
def design():
    G, E_ss = subsystem(), environment_ss()
    model = rc.balanced_truncation(E_ss, 2).model
    khat = rc.design_hinf(G, model)
    return G, E_ss, khat, rc.retrofit_controller(G, khat, model), rc.simple_controller(G, khat)


def _response(sys, omega=OMEGA):
    return np.moveaxis(np.asarray(sys(1j * omega, squeeze=False)), -1, 0)


def test_controllers_are_labelled_statespace(design):
    G, _, khat, K, S = design
    assert isinstance(K, ct.StateSpace) and isinstance(S, ct.StateSpace) and isinstance(khat, ct.StateSpace)
    assert list(K.input_labels) == ["th1", "th2", "w", "v"] and list(K.output_labels) == ["u1", "u2"]
    assert list(S.input_labels) == ["th1", "th2", "w", "v"]
    assert list(khat.input_labels) == ["th1_hat", "th2_hat", "w_hat"] and list(khat.output_labels) == ["u1", "u2"]
    assert K.feedback_sign == 1 and K.nstates == K.n_states == K.lti.n_states
    for k in (K, S, khat):
        plain = k.to_statespace()
        assert type(plain) is ct.StateSpace and list(plain.input_labels) == list(k.input_labels)
        np.testing.assert_array_equal(plain.A, k.A)
        back = pickle.loads(pickle.dumps(k))
        assert type(back) is type(k) and list(back.input_labels) == list(k.input_labels)
        np.testing.assert_array_equal(back.D, k.D)
        np.testing.assert_array_equal(copy.deepcopy(k).B, k.B)
    assert pickle.loads(pickle.dumps(K)).module_controller.gamma == khat.gamma


def test_bode_and_forced_response_on_what_users_hold(design):
    G, E_ss, khat, K, S = design
    loop = rc.closed_loop(G, E_ss, K).to_statespace()
    assert list(loop.input_labels) == ["d"] and list(loop.output_labels) == ["om0", "om1", "om2", "u1", "u2"]
    for sys in (K, S, khat, G.to_statespace(), loop):
        resp = ct.frequency_response(sys, OMEGA)  # what ct.bode computes
        np.testing.assert_allclose(np.moveaxis(np.asarray(resp.complex), -1, 0), _response(sys), rtol=1e-12)
    lines = ct.bode(K, OMEGA)  # the plot python-control users call on the controller they hold
    assert lines.axes.shape == (2 * K.noutputs, K.ninputs)  # magnitude and phase per output, one column per input
    plt.close("all")
    t = np.linspace(0.0, 5.0, 51)
    u = np.vstack([np.sin(t)] * K.ninputs)
    out = ct.forced_response(K, t, u)
    assert out.outputs.shape == (2, t.size) and list(out.output_labels) == ["u1", "u2"]
    ref = ct.forced_response(K.to_statespace(), t, u)
    np.testing.assert_allclose(out.outputs, ref.outputs, rtol=1e-12, atol=1e-12)
    # the closed loop's impulse response equals the library's own simulation
    sim = rc.simulate(G, E_ss, K, t, impulse=0)
    imp = ct.impulse_response(loop, t, squeeze=True)
    np.testing.assert_allclose(np.asarray(imp.outputs)[:3].T, sim.z, rtol=1e-6, atol=1e-8)


def test_interconnect_controller_equals_closed_loop(design):
    """The user's python-control network closed with K by name equals the library's loop to 1e-9."""
    G, E_ss, _, K, S = design
    net = network_ss()
    for k in (K, S):
        mine = rc.closed_loop(G, E_ss, k)
        theirs = interconnect_controller(net, k, inputs=["d"], outputs=["om0", "om1", "om2", "u1", "u2"])
        assert list(theirs.output_labels) == list(mine.outputs) and list(theirs.input_labels) == list(mine.inputs)
        for M1, M2 in ((theirs.A, mine.A), (theirs.B, mine.B), (theirs.C, mine.C), (theirs.D, mine.D)):
            np.testing.assert_allclose(M1, M2, rtol=0, atol=1e-9 * max(1.0, np.abs(M2).max()))
        np.testing.assert_allclose(_response(theirs), mine.freqresp(OMEGA), rtol=1e-9, atol=1e-12)
    # the default outputs: every plant output, then u
    full = interconnect_controller(net, K)
    assert list(full.output_labels) == list(net.output_labels) + ["u1", "u2"] and list(full.input_labels) == ["d"]


def test_feedback_sign(design):
    """u = +K(y, w, v): ct.feedback(..., sign=1) is the library's loop; the default sign=-1 is another loop."""
    G, E_ss, _, K, _ = design
    net = network_ss()
    plant = net[["th1", "th2", "w", "v"], ["u1", "u2"]]  # u → (y, w, v)
    positive = ct.feedback(plant, K, sign=1)
    negative = ct.feedback(plant, K)
    mine = rc.closed_loop(G, E_ss, K)
    assert spectral_abscissa(positive.A) == pytest.approx(spectral_abscissa(mine.A), abs=1e-9)
    assert not np.allclose(np.sort_complex(np.linalg.eigvals(negative.A)), np.sort_complex(np.linalg.eigvals(mine.A)))


def test_interconnect_controller_refuses_mismatched_names(design):
    G, E_ss, _, K, _ = design
    net = network_ss()
    renamed = ct.ss(net.A, net.B, net.C, net.D, inputs=list(net.input_labels),
                    outputs=["om0", "om1", "om2", "a", "b", "w", "v"])
    with pytest.raises(ShapeError, match=r"plant: has no outputs named \['th1', 'th2'\]"):
        interconnect_controller(renamed, K)
    with pytest.raises(ShapeError, match=r"no signal named \['nope'\]"):
        interconnect_controller(net, K, outputs=["nope"])
    with pytest.raises(SystemTypeError, match=r"^plant: expected a control.StateSpace"):
        interconnect_controller(ct.tf([1], [1, 1]), K)
    with pytest.raises(SystemTypeError, match=r"^controller: "):
        interconnect_controller(net, "K")
