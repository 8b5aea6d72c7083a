"""Data model (eq. prefed, timesys, timepre): Subsystem, Environment, pre-existing system, admissibility."""

import control
import numpy as np
import pytest

from retrofit_control.linalg.lti import LTI, series
from retrofit_control.model.interconnect import (
    check_admissible,
    loop_matrices,
    modeling_error,
    plus_subsystem,
    preexisting_system,
)
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Dims, Environment, Subsystem
from retrofit_control.synthesis.retrofit import retrofit_controller
from strategies import fr_blocks, fr_env


def _random_subsystem(seed=0, n=4, nu=2, nv=2, nd=1, nw=2, nz=1, ny=3):
    rng = np.random.default_rng(seed)
    r = rng.standard_normal
    return Subsystem(r((n, n)), r((n, nu)), r((n, nv)), r((n, nd)), r((nw, n)), r((nz, n)), r((ny, n)), name="G")


def test_subsystem_dims_and_blocks():
    G = _random_subsystem()
    assert G.n == 4
    assert G.dims == Dims(x=4, u=2, v=2, d=1, w=2, z=1, y=3)
    lti = G.as_lti()
    assert lti.inputs == ("v[0]", "v[1]", "d[0]", "u[0]", "u[1]")
    assert lti.outputs == ("w[0]", "w[1]", "z[0]", "y[0]", "y[1]", "y[2]")
    ref = fr_blocks(G, 0.7)
    for a in "wzy":
        for b in "vdu":
            np.testing.assert_allclose(G.transfer(a, b).freqresp(0.7), ref[a + b], rtol=1e-12, atol=1e-14)
    ss = G.to_statespace()
    assert list(ss.input_labels) == list(lti.inputs) and list(ss.output_labels) == list(lti.outputs)


def test_from_statespace_by_names_round_trip():
    G = _random_subsystem(1)
    ss = G.to_statespace()
    d = G.dims
    names_in = {k: [f"{k}[{i}]" for i in range(getattr(d, k))] for k in ("v", "d", "u")}
    names_out = {k: [f"{k}[{i}]" for i in range(getattr(d, k))] for k in ("w", "z", "y")}
    G2 = Subsystem.from_statespace(ss, inputs=names_in, outputs=names_out, name="again")
    for k in ("A", "B", "L", "W", "Gamma", "S", "C"):
        np.testing.assert_array_equal(getattr(G2, k), getattr(G, k))
    assert G2.name == "again"


def test_from_statespace_by_indices_with_permuted_and_custom_labels():
    """Signals in an arbitrary order, with the user's own names, split by index or by name."""
    rng = np.random.default_rng(2)
    n = 3
    A, Bm, Cm = rng.standard_normal((n, n)), rng.standard_normal((n, 4)), rng.standard_normal((4, n))
    ss = control.ss(A, Bm, Cm, np.zeros((4, 4)), inputs=["force", "dist", "tie", "ctrl"],
                    outputs=["angle", "speed", "tieout", "perf"])
    G = Subsystem.from_statespace(ss, inputs={"u": [3, 0], "d": [1], "v": [2]}, outputs={"y": [0, 1], "w": [2], "z": [3]})
    np.testing.assert_array_equal(G.B, Bm[:, [3, 0]])
    np.testing.assert_array_equal(G.W, Bm[:, [1]])
    np.testing.assert_array_equal(G.L, Bm[:, [2]])
    np.testing.assert_array_equal(G.C, Cm[[0, 1]])
    np.testing.assert_array_equal(G.Gamma, Cm[[2]])
    np.testing.assert_array_equal(G.S, Cm[[3]])
    Gn = Subsystem.from_statespace(
        ss, inputs={"u": ["ctrl", "force"], "d": ["dist"], "v": ["tie"]},
        outputs={"y": ["angle", "speed"], "w": ["tieout"], "z": ["perf"]},
    )
    for k in ("A", "B", "L", "W", "Gamma", "S", "C"):
        np.testing.assert_array_equal(getattr(Gn, k), getattr(G, k))
    # a missing group is empty (no disturbance, no measurement): still a valid subsystem
    G0 = Subsystem.from_statespace(ss, inputs={"u": [0], "v": [2]}, outputs={"w": [2], "z": [3]})
    assert G0.dims.d == 0 and G0.dims.y == 0 and G0.W.shape == (n, 0) and G0.C.shape == (0, n)
    # the round trip through as_lti keeps G0's (empty) blocks
    assert G0.as_lti().n_inputs == 2 and G0.as_lti().n_outputs == 2


def test_subsystem_accepts_lists_and_vectors():
    G = Subsystem(A=[[-1.0, 0.0], [0.0, -2.0]], B=[1.0, 0.0], L=[[0.0], [1.0]], W=[[1.0], [1.0]],
                  Gamma=[[0.0, 1.0]], S=[1.0, 1.0], C=np.array([1.0, 0.0]))
    assert G.B.shape == (2, 1) and G.B.dtype == float  # a 1-D input matrix is one input (a column)
    assert G.S.shape == (1, 2) and G.C.shape == (1, 2)  # a 1-D output matrix is one output (a row)
    assert isinstance(G.A, np.ndarray)


def test_environment_static_and_dynamic():
    D = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    E = Environment.static(D, name="gain")
    assert E.is_static and E.n_states == 0 and (E.n_v, E.n_w) == (3, 2)
    assert E.A.shape == (0, 0) and E.B.shape == (0, 2) and E.C.shape == (3, 0)
    np.testing.assert_array_equal(E.as_lti().freqresp(3.0), D)
    assert E.as_lti().inputs == ("w[0]", "w[1]") and E.as_lti().outputs == ("v[0]", "v[1]", "v[2]")
    Z = Environment.zero(2, 3)
    assert Z.is_static and not np.any(Z.D) and Z.D.shape == (2, 3)
    dyn = Environment([[-1.0]], [[2.0]], [[3.0]], [[0.5]])
    assert not dyn.is_static
    assert dyn.as_lti().freqresp(0.0)[0, 0] == pytest.approx(6.5)
    back = Environment.from_statespace(dyn.to_statespace())
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(back, k), getattr(dyn, k))
    # unstable models are allowed (Theorem 3.3 does not need a stable Ḡ_apx)
    assert Environment([[3.0]], [[1.0]], [[1.0]], [[0.0]]).n_states == 1


def test_preexisting_system_against_hand_built():
    G = _random_subsystem(3, n=3, nu=1, nv=1, nd=2, nw=1, nz=2, ny=1)
    rng = np.random.default_rng(4)
    E = Environment(-2 * np.eye(2) + 0.1 * rng.standard_normal((2, 2)), rng.standard_normal((2, 1)),
                    rng.standard_normal((1, 2)), rng.standard_normal((1, 1)))
    pre = preexisting_system(G, E)
    A = np.zeros((5, 5))
    A[:3, :3] = G.A + G.L @ E.D @ G.Gamma
    A[:3, 3:] = G.L @ E.C
    A[3:, :3] = E.B @ G.Gamma
    A[3:, 3:] = E.A
    np.testing.assert_allclose(pre.A, A, atol=1e-14)
    np.testing.assert_allclose(loop_matrices(G, E), A, atol=1e-14)
    B = np.zeros((5, 3))
    B[:3, :2], B[:3, 2:] = G.W, G.B
    Cm = np.zeros((3, 5))
    Cm[:2, :3], Cm[2:, :3] = G.S, G.C
    np.testing.assert_array_equal(pre.B, B)
    np.testing.assert_array_equal(pre.C, Cm)
    assert pre.inputs == ("d[0]", "d[1]", "u[0]") and pre.outputs == ("z[0]", "z[1]", "y[0]")
    # frequency domain: G_(z,y)(d,u) + G_(z,y)v (I − Ḡ G_wv)⁻¹ Ḡ G_w(d,u)
    w = 0.9
    g = fr_blocks(G, w)
    Eb = fr_env(E, w)
    Gzy_v = np.vstack([g["zv"], g["yv"]])
    Gw_du = np.hstack([g["wd"], g["wu"]])
    ref = np.block([[g["zd"], g["zu"]], [g["yd"], g["yu"]]]) + Gzy_v @ np.linalg.solve(np.eye(1) - Eb @ g["wv"], Eb @ Gw_du)
    np.testing.assert_allclose(pre.freqresp(w), ref, rtol=1e-10, atol=1e-12)
    # static environment: eq. (timepre) exactly, A + L Ḡ Γ
    S = Environment.static([[0.7]])
    np.testing.assert_allclose(preexisting_system(G, S).A, G.A + 0.7 * G.L @ G.Gamma, atol=1e-14)


def test_check_admissible_reports_the_one_marginal_mode_of_the_paper_network():
    net = paper_network(4.0)
    adm = check_admissible(net.subsystem, net.environment)
    assert adm.admissible
    assert adm.marginal.size == 1 and abs(adm.marginal[0]) < 1e-9
    assert adm.max_real < 0
    assert "1 marginal mode(s)" in adm.message and "unobservable from z" in adm.message
    # the common angle: the pre-existing system has exactly one (numerically) zero eigenvalue
    eig = np.linalg.eigvals(loop_matrices(net.subsystem, net.environment))
    assert np.sum(np.abs(eig) < 1e-9) == 1
    assert adm.max_real == pytest.approx(np.max(eig.real[np.abs(eig) >= 1e-9]), abs=1e-12)
    # once z sees the angles, the marginal mode makes the network inadmissible
    G = net.subsystem
    Gz = Subsystem(G.A, G.B, G.L, G.W, G.Gamma, np.vstack([G.S, G.C[:1]]), G.C)
    assert not check_admissible(Gz, net.environment, raise_error=False).admissible
    # a strictly stable network: admissible with nothing reported
    H = Subsystem(-np.eye(2), [[1.0], [0.0]], [[0.0], [1.0]], [[1.0], [1.0]], [[1.0, 0.0]], [[1.0, 1.0]], [[0.0, 1.0]])
    res = check_admissible(H, Environment.static([[0.5]]))
    assert res.admissible and res.marginal.size == 0 and res.message == "the pre-existing system is stable"


def test_plus_and_modeling_error_against_formulas():
    """G⁺ (eq. defGpls) and Δ = Ḡ − Ḡ_apx (eq. modeler) realizations vs their frequency-domain formulas."""
    G = _random_subsystem(5, n=3, nu=1, nv=2, nd=1, nw=2, nz=1, ny=1)
    rng = np.random.default_rng(6)
    M = Environment(np.array([[0.5]]), rng.standard_normal((1, 2)), rng.standard_normal((2, 1)), rng.standard_normal((2, 2)))
    E = Environment.static(rng.standard_normal((2, 2)))
    P = plus_subsystem(G, M)
    assert P.n == 4 and P.dims.u == 1
    w = 1.3
    g = fr_blocks(G, w)
    Ga = fr_env(M, w)
    mid = Ga @ np.linalg.inv(np.eye(2) - g["wv"] @ Ga)
    pf = fr_blocks(P, w)
    for a in "wzy":
        for b in "vdu":
            np.testing.assert_allclose(pf[a + b], g[a + b] + g[a + "v"] @ mid @ g["w" + b], rtol=1e-9, atol=1e-12)
    D = modeling_error(E, M)
    np.testing.assert_allclose(D.as_lti().freqresp(w), fr_env(E, w) - Ga, rtol=1e-12)


def test_lti_series_and_retrofit_signal_names():
    first = LTI([[-1.0]], [[1.0]], [[2.0]], [[0.5]], inputs=("a",), outputs=("b",))
    second = LTI([[-3.0]], [[1.0]], [[1.0]], [[1.0]], inputs=("b",), outputs=("c",))
    s = series(first, second)
    w = 0.4
    assert s.freqresp(w)[0, 0] == pytest.approx(second.freqresp(w)[0, 0] * first.freqresp(w)[0, 0])
    assert s.inputs == ("a",) and s.outputs == ("c",)
    net = paper_network(1.0)
    from retrofit_control.synthesis.h2 import design_h2

    K = retrofit_controller(net.subsystem, design_h2(net.subsystem, None), None)
    ss = K.to_statespace()
    d = net.subsystem.dims
    expected = [f"y[{i}]" for i in range(d.y)] + [f"w[{i}]" for i in range(d.w)] + [f"v[{i}]" for i in range(d.v)]
    assert list(ss.input_labels) == expected
    assert list(ss.output_labels) == [f"u[{i}]" for i in range(d.u)]
    assert K.kind == "retrofit" and K.n_states == net.subsystem.n + K.module_controller.n_states
