"""The controller as installed on a case read by ANDES: w formed from y with the design point's Γ.

Checked against a loop assembled by hand in which the controller reads w = Γ_ref x (its own design map) while the
grid reads the plant's own w = Γ x, without numpy tricks shared with the function under test.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.errors import DataError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.andes_split import installed_controller
from retrofit_control.model.systems import Environment, Subsystem
from strategies import hand_closed_loop, match_eigenvalues


def _case(seed: int, n: int = 5, nv: int = 2, nw: int = 2, ne: int = 3, nk: int = 4):
    """G whose y is every state (a scaled permutation, as the ANDES split's y in balanced coordinates), Ḡ, K."""
    rng = np.random.default_rng(seed)
    r = rng.standard_normal
    C = np.eye(n)[rng.permutation(n)] * rng.uniform(0.5, 2.0, n)[None, :]
    G = Subsystem(r((n, n)) - 3 * np.eye(n), r((n, 1)), r((n, nv)), r((n, 1)), r((nw, n)), r((1, n)), C, name="G")
    E = Environment(r((ne, ne)) - 3 * np.eye(ne), r((ne, nw)), r((nv, ne)), 0.3 * r((nv, nw)))
    m = n + nw + nv
    K = LTI(r((nk, nk)) - 2 * np.eye(nk), r((nk, m)), r((1, nk)), 0.2 * r((1, m)))
    return G, E, K, rng


def _loop_reading(G: Subsystem, E: Environment, K: LTI, Gamma_measured: np.ndarray) -> np.ndarray:
    """The closed loop's A when the grid reads w = G.Gamma x and the controller reads w_m = Gamma_measured x."""
    n, ne, nk = G.A.shape[0], E.A.shape[0], K.A.shape[0]
    ny, nw = G.C.shape[0], G.Gamma.shape[0]
    Ky, Kw, Kv = K.B[:, :ny], K.B[:, ny : ny + nw], K.B[:, ny + nw :]
    Dy, Dw, Dv = K.D[:, :ny], K.D[:, ny : ny + nw], K.D[:, ny + nw :]
    # v = E.C x_e + E.D Γ x;  m = (C x, Γ_m x, v)
    v_x, v_e = E.D @ G.Gamma, E.C
    u_x = Dy @ G.C + Dw @ Gamma_measured + Dv @ v_x
    A = np.zeros((n + ne + nk, n + ne + nk))
    A[:n, :n] = G.A + G.L @ v_x + G.B @ u_x
    A[:n, n : n + ne] = G.L @ v_e + G.B @ Dv @ v_e
    A[:n, n + ne :] = G.B @ K.C
    A[n : n + ne, :n] = E.B @ G.Gamma
    A[n : n + ne, n : n + ne] = E.A
    A[n + ne :, :n] = Ky @ G.C + Kw @ Gamma_measured + Kv @ v_x
    A[n + ne :, n : n + ne] = Kv @ v_e
    A[n + ne :, n + ne :] = K.A
    return A


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_at_the_design_point_it_is_the_controller_itself(seed):
    G, E, K, _ = _case(seed)
    Ki = installed_controller(K, G)
    assert np.all(Ki.B[:, G.C.shape[0] : G.C.shape[0] + G.Gamma.shape[0]] == 0)  # it ignores the input w
    a = hand_closed_loop(G, E, K)
    b = hand_closed_loop(G, E, Ki)
    ea, eb = np.linalg.eigvals(a.A), np.linalg.eigvals(b.A)
    assert match_eigenvalues(ea, eb) <= 1e-8 * max(1.0, np.max(np.abs(ea)))
    for s in (0.1j, 1j, 10j):
        fa = a.C @ np.linalg.solve(s * np.eye(a.A.shape[0]) - a.A, a.B)
        fb = b.C @ np.linalg.solve(s * np.eye(b.A.shape[0]) - b.A, b.B)
        assert np.allclose(fa, fb, rtol=1e-8, atol=1e-10)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_after_the_point_moved_it_reads_its_own_gamma_not_the_new_one(seed):
    G, E, K, rng = _case(seed)
    G2 = Subsystem(G.A + 0.05 * rng.standard_normal(G.A.shape), G.B, G.L, G.W,
                   G.Gamma + 0.3 * rng.standard_normal(G.Gamma.shape), G.S, G.C, name="G'")  # fmt: skip
    Ki = installed_controller(K, G)  # designed at G, installed, then the point moves to G2
    want = np.linalg.eigvals(_loop_reading(G2, E, K, G.Gamma))
    got = np.linalg.eigvals(hand_closed_loop(G2, E, Ki).A)
    assert match_eigenvalues(want, got) <= 1e-8 * max(1.0, np.max(np.abs(want)))
    # and not the loop fed the new split's Γ (what a controller reading w = Γ'x would be)
    fed_new = np.linalg.eigvals(_loop_reading(G2, E, K, G2.Gamma))
    assert match_eigenvalues(fed_new, got) > 1e-6
    # the package's own loop evaluation agrees with the hand assembly on the worst eigenvalue
    v = evaluate_loop(G2, E, Ki, norm=False)
    assert v.max_real == pytest.approx(float(np.max(want.real)), abs=1e-7 * max(1.0, np.max(np.abs(want))))


def test_w_that_y_does_not_determine_is_refused():
    G, E, K, _ = _case(3)
    hidden = Subsystem(G.A, G.B, G.L, G.W, G.Gamma, G.S, G.C[:-1], name="G")  # one state not measured
    m = hidden.C.shape[0] + hidden.Gamma.shape[0] + hidden.L.shape[1]
    K2 = LTI(K.A, K.B[:, :m], K.C, K.D[:, :m])
    with pytest.raises(DataError, match="not a function of the measurement"):
        installed_controller(K2, hidden)
    with pytest.raises(DataError, match="inputs"):
        installed_controller(K, hidden)  # one input too many for this G
    assert installed_controller(None, G) is None
