"""The proven entrywise enclosure of the zero-order-hold exponential (linalg.expm_enclosure), against Arb."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.sampled import loop_increment
from retrofit_control.linalg.expm_enclosure import bounded_product, bounded_sum, zoh_exponential
from retrofit_control.linalg.flint import arb_bounds, arb_matrix, exponential_bounds, working_precision
from retrofit_control.linalg.schur import certified_schur_verdict, fast_schur_verdict, schur_judge, zoh_loop_ball

U = 2.0**-53
KINDS = ("dense", "stable", "stiff", "defective", "oscillatory")


def random_matrix(seed: int, kind: str, n: int, norm: float) -> tuple[np.ndarray, float]:
    """``(A, t)`` with ``‖A t‖₁ = norm``: dense Gaussian, shifted stable, stiff symmetric (eigenvalues −1e-2 … −1e3),
    defective (a Jordan-like upper triangle), or lightly damped oscillators in a random basis."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    if kind == "stable":
        A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.1, 2.0)) * np.eye(n)
    elif kind == "stiff":
        Q = np.linalg.qr(rng.standard_normal((n, n)))[0]
        A = Q @ np.diag(-(10.0 ** rng.uniform(-2, 3, n))) @ Q.T
    elif kind == "defective":
        A = np.triu(np.ones((n, n)), 1) * rng.uniform(0.5, 3.0) - rng.uniform(0.0, 1.0) * np.eye(n)
    elif kind == "oscillatory":
        A = np.diag(-rng.uniform(0.0, 0.1, n))
        for i in range(0, n - 1, 2):
            w = rng.uniform(0.5, 5.0)
            A[i, i + 1], A[i + 1, i] = w, -w
        S = rng.standard_normal((n, n)) + 3 * np.eye(n)
        A = S @ A @ np.linalg.inv(S)
    a1 = float(np.abs(A).sum(axis=0).max())
    if a1 == 0:
        A, a1 = np.ones((n, n)), float(n)
    return A, norm / a1


def arb_zoh(A: np.ndarray, t: float):
    """Arb's enclosure of ``e^{At} − I`` and ``∫₀ᵗ e^{As} ds`` (the augmented exponential), as (lower, upper) pairs."""
    n = A.shape[0]
    aug = np.block([[A, np.eye(n)], [np.zeros((n, 2 * n))]])
    lo, hi = exponential_bounds(aug, t, minus_identity=True)
    return (lo[:n, :n], hi[:n, :n]), (lo[:n, n:], hi[:n, n:])


def check(X, E, bounds) -> float:
    """Assert that the exact values Arb encloses in ``[lo, hi]`` lie within ``X ± E`` (up to the ulp that rounding
    Arb's ball outward to doubles adds); return the looseness: ``max E`` over the largest true error (floored at
    half an ulp of the largest entry: what rounding the result alone costs)."""
    lo, hi = bounds
    assert np.all(X - lo <= E + np.spacing(np.abs(lo))) and np.all(hi - X <= E + np.spacing(np.abs(hi)))
    mid = 0.5 * (lo + hi)
    err = float(np.max(np.abs(X - mid)))
    return float(np.max(E)) / max(err, U * float(np.max(np.abs(mid))))


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), kind=st.sampled_from(KINDS), n=st.integers(1, 12),
       log_norm=st.floats(-3.0, 2.0))
def test_the_enclosure_contains_arbs_exponential(seed, kind, n, log_norm):
    """Every entry of Arb's ``arb_mat.exp`` lies within the proven bounds, and the bounds are not absurdly loose:
    at most 1e3 × max(1, ‖At‖₁)^1.5 times the true error (``benchmarks/expm_enclosure.py --accuracy``, 300 draws:
    median 13–21 per kind, 90 % under 410; at most 52 for ‖At‖₁ ≤ 1.5; the worst 7.3e4 at ‖At‖₁ = 83, lightly
    damped oscillators, whose bound grows with ‖At‖₁ through the squarings)."""
    norm = 10.0**log_norm
    A, t = random_matrix(seed, kind, n, norm)
    z = zoh_exponential(A, t)
    P, G = arb_zoh(A, t)
    loose = max(check(z.increment, z.increment_error, P), check(z.integral, z.integral_error, G))
    assert loose <= 1e3 * max(1.0, norm) ** 1.5


def test_the_enclosure_is_tight_on_typical_matrices():
    """Over 100 seeded draws with ‖At‖₁ in [1e-3, 1e2]: the median looseness below 100, 90 % below 1e3 (measured on
    300: medians 13–21, 90 % quantiles 108–404)."""
    rng = np.random.default_rng(20261224)
    loose = []
    for k in range(100):
        A, t = random_matrix(k, KINDS[k % len(KINDS)], int(rng.integers(1, 13)), 10.0 ** rng.uniform(-3, 2))
        z = zoh_exponential(A, t)
        P, G = arb_zoh(A, t)
        loose.append(max(check(z.increment, z.increment_error, P), check(z.integral, z.integral_error, G)))
    assert np.median(loose) < 100 and np.quantile(loose, 0.9) < 1e3


def test_the_integral_times_b_is_enclosed():
    """With ``B`` the squaring carries ``Ψ B``: its bound holds against Arb's ``Ψ`` times ``B`` in ball arithmetic."""
    A, t = random_matrix(3, "oscillatory", 6, 20.0)
    B = np.random.default_rng(3).standard_normal((6, 2))
    z = zoh_exponential(A, t, B)
    aug = np.block([[A, B], [np.zeros((2, 8))]])  # its exponential's top right block is Ψ B
    lo, hi = exponential_bounds(aug, t)
    check(z.integral, z.integral_error, (lo[:6, 6:], hi[:6, 6:]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), p=st.integers(1, 6), k=st.integers(1, 8), q=st.integers(1, 6),
       scale=st.floats(-8.0, 8.0))
def test_bounded_products_and_sums_enclose_the_exact_ones(seed, p, k, q, scale):
    """``bounded_product``/``bounded_sum`` of perturbed factors against the exact product/sum in ball arithmetic."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((p, k)) * 10.0**scale
    Y = rng.standard_normal((k, q))
    EX = np.abs(X) * 1e-10
    Xs = X + EX * rng.uniform(-1, 1, X.shape)  # an "exact" X* within EX of X (a double, so exact)
    Z, EZ = bounded_product(X, EX, Y)
    W = rng.standard_normal((p, k))
    S, ES = bounded_sum(X, EX, W)
    with working_precision(256):
        check(Z, EZ, arb_bounds(arb_matrix(Xs) * arb_matrix(Y)))
        check(S, ES, arb_bounds(arb_matrix(Xs) + arb_matrix(W)))
    Z, EZ = bounded_product(X, None, Y)  # exact factors: the rounding alone
    with working_precision(256):
        check(Z, EZ, arb_bounds(arb_matrix(X) * arb_matrix(Y)))


def test_underflow_and_overflow_leave_nothing_proven():
    z = zoh_exponential(np.array([[1e-320]]), 1.0)
    assert np.all(np.isinf(z.increment_error)) and np.all(np.isinf(z.integral_error))
    z = zoh_exponential(np.array([[800.0]]), 1.0)
    assert np.all(np.isinf(z.increment_error))
    z = zoh_exponential(np.zeros((0, 0)), 1.0)
    assert z.increment.shape == (0, 0)


def _near_circle(nu: float, beta: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact increment ``N* = [[ν, β], [0, −1/2]]`` (eigenvalue ν, condition ~ 2β) and a double-precision
    copy off by ``eps`` in the sensitive entry (2, 1): its eigenvalue near ν moves by about ``2 β eps``."""
    Nstar = np.array([[nu, beta], [0.0, -0.5]])
    N = Nstar.copy()
    N[1, 0] = eps
    return Nstar, N


def test_a_verdict_rounding_would_flip_goes_to_the_certified_path():
    """|μ| = 1 − 1e-10, condition 2e6: an error of 1e-16 in one entry (the rounding of a double-precision
    exponential) moves the computed eigenvalue outside the circle.  The disks of the computed matrix alone call it
    unstable; with the error bound the fast path leaves it to the ball arithmetic of the exact matrix: stable."""
    Nstar, N = _near_circle(-1e-10, 1e6, 1e-16)
    assert abs(1 + np.linalg.eigvals(N)).max() > 1  # the computed matrix is (truly) unstable
    assert fast_schur_verdict(N).status == "unstable"  # what the old margin-free disks of N would say
    assert certified_schur_verdict(Nstar).status == "stable"
    E = np.full((2, 2), 1e-16)
    v = schur_judge(N, error=E, exact=lambda prec: arb_matrix(Nstar))
    assert v.status == "stable" and v.certified


@settings(max_examples=40, deadline=None)
@given(log_dist=st.floats(-11.5, -8.0), sign=st.sampled_from([-1.0, 1.0]), log_beta=st.floats(3.0, 8.0),
       rel=st.floats(-1.0, 1.0))
def test_never_a_wrong_verdict_within_the_rounding(log_dist, sign, log_beta, rel):
    """Any computed matrix within the error bound of the exact one: the verdict is the exact one's or undecided."""
    e = 1e-16
    Nstar, N = _near_circle(sign * 10.0**log_dist, 10.0**log_beta, rel * e)
    truth = certified_schur_verdict(Nstar).status
    v = schur_judge(N, error=np.full((2, 2), e), exact=lambda prec: arb_matrix(Nstar))
    assert v.status in (truth, "undecided")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n0=st.integers(1, 4), nk=st.integers(0, 3), log_ts=st.floats(-3.0, 0.5))
def test_sampled_loop_bound_contains_the_exact_loop(seed, n0, nk, log_ts):
    """The loop's increment (``loop_increment``) within its bound of Arb's (``zoh_loop_ball``), and its verdict with
    that bound never contradicts the certified verdict of the exact loop."""
    rng = np.random.default_rng(seed)
    A0 = rng.standard_normal((n0, n0)) * rng.uniform(0.1, 10.0)
    Bu, M = rng.standard_normal((n0, 2)), rng.standard_normal((3, n0))
    ctrl = (rng.standard_normal((nk, nk)) * 0.5, rng.standard_normal((nk, 3)), rng.standard_normal((2, nk)),
            rng.standard_normal((2, 3)) * 0.3)
    Ts = 10.0**log_ts
    N, E = loop_increment(A0, Bu, M, ctrl, Ts)
    with working_precision(128):
        check(N, E, arb_bounds(zoh_loop_ball(A0, Bu, M, ctrl, Ts)))
    exact = certified_schur_verdict(N, exact=lambda prec: zoh_loop_ball(A0, Bu, M, ctrl, Ts))
    v = schur_judge(N, error=E, exact=lambda prec: zoh_loop_ball(A0, Bu, M, ctrl, Ts))
    assert v.status in (exact.status, "undecided") or exact.status == "undecided"
