"""The modal H∞ norm and modal forms (linalg/modal.py) and their use in norms.hinf_norm (issue 5).

References are independent of the modal code: SLICOT AB13DD (``hinf_norm(..., method="ab13dd")``), dense
frequency sweeps by ``numpy.linalg.solve`` of ``C (jωI − A)⁻¹ B + D``, the Schur-based stability rule and
eigendecompositions of the assembled matrices.
"""

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from retrofit_control.errors import RetrofitError
from retrofit_control.linalg import modal
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import (
    COUPLING_TOL,
    MARGINAL_TOL,
    STABILITY_TOL,
    hinf_norm,
    stability_from_modal_form,
    stability_up_to_hidden_modes,
    stable_peak_gain,
)
from strategies import match_eigenvalues, resolvent_condition


def _real_block(lam_re: float, lam_im: float) -> np.ndarray:
    return np.array([[lam_re, lam_im], [-lam_im, lam_re]])


def _pole_blocks(rng: np.random.Generator, n: int) -> np.ndarray:
    """Real block-diagonal matrix of order n with a mix of poles over a wide range of time scales.

    Kinds: lightly damped pairs (ζ down to 1e-3), well-damped pairs, real poles spread over four decades
    around a random overall scale, and slow real poles near −1e-3.
    """
    w0 = 10 ** rng.uniform(-1, 1)
    blocks, k = [], 0
    while k < n:
        kinds = ["light", "pair", "real", "slow"] if n - k >= 2 else ["real", "slow"]
        kind = kinds[int(rng.integers(len(kinds)))]
        if kind in ("light", "pair"):
            wn = w0 * 10 ** rng.uniform(-1.5, 1.5)
            zeta = 10 ** rng.uniform(-3, -1) if kind == "light" else rng.uniform(0.05, 0.95)
            blocks.append(_real_block(-zeta * wn, wn * np.sqrt(1 - zeta**2)))
            k += 2
        elif kind == "real":
            blocks.append(np.array([[-w0 * 10 ** rng.uniform(-2, 2)]]))
            k += 1
        else:
            blocks.append(np.array([[-1e-3 * rng.uniform(0.5, 2.0)]]))
            k += 1
    return sla.block_diag(*blocks)


def _similarity(rng: np.random.Generator, n: int, cond: float) -> np.ndarray:
    """Random invertible matrix with condition number ``cond``."""
    Q1 = np.linalg.qr(rng.standard_normal((n, n)))[0]
    Q2 = np.linalg.qr(rng.standard_normal((n, n)))[0]
    s = np.geomspace(1.0, cond, n) if n > 1 else np.ones(1)
    return Q1 @ np.diag(rng.permutation(s)) @ Q2


def random_stable_system(rng: np.random.Generator, n: int, m: int, p: int, with_d: bool, kind: str) -> LTI:
    """``"structured"``: the poles of :func:`_pole_blocks` behind a similarity of condition ≤ 30;
    ``"dense"``: a Gaussian matrix shifted to a spectral abscissa in [−1, −1e-3]."""
    if kind == "structured":
        T = _similarity(rng, n, 10 ** rng.uniform(0, 1.5))
        A = T @ _pole_blocks(rng, n) @ np.linalg.inv(T)
    else:
        A = rng.standard_normal((n, n))
        A -= (np.max(np.linalg.eigvals(A).real) + 10 ** rng.uniform(-3, 0)) * np.eye(n)
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    return LTI(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), D)


def norm_condition(A: np.ndarray, skip_marginal: bool = False) -> float:
    """Estimate of the sensitivity of a peak gain to a relative backward error of A (numpy only):
    ‖A‖₂ · maxᵢ κᵢ / |Re λᵢ| (κᵢ the eigenvalue condition number in A), over all modes or only the
    non-marginal ones."""
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V)
    kappa = np.linalg.norm(V, axis=0) * np.linalg.norm(W, axis=1)
    keep = np.ones(lam.size, dtype=bool)
    if skip_marginal:
        keep = np.abs(lam.real) > 10 * MARGINAL_TOL * max(1.0, float(np.linalg.norm(A, 1)))
    return float(np.linalg.norm(A, 2) * np.max(kappa[keep] / np.abs(lam.real[keep]), initial=0.0))


def gains(sys: LTI, w: np.ndarray) -> np.ndarray:
    """σ̄(C (jωI − A)⁻¹ B + D) at each ω, by a batched dense solve."""
    n = sys.A.shape[0]
    M = 1j * np.asarray(w, dtype=float)[:, None, None] * np.eye(n)[None] - sys.A[None]
    X = np.linalg.solve(M, np.broadcast_to(sys.B.astype(complex), (len(w),) + sys.B.shape))
    G = sys.C[None] @ X + sys.D[None]
    return np.linalg.norm(G, 2, axis=(1, 2))


def dense_sweep(sys: LTI, num: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """ω = 0, the poles' |Im λ| and ``num`` log-spaced points over [1e-3 min|λ|, 1e3 max|λ|]; the gains."""
    lam = np.linalg.eigvals(sys.A)
    mag = np.abs(lam)
    grid = np.concatenate([[0.0], np.abs(lam.imag), mag, np.geomspace(1e-3 * mag.min(), 1e3 * mag.max(), num)])
    grid = np.unique(grid)
    return grid, gains(sys, grid)


def gain_at(sys: LTI, w: float) -> float:
    if np.isinf(w):
        return float(np.linalg.norm(sys.D, 2))
    return float(gains(sys, np.array([w]))[0])


def _hidden(A: np.ndarray, B: np.ndarray, C: np.ndarray, rng) -> LTI:
    """(A, B, C, 0) behind a random similarity transform of moderate condition."""
    T = _similarity(rng, A.shape[0], 5.0)
    Ti = np.linalg.inv(T)
    return LTI(T @ A @ Ti, T @ B, C @ Ti, np.zeros((C.shape[0], B.shape[1])))


SYSTEM_ARGS = dict(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 30),
    m=st.integers(1, 4),
    p=st.integers(1, 4),
    with_d=st.booleans(),
    kind=st.sampled_from(["structured", "dense"]),
)


@settings(max_examples=60, deadline=None)
@given(**SYSTEM_ARGS)
def test_modal_norm_agrees_with_ab13dd_and_dense_sweep(seed, n, m, p, with_d, kind):
    """method="modal" (when it does not raise) equals AB13DD to rel 1e-7; no frequency of a dense sweep
    (thousands of log-spaced points, the poles' |Im λ|) has a gain above it by more than rel 1e-8; the
    returned frequency attains the value (rel 1e-8), or is inf with value ‖D‖.

    Only draws whose peak gain is well conditioned (``norm_condition`` ≤ 1e7) are used: beyond it the
    backward error of any algorithm moves the norm by more than the tolerance.
    """
    sys = random_stable_system(np.random.default_rng(seed), n, m, p, with_d, kind)
    assume(norm_condition(sys.A) <= 1e7)
    try:
        val, freq = hinf_norm(sys, method="modal", return_frequency=True)
    except RetrofitError:
        assume(False)
    ref = hinf_norm(sys, method="ab13dd")
    assert np.isfinite(val) and val == pytest.approx(ref, rel=1e-7)
    grid, g = dense_sweep(sys)
    k = int(np.argmax(g))
    assert g[k] <= val * (1 + 1e-8), f"sweep gain {g[k]} at ω = {grid[k]} above the modal norm {val}"
    if np.isinf(freq):
        assert val == pytest.approx(np.linalg.norm(sys.D, 2), rel=1e-12)
    else:
        assert freq >= 0
        assert gain_at(sys, freq) == pytest.approx(val, rel=1e-8)


def test_modal_norm_of_sharp_resonances_at_several_time_scales():
    """Two resonances (ζ = 1e-3) three decades apart plus a slow real pole: the exact peak of each
    resonance is known; the modal norm finds the larger one to rel 1e-8 at its frequency."""
    A = sla.block_diag(_real_block(-1e-3 * 0.05, 0.05), _real_block(-1e-3 * 50.0, 50.0), [[-1e-3]])
    B = np.array([[0.0], [1e-2], [0.0], [50.0], [1e-6]])
    C = np.array([[1.0, 0.0, 1.0, 0.0, 1.0]])
    sys = _hidden(A, B, C, np.random.default_rng(3))
    val, freq = hinf_norm(sys, method="modal", return_frequency=True)
    ref = hinf_norm(sys, method="ab13dd")
    assert val == pytest.approx(ref, rel=1e-7)
    g = dense_sweep(sys, num=20000)[1]
    assert g.max() <= val * (1 + 1e-8)
    assert gain_at(sys, freq) == pytest.approx(val, rel=1e-8)
    assert freq == pytest.approx(0.05, rel=2e-3) or freq == pytest.approx(50.0, rel=2e-3)


def _flat_low_frequency_peak() -> LTI:
    """Poles −93.8, −34.5, −1.12e-3, −7.74e-4 (a 5-decade spread); the gain peaks at ω ≈ 2.34e-4, 0.2 %
    above the DC gain."""
    A = np.array([
        [-150.64009728723747, 73.30450560190525, 35.75993405934816, 33.50236205198697],
        [53.29271195635823, -73.19163561160667, -17.688153969332, -6.735721362444993],
        [-86.95964400242477, 59.09196914728451, 22.430205560172208, 17.523504643909884],
        [-351.5115077128192, 218.4356928799672, 88.49503573235415, 73.04568135931702],
    ])
    B = np.array([[-1.8773896290790248], [0.15788440455577582], [0.4672327544049728], [0.2649938619554166]])
    C = np.array([[-0.5905121760104582, -1.6911478485826392, -1.278108722589285, 0.5207754106139902]])
    return LTI(A, B, C, np.zeros((1, 1)))


def test_modal_finds_a_flat_peak_below_the_slow_poles():
    """The modal norm of :func:`_flat_low_frequency_peak` is attained (direct solve) and 0.2 % above the DC
    gain, and no frequency of a dense sweep exceeds it."""
    sys = _flat_low_frequency_peak()
    val, freq = hinf_norm(sys, method="modal", return_frequency=True)
    assert gain_at(sys, freq) == pytest.approx(val, rel=1e-8)
    assert val > 1.002 * gain_at(sys, 0.0)
    assert freq == pytest.approx(2.344e-4, rel=1e-2)
    assert dense_sweep(sys, num=20000)[1].max() <= val * (1 + 1e-8)
    assert hinf_norm(sys) == pytest.approx(val, rel=1e-9)


def test_ab13dd_reference_finds_a_flat_peak_below_the_slow_poles():
    """The AB13DD method on :func:`_flat_low_frequency_peak` returns at least the gain attained at the
    modal peak frequency.  Regression: SLICOT AB13DD (tol 1e-10) returns the DC gain 958.0248 (the peak is
    959.9538), and the cross-check sweep of _sweep_polish started at 1e-4·max|λ|, above the slow poles."""
    sys = _flat_low_frequency_peak()
    attained = gain_at(sys, 2.3438308e-4)
    assert hinf_norm(sys, method="ab13dd") >= attained * (1 - 1e-9)


@settings(max_examples=40, deadline=None)
@given(**SYSTEM_ARGS)
def test_auto_agrees_with_ab13dd(seed, n, m, p, with_d, kind):
    """method="auto" (modal, AB13DD fallback) never differs from AB13DD by more than rel 1e-7, and its
    returned frequency attains the value."""
    sys = random_stable_system(np.random.default_rng(seed), n, m, p, with_d, kind)
    assume(norm_condition(sys.A) <= 1e7)
    val, freq = hinf_norm(sys, return_frequency=True)
    assert val == pytest.approx(hinf_norm(sys, method="ab13dd"), rel=1e-7)
    assert gain_at(sys, freq) == pytest.approx(val, rel=1e-8)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(2, 5),
    extra=st.integers(0, 6),
    log_eps=st.floats(-16, -2),
    perturb=st.booleans(),
    m=st.integers(1, 3),
    p=st.integers(1, 3),
)
def test_auto_on_nearly_defective_matrices(seed, k, extra, log_eps, perturb, m, p):
    """Jordan blocks (exact, or perturbed by 10^log_eps so that the eigenvector condition passes through
    modal.MAX_CONDITION) inside a larger stable system: either the modal form is refused (None, and
    method="modal" raises RetrofitError) or the modal norm is right; "auto" always equals AB13DD to
    rel 1e-7.  Draws whose frequency response is ill-conditioned (``resolvent_condition`` > 1e7) are
    skipped: rounding alone then moves the norm by more than the tolerance."""
    rng = np.random.default_rng(seed)
    a = 10 ** rng.uniform(-1, 1)
    J = -a * np.eye(k) + np.diag(np.full(k - 1, a * 10 ** rng.uniform(-1, 0.3)), 1)
    if perturb:
        J = J + 10**log_eps * a * rng.standard_normal((k, k))
    Ab = sla.block_diag(J, _pole_blocks(rng, extra)) if extra else J
    n = Ab.shape[0]
    T = _similarity(rng, n, 10.0)
    A = T @ Ab @ np.linalg.inv(T)
    assume(np.max(np.linalg.eigvals(A).real) < -1e-6 and resolvent_condition(A) <= 1e7)
    sys = LTI(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m)))
    ref = hinf_norm(sys, method="ab13dd")
    mf = modal.modal_form(A)
    event("modal form refused" if mf is None else "modal form accepted")
    if mf is None:
        with pytest.raises(RetrofitError):
            hinf_norm(sys, method="modal")
    else:
        assert mf.condition <= modal.MAX_CONDITION
        try:
            assert hinf_norm(sys, method="modal") == pytest.approx(ref, rel=1e-7)
        except RetrofitError:
            pass
    val, freq = hinf_norm(sys, method="auto", return_frequency=True)
    assert val == pytest.approx(ref, rel=1e-7)
    assert gain_at(sys, freq) == pytest.approx(val, rel=1e-7)


def test_exact_jordan_block_falls_back():
    """[[−1, 1], [0, −1]]: no modal form; "modal" raises, "auto" gives AB13DD's value, which is the
    exact peak of 1/(s+1)² + 1/(s+1) at ω = 0 (= 2)."""
    A = np.array([[-1.0, 1.0], [0.0, -1.0]])
    sys = LTI(A, [[1.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    assert modal.modal_form(A) is None
    with pytest.raises(RetrofitError):
        hinf_norm(sys, method="modal")
    assert hinf_norm(sys) == pytest.approx(2.0, rel=1e-9)
    assert hinf_norm(sys, method="ab13dd") == pytest.approx(2.0, rel=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n1=st.integers(1, 12),
    n2=st.integers(1, 12),
    coupling=st.floats(1e-3, 1e2),
    pass_scale=st.booleans(),
)
def test_block_lower_triangular_modal_form(seed, n1, n2, coupling, pass_scale):
    """Modal form of [[A₁₁, 0], [A₂₁, A₂₂]] from the blocks' forms: eigenvalues equal (as multisets) to
    those of the assembled matrix's modal_form; V diag(λ) W reconstructs the matrix and W V = I (to a
    tolerance scaled by the reported condition number); the scale is ‖A‖₁ when given, an upper bound of
    it otherwise."""
    rng = np.random.default_rng(seed)
    if rng.uniform() < 0.5:
        T = _similarity(rng, n1, 3.0)
        A11 = T @ _pole_blocks(rng, n1) @ np.linalg.inv(T)
    else:
        A11 = rng.standard_normal((n1, n1))
    A22 = rng.standard_normal((n2, n2)) - rng.uniform(0, 2) * np.eye(n2)
    A21 = coupling * rng.standard_normal((n2, n1))
    A = np.block([[A11, np.zeros((n1, n2))], [A21, A22]])
    up, lo = modal.modal_form(A11), modal.modal_form(A22)
    assume(up is not None and lo is not None)
    scale = max(1.0, float(np.linalg.norm(A, 1)))
    mf = modal.block_lower_triangular_modal_form(up, lo, A21, scale if pass_scale else None)
    full = modal.modal_form(A)
    # ‖vᵢ‖‖wᵢ‖ with wᵢvᵢ = 1 is the eigenvalue condition number, a property of A: both forms agree on it
    if mf is None:
        assert full is None or full.condition > 0.5 * modal.MAX_CONDITION
        return
    if full is not None:
        assert mf.condition == pytest.approx(full.condition, rel=1e-6)
    n = n1 + n2
    assert mf.V.shape == mf.W.shape == (n, n) and mf.lam.shape == (n,)
    assert mf.condition <= modal.MAX_CONDITION
    ref_lam = full.lam if full is not None else np.linalg.eigvals(A)
    cond = mf.condition
    assert match_eigenvalues(mf.lam, ref_lam) <= 1e-13 * scale * cond
    err = np.linalg.norm(mf.V @ np.diag(mf.lam) @ mf.W - A, 2)
    assert err <= 1e-13 * scale * cond
    assert np.linalg.norm(mf.W @ mf.V - np.eye(n), 2) <= 1e-12 * cond
    # eigenvector property column by column: A vᵢ = λᵢ vᵢ
    res = np.linalg.norm(A @ mf.V - mf.V * mf.lam[None, :], axis=0) / np.linalg.norm(mf.V, axis=0)
    assert res.max() <= 1e-12 * scale
    # the reported condition number is that of (V, W)
    assert cond == pytest.approx(np.max(np.linalg.norm(mf.V, axis=0) * np.linalg.norm(mf.W, axis=1)), rel=1e-12)
    if pass_scale:
        assert mf.scale == scale
    else:
        assert mf.scale >= scale * (1 - 1e-12)


def test_block_lower_triangular_refuses_a_shared_eigenvalue():
    """Both blocks have the eigenvalue −1 exactly: the Sylvester equation is singular, the result None
    (whether the coupling of the shared pair is zero or not).  Nearly shared with a strong coupling
    (eigenvector condition ~1e9): None too, like the assembled matrix's modal_form."""
    up = modal.modal_form(np.diag([-1.0, -2.0]))
    lo = modal.modal_form(np.diag([-3.0, -1.0]))
    for A21 in (np.ones((2, 2)), np.array([[0.0, 1.0], [0.0, 1.0]]), np.array([[1.0, 0.0], [1.0, 0.0]])):
        assert modal.block_lower_triangular_modal_form(up, lo, A21) is None
    A = np.array([[-1.0, 0.0], [1.0, -1.0 - 1e-9]])
    near = modal.block_lower_triangular_modal_form(modal.modal_form(A[:1, :1]), modal.modal_form(A[1:, 1:]), A[1:, :1])
    assert near is None and modal.modal_form(A) is None
    # distinct eigenvalues: accepted
    lo2 = modal.modal_form(np.diag([-3.0, -4.0]))
    assert modal.block_lower_triangular_modal_form(up, lo2, np.ones((2, 2))) is not None


def test_block_lower_triangular_norm_equals_direct():
    """A norm computed from the assembled block form equals the one from the whole matrix's form."""
    from retrofit_control.linalg.norms import hinf_norm_from_modal_form

    rng = np.random.default_rng(11)
    A11 = _pole_blocks(rng, 5)
    A22 = rng.standard_normal((7, 7)) - 4 * np.eye(7)
    A21 = rng.standard_normal((7, 5))
    A = np.block([[A11, np.zeros((5, 7))], [A21, A22]])
    B, C = rng.standard_normal((12, 2)), rng.standard_normal((3, 12))
    D = np.zeros((3, 2))
    mf = modal.block_lower_triangular_modal_form(modal.modal_form(A11), modal.modal_form(A22), A21)
    assert mf is not None
    a = hinf_norm_from_modal_form(mf, B, C, D)
    assert a is not None
    assert a[0] == pytest.approx(hinf_norm(LTI(A, B, C, D), method="ab13dd"), rel=1e-7)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 10), re=st.floats(1e-6, 10.0),
       oscillatory=st.booleans(), visible=st.booleans())
def test_unstable_systems_are_inf(seed, n, re, oscillatory, visible):
    """A pole with Re λ > 0 (observable and controllable or not: never removed): inf for every method,
    and the modal stability verdict agrees with the Schur rule.  Re λ is kept above the marginal
    tolerance (MARGINAL_TOL·max(1, ‖A‖₁)), under which a hidden mode is removed by design."""
    rng = np.random.default_rng(seed)
    bad = _real_block(re, 10 ** rng.uniform(-2, 2)) if oscillatory else np.array([[re]])
    k = bad.shape[0]
    A = sla.block_diag(bad, _pole_blocks(rng, n))
    B, C = rng.standard_normal((k + n, 2)), rng.standard_normal((2, k + n))
    if not visible:
        C[:, :k] = 0.0
        A[:k, k:] = rng.standard_normal((k, n))  # unobservable, driven by the stable part
    sys = _hidden(A, B, C, rng)
    assume(re > 10 * MARGINAL_TOL * max(1.0, float(np.linalg.norm(sys.A, 1))))
    for method in ("auto", "modal", "ab13dd"):
        assert hinf_norm(sys, method=method) == np.inf
    val, freq = hinf_norm(sys, method="modal", return_frequency=True)
    assert val == np.inf and np.isnan(freq)
    verdict = stability_from_modal_form(modal.modal_form(sys.A), sys.C)
    assert verdict is not None and not verdict[0]
    schur = stability_up_to_hidden_modes(sys.A, sys.C)
    assert not schur[0] and verdict[1] == pytest.approx(schur[1], rel=1e-6)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 10), hide=st.sampled_from(["unobservable", "uncontrollable"]),
       oscillatory=st.booleans())
def test_hidden_marginal_mode_removed(seed, n, hide, oscillatory):
    """An integrator (or an undamped pair ±jω) hidden from the output or the input is removed: the norm is
    finite and equal (rel 1e-7) to the norm of the stable part alone, for "auto" and "ab13dd", and for
    "modal" unless it declines (RetrofitError, allowed by its contract); the modal rule removes exactly the
    marginal modes.

    Draws where a visible mode is ill-conditioned in the full matrix (``norm_condition`` of the
    non-marginal modes > 1e7, e.g. a slow pole close to the hidden integrator and strongly coupled to it)
    are skipped: rounding then moves the norm of the full realization by more than 1e-7.
    """
    rng = np.random.default_rng(seed)
    As = _pole_blocks(rng, n)
    Bs, Cs = rng.standard_normal((n, 2)), rng.standard_normal((2, n))
    marg = _real_block(0.0, 10 ** rng.uniform(-1, 1)) if oscillatory else np.zeros((1, 1))
    k = marg.shape[0]
    A = sla.block_diag(marg, As)
    if hide == "unobservable":  # x₀' = marg x₀ + F xₛ: not seen by C, does not feed xₛ
        A[:k, k:] = rng.standard_normal((k, n))
        B = np.vstack([rng.standard_normal((k, 2)), Bs])
        C = np.hstack([np.zeros((2, k)), Cs])
    else:  # xₛ' = Aₛ xₛ + F x₀ + Bₛ u, x₀' = marg x₀: not reached by B
        A[k:, :k] = rng.standard_normal((n, k))
        B = np.vstack([np.zeros((k, 2)), Bs])
        C = np.hstack([rng.standard_normal((2, k)), Cs])
    sys = _hidden(A, B, C, rng)
    assume(norm_condition(sys.A, skip_marginal=True) <= 1e7)
    ref = hinf_norm(LTI(As, Bs, Cs, np.zeros((2, 2))), method="ab13dd")
    assert np.isfinite(ref)
    for method in ("auto", "ab13dd"):
        assert hinf_norm(sys, method=method) == pytest.approx(ref, rel=1e-7), method
    try:
        assert hinf_norm(sys, method="modal") == pytest.approx(ref, rel=1e-7)
        event("modal computed")
    except RetrofitError:
        event("modal declined")
    verdict = modal.hidden_marginal_modes(modal.modal_form(sys.A), sys.C, sys.B, marginal_tol=MARGINAL_TOL,
                                          coupling_tol=COUPLING_TOL, stability_tol=STABILITY_TOL)
    assert verdict is not None and verdict.stable
    assert np.sort_complex(verdict.removed) == pytest.approx(np.sort_complex(np.linalg.eigvals(marg)), abs=1e-9)
    if hide == "unobservable":
        verdict = stability_from_modal_form(modal.modal_form(sys.A), sys.C)
        assert verdict is not None and verdict[0]
        assert stability_up_to_hidden_modes(sys.A, sys.C)[0]


@pytest.mark.parametrize("oscillatory", [False, True])
@pytest.mark.parametrize("re", [0.0, -1e-11, 1e-11])
def test_visible_marginal_mode_is_inf(oscillatory, re):
    """An integrator (undamped pair) that is observable and controllable makes the norm inf for every
    method, next to a stable part; so does one with Re λ = −1e-11, inside the stability margin
    (Re λ < −STABILITY_TOL·max(1, ‖A‖₁) is required), and one with Re λ = +1e-11."""
    rng = np.random.default_rng(5)
    marg = _real_block(re, 2.0) if oscillatory else np.array([[re]])
    A = sla.block_diag(marg, _pole_blocks(rng, 6))
    n = A.shape[0]
    sys = _hidden(A, rng.standard_normal((n, 2)), rng.standard_normal((2, n)), rng)
    assert abs(re) < STABILITY_TOL * max(1.0, float(np.linalg.norm(sys.A, 1)))
    for method in ("auto", "modal", "ab13dd"):
        assert hinf_norm(sys, method=method) == np.inf, method
    assert not stability_from_modal_form(modal.modal_form(sys.A), sys.C)[0]
    assert not stability_up_to_hidden_modes(sys.A, sys.C)[0]
    assert stable_peak_gain(sys.A, sys.B, sys.C, sys.D) == (False, np.inf)


def test_cached_modal_form_is_memoized_on_content():
    """An equal (copied, or non-contiguous) array returns the same object; a different array (even one
    entry changed, or the original mutated in place) returns a different, correct form."""
    rng = np.random.default_rng(7)
    A = rng.standard_normal((9, 9)) - 3 * np.eye(9)
    first = modal.cached_modal_form(A)
    assert first is not None
    assert modal.cached_modal_form(A.copy()) is first
    assert modal.cached_modal_form(np.asfortranarray(A)) is first
    assert modal.cached_modal_form(np.array(A.T).T) is first
    np.testing.assert_allclose(np.sort_complex(first.lam), np.sort_complex(np.linalg.eigvals(A)), atol=1e-12)
    B = A.copy()
    B[3, 4] += 1e-3
    other = modal.cached_modal_form(B)
    assert other is not first
    assert np.linalg.norm(other.V @ np.diag(other.lam) @ other.W - B) <= 1e-10 * np.linalg.norm(B)
    # mutating the cached array's source must not change what the cache returns for the old content
    C = A.copy()
    got = modal.cached_modal_form(C)
    assert got is first
    C[0, 0] -= 1.0
    changed = modal.cached_modal_form(C)
    assert changed is not first
    assert np.linalg.norm(changed.V @ np.diag(changed.lam) @ changed.W - C) <= 1e-10 * np.linalg.norm(C)
    assert modal.cached_modal_form(A) is first
    # a defective matrix is cached as None, consistently
    J = np.array([[-1.0, 1.0], [0.0, -1.0]])
    assert modal.cached_modal_form(J) is None and modal.cached_modal_form(J.copy()) is None
    # more distinct matrices than the cache's bound in bytes holds: the first is recomputed, still correct
    from retrofit_control.linalg.modal_cache import process_cache

    cache = process_cache()
    bound = cache.max_bytes
    cache.max_bytes = 6 * (A.nbytes + first.lam.nbytes + first.V.nbytes + first.W.nbytes)
    try:
        for k in range(8):
            modal.cached_modal_form(A + (k + 1) * np.eye(9))
            assert cache.nbytes <= cache.max_bytes
        again = modal.cached_modal_form(A)
        assert again is not first
    finally:
        cache.max_bytes = bound
    np.testing.assert_allclose(again.V @ np.diag(again.lam) @ again.W, A, atol=1e-10)


def test_rounding_sensitive_modal_form_falls_back():
    """A hidden integrator coupled to a slow visible pole (κ ≈ 3.4e3): rounding in the eigendecomposition
    moves the modal norm by ~2e-6, as modal.MODAL_ACCURACY's estimate predicts, so "modal" declines and
    "auto" (AB13DD after the Schur-based removal) matches the reduced system's norm to 1e-7."""
    from retrofit_control.linalg.norms import remove_hidden_marginal_modes

    rng = np.random.default_rng(93)
    As = _pole_blocks(rng, 7)
    Bs, Cs = rng.standard_normal((7, 2)), rng.standard_normal((2, 7))
    A = sla.block_diag(np.zeros((1, 1)), As)
    A[:1, 1:] = rng.standard_normal((1, 7))
    B = np.vstack([rng.standard_normal((1, 2)), Bs])
    C = np.hstack([np.zeros((2, 1)), Cs])
    full = _hidden(A, B, C, rng)
    Ar, Br, Cr, rep = remove_hidden_marginal_modes(full.A, full.B, full.C)
    assert rep.stable and rep.removed.size == 1
    reduced = hinf_norm(LTI(Ar, Br, Cr, full.D), method="ab13dd")
    with pytest.raises(RetrofitError):
        hinf_norm(full, method="modal")
    assert hinf_norm(full) == pytest.approx(reduced, rel=1e-7)


def test_pessimistic_rounding_estimate_is_settled_by_the_realization():
    """Paper network, k_c = 1, α = 0.01, 2-state model: nearly defective pairs make the rounding estimate of
    the cascade's modal norm exceed MODAL_ACCURACY (their residues cancel), so without the state matrix the
    modal norm declines; with it, the modal response is checked against linear solves (skipping the hidden
    common-angle mode at ω = 0, where ‖T_zd‖ peaks) and the norm is accepted and equals AB13DD's."""
    from retrofit_control.analysis.cascade import cascade
    from retrofit_control.envmodels.reduction import balanced_truncation
    from retrofit_control.linalg.norms import COUPLING_TOL, MARGINAL_TOL, STABILITY_TOL
    from retrofit_control.model.oscillators import paper_network
    from retrofit_control.synthesis.hinf import design_hinf
    from retrofit_control.synthesis.retrofit import retrofit_controller

    net = paper_network(1.0)
    G, E = net.subsystem, net.environment
    M = balanced_truncation(E, 2).model
    # at the optimum (the default γ margin gives a loop whose estimate passes)
    cas = cascade(G, E, retrofit_controller(G, design_hinf(G, M, alpha=0.01, gamma_margin=0.0), M))
    T = cas.t_zd()
    mf = cas.modal_forms[1]
    v = modal.hidden_marginal_modes(mf, T.C, T.B, marginal_tol=MARGINAL_TOL, coupling_tol=COUPLING_TOL,
                                    stability_tol=STABILITY_TOL)
    part = modal.partial_fractions(mf, T.B, T.C, T.D, v.kept)
    estimate = np.finfo(float).eps * mf.scale * np.sum(part.kappa * part.rnorm / part.lam.real**2)
    reference = hinf_norm(T, method="ab13dd", return_frequency=True)
    assert estimate > modal.MODAL_ACCURACY * reference[0]
    assert modal.modal_hinf_norm(mf, T.B, T.C, T.D, v.kept) is None
    value, freq = modal.modal_hinf_norm(mf, T.B, T.C, T.D, v.kept, A=T.A)
    assert value == pytest.approx(reference[0], rel=1e-9)
    assert freq == pytest.approx(0.0, abs=1e-6)
    assert cas.hinf_norm() == pytest.approx(reference[0], rel=1e-9)


def test_rounding_check_with_every_check_point_next_to_a_hidden_mode_declines():
    """A lightly damped visible pair at −1.5e-5 ± j next to a hidden marginal pair ±j (review finding): the
    rounding estimate is far above MODAL_ACCURACY and every check frequency sits next to the hidden pair,
    so the modal norm declines instead of accepting unchecked; "auto" then agrees with the exact peak of
    (s + d)/((s + d)² + 1) to the accuracy of AB13DD."""
    d = 1.5e-5
    A = np.zeros((5, 5))
    A[0:2, 0:2] = [[-d, 1.0], [-1.0, -d]]
    A[2:4, 2:4] = [[0.0, 1.0], [-1.0, 0.0]]
    A[4, 4] = -1e3
    A[2:4, 0:2] = 3 * np.array([[0.3, 0.1], [0.2, 0.5]])
    B = np.array([[1.0], [0.0], [1.0], [0.0], [1.0]])
    C = np.array([[1.0, 0.0, 0.0, 0.0, 0.0]])
    sys = LTI(A, B, C, np.zeros((1, 1)))
    with pytest.raises(RetrofitError):
        hinf_norm(sys, method="modal")
    w = np.linspace(1 - 1e-4, 1 + 1e-4, 20001)
    s = 1j * w
    exact = np.max(np.abs((s + d) / ((s + d) ** 2 + 1)))
    assert hinf_norm(sys) == pytest.approx(exact, rel=1e-5)


def test_complex_input_is_refused_by_the_modal_api():
    """The modal search covers ω ≥ 0 only, which is right for real systems: complex matrices are refused."""
    with pytest.raises(ValueError, match="real"):
        modal.modal_form(np.diag([-1.0, -2.0]).astype(complex))
    mf = modal.modal_form(np.diag([-1.0, -2.0]))
    with pytest.raises(ValueError, match="real"):
        modal.modal_hinf_norm(mf, np.array([[1.0], [1j]]), np.array([[1.0, 1.0]]), np.zeros((1, 1)))


def test_cached_modal_forms_are_read_only():
    """The cached form is shared between callers, so its arrays cannot be written."""
    A = np.diag([-1.0, -3.0]) + 0.1
    mf = modal.cached_modal_form(A)
    for arr in (mf.lam, mf.V, mf.W):
        with pytest.raises(ValueError):
            arr[0] = 0
