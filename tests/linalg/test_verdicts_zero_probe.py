"""The zero probe of linalg/verdicts.py: where the verified eigenvalue disks of the judged matrix under every
perturbation the structural-zero check considers all exclude 0, the check (linalg/zero_structure.py) cannot
prove a structural zero, and judge skips it.

Independent computations: :func:`zero_structure` itself (Collatz–Wielandt bound, null-vector proofs) and the
exact singular matrix within the probe's class that a near-null vector gives (Oettli–Prager).
"""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import verdicts
from retrofit_control.linalg.null_modes import NULL_TOL, find_null_modes
from retrofit_control.linalg.scaling import balanced
from retrofit_control.linalg.zero_structure import zero_structure


def _probe(A):
    Ab, _, _, d = balanced(A)
    return verdicts._fast_verdict(Ab, probe=verdicts._zero_probe(np.abs(A), d))[:2]


def _matrix(seed, n, smallest):
    """A real matrix with eigenvalues −1 … −n except one at ``smallest`` (a random similarity, scaled states)."""
    rng = np.random.default_rng(seed)
    lam = -np.arange(1.0, n + 1.0)
    lam[0] = smallest
    S = rng.standard_normal((n, n)) + n * np.eye(n)
    A = S @ np.diag(lam) @ np.linalg.inv(S)
    s = 2.0 ** rng.integers(-8, 9, n)
    return A * (s[None, :] / s[:, None])


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 12), st.sampled_from([-1e-1, -1e-4, -1e-8, -1e-11, 1e-12, -1e-14, 0.0]))
def test_zero_free_means_no_structural_zero_can_be_proven(seed, n, smallest):
    A = _matrix(seed, n, smallest)
    v, zero_free = _probe(A)
    z = zero_structure(A)
    if zero_free:
        assert not z.structural_zero, z.reason
        # and the judge's verdict is the one with the check, whenever the check is decided
        if z.status == "nonsingular":
            assert verdicts.judge(A).status == verdicts._structural_zero_check(A, (), v).status


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 12))
def test_the_probe_refuses_a_matrix_within_its_class_of_a_singular_one(seed, n):
    """An eigenvalue of size 1e-13 relative: D − (D x) e_kᵀ / x_k is singular and within the probe's class, so the
    disks must contain 0 (the probe can fail)."""
    A = _matrix(seed, n, 0.0)
    x = np.linalg.svd(A)[2][-1]
    k = int(np.argmax(np.abs(x)))
    # a change of column k of size ≤ 1e-13 of each row's sum: still singular up to that change
    A = A.copy()
    A[:, k] += 1e-13 * np.abs(A).sum(axis=1) * np.sign(x[k])
    assert not _probe(A)[1]


def _network(seed, n):
    """x' = [[0, I], [−L, −c I]] x of a connected random graph: its null mode θ = 1, θ̇ = 0 is invisible in z = θ̇."""
    rng = np.random.default_rng(seed)
    W = np.triu(rng.uniform(0.5, 2.0, (n, n)) * (rng.random((n, n)) < 0.6), 1)
    W = W + W.T
    for i in range(n - 1):  # a path keeps it connected
        W[i, i + 1] = W[i + 1, i] = max(W[i, i + 1], 1.0)
    L = np.diag(W.sum(axis=1)) - W
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-L, -rng.uniform(0.1, 1.0) * np.eye(n)]])
    return A, np.hstack([np.zeros((n, n)), np.eye(n)])


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10**6), st.integers(2, 8))
def test_with_null_modes_set_aside_the_skip_keeps_the_verdict(seed, n):
    A, C = _network(seed, n)
    modes = find_null_modes(A, C)
    assert len(modes) == 1
    v = verdicts.judge(A, null_mode=modes)
    assert v.status == "stable"
    z = zero_structure(A, modes)
    assert z.status == "nonsingular"  # so the check would have returned the verdict unchanged
    assert verdicts._structural_zero_check(A, modes, v).status == v.status


def test_probe_bound_dominates_both_perturbations_of_the_check():
    """u wᵀ ≥ ZERO_TOL · mag and ≥ NULL_TOL · rowsum(mag) in every column, in balanced coordinates."""
    from retrofit_control.linalg.null_modes import ZERO_TOL

    rng = np.random.default_rng(3)
    mag = np.abs(rng.standard_normal((6, 6)))
    d = 2.0 ** rng.integers(-5, 6, 6)
    u, w = verdicts._zero_probe(mag, d)
    P = np.outer(u, w)
    scaled = mag * (d[None, :] / d[:, None])
    assert np.all(P >= ZERO_TOL * scaled)
    assert np.all(P >= NULL_TOL * (mag.sum(axis=1) / d)[:, None] * d[None, :])
