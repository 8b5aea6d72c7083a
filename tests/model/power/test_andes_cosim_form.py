"""The saturated controller in the co-simulation loop (model.power.saturated_form, model.power.andes_cosim's
cosimulate_form) on a stand-in for ANDES's stepper (a linear plant advanced exactly between samples), without ANDES:

* the loop against an independent recursion: the trapezoid rule on x_c in its own coordinates, the dead-zone
  δ = u − u_c at each sample found by a root finder (not the closed form), the ride-through latch written out again;
* nothing at its limit and no hold: a retrofit controller's saturated form with model recovery (x_aw present) is the
  linear retrofit controller discretized by Tustin (the present linear path) to rounding, on random retrofit problems;
* the refusals.
"""

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from cosim_plants import exact_zoh
from retrofit_control.errors import ParameterError, RetrofitError, ShapeError
from retrofit_control.model.power.andes_cosim import CosimMap, cosimulate, cosimulate_form
from retrofit_control.model.power.saturated_form import DiscreteForm, tustin_form
from retrofit_control.synthesis.antiwindup import saturated_controller
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.synthesis.sampled import discretize_controller
from strategies import make_case

NAMES = ("omega G 1", "delta G 1", "v Bus 1", "vout E 1")
X0 = np.array([1.0, 0.3, 1.02, 1.9])


class Plant:
    """x' = A (x − x0) + b (p − p0) + e d, advanced exactly over one sample; abs(V) of the machine is x[2]."""

    names, name = NAMES, "stand-in"

    def __init__(self, A, b, e, d, h):
        self.Phi, self.gam, self.gd = exact_zoh(A, b, e, h)
        self.d, self.x, self.p = d, X0.copy(), 0.7

    def values(self):
        return self.x.copy()

    def variable(self, model, idx, name):
        return {"omega": 0, "delta": 1, "v": 2, "vout": 3}[name]

    def parameter(self, model, idx, name):
        return 0.7

    def set_parameter(self, model, idx, name, value):
        self.p = value

    def advance(self, t):
        self.x = X0 + self.Phi @ (self.x - X0) + self.gam * (self.p - 0.7) + self.gd * self.d
        return True


def _plant(rng, nm):
    A = rng.normal(size=(4, 4)) - 3 * np.eye(4)
    M = rng.normal(size=(nm, 4))
    cmap = CosimMap(variables=NAMES, reference=X0.copy(), matrix=M, dims=(nm - 2, 1, 1), u=("E", 1, "vref0"), d=None,
                    machines=(("G", 1, 1, ("E", 1)),), controlled=0)  # fmt: skip
    return A, rng.normal(size=4), rng.normal(size=4), cmap


def _trapezoid(A, b, e, M, form_c, h, steps, d, limit, voltage, hold):
    """x_c[k] = (I − hF/2)⁻¹ ((I + hF/2) x_c[k−1] + (h/2) G (e[k−1] + e[k])), e = (m, δ), δ[k] = dz(H x_c[k] + J m[k])
    solved for δ[k] by brentq; u = 0 while held; the latch: held below ``voltage`` and ``hold`` s after."""
    F, Gm, Gd, H, J = form_c
    Phi, gam, gd = exact_zoh(A, b, e, h)
    n = F.shape[0]
    left, right = np.eye(n) - h / 2 * F, np.eye(n) + h / 2 * F
    x = np.zeros(4)
    xc_prev, e_prev = np.zeros(n), np.zeros(M.shape[0] + 1)
    low, release, us, raws, holds = False, -np.inf, [], [], []
    for k in range(steps + 1):
        m = M @ x
        if voltage is not None:
            v_low = X0[2] + x[2] < voltage
            if v_low:
                release = -np.inf
            elif low:
                release = k * h + hold
            low = v_low
        held = voltage is not None and (low or k * h < release)
        rhs = right @ xc_prev + h / 2 * (np.hstack([Gm, Gd]) @ e_prev) + h / 2 * (Gm @ m)
        base, slope = np.linalg.solve(left, rhs), np.linalg.solve(left, h / 2 * Gd[:, 0])

        def state(delta, base=base, slope=slope):
            return base + slope * delta

        c0, c1 = float((H @ base + J @ m)[0]), float((H @ slope)[0])

        def residual(delta, c0=c0, c1=c1, held=held):
            uc = c0 + c1 * delta
            return delta - ((0.0 if held else min(max(uc, -limit), limit)) - uc)

        if residual(0.0) == 0.0:
            delta = 0.0
        else:
            span = 1.0
            while residual(-span) * residual(span) > 0:
                span *= 4
            delta = brentq(residual, -span, span, xtol=1e-15, rtol=1e-14)
        xc = state(delta)
        uc = float((H @ xc + J @ m)[0])
        u = uc + delta
        us.append(u)
        raws.append(uc)
        holds.append(held)
        x = Phi @ x + gam * u + gd * d
        xc_prev, e_prev = xc, np.hstack([m, delta])
    return np.array(us), np.array(raws), np.array(holds)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), limit=st.sampled_from([np.inf, 0.3, 0.05]), d=st.floats(-1, 1),
       ride=st.sampled_from([None, (0.0, 0.1), (0.004, 0.25)]))  # fmt: skip
def test_form_loop_is_the_trapezoid_rule_with_the_dead_zone_solved(seed, limit, d, ride):
    rng = np.random.default_rng(seed)
    nm, n = 4, 3
    A, b, e, cmap = _plant(rng, nm)
    F = 0.5 * rng.normal(size=(n, n)) - np.eye(n)
    form_c = (F, rng.normal(size=(n, nm)), 0.5 * rng.normal(size=(n, 1)), rng.normal(size=(1, n)), rng.normal(size=(1, nm)))
    voltage, hold = (None, None) if ride is None else (X0[2] - ride[0], ride[1])
    h, steps = 0.05, 30
    try:
        form = tustin_form(*form_c, h, limit=limit, voltage=voltage, hold=hold)
    except ParameterError:  # 1 + d_δ ≤ 0: no unique sample equation
        assume(False)
    assume(1 + form.D_delta > 0.1)
    r = cosimulate_form(Plant(A, b, e, d, h), cmap, form, h=h, t_end=steps * h)
    u, raw, held = _trapezoid(A, b, e, cmap.matrix, form_c, h, steps, d, limit, voltage, hold)
    scale = max(1.0, float(np.max(np.abs(raw))))
    assert r.failed is None and r.t.size == steps + 1
    assert np.array_equal(r.held, held)
    assert np.max(np.abs(r.u - u)) <= 1e-8 * scale
    assert np.max(np.abs(r.u_raw - raw)) <= 1e-8 * scale
    assert np.all(np.abs(r.u) <= limit) and np.all(r.u[r.held] == 0.0)  # the limit and the hold


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), big=st.sampled_from([np.inf, 1e6]), ride=st.booleans())
@example(seed=5975, big=np.inf, ride=True)
def test_unsaturated_model_recovery_form_is_the_linear_discrete_retrofit_controller(seed, big, ride):
    """ū never reached (inf, or 1e6 with the anti-windup state present) and no hold: the Tustin form of the saturated
    controller is the present linear path (discretize_controller of K, cosimulate) to rounding."""
    rng = np.random.default_rng(seed)
    case = make_case(rng, n=3, nu=1, nv=1, nw=1, ny=1, model_kind="stable")
    assume(case is not None)
    G = case.G
    try:
        K = retrofit_controller(G, case.module_controller, case.model)
        S = saturated_controller(G, K, limit=big, anti_windup="model_recovery")
    except RetrofitError:
        assume(False)
    nm = S.n_inputs
    A, b, e, cmap = _plant(rng, nm)
    h, steps = 0.05, 60
    L = discretize_controller(K, h).lti
    # a threshold abs(V) never goes below: the latch is armed but never holds (far below: hypothesis drew an unstable
    # random loop, seed 5975, whose V passed X0 − 1e3 at step 15)
    voltage, hold = (-1e300, 0.3) if ride else (None, None)
    form = tustin_form(S.F, S.G_m, S.G_delta, S.H, S.J, h, limit=big, voltage=voltage, hold=hold)
    assert form.n_states == K.lti.n_states + S.sizes["anti_windup"]
    r = cosimulate_form(Plant(A, b, e, 0.3, h), cmap, form, h=h, t_end=steps * h)
    ref = cosimulate(Plant(A, b, e, 0.3, h), cmap, L.A, L.B, L.C, L.D, h=h, t_end=steps * h)
    scale = max(1e-300, float(np.max(np.abs(ref.u))))
    assert not r.held.any() and np.array_equal(r.u, r.u_raw)
    assert np.max(np.abs(r.u - ref.u)) <= 1e-8 * scale
    if S.sizes["anti_windup"]:
        assert np.max(np.abs(r.state[:, -S.sizes["anti_windup"] :])) == 0.0  # x_aw stays 0


def test_the_linear_form_is_the_clipped_linear_controller_bit_for_bit():
    rng = np.random.default_rng(5)
    A, b, e, cmap = _plant(rng, 4)
    ctrl = (0.3 * rng.normal(size=(3, 3)), rng.normal(size=(3, 4)), rng.normal(size=(1, 3)), rng.normal(size=(1, 4)))
    a = cosimulate(Plant(A, b, e, 0.5, 0.05), cmap, *ctrl, h=0.05, t_end=2.0, limit=0.05)
    f = cosimulate_form(Plant(A, b, e, 0.5, 0.05), cmap, DiscreteForm.linear(*ctrl, limit=0.05), h=0.05, t_end=2.0)
    assert np.array_equal(a.u, f.u) and np.array_equal(a.u_raw, f.u_raw) and np.array_equal(a.state, f.state)
    assert np.any(np.abs(a.u_raw) > 0.05) and not f.held.any()


def test_refusals():
    with pytest.raises(ShapeError, match="one u channel"):
        DiscreteForm(np.eye(2), np.zeros((2, 3)), np.zeros((2, 2)), np.zeros((1, 2)), np.zeros((1, 3)))
    with pytest.raises(ParameterError, match="1 \\+ d_δ"):
        DiscreteForm(np.eye(2), np.zeros((2, 3)), np.zeros((2, 1)), np.zeros((1, 2)), np.zeros((1, 3)), D_delta=-1.0)
    with pytest.raises(ParameterError, match="limit"):
        DiscreteForm.linear(np.eye(1), np.zeros((1, 3)), np.zeros((1, 1)), np.zeros((1, 3)), limit=0.0)
    with pytest.raises(ShapeError, match="2 outputs"):
        tustin_form(np.eye(1), np.zeros((1, 2)), np.zeros((1, 1)), np.zeros((2, 1)), np.zeros((2, 2)), 0.01, limit=1.0)


def test_running_form_is_the_linear_path_without_anti_windup_and_tustin_with_it():
    """running_form: anti_windup "none" runs the given linear discrete controller, else Tustin of the saturated
    form; the limit and the ride-through come from the saturated controller."""
    from types import SimpleNamespace

    from retrofit_control.model.power.saturated_form import running_form

    rng = np.random.default_rng(5)
    F, G_m, G_d = -np.eye(2) + 0.1 * rng.standard_normal((2, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 1))
    H, J = rng.standard_normal((1, 2)), rng.standard_normal((1, 3))
    rt = SimpleNamespace(voltage=0.8, hold=0.3)
    lin = (0.5 * np.eye(2), rng.standard_normal((2, 3)), rng.standard_normal((1, 2)), rng.standard_normal((1, 3)))
    S = SimpleNamespace(F=F, G_m=G_m, G_delta=G_d, H=H, J=J, limit=np.array([0.1]), ride_through=rt, anti_windup="none")
    f = running_form(S, lin, 0.01)
    ref = DiscreteForm.linear(*lin, limit=0.1, voltage=0.8, hold=0.3)
    for key in ("A", "B_m", "C", "D_m"):
        np.testing.assert_array_equal(getattr(f, key), getattr(ref, key))
    assert (f.limit, f.voltage, f.hold) == (0.1, 0.8, 0.3)
    S.anti_windup, S.ride_through = "model_recovery", None
    f = running_form(S, lin, 0.01)
    ref = tustin_form(F, G_m, G_d, H, J, 0.01, limit=0.1)
    for key in ("A", "B_m", "B_delta", "C", "D_m", "D_delta"):
        np.testing.assert_array_equal(getattr(f, key), getattr(ref, key))
    assert f.voltage is None and f.hold is None
