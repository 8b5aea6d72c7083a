"""Three-valued stability verdicts on hand-built matrices whose eigenvalues are known exactly.

Ground truth comes from the construction (permuted triangular matrices: the eigenvalues are the diagonal,
no rounding), never from the code under test.
"""

import numpy as np
import pytest

from retrofit_control.linalg import verdicts as V
from retrofit_control.linalg.stability import is_stable
from retrofit_control.model.interconnect import loop_matrices
from retrofit_control.model.oscillators import paper_network


def _triangular(diag, off: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = len(diag)
    T = np.triu(off * rng.standard_normal((n, n)), 1) + np.diag(diag)
    p = rng.permutation(n)
    return T[np.ix_(p, p)]


def _network():
    net = paper_network()
    G, E = net.subsystem, net.environment
    A = loop_matrices(G, E)
    Cz = np.hstack([G.S, np.zeros((G.S.shape[0], E.n_states))])
    return A, Cz


@pytest.mark.parametrize("sign, status", [(1.0, "unstable"), (-1.0, "stable")])
@pytest.mark.parametrize("seed", range(3))
def test_modes_at_1e_12_scale_relative_are_decided(sign, status, seed):
    s = 1e6
    A = _triangular([sign * 1e-12 * s, -1.0, -3.0, -s, -0.5 * s], 1e3, seed)
    v = V.judge(A)
    assert v.status == status, v.reason
    # the rule it replaces: every mode left of −1e-10·‖A‖₁ — calls the stable one unstable
    assert not is_stable(A)


@pytest.mark.parametrize("seed", range(3))
def test_undecided_fast_path_goes_to_the_certified_path(seed):
    # a strongly non-normal matrix: the double-precision radii cannot separate ±1e-12 from the axis
    for sign, status in ((1.0, "unstable"), (-1.0, "stable")):
        A = _triangular([sign * 1e-12, -1e-3, -1.0, -2.0, -1.5], 1e8, seed)
        assert V.fast_verdict(A).status == "undecided"
        c = V.certified_verdict(A)
        assert c.status == status and c.certified, c.reason
        assert V.judge(A).status == status


def test_jordan_blocks():
    s = 1e4
    stable_jordan = np.array([[-1e-12 * s, 1.0, 0.0], [0.0, -1e-12 * s, 1.0], [0.0, 0.0, -s]])
    assert V.judge(stable_jordan).status == "stable"
    zero_jordan = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    v = V.judge(zero_jordan)
    assert v.status == "unstable" and v.certified
    # a Jordan chain at 0 that no output sees is not a null mode to set aside
    assert V.find_null_modes(zero_jordan, np.zeros((1, 3))) == () or V.judge(
        zero_jordan, null_mode=V.find_null_modes(zero_jordan, np.zeros((1, 3)))).status != "stable"


def test_hidden_unstable_controller_state_at_large_scale_is_unstable():
    A0, Cz = _network()
    n0 = A0.shape[0]
    A = np.zeros((n0 + 2, n0 + 2))
    A[:n0, :n0] = A0
    A[n0, n0] = 1.0  # a controller state that nothing drives or reads
    A[n0 + 1, n0 + 1] = -2e8  # and a fast one: ‖A‖₁ = 2e8
    C = np.hstack([Cz, np.zeros((Cz.shape[0], 2))])
    modes = V.find_null_modes(A, C)
    assert len(modes) == 1  # the common angle only; the +1 state is not a null mode
    v = V.judge(A, null_mode=modes)
    assert v.status == "unstable", v.reason


def test_slow_genuine_mode_next_to_a_large_scale_is_stable():
    A = _triangular([-0.0029, -4.5e7, -1.0, -30.0], 1.0, 1)
    assert np.linalg.norm(A, 1) > 4e7
    assert not is_stable(A)  # −0.0029 against the old threshold −1e-10·‖A‖₁ ≈ −0.0045
    v = V.judge(A)
    assert v.status == "stable" and v.upper < 0


def test_momentum_mode_hidden_is_set_aside_visible_is_not():
    A, Cz = _network()
    v, modes = V.network_verdict(A, Cz)
    assert v.status == "stable" and len(modes) == 1 and v.hidden.size == 1
    assert modes[0].residual <= V.NULL_TOL
    # the same mode seen by an output: θ of the first node
    Ctheta = np.zeros((1, A.shape[0]))
    Ctheta[0, 0] = 1.0
    assert V.find_null_modes(A, Ctheta) == ()
    v2 = V.judge(A)
    assert v2.status != "stable"


def test_gerschgorin_radii_contain_the_exact_eigenvalues():
    rng = np.random.default_rng(5)
    for seed in range(5):
        diag = rng.uniform(-5, 1, 6)
        A = _triangular(diag, 10.0 ** rng.uniform(0, 3), seed)
        lam, Vv = np.linalg.eig(A)
        r = V.eigenvalue_radii(A, lam, Vv, np.linalg.inv(Vv))
        for d in diag:
            assert np.any(np.abs(lam - d) <= r)


def test_combine_orders_the_verdicts():
    s = V.StabilityVerdict("stable", -1.0, -0.5, "a")
    u = V.StabilityVerdict("unstable", 1.0, reason="b")
    q = V.StabilityVerdict("undecided", 0.0, reason="c")
    assert V.combine([s, q], ["x", "y"]).status == "undecided"
    assert V.combine([q, u, s], ["x", "y", "z"]).status == "unstable"
    assert V.combine([s, s], ["x", "y"]).stable
    assert set(s.as_json()) == {"verdict", "reason", "certified", "hidden_modes"}
