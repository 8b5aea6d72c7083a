"""The H∞ norm (linalg/norms.py, hinf_norm and stable_peak_gain): inf when unstable, hidden marginal modes
removed, agreement with sweeps and AB13DD."""

import control
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.closed_loop import closed_loop, t_zd
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import (
    STABILITY_TOL,
    hinf_norm,
    is_stable,
    remove_hidden_marginal_modes,
    stable_peak_gain,
)
from retrofit_control.model.interconnect import preexisting_system
from retrofit_control.model.oscillators import paper_network
from strategies import fr, resolvent_condition, sweep_peak


def _random_stable(rng, n, m, p, with_d):
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    return LTI(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), D)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 8),
    m=st.integers(1, 3),
    p=st.integers(1, 3),
    with_d=st.booleans(),
)
@example(seed=386, n=7, m=3, p=2, with_d=False)  # a resonance sharper than the 400-point sweep: it saw 58.2 of 60.3
def test_norm_agrees_with_dense_sweep(seed, n, m, p, with_d):
    """No frequency of a dense sweep exceeds the norm, and the norm is attained at its frequency (so it is the
    maximum, not an overestimate).  The sweep alone is not dense enough near a sharp resonance: there the norm is
    checked against the sweep refined around the poles' frequencies as well."""
    sys = _random_stable(np.random.default_rng(seed), n, m, p, with_d)
    val, freq = hinf_norm(sys, return_frequency=True)
    peak = sweep_peak(sys, wmin=1e-3, wmax=1e3, num=400)
    lam = np.linalg.eigvals(sys.A)
    near = np.abs(lam.imag)[:, None] + np.abs(lam.real)[:, None] * np.linspace(-3.0, 3.0, 121)[None, :]
    ws = near[near > 0]
    gains = [np.linalg.norm(fr(sys.A, sys.B, sys.C, sys.D, w), 2) for w in ws]
    if ws.size:
        best, step = float(ws[int(np.argmax(gains))]), 0.05 * float(np.min(np.abs(lam.real)))
        for _ in range(6):  # zoom on the best point: 41 frequencies across ±step, step / 20 each round
            grid = best + step * np.linspace(-1.0, 1.0, 41)
            g = [np.linalg.norm(fr(sys.A, sys.B, sys.C, sys.D, w), 2) for w in grid[grid > 0]]
            best, step = float(grid[grid > 0][int(np.argmax(g))]), step / 20
            gains.append(max(g))
        peak = max(peak, *gains)
    assert peak <= val * (1 + 1e-9)
    assert val <= peak * (1 + 1e-6)
    at_peak = np.linalg.norm(sys.D, 2) if np.isinf(freq) else np.linalg.norm(fr(sys.A, sys.B, sys.C, sys.D, freq), 2)
    assert at_peak == pytest.approx(val, rel=1e-6)


def test_flat_peak_missed_by_ab13dd_at_tight_tolerance():
    """Regression: AB13DD at tol = 1e-10 returned ‖D‖ = 0.99603 for this system; its peak is 0.99800."""
    sys = _random_stable(np.random.default_rng(16624585), 2, 1, 1, True)
    val = hinf_norm(sys)
    assert val == pytest.approx(sweep_peak(sys), rel=1e-9)
    assert val > np.linalg.norm(sys.D, 2) * 1.001


def test_norm_of_lightly_damped_peak():
    """A sharp resonance (damping 1e-3) that a coarse sweep misses."""
    wn, zeta = 7.3, 1e-3
    sys = LTI([[0, 1], [-(wn**2), -2 * zeta * wn]], [[0], [1]], [[1, 0]], [[0]])
    exact = 1 / (2 * zeta * wn**2 * np.sqrt(1 - zeta**2))
    val, freq = hinf_norm(sys, return_frequency=True)
    assert val == pytest.approx(exact, rel=1e-8)
    assert freq == pytest.approx(wn * np.sqrt(1 - 2 * zeta**2), rel=1e-6)


def test_first_order_and_control_norm():
    sys = LTI([[-2.0]], [[3.0]], [[1.0]], [[0.5]])
    assert hinf_norm(sys) == pytest.approx(2.0, rel=1e-10)  # peak at ω = 0: 3/2 + 0.5
    ss = sys.to_statespace()
    assert hinf_norm(ss) == pytest.approx(control.norm(ss, p="inf"), rel=1e-8)
    assert hinf_norm((sys.A, sys.B, sys.C, sys.D)) == pytest.approx(2.0, rel=1e-10)


def test_unstable_systems_are_inf():
    # strictly unstable, observable and controllable: AB13DD alone would give a finite L∞ value
    assert hinf_norm(LTI([[1.0]], [[1.0]], [[1.0]], [[0.0]])) == np.inf
    assert hinf_norm(LTI([[1.0]], [[1.0]], [[1.0]], [[0.0]]), return_frequency=True)[0] == np.inf
    # strictly unstable but unobservable: still internally unstable, never removed
    A = np.diag([1.0, -1.0])
    assert hinf_norm(LTI(A, [[1.0], [1.0]], [[0.0, 1.0]], [[0.0]])) == np.inf
    # marginal and both observable and controllable: integrator, undamped oscillator
    assert hinf_norm(LTI([[0.0]], [[1.0]], [[1.0]], [[0.0]])) == np.inf
    assert hinf_norm(LTI([[0.0, 1.0], [-4.0, 0.0]], [[0.0], [1.0]], [[0.0, 1.0]], [[0.0]])) == np.inf
    # a tiny positive real part beyond the marginal tolerance
    assert hinf_norm(LTI([[1e-5]], [[1.0]], [[1.0]], [[0.0]])) == np.inf
    assert not is_stable(np.array([[0.0]]))
    assert is_stable(np.array([[-1.0]]))
    assert is_stable(np.zeros((0, 0)))


@pytest.mark.parametrize("hide", ["unobservable", "uncontrollable"])
def test_hidden_marginal_mode_removed(hide):
    """0 ⊕ (−1): the integrator is hidden, the norm is that of 1/(s+1) (= 1), not inf."""
    A = np.array([[0.0, 0.3], [0.0, -1.0]]) if hide == "unobservable" else np.array([[0.0, 0.0], [0.3, -1.0]])
    B = np.array([[0.7], [1.0]]) if hide == "unobservable" else np.array([[0.0], [1.0]])
    C = np.array([[0.0, 1.0]]) if hide == "unobservable" else np.array([[0.7, 1.0]])
    T = np.array([[1.0, 2.0], [0.5, 1.5]])  # hide the structure behind a similarity transform
    Ti = np.linalg.inv(T)
    sys = LTI(T @ A @ Ti, T @ B, C @ Ti, [[0.0]])
    assert hinf_norm(sys) == pytest.approx(1.0, rel=1e-8)
    A2, B2, C2, rep = remove_hidden_marginal_modes(sys.A, sys.B, sys.C)
    assert rep.stable and rep.removed.size == 1 and abs(rep.removed[0]) < 1e-12
    assert A2.shape == (1, 1) and A2[0, 0] == pytest.approx(-1.0)


def test_hidden_oscillatory_marginal_pair_removed():
    """An undamped mode pair ±2j unobservable from the output."""
    A = np.zeros((3, 3))
    A[:2, :2] = [[0.0, 2.0], [-2.0, 0.0]]
    A[2, 2] = -0.5
    A[0, 2] = 1.0
    sys = LTI(A, [[1.0], [1.0], [1.0]], [[0.0, 0.0, 1.0]], [[0.0]])
    assert hinf_norm(sys) == pytest.approx(2.0, rel=1e-8)  # 1/(s+0.5) at ω = 0


def test_one_unobservable_and_one_uncontrollable_marginal_mode():
    """Two integrators, one hidden from the output and the other from the input: G(s) = 1/(s+1)."""
    A = np.diag([0.0, 0.0, -1.0])
    A[0, 2] = 0.4  # unobservable integrator driven by the stable state
    A[2, 1] = 0.6  # uncontrollable integrator feeding the stable state
    B = np.array([[1.0], [0.0], [1.0]])
    C = np.array([[0.0, 1.0, 1.0]])
    sys = LTI(A, B, C, [[0.0]])
    # G(s) = C (sI − A)⁻¹ B: only the stable state is both reachable and observable
    assert np.linalg.norm(fr(A, B, C, None, 0.3)) == pytest.approx(abs(1 / (0.3j + 1)), rel=1e-12)
    assert hinf_norm(sys) == pytest.approx(1.0, rel=1e-8)


def test_oscillator_network_preexisting_norm_is_finite():
    """The network's common angle is marginal and unobservable from z = θ̇: finite norm, equal to a sweep."""
    net = paper_network(4.0)
    pre = preexisting_system(net.subsystem, net.environment)
    Tzd = pre.select(outputs=list(range(net.subsystem.dims.z)), inputs=list(range(net.subsystem.dims.d)))
    assert np.sum(np.abs(np.linalg.eigvals(Tzd.A)) < 1e-9) == 1
    val = hinf_norm(Tzd)
    assert np.isfinite(val)
    peak = sweep_peak(Tzd, wmin=1e-2, wmax=1e2, num=2000)
    assert peak <= val * (1 + 1e-9)
    assert val == pytest.approx(peak, rel=1e-6)
    assert val == pytest.approx(hinf_norm(t_zd(closed_loop(net.subsystem, net.environment, None), net.subsystem)))
    # with y = θ in the output the common angle becomes visible: inf
    assert hinf_norm(pre) == np.inf


def test_static_gain_and_empty_cases():
    D = np.array([[3.0, 4.0], [0.0, 0.0]])
    assert hinf_norm(LTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), D)) == pytest.approx(5.0)
    val, freq = hinf_norm(LTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), D), return_frequency=True)
    assert (val, freq) == (pytest.approx(5.0), 0.0)
    # no inputs or no outputs: the transfer matrix is empty, its norm 0
    assert hinf_norm(LTI([[-1.0]], np.zeros((1, 0)), [[1.0]], np.zeros((1, 0)))) == 0.0
    assert hinf_norm(LTI([[-1.0]], [[1.0]], np.zeros((0, 1)), np.zeros((0, 1)))) == 0.0
    assert hinf_norm(LTI(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0)))) == 0.0
    # zero dynamic part: the norm is ‖D‖
    assert hinf_norm(LTI([[-1.0]], [[0.0]], [[0.0]], [[2.0]])) == pytest.approx(2.0)


def test_ab13dd_failure_falls_back_to_an_equivalent_realization():
    """AB13DD does not converge on ‖Ḡ − Ḡ_apx‖ (static model, k_c = 6.5, 60 states); the norm retries on an
    equivalent realization, warns, and agrees with a dense frequency sweep and with the modal method."""
    import warnings

    from retrofit_control.envmodels.reduction import static_model
    from retrofit_control.linalg.norms import NormFallbackWarning
    from retrofit_control.model.interconnect import modeling_error
    from retrofit_control.model.oscillators import paper_network

    E = paper_network(6.5).environment
    delta = modeling_error(E, static_model(E).model).as_lti()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NormFallbackWarning)
        value = hinf_norm(delta, method="ab13dd")
    assert any(issubclass(c.category, NormFallbackWarning) for c in caught)
    omega = np.linspace(0.0, 8.0, 4001)
    sweep = max(np.linalg.norm(G, 2) for G in delta.freqresp(omega))
    assert sweep <= value * (1 + 1e-9)
    assert value == pytest.approx(sweep, rel=1e-3)
    assert hinf_norm(delta, method="modal") == pytest.approx(value, rel=1e-8)


def test_a_stable_visible_mode_is_never_removed_at_large_scale():
    """diag(−0.1, −1e8): ‖A‖₁ = 1e8 put the visible −0.1 mode inside an old marginal band |Re λ| ≤ 1e-8‖A‖₁
    and the norm came out 1.0 instead of 11 (review finding); a mode that passes the stability verdict is
    never a removal candidate, in the modal and the Schur rule alike."""
    A = np.diag([-0.1, -1e8])
    B = np.array([[1.0], [1.0]])
    C = np.array([[1.0, 1e8]])
    D = np.zeros((1, 1))
    for method in ("auto", "modal", "ab13dd"):
        assert hinf_norm((A, B, C, D), method=method) == pytest.approx(11.0, rel=1e-9)
    _, _, _, rep = remove_hidden_marginal_modes(A, B, C)
    assert rep.removed.size == 0 and rep.stable


def test_slow_observable_marginal_pair_is_not_removed():
    """A marginal pair ±1e-3 j, weakly observable (c = 1e-6) and controllable: unstable (inf) for both rules.
    The Schur rule used to scale the block by max(1, ‖T‖) and lost one observable direction (review)."""
    w0, c = 1e-3, 1e-6
    A = np.zeros((3, 3))
    A[0, 1], A[1, 0], A[2, 2] = w0, -w0, -1.0
    B = np.array([[0.0], [1.0], [1.0]])
    C = np.array([[c, 0.0, 1.0]])
    D = np.zeros((1, 1))
    assert hinf_norm((A, B, C, D)) == np.inf
    assert hinf_norm((A, B, C, D), method="ab13dd") == np.inf


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 20),
    m=st.integers(1, 3),
    p=st.integers(1, 3),
    abscissa=st.sampled_from([-1.0, -1e-3, -1e-9, 0.0, 1e-9, 1e-3, 1.0]),
    defective=st.booleans(),
    with_d=st.booleans(),
)
def test_stable_peak_gain(seed, n, m, p, abscissa, defective, with_d):
    """stable_peak_gain(A, B, C, D) = (is_stable(A), AB13DD norm) on random matrices with a prescribed
    spectral abscissa (±1e-9 and 0 relative to max(1, ‖A‖₁), i.e. on either side of and at the stability
    margin STABILITY_TOL = 1e-10), some with a Jordan block (no modal form): the norm is inf exactly when
    not stable, and no mode is removed.  The norm is compared to rel 1e-7, or 10·eps·resolvent_condition
    when larger (the nearly marginal draws)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    if defective and n >= 2:
        A[:2, :2] = [[0.0, 1.0], [0.0, 0.0]]
        A[2:, :2] = 0.0
    A = A - np.max(np.linalg.eigvals(A).real) * np.eye(n)
    scale = max(1.0, float(np.linalg.norm(A, 1)))
    target = abscissa * scale if abs(abscissa) < 1e-6 else abscissa
    A = A + target * np.eye(n)
    sa = float(np.max(np.linalg.eigvals(A).real))
    B, C = rng.standard_normal((n, m)), rng.standard_normal((p, n))
    D = rng.standard_normal((p, m)) if with_d else np.zeros((p, m))
    stable, val = stable_peak_gain(A, B, C, D)
    assert stable == is_stable(A)
    if target != 0 and abs(sa - target) <= 0.1 * abs(target):  # the prescribed abscissa is what is computed
        assert stable == (target < 0)
    if not stable:
        assert val == np.inf
        return
    assert sa < -STABILITY_TOL * scale
    # the −1e-9 cases have peaks ~1e9 times the data: their conditioning sets the tolerance
    rtol = max(1e-7, 10 * np.finfo(float).eps * resolvent_condition(A))
    assert val == pytest.approx(hinf_norm(LTI(A, B, C, D), method="ab13dd"), rel=rtol)


def test_stable_peak_gain_keeps_hidden_marginal_modes():
    """Unlike hinf_norm, stable_peak_gain removes nothing: an unobservable integrator makes it (False, inf)."""
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    B, C, D = np.array([[0.0], [1.0]]), np.array([[0.0, 1.0]]), np.zeros((1, 1))
    assert stable_peak_gain(A, B, C, D) == (False, np.inf)
    assert hinf_norm(LTI(A, B, C, D)) == pytest.approx(1.0, rel=1e-9)
