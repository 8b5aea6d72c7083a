"""Sparse closed loops and impulse responses (analysis/sparse.py) equal the dense ones; the trapezoidal
rule is second order."""

import numpy as np
import pytest

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.simulation import simulate
from retrofit_control.analysis.sparse import sparse_closed_loop, sparse_impulse_response
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.sparse import sparse_paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller


@pytest.fixture(scope="module")
def retrofit_kc10():
    net = paper_network(10.0)
    with pytest.warns(UserWarning):  # order 8 cuts between nearly tied Hankel singular values
        model = balanced_truncation(net.environment, 8).model
    return net, retrofit_controller(net.subsystem, design_hinf(net.subsystem, model), model)


@pytest.mark.slow
def test_sparse_loop_and_impulse_equal_dense(retrofit_kc10):
    net, K = retrofit_kc10
    A, B, C = sparse_closed_loop(net.subsystem, sparse_paper_network(10.0), K)
    loop = closed_loop(net.subsystem, net.environment, K)
    np.testing.assert_array_equal(A.toarray(), loop.A)
    np.testing.assert_array_equal(B, loop.B)
    np.testing.assert_array_equal(C.toarray(), loop.C)
    t = np.linspace(0.0, 20.0, 2001)
    for channel in (0, 2):
        ref = simulate(net.subsystem, net.environment, K, t, impulse=channel)
        Y = sparse_impulse_response(A, B, C, t, impulse=channel)
        np.testing.assert_allclose(Y, np.hstack([ref.z, ref.u]), rtol=0, atol=1e-6)


def test_sparse_trapezoidal_is_second_order(retrofit_kc10):
    net, K = retrofit_kc10
    A, B, C = sparse_closed_loop(net.subsystem, net.environment, None)  # dense Environment accepted
    t = np.linspace(0.0, 5.0, 501)
    exact = sparse_impulse_response(A, B, C, t)
    err = [np.max(np.abs(sparse_impulse_response(A, B, C, t[::s], method="trapezoidal") - exact[::s])) for s in (1, 2)]
    assert err[0] < 1e-2 and 3.5 < err[1] / err[0] < 4.5
