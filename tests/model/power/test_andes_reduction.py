"""The reduction of a DAE's Jacobians (model/power/andes_reduction.py), without ANDES: on random DAEs
T ẋ = f, 0 = g with zero time constants, the state matrix of the reduced form has the finite eigenvalues of
the pencil (J, E) of the whole DAE (an independent computation), and a measurement-only state is set aside
with the verdict of its own block."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from retrofit_control.errors import DataError
from retrofit_control.model.power.andes_reduction import AndesGrid, reduce_jacobians


def _dae(seed: int, n_x: int, n_y: int, n_zero: int):
    rng = np.random.default_rng(seed)
    fx = rng.standard_normal((n_x, n_x)) - 3.0 * np.eye(n_x)
    fy, gx = rng.standard_normal((n_x, n_y)), rng.standard_normal((n_y, n_x))
    gy = rng.standard_normal((n_y, n_y)) + 4.0 * np.eye(n_y)
    Tf = rng.uniform(0.1, 5.0, n_x)
    Tf[rng.choice(n_x, n_zero, replace=False)] = 0.0
    return fx, fy, gx, gy, Tf


def _reduce(fx, fy, gx, gy, Tf, machine_states=None, **kw):
    n_x, n_y = fx.shape[0], gy.shape[0]
    machine_states = range(n_x) if machine_states is None else machine_states
    x_owner = [("GENROU", 1) if i in machine_states else ("Meas", i) for i in range(n_x)]
    return reduce_jacobians(fx, fy, gx, gy, Tf, x_names=[f"x{i}" for i in range(n_x)],
                            y_names=[f"y{i}" for i in range(n_y)], x_owner=x_owner, y_owner=[("Bus", i) for i in range(n_y)],
                            x_units=["pu"] * n_x, y_units=["pu"] * n_y, machine_models={"GENROU"}, **kw)  # fmt: skip


def _grid(fields: dict) -> AndesGrid:
    return AndesGrid(name="random", files=(), machines=(), system=None, **fields)


def _finite_pencil_eigenvalues(fx, fy, gx, gy, Tf) -> np.ndarray:
    """Finite λ of J v = λ E v, J = [[f_x, f_y], [g_x, g_y]], E = diag(T_f, 0)."""
    J = np.block([[fx, fy], [gx, gy]])
    E = np.diag(np.concatenate([Tf, np.zeros(gy.shape[0])]))
    lam = sla.eig(J, E, right=False)
    return lam[np.isfinite(lam)]


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), n_x=st.integers(2, 7), n_y=st.integers(1, 5), frac=st.floats(0.0, 0.6))
def test_reduced_state_matrix_has_the_finite_eigenvalues_of_the_dae_pencil(seed, n_x, n_y, frac):
    n_zero = int(frac * n_x)
    fx, fy, gx, gy, Tf = _dae(seed, n_x, n_y, n_zero)
    out = _reduce(fx, fy, gx, gy, Tf)
    grid = _grid(out)
    assert grid.n_states == n_x - n_zero and len(out["folded"]) == n_zero
    assert out["measurement"] == () and out["dead"] == () and out["reduced"] == ()
    # the folded states become algebraic variables, after ANDES's own ones
    assert out["y_names"] == tuple(f"y{i}" for i in range(n_y)) + out["folded"]
    assert np.all(out["y_index"][n_y:] >= n_y)
    lam = np.linalg.eigvals(grid.A)
    ref = _finite_pencil_eigenvalues(fx, fy, gx, gy, Tf)
    assert lam.size == ref.size
    rows, cols = linear_sum_assignment(np.abs(lam[:, None] - ref[None, :]))  # pair each eigenvalue with its nearest
    np.testing.assert_allclose(lam[rows], ref[cols], rtol=1e-7, atol=1e-8 * max(1.0, np.abs(ref).max()))


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**31), n_x=st.integers(2, 6), n_y=st.integers(1, 4), rate=st.floats(-2.0, 2.0))
def test_a_state_no_machine_state_reads_is_set_aside_with_its_own_verdict(seed, n_x, n_y, rate):
    fx, fy, gx, gy, Tf = _dae(seed, n_x + 1, n_y, 0)
    s = n_x  # the measurement: it reads everything, nothing reads it
    fx[:s, s], gx[:, s] = 0.0, 0.0
    fx[s, s] = rate * Tf[s]
    out = _reduce(fx, fy, gx, gy, Tf, machine_states=range(n_x))
    grid = _grid(out)
    assert out["measurement"] == (f"x{s}",) and grid.x_names == tuple(f"x{i}" for i in range(n_x))
    expected = "stable" if rate < 0 else "unstable"
    if rate != 0.0:
        assert out["measurement_verdict"].status == expected
    # the other states' matrix is the whole one without that state (A is block triangular)
    whole = _grid(_reduce(fx, fy, gx, gy, Tf, machine_states=range(n_x + 1)))
    np.testing.assert_allclose(grid.A, whole.A[:n_x, :n_x], rtol=1e-12, atol=1e-12)


def _with_dead_rows(fx, fy, gx, gy, rows):
    """The DAE with one more algebraic variable and equation per row of ``rows``: equations 0 = row · x that read
    no algebraic variable (dead rows), variables no equation reads."""
    n_y, k = gy.shape[0], len(rows)
    gy2 = np.zeros((n_y + k, n_y + k))
    gy2[:n_y, :n_y] = gy
    gx2 = np.vstack([gx, np.asarray(rows, dtype=float)])
    fy2 = np.hstack([fy, np.zeros((fy.shape[0], k))])
    return fx, fy2, gx2, gy2


def test_a_dead_row_reading_states_eliminates_one_state_and_a_pivotless_one_is_refused():
    fx, fy, gx, gy, Tf = _dae(3, 4, 2, 0)
    # 0 = 2 x1 − x2: the largest coefficient's state (x1) is eliminated, x = R x_free
    out = _reduce(*_with_dead_rows(fx, fy, gx, gy, [[0.0, 2.0, -1.0, 0.0]]), Tf)
    assert out["dead"] == ("y2",) and out["constrained"] == ("x1",)
    assert out["x_names"] == ("x0", "x2", "x3") and out["y_names"] == ("y0", "y1")
    # x1 = x2 / 2 substituted into the kept states' equations
    R = np.array([[1, 0, 0], [0, 0.5, 0], [0, 1, 0], [0, 0, 1.0]])
    keep = [0, 2, 3]
    np.testing.assert_allclose(out["fx"], fx[keep] @ R, rtol=1e-14)
    np.testing.assert_allclose(out["gx"], gx @ R, rtol=1e-14)
    # two constraints on the same single state: the second has no pivot left
    with pytest.raises(DataError, match=r"case\.raw: the state constraints .*have no pivot"):
        _reduce(*_with_dead_rows(fx, fy, gx, gy, [[0, 1.0, 0, 0], [0, 3.0, 0, 0]]), Tf, where="case.raw")
