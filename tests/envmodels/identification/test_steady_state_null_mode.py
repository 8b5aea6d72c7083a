"""The pre-existing network's null mode as a DC constraint (steady_state.NullModeConstraint).

A grid split at a generator does not conserve momentum in w = (δ, E), yet a common angle shift is an equilibrium of
the whole network: I − G_wv(0) Ḡ(0) is singular along w₀ = e_δ. The constraint keeps that mode in a model whose DC
gain misses it, by the least change of D.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.envmodels.identification.steady_state import (
    NullModeConstraint,
    dc_gain,
    impose_dc_constraint,
    null_mode_constraint,
    subsystem_dc_gain,
)
from retrofit_control.model.systems import Environment


@pytest.fixture(scope="module")
def split9():
    import warnings

    from retrofit_control.workflows.grid.export import grid_split

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return grid_split("ieee68", 9)


def test_the_true_grid_environment_keeps_the_null_mode(split9):
    """On the 68-bus split at generator 9, I − G_wv(0) Ḡ(0) is singular along e_δ, so the constraint made from the
    true Ḡ(0) has w₀ = e_δ and leaves the true environment unchanged."""
    G, E = split9.subsystem, split9.environment
    M = np.eye(2) - subsystem_dc_gain(G) @ dc_gain(E)
    s = np.linalg.svd(M, compute_uv=False)
    assert s[-1] < 1e-12 * s[0]
    con = null_mode_constraint(G, dc_gain(E))
    assert np.allclose(con.w0, [1.0, 0.0], atol=1e-12)
    assert np.abs(impose_dc_constraint(E, con).D - E.D).max() <= 1e-12 * np.abs(dc_gain(E)).max()


def test_a_model_that_grounds_the_grid_is_made_admissible(split9):
    """A model with the true poles and a 20 % error in C moves the common angle into the right half plane; the
    constraint (w₀ from its own DC gain) gives a pre-existing network proven stable, its null mode set aside."""
    G, E = split9.subsystem, split9.environment
    wrong = Environment(E.A, E.B, 1.2 * E.C, E.D)
    assert evaluate_loop(G, wrong, None).status == "unstable"
    con = null_mode_constraint(G, dc_gain(wrong))
    fixed = impose_dc_constraint(wrong, con)
    assert np.array_equal(fixed.A, wrong.A) and np.array_equal(fixed.C, wrong.C)
    assert np.allclose(subsystem_dc_gain(G) @ dc_gain(fixed) @ con.w0, con.w0, atol=1e-10)
    assert evaluate_loop(G, fixed, None).status == "stable"


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), nw=st.integers(1, 3), nv=st.integers(1, 4))
def test_the_change_of_d_is_the_least_one(seed, nw, nv):
    """Ḡ(0) + Δ with G_wv(0)(Ḡ(0) + Δ) w₀ = w₀: Δ equals the least-Frobenius-norm solution of that linear
    constraint computed independently (the pseudo-inverse of w₀ᵀ ⊗ G_wv(0) acting on vec Δ)."""
    rng = np.random.default_rng(seed)
    if nv < nw:
        nv = nw  # G_wv(0) has full row rank dim w
    n = 4
    A = -np.eye(n) * rng.uniform(0.5, 2.0, n) + 0.2 * rng.standard_normal((n, n))
    A -= (max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n) if max(np.linalg.eigvals(A).real) > -0.1 else 0.0
    env = Environment(A, rng.standard_normal((n, nw)), rng.standard_normal((nv, n)), rng.standard_normal((nv, nw)))
    g = rng.standard_normal((nw, nv))
    w0 = rng.standard_normal(nw)
    w0 /= np.linalg.norm(w0)
    fixed = impose_dc_constraint(env, NullModeConstraint(gwv=g, w0=w0))
    delta = fixed.D - env.D
    assert np.allclose(g @ dc_gain(fixed) @ w0, w0, atol=1e-9 * max(1.0, np.abs(g).max() * np.abs(dc_gain(env)).max()))
    r = w0 - g @ dc_gain(env) @ w0
    K = np.kron(w0[None, :], g)  # vec (column-major) of g Δ w0 = (w0ᵀ ⊗ g) vec Δ
    expected = (np.linalg.pinv(K) @ r).reshape((nv, nw), order="F")
    assert np.allclose(delta, expected, atol=1e-9 * max(1.0, np.abs(expected).max()))


def test_no_constraint_without_a_usable_dc_gain():
    """A subsystem whose A is singular, or whose G_wv(0) has rank below dim w, has no null-mode constraint."""
    from types import SimpleNamespace

    singular = SimpleNamespace(A=np.zeros((2, 2)), L=np.eye(2), Gamma=np.eye(2), S=np.zeros((1, 2)))
    assert null_mode_constraint(singular, np.eye(2)) is None
    deficient = SimpleNamespace(A=-np.eye(2), L=np.array([[1.0], [1.0]]), Gamma=np.eye(2), S=np.zeros((1, 2)))
    assert null_mode_constraint(deficient, np.ones((1, 2))) is None


def test_scale_of_w0_and_refusals():
    """w₀ of any nonzero scale gives the same constrained model; a rank-deficient G_wv(0) or shapes that do not fit
    are refused; a subsystem with more v than w signals gets no constraint (z-blindness of v₀ is not provided)."""
    from types import SimpleNamespace

    from retrofit_control.errors import RetrofitError

    rng = np.random.default_rng(5)
    A = -np.diag([1.0, 2.0, 3.0]) + 0.1 * rng.standard_normal((3, 3))
    env = Environment(A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 2)))
    g, w0 = rng.standard_normal((2, 2)), np.array([0.6, 0.8])
    one = impose_dc_constraint(env, NullModeConstraint(gwv=g, w0=w0))
    three = impose_dc_constraint(env, NullModeConstraint(gwv=g, w0=3.0 * w0))
    assert np.allclose(one.D, three.D, atol=1e-12)
    assert np.allclose(g @ dc_gain(one) @ w0, w0, atol=1e-10)
    with pytest.raises(RetrofitError, match="rank-deficient"):
        impose_dc_constraint(env, NullModeConstraint(gwv=np.ones((2, 2)), w0=w0))
    with pytest.raises(RetrofitError, match="does not fit"):
        impose_dc_constraint(env, NullModeConstraint(gwv=np.eye(3), w0=np.ones(3)))
    wide = SimpleNamespace(A=-np.eye(3), L=np.eye(3), Gamma=np.eye(2, 3), S=np.zeros((1, 3)))
    assert null_mode_constraint(wide, np.zeros((3, 2))) is None


def test_the_direction_does_not_depend_on_the_units_of_z(split9):
    """The z-blind directions are decided relative to the largest singular value: z in units 1e-12 times smaller
    gives the same w₀."""
    from dataclasses import replace

    G, E = split9.subsystem, split9.environment
    wrong = dc_gain(Environment(E.A, E.B, 1.2 * E.C, E.D))
    a = null_mode_constraint(G, wrong)
    b = null_mode_constraint(replace(G, S=1e-12 * G.S), wrong)
    assert a is not None and b is not None and np.allclose(a.w0, b.w0, atol=1e-12)
