"""The verified Lyapunov certificate on constructed nearly defective matrices, against the exact spectrum.

Ground truth: the construction (block triangular near-Jordan blocks, eigenvalues the diagonal up to the rounding of
an orthogonal similarity, far below the margins drawn) and, independently, Arb's enclosures of the exact
characteristic polynomial of the matrix as given (:func:`retrofit_control.linalg.flint.real_part_enclosures`).
"""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import flint as F
from retrofit_control.linalg import verdicts as V
from retrofit_control.linalg.lyapunov import LYAPUNOV_MIN_STATES, lyapunov_certificate, min_eigenvalue_lower


def _near_jordan(blocks, seed: int, gap: float = 1e-13, coupling: float = 1.0) -> np.ndarray:
    """``Q T Qᵀ``: T block diagonal, each block upper bidiagonal with diagonal ``a, a + gap, …`` and superdiagonal
    ``coupling`` (nearly defective: eigenvector condition about ``gap^{1-k}``), Q a random orthogonal matrix."""
    rng = np.random.default_rng(seed)
    n = sum(k for _, k in blocks)
    T = np.zeros((n, n))
    i = 0
    for a, k in blocks:
        for j in range(k):
            T[i + j, i + j] = a + j * gap
            if j + 1 < k:
                T[i + j, i + j + 1] = coupling
        i += k
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Q @ T @ Q.T


_blocks = st.lists(st.tuples(st.floats(0.2, 3.0), st.integers(1, 3)), min_size=1, max_size=4)


def _exact_status(A: np.ndarray) -> str:
    enc = F.real_part_enclosures(A)
    if np.all(enc.upper < 0):
        return "stable"
    if np.any(enc.lower > 0):
        return "unstable"
    return "undecided"


@settings(max_examples=40, deadline=None)
@given(_blocks, st.integers(0, 3), st.booleans(), st.integers(0, 2**16))
@example([(1.0, 1), (1.0, 3), (1.0, 2)], 0, True, 0)  # two near-Jordan blocks at one eigenvalue, one unstable block
def test_certificate_decides_nearly_defective_matrices_as_the_exact_spectrum(blocks, flip, unstable, seed):
    # a sign flip of one block's eigenvalues makes the matrix unstable; the others stay in the left half plane
    blocks = [(-a, k) for a, k in blocks]
    if unstable:
        j = flip % len(blocks)
        blocks[j] = (-blocks[j][0], blocks[j][1])
    A = _near_jordan(blocks, seed)
    truth = "unstable" if unstable else "stable"
    assert _exact_status(A) == truth  # the construction's margins (≥ 0.2) are far beyond its rounding
    c = lyapunov_certificate(A)
    stable_a = [a for a, k in blocks if a < 0]
    if unstable and len(stable_a) != len(set(stable_a)):
        # two nearly defective blocks at one stable eigenvalue form a derogatory cluster (P of norm ~1e14 in the
        # hypothesis example): the certificate may decline there, never decide wrongly, and the verdict decides
        assert c.status in (truth, None), c.reason
        assert V.judge(A).status == truth
    else:
        assert c.status == truth, c.reason
    if truth == "stable":
        lam = np.linalg.eigvals(A)
        assert c.upper < 0 and c.upper >= float(np.max(lam.real)) - 1e-9  # a valid bound of the largest Re λ


@pytest.mark.parametrize("gap", [0.0, 1e-14, 1e-10])
@pytest.mark.parametrize("seed", range(3))
def test_the_eigenvalue_disks_cannot_decide_them(gap, seed):
    # two nearly defective triples: the double-precision disks (of the whole eigenvector basis) are infinite, what
    # the certificate is for
    for sign, truth in ((-1.0, "stable"), (1.0, "unstable")):
        A = _near_jordan([(-1.0, 3), (sign * 0.5, 3)], seed, gap=gap)
        assert V.fast_verdict(A).status == "undecided"
        assert lyapunov_certificate(A).status == truth


@settings(max_examples=30, deadline=None)
@given(st.floats(1e-6, 1e-2), st.floats(1.01, 10.0), st.integers(0, 2**16))
def test_an_error_bound_that_could_flip_the_verdict_refuses_stable(eps, over, seed):
    # A has a slow eigenvalue −eps; an entrywise error of over·eps on its diagonal could move it to the right:
    # the certificate of every A + E, |E| ≤ extra, must not say stable, whatever it says without the error
    rng = np.random.default_rng(seed)
    n = 5
    T = np.triu(rng.standard_normal((n, n)), 1) + np.diag([-eps, -1.0, -2.0, -3.0, -4.0])
    assert lyapunov_certificate(T).status == "stable"
    extra = np.zeros((n, n))
    extra[0, 0] = over * eps
    assert lyapunov_certificate(T, extra=extra).status != "stable"


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(-5.0, 5.0), min_size=1, max_size=8), st.integers(0, 2**16))
def test_min_eigenvalue_lower_bounds_the_exact_smallest_eigenvalue(lam, seed):
    rng = np.random.default_rng(seed)
    n = len(lam)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = Q @ np.diag(lam) @ Q.T
    M = 0.5 * (M + M.T)
    low = min_eigenvalue_lower(M)
    exact = float(np.min(F.real_part_enclosures(M).upper))  # ≥ the exact smallest eigenvalue
    assert low <= exact
    if min(lam) > 0.1:
        assert low >= 0.85 * min(lam)  # and not vacuous


def test_judge_uses_the_certificate_from_its_size_on():
    assert LYAPUNOV_MIN_STATES == F.EXACT_LIMIT + 1  # below, the exact characteristic polynomial decides
    blocks = [(-0.05 - 0.02 * i, 3) for i in range(LYAPUNOV_MIN_STATES // 3 + 1)]
    A = _near_jordan(blocks, 7)
    assert V.fast_verdict(A).status == "undecided"
    v = V.judge(A)
    assert v.status == "stable" and v.certified and "Lyapunov" in v.reason and v.upper < 0
    B = _near_jordan([(0.05, 3)] + blocks[1:], 7)
    w = V.judge(B)
    assert w.status == "unstable" and "Lyapunov" in w.reason


def test_judge_below_the_size_keeps_the_certified_path(monkeypatch):
    A = _near_jordan([(-0.5, 3), (-1.0, 2)], 3)
    v = V.judge(A)
    assert v.status == "stable" and "Lyapunov" not in v.reason
    monkeypatch.setattr(V, "LYAPUNOV_MIN_STATES", 1)
    w = V.judge(A)
    assert w.status == "stable" and "Lyapunov" in w.reason


@pytest.mark.slow
def test_wecc_pre_existing_grid_is_proven_stable():
    andes = pytest.importorskip("andes")
    from retrofit_control.model.interconnect import check_admissible
    from retrofit_control.model.power.andes_case import AndesCase
    from retrofit_control.workflows.grid.andes import andes_split

    case = AndesCase(andes.get_case("wecc/wecc.raw"), andes.get_case("wecc/wecc_full.dyr"))
    split, _ = andes_split(case, 3, check=False)
    adm = check_admissible(split.subsystem, split.environment, raise_error=False)
    assert adm.admissible and "Lyapunov" in adm.verdict.reason, adm.message
