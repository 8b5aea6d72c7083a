"""Signals are matched by name where both sides carry names (issue 23, class 4).

An environment whose channels carry G's w/v names in another order gave a different ‖T_zd‖∞ (2.646 instead
of 2.553), a controller whose outputs carry G's u names in another order turned a stable loop unstable, and
``retrofit check`` passed a controller file whose ``inputs`` were reversed or too short, while
``interconnect_controller`` connects by name.  One matcher (``model.signals.match_signals``) now serves
``as_environment`` / ``as_controller`` (reorder), the port checks (refuse another order where nothing
reordered) and the controller-file reader; unnamed systems and default names stay positional.
"""

from __future__ import annotations

import dataclasses

import control as ct
import numpy as np
import pytest

import retrofit_control as rc
from case_files import small_case
from retrofit_control import cli
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.pycontrol import interconnect_controller
from retrofit_control.errors import ShapeError
from retrofit_control.files.case import load_case
from retrofit_control.files.matrices import controller_arrays, mat_bytes, npz_bytes, read_controller
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import as_controller, as_environment
from retrofit_control.model.signals import default_names, match_signals
from retrofit_control.model.systems import Environment
from retrofit_control.workflows.design import design_case

W, V, U = ["th1", "th5", "th6"], ["f1", "f5", "f6"], ["u2", "u3", "u4"]
Y = ["th2", "th3", "th4", "om2", "om3", "om4"]


@pytest.fixture(scope="module")
def named():
    net = rc.paper_network()
    G = dataclasses.replace(net.subsystem, labels={"w": W, "v": V, "u": U, "y": Y})
    E = Environment(net.environment.A, net.environment.B, net.environment.C, net.environment.D, labels=(W, V))
    khat = rc.design_hinf(G, None, alpha=0.2)
    return G, E, rc.retrofit_controller(G, khat), rc.simple_controller(G, khat)


def _permuted_env(E, pw, pv, names_w=W, names_v=V):
    """The same environment with its channels in the orders pw (inputs) and pv (outputs), names kept with them."""
    return ct.ss(E.A, E.B[:, pw], E.C[pv], E.D[np.ix_(pv, pw)], inputs=[names_w[i] for i in pw],
                 outputs=[names_v[i] for i in pv])


def _permuted_controller(K, pi, po):
    L = K.lti if hasattr(K, "lti") else K
    return LTI(L.A, L.B[:, pi], L.C[po], L.D[np.ix_(po, pi)], inputs=[L.inputs[i] for i in pi],
               outputs=[L.outputs[i] for i in po])


def test_environment_channels_in_another_order_give_the_same_numbers(named):
    G, E, K, S = named
    E2 = _permuted_env(E, [2, 0, 1], [1, 2, 0])
    ref = rc.evaluate_loop(G, E)
    got = rc.evaluate_loop(G, E2)
    assert got.hinf == pytest.approx(ref.hinf, rel=1e-9) and got.verdict.status == ref.verdict.status
    assert rc.evaluate_retrofit(G, E2, K).hinf == pytest.approx(rc.evaluate_retrofit(G, E, K).hinf, rel=1e-9)
    assert rc.evaluate_loop(G, E2, S).hinf == pytest.approx(rc.evaluate_loop(G, E, S).hinf, rel=1e-9)
    assert rc.check_admissible(G, E2).admissible
    np.testing.assert_array_equal(closed_loop(G, E2, K).A, closed_loop(G, E, K).A)
    M = as_environment(E2, subsystem=G)
    assert M.labels == (tuple(W), tuple(V))
    np.testing.assert_array_equal(M.D, E.D)


def test_controller_signals_in_another_order_keep_the_loop(named):
    G, E, K, S = named
    n_in = K.lti.n_inputs
    pi, po = list(range(n_in))[::-1], [2, 0, 1]
    for ctrl in (K, S):
        ref = rc.evaluate_loop(G, E, ctrl.lti)
        for perm in (_permuted_controller(ctrl, list(range(n_in)), po), _permuted_controller(ctrl, pi, po)):
            got = rc.evaluate_loop(G, E, perm)
            assert got.verdict.status == ref.verdict.status
            assert got.hinf == pytest.approx(ref.hinf, rel=1e-9)
            np.testing.assert_array_equal(as_controller(perm, subsystem=G).D, ctrl.lti.D)
            # as a python-control system too, and interconnect_controller (by name) agrees
            ss = perm.to_statespace()
            assert rc.evaluate_loop(G, E, ss).hinf == pytest.approx(ref.hinf, rel=1e-9)
    assert rc.evaluate_loop(G, E, K.lti).verdict.status == "stable"


def test_interconnect_controller_and_closed_loop_agree(named):
    G, E, K, _ = named
    d = G.dims
    ne = E.n_states
    A = np.block([[G.A + G.L @ E.D @ G.Gamma, G.L @ E.C], [E.B @ G.Gamma, E.A]])
    B = np.vstack([np.hstack([G.W, G.B]), np.zeros((ne, d.d + d.u))])
    C = np.vstack([np.hstack([G.C, np.zeros((d.y, ne))]), np.hstack([G.Gamma, np.zeros((d.w, ne))]),
                   np.hstack([E.D @ G.Gamma, E.C]), np.hstack([G.S, np.zeros((d.z, ne))])])
    plant = ct.ss(A, B, C, 0, inputs=[*G.labels["d"], *U], outputs=[*Y, *W, *V, *G.labels["z"]])
    perm = _permuted_controller(K, list(range(K.lti.n_inputs))[::-1], [1, 2, 0])
    loop = interconnect_controller(plant, perm.to_statespace(), inputs=list(G.labels["d"]))
    mine = closed_loop(G, E, perm)
    def spectrum(M):
        lam = np.linalg.eigvals(M)
        return lam[np.lexsort((np.round(lam.imag, 6), np.round(lam.real, 6)))]

    np.testing.assert_allclose(spectrum(loop.A), spectrum(mine.A), rtol=1e-7, atol=1e-8)


def test_names_that_differ_are_refused_naming_the_signals(named):
    G, E, K, _ = named
    bad = ct.ss(E.A, E.B, E.C, E.D, inputs=["th1", "th5", "thX"], outputs=V)
    with pytest.raises(ShapeError, match=r"thX.*th6|missing \['th6'\]"):
        rc.evaluate_loop(G, bad)
    L = K.lti
    wrong = LTI(L.A, L.B, L.C, L.D, inputs=L.inputs, outputs=("u2", "u3", "u9"))
    with pytest.raises(ShapeError, match=r"unknown \['u9'\]"):
        rc.evaluate_loop(G, E, wrong)
    # where nothing reorders (the design path), another order is refused, not used silently
    E_perm = as_environment(_permuted_env(E, [1, 0, 2], [0, 1, 2]))
    with pytest.raises(ShapeError, match="another order"):
        G.check_environment(E_perm)
    with pytest.raises(ShapeError, match="another order"):
        rc.design_hinf(G, E_perm, alpha=0.2)
    with pytest.raises(ShapeError, match="another order"):
        G.check_controller(_permuted_controller(K, list(range(L.n_inputs)), [1, 0, 2]))


def test_unnamed_and_default_names_stay_positional(named):
    G, E, K, _ = named
    ref = rc.evaluate_loop(G, E).hinf
    plain = ct.ss(E.A, E.B, E.C, E.D)  # python-control's u[i], y[i]
    assert rc.evaluate_loop(G, plain).hinf == pytest.approx(ref, rel=1e-12)
    assert rc.evaluate_loop(G, LTI(E.A, E.B, E.C, E.D)).hinf == pytest.approx(ref, rel=1e-12)
    # G without names: an environment with names of its own connects by position
    G0 = dataclasses.replace(G, labels=None)
    E_named = ct.ss(E.A, E.B, E.C, E.D, inputs=["a", "b", "c"], outputs=["p", "q", "r"])
    assert rc.evaluate_loop(G0, E_named).hinf == pytest.approx(ref, rel=1e-12)
    # ... unless its names are exactly G's default names in another order
    E_def = _permuted_env(E, [2, 1, 0], [0, 1, 2], names_w=["w[0]", "w[1]", "w[2]"], names_v=["v[0]", "v[1]", "v[2]"])
    assert rc.evaluate_loop(G0, E_def).hinf == pytest.approx(ref, rel=1e-9)
    assert default_names(["y[0]", "y[1]", "w[0]", "v[0]", "v[1]"]) and not default_names(["y[1]", "y[0]"])
    assert match_signals(["u[0]", "u[1]"], ["a", "b"], what="inputs", owner="K", target="t") is None
    assert match_signals(["b", "a"], ["a", "b"], what="inputs", owner="K", target="t") == (1, 0)


def _controller_file(tmp_path, name, arrays, suffix=".npz"):
    p = tmp_path / f"{name}{suffix}"
    p.write_bytes(npz_bytes(arrays) if suffix == ".npz" else mat_bytes(arrays))
    return p


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_controller_file_inputs_are_matched_by_name(named, tmp_path, suffix):
    G, _, K, _ = named
    arrays = controller_arrays(K)
    rev = dict(arrays, B=arrays["B"][:, ::-1], D=arrays["D"][:, ::-1], inputs=arrays["inputs"][::-1])
    back = read_controller(_controller_file(tmp_path, "rev", rev, suffix), G)
    np.testing.assert_array_equal(back.B, K.lti.B)
    np.testing.assert_array_equal(back.D, K.lti.D)
    assert back.inputs == G.names("y", "w", "v")
    # names reversed over the same matrices: honoured (the columns are reordered), not ignored
    swapped = read_controller(_controller_file(tmp_path, "swapped", dict(arrays, inputs=arrays["inputs"][::-1]), suffix), G)
    np.testing.assert_array_equal(swapped.D, K.lti.D[:, ::-1])
    short = _controller_file(tmp_path, "short", dict(arrays, inputs=arrays["inputs"][:3]), suffix)
    with pytest.raises(ShapeError, match=r"short.*inputs array names 3 signals.*12 inputs"):
        read_controller(short, G)
    unknown = _controller_file(tmp_path, "unknown", dict(arrays, outputs=np.array(["u2", "u3", "zz"])), suffix)
    with pytest.raises(ShapeError, match=r"unknown \['zz'\]"):
        read_controller(unknown, G)


def test_check_refuses_a_controller_file_with_too_few_input_names(tmp_path, capsys):
    case_file = small_case(tmp_path, 'kind = "static"', 'method = "hinf"\nalpha = 0.2')
    case = load_case(case_file)
    K = design_case(case).controller
    arrays = controller_arrays(K)
    good = _controller_file(tmp_path, "good", dict(arrays, B=arrays["B"][:, ::-1], D=arrays["D"][:, ::-1],
                                                   inputs=arrays["inputs"][::-1]))
    short = _controller_file(tmp_path, "short", dict(arrays, inputs=arrays["inputs"][:1]))
    base = ["check", str(case_file), "--environments", "2", "--seed", "1", "--controller"]
    capsys.readouterr()
    assert cli.main([*base, str(good)]) == 0
    capsys.readouterr()
    assert cli.main([*base, str(short)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "short.npz" in err[0] and "inputs array names 1 signals" in err[0], err
