"""The API boundary names the fix: a transfer function is to be converted with control.ss(...), a bare NumPy
array built with the constructor the message names, and that constructor then works."""

from __future__ import annotations

import control as ct
import numpy as np
import pytest

import retrofit_control as rc
from case_files import small_network
from retrofit_control.errors import SystemTypeError


@pytest.fixture(scope="module")
def net():
    return small_network()


def test_a_transfer_function_is_refused_with_control_ss_everywhere(net):
    G, E = net.subsystem, net.environment
    tf = ct.tf([1.0], [1.0, 1.0])
    calls = {
        "subsystem": lambda: rc.evaluate_loop(tf, E),
        "environment": lambda: rc.evaluate_loop(G, tf),
        "controller": lambda: rc.evaluate_loop(G, E, tf),
        "module_controller": lambda: rc.retrofit_controller(G, tf),
        "system": lambda: rc.hinf_norm(tf),
    }
    for argument, call in calls.items():
        with pytest.raises(SystemTypeError, match=r"got TransferFunction; convert it with control\.ss\(\.\.\.\)") as e:
            call()
        assert str(e.value).startswith(f"{argument}: "), e.value
    with pytest.raises(SystemTypeError, match=r"rc\.Subsystem\.from_statespace\(control\.ss\(\.\.\.\)"):
        rc.design_hinf(tf, None)


def test_an_array_is_refused_with_the_constructor_to_use(net):
    G, E = net.subsystem, net.environment
    d = G.dims
    D = np.full((d.v, d.w), 0.3)
    with pytest.raises(SystemTypeError, match=r"got ndarray; a static environment v = D w is rc\.Environment\.static\(D\)"):
        rc.evaluate_loop(G, D)
    with pytest.raises(SystemTypeError, match=r"got ndarray; build G from its matrices with rc\.Subsystem\(A=\.\.\."):
        rc.check_admissible(G.A, E)
    Kd = np.zeros((d.u, d.y + d.w + d.v))
    Kd[0, 0] = -0.5
    with pytest.raises(SystemTypeError, match=r"got ndarray; a static gain u = D \(y, w, v\) is "
                                              r"rc\.LTI\(\[\], \[\], \[\], D\)"):
        rc.evaluate_loop(G, E, Kd)
    with pytest.raises(SystemTypeError, match=r"module_controller: .*\(inputs ŷ, ŵ; outputs u\), got ndarray; a static "
                                              r"module controller"):
        rc.retrofit_controller(G, np.zeros((d.u, d.y + d.w)))
    with pytest.raises(SystemTypeError, match=r"rc\.LTI\(A, B, C, D\)"):
        rc.hinf_norm(np.eye(2))

    # the constructors named work: the same loops as built by hand from the matrices
    loop = rc.closed_loop(G, rc.Environment.static(D))
    np.testing.assert_allclose(loop.A, G.A + G.L @ D @ G.Gamma, rtol=0, atol=1e-14)
    K = rc.LTI([], [], [], Kd)
    loop = rc.closed_loop(G, E, K)
    M = np.vstack([np.hstack([G.C, np.zeros((d.y, E.n_states))]), np.hstack([G.Gamma, np.zeros((d.w, E.n_states))]),
                   np.hstack([E.D @ G.Gamma, E.C])])  # (y, w, v) from (x, x_e)
    A0 = np.block([[G.A + G.L @ E.D @ G.Gamma, G.L @ E.C], [E.B @ G.Gamma, E.A]])
    Bu = np.vstack([G.B, np.zeros((E.n_states, d.u))])
    np.testing.assert_allclose(loop.A, A0 + Bu @ Kd @ M, rtol=0, atol=1e-12)
