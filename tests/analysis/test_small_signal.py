"""Modes, damping and participation factors (analysis.small_signal) against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.small_signal import least_damped, loop_modes, modes, share
from retrofit_control.errors import ShapeError


@pytest.mark.parametrize("zeta,wn", [(0.05, 2.0), (0.3, 10.0), (0.9, 0.5)])
def test_second_order_frequency_and_damping(zeta, wn):
    A = np.array([[0.0, 1.0], [-wn**2, -2 * zeta * wn]])
    (m,) = modes(A)
    assert m.damping == pytest.approx(zeta, rel=1e-10)
    assert m.frequency_hz == pytest.approx(wn * np.sqrt(1 - zeta**2) / (2 * np.pi), rel=1e-10)
    assert m.participation.sum() == pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 8), st.integers(0, 2**31 - 1))
def test_participation_factors_match_left_and_right_eigenvectors(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 2 * np.eye(n)
    lam, VL, VR = sla.eig(A, left=True, right=True)
    got = {round(m.eigenvalue.real, 8) + 1j * round(m.eigenvalue.imag, 8): m.participation for m in modes(A)}
    for i in range(n):
        if lam[i].imag < -1e-9:
            continue
        # independent: p_ki = abs(l_k r_k) / abs(l^H r), left eigenvectors from LAPACK's left=True
        p = np.abs(VL[:, i].conj() * VR[:, i]) / abs(VL[:, i].conj() @ VR[:, i])
        key = round(lam[i].real, 8) + 1j * round(lam[i].imag, 8)
        assert np.allclose(got[key], p / p.sum(), atol=1e-8)


@settings(max_examples=20, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2**31 - 1))
def test_participation_factors_are_invariant_under_diagonal_scaling(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - np.eye(n)
    s = 10.0 ** rng.uniform(-3, 3, n)
    a, b = modes(A), modes((A * s[None, :]) / s[:, None])
    for ma, mb in zip(sorted(a, key=lambda m: (m.eigenvalue.real, m.eigenvalue.imag)),
                      sorted(b, key=lambda m: (m.eigenvalue.real, m.eigenvalue.imag))):  # fmt: skip
        assert np.allclose(ma.participation, mb.participation, atol=1e-6)


def test_decoupled_states_participate_only_in_their_own_mode():
    A = sla.block_diag(np.array([[0.0, 1.0], [-4.0, -0.4]]), np.array([[-3.0]]))
    ms = modes(A)
    osc = least_damped(ms, 1)[0]
    assert share(osc, [0, 1]) == pytest.approx(1.0) and share(osc, [2]) == pytest.approx(0.0, abs=1e-12)


def test_loop_modes_groups_and_names_on_the_paper_network():
    import retrofit_control as rc

    net = rc.paper_network(kc=4.0)
    G, E = net.subsystem, net.environment
    pre = loop_modes(G, E)
    assert len(pre.names) == G.n + E.n_states and set(pre.groups) == {"subsystem", "environment"}
    model = rc.balanced_truncation(E, 4).model
    K = rc.retrofit_controller(G, rc.design_hinf(G, model), model)
    cl = loop_modes(G, E, K)
    assert len(cl.names) == G.n + E.n_states + K.lti.n_states
    for row in cl.table(3):
        assert sum(row["share"].values()) == pytest.approx(1.0)
    # the pre-existing loop's eigenvalues are the loop matrix's
    lam = np.linalg.eigvals(rc.model.interconnect.loop_matrices(G, E))
    top = pre.table(1)[0]["eigenvalue"]
    assert np.min(np.abs(lam - complex(*top))) < 1e-8


def test_bad_matrix_is_refused():
    with pytest.raises(ShapeError, match="square"):
        modes(np.ones((2, 3)))


def test_kept_eigenvalues_is_the_largest_relative_distance_to_the_nearest():
    from retrofit_control.analysis.small_signal import kept_eigenvalues

    pre = np.array([-1.0 + 2.0j, -0.5, -3.0])
    assert kept_eigenvalues(pre, np.concatenate([pre, [-7.0]])) == 0.0
    moved = np.array([-1.0 + 2.1j, -0.5, -3.3])
    # independent: -3 → -3.3 is 0.3 / 3 = 0.1, larger than 0.1 / sqrt(5) for the complex one
    assert kept_eigenvalues(pre, moved) == pytest.approx(0.1)
    assert kept_eigenvalues(np.zeros(0), moved) == 0.0
