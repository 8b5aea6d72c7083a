"""Norms that hold (linalg/norms.py): ``hinf_peak`` tells an attained peak from a limit at ω → 0⁺ or ω → ∞,
and on ill-conditioned (stiff, non-normal) loops the norm is never below an independent dense frequency
sweep of the realization's own response C (jωI − A)⁻¹ B + D (numpy solves, golden-section polish).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import modal
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import HinfPeak, hinf_norm, hinf_peak
from strategies import fr, make_case, random_case_kwargs, resolvent_condition

#: The norm may be below the polished dense sweep by at most this (relative): the certificate's 1e-10 plus
#: the rounding of the realization's own solves at resolvent condition numbers up to ~1e9.
SWEEP_TOL = 1e-8


def golden_max(f, lo: float, hi: float, iters: int = 80) -> tuple[float, float]:
    """Golden-section search for a maximum of ``f`` on ``[lo, hi]``: ``(max f, where)``."""
    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return (fc, c) if fc >= fd else (fd, d)


def dense_sweep(A, B, C, D, num: int = 4000) -> tuple[float, float]:
    """max σ̄ over 0, the poles' |Im λ| and a log grid from 1e-3 × the slowest |λ| to 1e3 × the fastest, then a
    golden-section search between the neighbours of the three best points (numpy solves only; a frequency
    where jωI − A is singular, ω = 0 for a free common angle, is skipped)."""
    lam = np.linalg.eigvals(A)
    mag = np.abs(lam)
    slow = max(float(mag.min()), 1e-6 * float(mag.max()))
    grid = np.unique(np.concatenate([[0.0], np.abs(lam.imag), np.geomspace(1e-3 * slow, 1e3 * mag.max(), num)]))

    def sig(w: float) -> float:
        try:
            return float(np.linalg.norm(fr(A, B, C, D, w), 2))
        except np.linalg.LinAlgError:
            return -np.inf

    vals = np.array([sig(w) for w in grid])
    best, where = float(vals.max()), float(grid[int(np.argmax(vals))])
    for k in np.argsort(vals)[::-1][:3]:
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
        val, w = golden_max(sig, lo, hi)
        if val > best:
            best, where = val, w
    return best, where


def _free_oscillators(damping: float = 2.0, k: float = 1.0) -> LTI:
    """Two free nodes θ̈ᵢ + D θ̇ᵢ + k (θᵢ − θⱼ) = dᵢ (no grounding: the common angle is a mode at 0), z = θ̇."""
    L = k * np.array([[1.0, -1.0], [-1.0, 1.0]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-L, -damping * np.eye(2)]])
    B = np.vstack([np.zeros((2, 2)), np.eye(2)])
    C = np.hstack([np.zeros((2, 2)), np.eye(2)])
    return LTI(A, B, C, np.zeros((2, 2)))


def test_supremum_approached_at_zero_plus_is_reported_as_a_limit():
    """z = θ̇ of a free oscillator pair: the common angle (λ = 0) is hidden from z, so s = 0 is a pole of the
    realization and the supremum 1/D (common velocity under a constant force) is only approached as ω → 0⁺."""
    T = _free_oscillators(damping=2.0)
    p = hinf_peak(T)
    assert isinstance(p, HinfPeak)
    assert p.limit == "0+" and not p.attained and p.frequency == 0.0
    sweep, where = dense_sweep(T.A, T.B, T.C, T.D)
    assert where < 1e-2  # the independent sweep also peaks at its lowest frequencies
    assert p.value == pytest.approx(sweep, rel=1e-9) and p.value >= sweep * (1 - SWEEP_TOL)
    assert p.value == pytest.approx(1 / 2.0, rel=1e-9)  # σ̄ of (sI − A)⁻¹ restricted to the velocity, s → 0
    assert p.lower <= p.value
    assert hinf_norm(T, return_frequency=True) == (pytest.approx(p.value, rel=1e-12), 0.0)  # float API unchanged


def test_grounded_oscillator_has_zero_dc_gain_and_an_attained_peak():
    """Grounded (A nonsingular), z = θ̇ has T(0) = 0 exactly: the peak is at a resonance and attained."""
    T = _free_oscillators(damping=0.3)
    A = T.A.copy()
    A[2, 0] -= 1.0  # node 1 grounded by a unit spring
    T = LTI(A, T.B, T.C, T.D)
    assert np.linalg.norm(fr(A, T.B, T.C, T.D, 0.0)) < 1e-14
    p = hinf_peak(T)
    assert p.limit is None and p.attained and p.frequency > 0
    assert p.lower == pytest.approx(p.value, rel=1e-12)
    assert p.value >= dense_sweep(A, T.B, T.C, T.D)[0] * (1 - SWEEP_TOL)


def test_a_supremum_at_infinite_frequency_is_reported_as_a_limit():
    """G(s) = 2 − 1/(s + 1): |G| grows from 1 at ω = 0 towards ‖D‖ = 2, never reached."""
    p = hinf_peak((np.array([[-1.0]]), np.array([[1.0]]), np.array([[-1.0]]), np.array([[2.0]])))
    assert p.limit == "inf" and not p.attained and np.isinf(p.frequency) and p.value == pytest.approx(2.0)


def test_unstable_system_peak_is_inf():
    p = hinf_peak((np.array([[1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1))))
    assert p.value == np.inf and p.method == "unstable" and not p.attained


def test_ill_conditioned_retrofit_loop_is_not_below_the_dense_sweep():
    """A stiff α = 0.01 retrofit loop designed at the optimum (‖A‖₁ ≈ 1.7e7, eigenvector basis cond ≈ 4e4,
    resolvent condition ≈ 1e9; draw 39 of the random problems with NumPy seed 1): AB13DD stopped 8e-4 off a
    smooth peak, 3.8e-7 below it, and the sweep that checks it did not see that peak.  The norm now is never
    below the exact gain at its own frequency and is polished around it."""
    from retrofit_control.analysis.cascade import cascade
    from retrofit_control.synthesis.hinf import design_hinf
    from retrofit_control.synthesis.retrofit import retrofit_controller

    rng = np.random.default_rng(1)
    n = 0
    while n < 39:
        c = make_case(rng, **random_case_kwargs(rng))
        n += c is not None
    mc = design_hinf(c.G, c.model, alpha=0.01, gamma_margin=0.0)
    T = cascade(c.G, c.env, retrofit_controller(c.G, mc, c.model)).t_zd()
    sweep, _ = dense_sweep(T.A, T.B, T.C, T.D)
    for value in (hinf_norm(T), hinf_norm(T, method="ab13dd"), hinf_peak(T).value):
        assert value >= sweep * (1 - SWEEP_TOL)
        assert value <= sweep * (1 + 1e-6)
    p = hinf_peak(T)
    assert p.lower <= p.value and p.lower == pytest.approx(np.linalg.norm(fr(T.A, T.B, T.C, T.D, p.frequency), 2))


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(3, 8), log_cond=st.floats(2.0, 5.0), log_fast=st.floats(1.0, 4.0))
def test_norm_of_ill_conditioned_systems_is_not_below_a_dense_sweep(seed, n, log_cond, log_fast):
    """Random stable systems in a badly conditioned state basis (cond T = 10^log_cond) with poles spread from
    ~0.1 to 10^log_fast: every method's value is ≥ the polished dense sweep of the same transfer function on
    the well-conditioned realization (the truth, to SWEEP_TOL) and on the given one (whose own solves are
    only accurate to about ε × its resolvent condition number, so to that too); hinf_peak's lower bound is
    the exact gain at its frequency."""
    rng = np.random.default_rng(seed)
    re = -np.geomspace(0.1, 10.0**log_fast, n) * rng.uniform(0.5, 1.5, n)
    A0 = np.diag(re)
    for i in range(0, n - 1, 3):  # a few lightly damped pairs
        w = rng.uniform(0.5, 5.0) * abs(re[i]) * 10
        A0[i, i + 1], A0[i + 1, i] = w, -w
    B0, C0 = rng.standard_normal((n, 2)), rng.standard_normal((2, n))
    D = rng.standard_normal((2, 2)) * rng.choice([0.0, 0.1])
    U, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Vt, _ = np.linalg.qr(rng.standard_normal((n, n)))
    Tm = U @ np.diag(np.geomspace(1.0, 10.0**log_cond, n)) @ Vt
    A, B, C = Tm @ A0 @ np.linalg.inv(Tm), Tm @ B0, C0 @ np.linalg.inv(Tm)
    truth, _ = dense_sweep(A0, B0, C0, D, num=800)
    own, _ = dense_sweep(A, B, C, D, num=800)
    own_tol = max(SWEEP_TOL, 10 * np.finfo(float).eps * resolvent_condition(A))
    for method in ("auto", "ab13dd"):
        value = hinf_norm((A, B, C, D), method=method)
        assert value >= truth * (1 - max(SWEEP_TOL, own_tol)) and value >= own * (1 - own_tol)
    p = hinf_peak((A, B, C, D))
    assert p.value >= own * (1 - own_tol) and p.lower <= p.value * (1 + 1e-12)
    if p.attained:
        assert p.lower == pytest.approx(np.linalg.norm(fr(A, B, C, D, p.frequency), 2), rel=1e-9)


def test_ill_conditioned_modal_form_is_verified_against_the_realization():
    """Above VERIFY_CONDITION the modal norm is accepted only after a linear-solve check (so without the
    state matrix it declines), and then it agrees with AB13DD."""
    rng = np.random.default_rng(1)
    n = 6
    Tm = np.linalg.qr(rng.standard_normal((n, n)))[0] @ np.diag(np.geomspace(1, 1e5, n))
    Tm = Tm @ np.linalg.qr(rng.standard_normal((n, n)))[0]  # non-orthogonal eigenvectors
    A = Tm @ np.diag(-np.arange(1.0, n + 1)) @ np.linalg.inv(Tm)
    B, C, D = Tm @ rng.standard_normal((n, 1)), rng.standard_normal((1, n)) @ np.linalg.inv(Tm), np.zeros((1, 1))
    mf = modal.modal_form(A)
    assert mf is not None and mf.condition > modal.VERIFY_CONDITION
    assert modal.modal_hinf_norm(mf, B, C, D) is None
    value, freq = modal.modal_hinf_norm(mf, B, C, D, A=A)
    assert value == pytest.approx(hinf_norm((A, B, C, D), method="ab13dd"), rel=1e-8)
    assert value == pytest.approx(np.linalg.norm(fr(A, B, C, D, freq), 2), rel=modal.MODAL_CHECK * 10)
