"""Interconnections (model/interconnect.py; eqs. prefed, timepre, defGpls): pre-existing system,
admissibility, G⁺ and the modeling error."""

import numpy as np
import pytest

from retrofit_control.model.interconnect import (
    check_admissible,
    loop_matrices,
    modeling_error,
    plus_subsystem,
    preexisting_system,
)
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment, Subsystem
from strategies import fr_blocks, fr_env, random_subsystem


def test_preexisting_system_against_hand_built():
    G = random_subsystem(3, n=3, nu=1, nv=1, nd=2, nw=1, nz=2, ny=1)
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
    G = random_subsystem(5, n=3, nu=1, nv=2, nd=1, nw=2, nz=1, ny=1)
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
