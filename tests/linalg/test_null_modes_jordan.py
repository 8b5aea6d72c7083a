"""Jordan chains at 0 are decided structurally, never by the sign of a rounding residue (issue 23, class 1).

An environment integrator that v cannot see, fed by the subsystem's angles (q' = Σ w), makes the common
angle of a momentum-conserving network and q a Jordan block at 0 (rank A = n − 1, rank A² = n − 2): the
state grows without bound.  Its data rounded, the common angle's eigenvalue is ±1e-16 and the verdict was
"stable" or "unstable" by that sign (7 of 24 networks "stable").  The networks here are built exactly
(:func:`verdict_networks.jordan_case`) and their data pushed a few ulps either way; chains of 1–3
integrators, triangular and dense realizations; the exact judge confirms each is unstable, and neither the
pre-existing network, ``check_admissible``, nor the retrofit or simple loops built on it may be called stable.
"""

from types import SimpleNamespace

import numpy as np
import pytest

import retrofit_control as rc
from retrofit_control.analysis.closed_loop import loop_verdict
from retrofit_control.linalg import null_modes as N
from retrofit_control.linalg import verdicts as V
from retrofit_control.model.interconnect import check_admissible, loop_matrices, preexisting_verdict
from verdict_networks import exact_preexisting, exact_simple_loop, exact_verdict, jordan_case


@pytest.fixture(scope="module")
def paper():
    net = rc.paper_network()
    khat = rc.design_hinf(net.subsystem, None, alpha=0.2)
    return SimpleNamespace(G=net.subsystem, E=net.environment, momentum=True, khat=khat)


CASES = [(1, -4, False), (1, 0, False), (1, 4, False), (2, -4, False), (2, 4, False), (3, -4, False), (3, 4, False),
         (1, 0, True), (2, 0, True)]


@pytest.mark.parametrize(("length", "push", "dense"), CASES)
def test_jordan_chain_networks_are_never_stable(paper, length, push, dense):
    jc = jordan_case(np.random.default_rng(length), paper, length, push, dense=dense)
    ex, size, why = exact_verdict(*exact_preexisting(jc.Gx, jc.Ex))
    assert (ex, size) == ("unstable", 1 + length), why
    v, _ = preexisting_verdict(jc.G, jc.E)
    assert v.status == "unstable", v.reason
    if not dense:  # dense: the perturbed block has an eigenvalue ~1e-5 in the right half plane, proven as given
        assert "structural zero" in v.reason and "Jordan chain at 0" in v.reason, v.reason
    adm = check_admissible(jc.G, jc.E, raise_error=False)
    assert not adm.admissible and adm.verdict.status == "unstable"
    with pytest.raises(rc.errors.InadmissibleEnvironmentError):
        check_admissible(jc.G, jc.E)
    assert rc.evaluate_loop(jc.G, jc.E).verdict.status == "unstable"
    K = rc.retrofit_controller(jc.G, paper.khat)
    assert rc.evaluate_retrofit(jc.G, jc.E, K).status == "unstable"
    assert rc.evaluate_loop(jc.G, jc.E, K).verdict.status == "unstable"
    S = rc.simple_controller(jc.G, paper.khat)
    s = loop_verdict(jc.G, jc.E, S)
    exs, _, why = exact_verdict(*exact_simple_loop(jc.Gx, jc.Ex, S.lti))
    # the simple controller measures the angles and can move the common angle off 0 (no chain left)
    assert s.status == exs or (s.status == "undecided" and exs != "stable"), (s.reason, why)


def test_rounding_pushes_the_common_angle_both_ways(paper):
    """Without the structural check the pushed networks were judged by the residue's sign: −4 ulps "stable"."""
    for push, sign in ((-4, -1), (4, 1)):
        jc = jordan_case(np.random.default_rng(0), paper, 1, push)
        A = loop_matrices(jc.G, jc.E)
        modes = V.find_null_modes(A, np.hstack([jc.G.S, np.zeros((jc.G.dims.z, jc.E.n_states))]))
        assert len(modes) == 1 and modes[0].vector[-1] == 1  # the integrator, proven; the angle is not
        D = N.deflate(A, modes)
        lam = np.linalg.eigvals(D)
        near = lam[np.argmin(np.abs(lam))]
        assert abs(near) < 1e-12 and np.sign(near.real) == sign
        # the eigenvalue path alone decides by that sign; the structural proof does not
        c = V.certified_verdict(A, null_mode=modes)
        assert c.status == ("stable" if sign < 0 else "unstable")
        z = N.zero_structure(A, modes)
        assert z.status == "chain" and z.structural_zero
        x = z.vector
        assert np.linalg.norm(A @ A @ x, np.inf) <= 1e-12 * np.abs(A).sum(axis=1).max() * np.abs(x).max()
        assert np.linalg.norm(A @ x, np.inf) > 1e-3 * np.abs(x).max()
        assert V.judge(A, null_mode=modes).status == "unstable"


def test_small_jordan_blocks_and_semisimple_zeros():
    zero_jordan = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    v = V.judge(zero_jordan)
    assert v.status == "unstable" and "Jordan chain" in v.reason
    for eps in (1e-17, -1e-17):  # the chain's zero perturbed by rounding either way
        A = np.array([[eps, 1.0, 0.0], [0.0, -eps, 0.0], [0.0, 0.0, -1.0]])
        assert V.judge(A).status == "unstable"
    # a proven null vector (z cannot see it) with a chain behind it: not set aside as semisimple
    A = np.array([[0.0, 1.0, 0.0], [0.0, 1e-17, 0.0], [1.0, 0.0, -1.0]])
    assert V.judge(A, null_mode=V.find_null_modes(A, np.zeros((1, 3)))).status == "unstable"
    # genuinely nonzero small eigenvalues are kept: structure (zeros) is exact, entries are data
    assert V.judge(np.diag([-1e-20, -1.0])).status == "stable"
    slow = np.array([[-1e-6, 1.0], [0.0, -1.0]])
    assert N.zero_structure(slow).status == "nonsingular" and V.judge(slow).status == "stable"
    assert N.singularity_bound(np.eye(2), np.zeros((2, 2))) < 1e-14
    assert N.singularity_bound(np.array([[1.0, 1.0], [1.0, 1.0]]), np.zeros((2, 2))) == np.inf


def test_hidden_semisimple_integrator_stays_stable(paper):
    """The integrator fed by a combination of w that the common angle does not excite: 0 is semisimple."""
    E = paper.E
    b = np.array([1.0, -2.0, 1.0])
    A = np.block([[E.A, np.zeros((E.n_states, 1))], [np.zeros((1, E.n_states + 1))]])
    H = rc.Environment(A, np.vstack([E.B, b]), np.hstack([E.C, np.zeros((3, 1))]), E.D)
    v, modes = preexisting_verdict(paper.G, H)
    assert v.status == "stable" and len(modes) == 2, v.reason


def test_undecided_when_neither_proof_succeeds(paper, monkeypatch):
    jc = jordan_case(np.random.default_rng(0), paper, 1, -4)
    A = loop_matrices(jc.G, jc.E)
    modes = V.find_null_modes(A, np.hstack([jc.G.S, np.zeros((jc.G.dims.z, jc.E.n_states))]))
    monkeypatch.setattr(N, "NULL_TOL", 1e-300)  # no near-null vector can be proven
    z = N.zero_structure(A, modes)
    assert z.status == "unknown" and not z.structural_zero
    v = V.judge(A, null_mode=modes)
    assert v.status == "undecided" and "may be 0 within the data's rounding" in v.reason
