"""The isolated-mode certificate (Wielandt deflation, a Lyapunov certificate of the rest, the Schur complement) on
constructed matrices whose slowest eigenvalue is real and very near the axis, against the exact spectrum.

Ground truth: the construction (an upper block triangular T whose first diagonal entry is the slow eigenvalue and
whose other blocks are nearly defective, under a random orthogonal similarity whose rounding, about 1e-15, is far
below the slow eigenvalue drawn) and, independently, Arb's enclosures of the exact characteristic polynomial of
the matrix as given (:func:`retrofit_control.linalg.flint.real_part_enclosures`); the ball-arithmetic coupling
against exact rational arithmetic (:mod:`fractions`).
"""

from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import flint as F
from retrofit_control.linalg import verdicts as V
from retrofit_control.linalg.isolated_mode import isolated_mode_certificate
from retrofit_control.linalg.lyapunov import LYAPUNOV_MIN_STATES, lyapunov_certificate


def _slow_mode_matrix(slow: float, blocks, seed: int, link: float = 1.0, gap: float = 1e-13) -> np.ndarray:
    """``Q T Qᵀ``: ``T[0, 0] = slow``, driven by the rest through a random first row (``link``), then near-Jordan
    blocks (diagonal ``a, a + gap, …``, superdiagonal 1); Q random orthogonal."""
    rng = np.random.default_rng(seed)
    n = 1 + sum(k for _, k in blocks)
    T = np.zeros((n, n))
    T[0, 0] = slow
    i = 1
    for a, k in blocks:
        for j in range(k):
            T[i + j, i + j] = a + j * gap
            if j + 1 < k:
                T[i + j, i + j + 1] = 1.0
        i += k
    T[0, 1:] = link * rng.standard_normal(n - 1)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return Q @ T @ Q.T


_blocks = st.lists(st.tuples(st.floats(0.2, 3.0), st.integers(1, 3)), min_size=1, max_size=4)


@settings(max_examples=60, deadline=None)
@given(st.sampled_from([-1.0, 1.0]), st.floats(-9.0, -4.0), _blocks, st.floats(0.0, 3.0), st.integers(0, 2**16))
def test_certificate_decides_as_the_construction_and_arb(sign, exponent, blocks, link, seed):
    slow = sign * 10.0**exponent
    A = _slow_mode_matrix(slow, [(-a, k) for a, k in blocks], seed, link)
    truth = "stable" if slow < 0 else "unstable"
    enc = F.real_part_enclosures(A)  # independent: Arb on the exact characteristic polynomial
    assert (np.all(enc.upper < 0) if truth == "stable" else np.any(enc.lower > 0))
    c = isolated_mode_certificate(A)
    assert c.status == truth, c.reason
    assert abs(c.mode - slow) <= 1e-12
    if truth == "stable":
        assert float(np.max(enc.upper)) >= slow - 1e-12  # Arb's bound sits at the slow mode …
        assert slow - 1e-12 <= c.upper < 0  # … and the certificate's is a valid bound too


@pytest.mark.parametrize("seed", range(4))
def test_it_decides_where_the_lyapunov_certificate_cannot(seed):
    # one slow real mode at 1e-9 of the axis, strongly driven, among nearly defective triples: the disks are infinite
    # and P ≻ 0 cannot be proven against its rounding (P grows like 1/(2|λ|) along the mode)
    blocks = [(-0.5 - 0.1 * i, 3) for i in range(4)]
    for slow, truth in ((-1e-9, "stable"), (1e-9, "unstable")):
        A = _slow_mode_matrix(slow, blocks, seed, link=10.0)
        assert V.fast_verdict(A).status == "undecided"
        assert lyapunov_certificate(A).status is None
        assert isolated_mode_certificate(A).status == truth


@settings(max_examples=30, deadline=None)
@given(st.floats(-8.0, -4.0), st.floats(1.01, 10.0), st.integers(0, 2**16))
def test_an_error_bound_that_could_flip_the_verdict_refuses_stable(exponent, over, seed):
    # |E| ≤ over·|slow|·I contains E = over·|slow|·I, which moves the slow eigenvalue into the right half plane
    slow = -(10.0**exponent)
    A = _slow_mode_matrix(slow, [(-1.0, 2), (-2.0, 1)], seed)
    n = A.shape[0]
    assert isolated_mode_certificate(A).status == "stable"
    assert isolated_mode_certificate(A, extra=over * abs(slow) * np.eye(n)).status != "stable"
    # an error far below the slow eigenvalue keeps the verdict
    assert isolated_mode_certificate(A, extra=1e-4 * abs(slow) * np.ones((n, n)) / n).status == "stable"


def test_a_complex_slowest_eigenvalue_is_not_its_case():
    T = np.array([[-1e-6, 1.0, 0.0], [-1.0, -1e-6, 0.3], [0.0, 0.0, -1.0]])
    c = isolated_mode_certificate(T)
    assert c.status is None and "not real" in c.reason


def test_the_rest_not_hurwitz_gives_no_certificate():
    T = np.triu(np.ones((4, 4)), 1) + np.diag([-1e-6, -1.0, 0.5, -2.0])  # slowest real 0.5 > 0 is the slow mode …
    assert isolated_mode_certificate(T).status == "unstable"
    T2 = np.triu(np.ones((4, 4)), 1) + np.diag([-1e-6, 0.5, 0.5 + 1e-13, -2.0])  # … a cluster is not isolated
    assert isolated_mode_certificate(T2).status in (None, "unstable")


@pytest.mark.parametrize("seed", range(3))
def test_deflation_coupling_encloses_the_exact_rational_values(seed):
    rng = np.random.default_rng(seed)
    n = 6
    A = rng.standard_normal((n, n))
    lam_all, V_ = np.linalg.eig(A + 3.0 * np.diag(np.arange(n)))  # real eigenvalues, well separated
    A = A + 3.0 * np.diag(np.arange(n))
    i = int(np.argmax(lam_all.real))
    x = V_[:, i].real
    k = int(np.argmax(np.abs(x)))
    x = x / x[k]
    x[k] = 1.0
    x_lo = 1e-17 * rng.standard_normal(n)
    x_lo[k] = 0.0
    lam, lam_lo = float(lam_all[i].real), 3e-18
    c_up, a_lo, a_hi = F.deflation_coupling(A, x, x_lo, lam, lam_lo, k)
    X = [Fraction(a) + Fraction(b) for a, b in zip(x, x_lo)]
    L = Fraction(lam) + Fraction(lam_lo)
    r = [sum(Fraction(A[p, q]) * X[q] for q in range(n)) - L * X[p] for p in range(n)]
    a = L + r[k]
    assert Fraction(a_lo) <= a <= Fraction(a_hi)
    c = [abs(r[p] - X[p] * r[k]) for p in range(n) if p != k]
    assert all(cp <= Fraction(float(u)) for cp, u in zip(c, c_up))
    mid = F.eigenpair_residual(A, x, x_lo, lam, lam_lo)
    assert np.allclose(mid, [float(t) for t in r], rtol=1e-12, atol=0)


def test_judge_uses_it_after_the_lyapunov_certificate():
    blocks = [(-0.05 - 0.02 * i, 3) for i in range(LYAPUNOV_MIN_STATES // 3 + 1)]
    before = V.certified_statistics()["isolated"]
    A = _slow_mode_matrix(-1e-6, blocks, 1, link=10.0)
    v = V.judge(A)
    assert v.status == "stable" and v.certified and "Wielandt" in v.reason and -1e-6 <= v.upper < 0, v.reason
    assert V.certified_statistics()["isolated"] > before
    w = V.judge(_slow_mode_matrix(1e-6, blocks, 1, link=10.0))
    assert w.status == "unstable", w.reason


def test_no_underflow_in_the_bounds():
    from retrofit_control.linalg.isolated_mode import TINY, _norm_up

    v = 1e-170 * np.ones(10)  # squares underflow: the bound must still be ≥ the true norm
    assert _norm_up(v) >= np.sqrt(10.0) * 1e-170
    assert _norm_up(np.array([3.0, 4.0])) >= 5.0 and _norm_up(np.zeros(3)) == 0.0
    # data whose products would underflow are refused (the bounds are relative), not judged
    T = np.diag([-1.0, -1.5, -2.0, -0.7, -(2.0**-830)])
    T[4, :4] = 1e-170
    extra = np.zeros((5, 5))
    extra[:4, 4] = 1e-3  # A + E with E = extra is unstable (Arb): no verdict may say stable
    assert float(np.min(np.abs(T[T != 0]))) < TINY
    c = isolated_mode_certificate(T, extra=extra)
    assert c.status is None and "underflow" in c.reason
