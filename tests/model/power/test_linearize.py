"""The IEEE 68-bus linearization: against GUILDA's own (get_sys_IEEE68bus.mat), against finite differences of
the DAE, and the closure identity of the split at every generator (G closed with Ḡ gives back the grid)."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from retrofit_control.model.interconnect import loop_matrices
from retrofit_control.model.power.dynamics import operating_point, pss_realization
from retrofit_control.model.power.grid import load_grid
from retrofit_control.model.power.linearize import jacobians, linearize, split_at_generator
from retrofit_control.model.power.reference import load_reference, reference_why_missing


@functools.lru_cache(maxsize=1)
def _system():
    return operating_point(load_grid("ieee68"))


@functools.lru_cache(maxsize=1)
def _linear():
    return linearize(_system())


def _matched_relative_error(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |λ − μ| / max(1, |μ|) over the best one-to-one matching of two spectra."""
    D = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(D)
    return float(np.max(D[r, c] / np.maximum(1.0, np.abs(b[c]))))


def test_linearization_matches_guilda_reference():
    ref = load_reference()
    if ref is None:
        pytest.skip(reference_why_missing())
    lin = _linear()
    A = ref["A_past"]
    assert lin.A.shape == A.shape == (112, 112)
    assert np.linalg.norm(lin.A - A) / np.linalg.norm(A) < 1e-9
    # inputs: column 2k is u_avr, 2k + 1 is P_m of machine k (the README's order)
    B = ref["B_past"]
    assert np.linalg.norm(lin.B_u - B[:, 0:32:2]) / np.linalg.norm(B[:, 0:32:2]) < 1e-9
    assert np.linalg.norm(lin.B_Pm - B[:, 1:32:2]) / np.linalg.norm(B[:, 1:32:2]) < 1e-6
    # the eigenvalues agree too, and the README's facts hold: the rotation mode and the 0.41 Hz mode
    ev = np.linalg.eigvals(lin.A)
    ev_ref = np.linalg.eigvals(A)
    assert np.min(np.abs(ev)) < 1e-4 and np.min(np.abs(ev_ref)) < 1e-4  # the rotation mode, ill-conditioned
    keep = np.abs(ev) > 1e-4
    # eigenvalues of this non-normal A are sensitive (near-double pairs): a 3e-11 change of A moves some by 1e-6
    assert _matched_relative_error(ev[keep], ev_ref[np.abs(ev_ref) > 1e-4]) < 1e-5
    osc = ev[(ev.imag > 2 * np.pi * 0.1) & (ev.imag < 2 * np.pi * 2.0)]
    zeta = -osc.real / np.abs(osc)
    least = osc[np.argmin(zeta)]
    assert abs(least.imag / (2 * np.pi) - 0.41) < 0.02 and abs(np.min(zeta) - 0.19) < 0.02


def test_state_order_is_guilda_order():
    names = _linear().names
    assert len(names) == 112
    assert names[:7] == ("delta[1]", "omega[1]", "E[1]", "Vfd[1]", "pss1[1]", "pss2[1]", "pss3[1]")
    assert names[-7] == "delta[16]"


def test_equilibrium_is_an_equilibrium():
    ps = _system()
    assert np.max(np.abs(ps.rhs(ps.x0, ps.V0))) < 1e-9
    assert np.max(np.abs(ps.network_residual(ps.x0, ps.V0))) < 1e-9
    # the network solve recovers the power-flow voltages from the machine states
    assert np.max(np.abs(ps.network_voltages(ps.x0) - ps.V0)) < 1e-10


def test_jacobians_match_finite_differences_away_from_the_equilibrium():
    ps = _system()
    rng = np.random.default_rng(3)
    x = ps.x0 + 0.05 * rng.standard_normal(ps.x0.size)
    V = ps.V0 * (1 + 0.05 * rng.standard_normal(ps.V0.size)) * np.exp(0.05j * rng.standard_normal(ps.V0.size))
    u = 0.1 * rng.standard_normal(16)
    J = jacobians(ps, x, V)
    h = 1e-6

    def fx(xx):
        return ps.rhs(xx, V, u)

    def fV(vr):
        return ps.rhs(x, vr[0::2] + 1j * vr[1::2], u)

    vr0 = np.empty(2 * V.size)
    vr0[0::2], vr0[1::2] = V.real, V.imag

    def central(f, z0):
        cols = []
        for i in range(z0.size):
            e = np.zeros(z0.size)
            e[i] = h
            cols.append((f(z0 + e) - f(z0 - e)) / (2 * h))
        return np.array(cols).T

    for analytic, numeric in (
        (J.f_x, central(fx, x)),
        (J.f_V, central(fV, vr0)),
        (J.g_x, central(lambda xx: ps.network_residual(xx, V), x)),
        (J.g_V, central(lambda vv: ps.network_residual(x, vv[0::2] + 1j * vv[1::2]), vr0)),
    ):
        scale = max(1.0, np.abs(numeric).max())
        assert np.abs(analytic - numeric).max() <= 1e-6 * scale


@pytest.mark.parametrize("k", range(16))
def test_closure_gives_back_the_whole_grid(k):
    ps, lin = _system(), _linear()
    split = split_at_generator(ps, k)
    G, E = split.subsystem, split.environment
    assert G.dims.as_dict() == {"x": 7, "u": 1, "v": 2, "d": 1, "w": 2, "z": 1, "y": 7}
    A_cl = loop_matrices(G, E)
    P, t = split.permutation(), split.scaling
    # the same matrix up to the state order and the balancing scaling (an identity of the elimination) ...
    assert np.linalg.norm(t[:, None] * A_cl / t[None, :] - lin.A[np.ix_(P, P)]) <= 1e-12 * np.linalg.norm(lin.A)
    assert np.abs(A_cl).sum(axis=0).max() < 1e3  # balanced: ‖A‖₁ was 1.2e6
    # ... hence the same eigenvalues, matched one to one
    assert _matched_relative_error(np.linalg.eigvals(A_cl), np.linalg.eigvals(lin.A)) < 1e-9
    # the ports are the ones of the issue
    names = split.state_names
    assert names[int(np.argmax(G.S[0]))] == f"omega[{split.bus_number}]"
    assert [names[int(np.argmax(r))] for r in G.Gamma] == [f"delta[{split.bus_number}]", f"E[{split.bus_number}]"]
    # y, w, z read the physical states: y = x_G in physical units
    assert np.allclose(G.C, np.diag(t[:7]))
    unscaled = split_at_generator(ps, k, balance=False)
    assert np.allclose(unscaled.environment.D, E.D) and np.array_equal(unscaled.subsystem.C, np.eye(7))
    assert np.count_nonzero(G.B) == 1 and np.count_nonzero(G.W) == 1


def test_split_choices_and_refusals():
    ps = _system()
    s = split_at_generator(ps, 3, y=("omega", "delta"), z=("omega", "E"))
    assert s.subsystem.dims.y == 2 and s.subsystem.dims.z == 2 and s.y_states == ("omega", "delta")
    from retrofit_control.errors import ShapeError

    with pytest.raises(ShapeError, match="out of range"):
        split_at_generator(ps, 16)
    with pytest.raises(ShapeError, match="unknown state 'speed'"):
        split_at_generator(ps, 0, z=("speed",))


@settings(max_examples=25, deadline=None)
@given(
    K=st.floats(1.0, 500.0),
    Tw=st.floats(0.5, 20.0),
    T1p=st.floats(0.01, 0.5),
    T1=st.floats(0.005, 0.5),
    T2p=st.floats(0.01, 0.5),
    T2=st.floats(0.005, 0.5),
    w=st.floats(0.01, 200.0),
)
def test_pss_realization_has_the_lead_lag_transfer_function(K, Tw, T1p, T1, T2p, T2, w):
    A, B, C, D = pss_realization(K, Tw, T1p, T1, T2p, T2)
    s = 1j * w
    realized = C @ np.linalg.solve(s * np.eye(3) - A, B) + D
    formula = K * s / (1 + s * Tw) * (1 + s * T1p) / (1 + s * T1) * (1 + s * T2p) / (1 + s * T2)
    assert abs(realized - formula) <= 1e-9 * max(1.0, abs(formula))
    # and the same poles as the formula's denominator
    poles = np.sort(np.linalg.eigvals(A).real)
    assert np.allclose(poles, np.sort(-1 / np.array([Tw, T1, T2])), rtol=1e-9)
