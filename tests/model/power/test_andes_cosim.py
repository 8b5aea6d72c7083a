"""The co-simulation loop (model.power.andes_cosim.cosimulate) on a stand-in for ANDES's stepper: a linear plant
x' = A (x − x0) + b (p − p0) + e d (d a step from t = 0) advanced exactly between samples, so the loop can be
checked against the sampled-data recursion written out independently, on random plants and controllers, with and
without a limit. No ANDES needed."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from cosim_plants import exact_zoh
from retrofit_control.errors import DataError
from retrofit_control.model.power.andes_cosim import CosimMap, cosimulate


class LinearStepper:
    """The stand-in: (x, y) = x; ω, δ, V, E_fd of the one machine are x[0..3]."""

    names = ("omega G 1", "delta G 1", "v Bus 1", "vout E 1")
    name = "stand-in"

    def __init__(self, A, b, e, x0, p0, d, h):
        self.Phi, self.gam, self.gd = exact_zoh(A, b, e, h)
        self.x0, self.p0, self.d, self.h = x0, p0, d, h
        self.x, self.p, self.t = x0.copy(), p0, 0.0

    def values(self):
        return self.x.copy()

    def variable(self, model, idx, name):
        return {"omega": 0, "delta": 1, "v": 2, "vout": 3}[name]

    def parameter(self, model, idx, name):
        return self.p0

    def set_parameter(self, model, idx, name, value):
        self.p = value

    def advance(self, t):
        assert abs(t - self.t - self.h) < 1e-9, "the loop advances by one sample"
        self.x = self.x0 + self.Phi @ (self.x - self.x0) + self.gam * (self.p - self.p0) + self.gd * self.d
        self.t = t
        return True


def _case(seed, n=4, nk=3, nm=4):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n)) - 3 * np.eye(n)
    b, e = rng.normal(size=n), rng.normal(size=n)
    x0 = np.array([1.0, 0.3, 1.02, 1.9])
    M = rng.normal(size=(nm, n))
    ctrl = (0.5 * rng.normal(size=(nk, nk)) / np.sqrt(nk), rng.normal(size=(nk, nm)), rng.normal(size=(1, nk)),
            rng.normal(size=(1, nm)))  # fmt: skip
    cmap = CosimMap(variables=LinearStepper.names, reference=x0.copy(), matrix=M, dims=(2, 1, 1), u=("E", 1, "vref0"),
                    d=None, machines=(("G", 1, 1, ("E", 1)),), controlled=0)  # fmt: skip
    return A, b, e, x0, cmap, ctrl


def _amplification(A, b, e, M, ctrl, h, steps):
    """max over k ≤ steps of ‖Φ_clᵏ‖₂ and ‖Φᵏ‖₂: how much the unclipped loop, or the plant with its input held at
    the limit, can grow an error of one step (at least 1)."""
    Phi, gam, _ = exact_zoh(A, b, e, h)
    Ak, Bk, Ck, Dk = ctrl
    cl = np.block([[Phi + np.outer(gam, Dk @ M), np.outer(gam, Ck)], [Bk @ M, Ak]])
    out, P, Q = 1.0, np.eye(cl.shape[0]), np.eye(Phi.shape[0])
    for _ in range(steps):
        P, Q = cl @ P, Phi @ Q
        out = max(out, float(np.linalg.norm(P, 2)), float(np.linalg.norm(Q, 2)))
    return out


def _recursion(A, b, e, M, ctrl, h, steps, d, limit):
    """x[k+1] = Φ x + Γ u[k] + Γ_d d, u[k] = clip(C_K x_K + D_K M x), x_K[k+1] = A_K x_K + B_K M x (deviations)."""
    Phi, gam, gd = exact_zoh(A, b, e, h)
    Ak, Bk, Ck, Dk = ctrl
    x, xk, us, raw = np.zeros(A.shape[0]), np.zeros(Ak.shape[0]), [], []
    for _ in range(steps + 1):
        m = M @ x
        r = float((Ck @ xk + Dk @ m)[0])
        raw.append(r)
        us.append(float(np.clip(r, -limit, limit)))
        x, xk = Phi @ x + gam * us[-1] + gd * d, Ak @ xk + Bk @ m
    return np.array(us), np.array(raw)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), limit=st.sampled_from([np.inf, 0.3, 0.05]), d=st.floats(-1, 1))
@example(seed=582, limit=np.inf, d=1e-13)  # an unstable random loop: rounding grows 1.6× per step
def test_loop_is_the_sampled_data_recursion(seed, limit, d):
    A, b, e, x0, cmap, ctrl = _case(seed)
    h, steps = 0.05, 40
    r = cosimulate(LinearStepper(A, b, e, x0, 0.7, d, h), cmap, *ctrl, h=h, t_end=steps * h, limit=limit)
    u, raw = _recursion(A, b, e, cmap.matrix, ctrl, h, steps, d, limit)
    scale = max(1.0, float(np.max(np.abs(raw))))
    # the co-simulation works on absolute variables (x0 + deviation), so each step rounds the deviation at
    # eps·|x0|; a random loop may be unstable and amplify that by up to max_k ‖Φ_clᵏ‖ over the run
    # (seed 582, d = 1e-13: a growth of 1.6 per step turned 2e-16 into 1.5e-7 at step 40)
    tol = 1e-9 * scale + 1e3 * np.finfo(float).eps * float(np.max(np.abs(x0))) * _amplification(A, b, e, cmap.matrix,
                                                                                                   ctrl, h, steps)
    assert r.failed is None and r.t.size == steps + 1
    assert np.max(np.abs(r.u_raw - raw)) <= tol
    assert np.max(np.abs(r.u - u)) <= tol
    assert np.all(np.abs(r.u) <= limit)  # the limit is never exceeded
    assert np.isfinite(r.efd).all() and r.state.shape == (steps + 1, 3)


def test_a_start_off_the_operating_point_is_refused():
    A, b, e, x0, cmap, ctrl = _case(1)
    with pytest.raises(DataError, match="another operating point than the split"):
        cosimulate(LinearStepper(A, b, e, x0 + 0.01, 0.7, 0.0, 0.05), cmap, *ctrl, h=0.05, t_end=0.5)


def test_a_missing_variable_is_refused():
    A, b, e, x0, cmap, ctrl = _case(2)
    bad = CosimMap(("omega G 1", "nothing"), x0[:2], cmap.matrix[:, :2], cmap.dims, cmap.u, None, cmap.machines, 0)
    with pytest.raises(DataError, match="no variable nothing"):
        cosimulate(LinearStepper(A, b, e, x0, 0.7, 0.0, 0.05), bad, *ctrl, h=0.05, t_end=0.5)
