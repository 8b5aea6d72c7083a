"""Bases of the kernel posterior that a grid can use: reflected unstable poles and the null-mode DC constraint.

On the IEEE 68-bus split at a generator the posterior mean's ERA realizations are unstable, or they ground the
network's common angle, so under ``dc_constraint="auto"`` no basis is accepted and nothing is predicted. The
stable reflection of a basis's poles (``reflect``, the default) and the null-mode constraint (``"null"``,
``"auto-null"``; envmodels.identification.steady_state) are tested here.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.identification.steady_state import NullModeConstraint, dc_gain, subsystem_dc_gain
from retrofit_control.errors import IdentificationError, ParameterError
from retrofit_control.workflows.posterior_ensemble import _reflected, kernel_ensemble


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), n=st.integers(1, 8), spread=st.floats(0.3, 2.0))
def test_reflection_mirrors_exactly_the_poles_outside_the_unit_circle(seed, n, spread):
    """The eigenvalues of ``_reflected(Ad)`` are those of ``Ad`` with each |λ| ≥ 1 replaced by 1/λ̄ (a real matrix)."""
    rng = np.random.default_rng(seed)
    Ad = spread * rng.standard_normal((n, n)) / np.sqrt(n)
    lam = np.linalg.eigvals(Ad)
    if np.min(np.abs(np.abs(lam) - 1.0)) < 1e-3 or np.min(np.abs(lam)) < 1e-3:
        return  # an eigenvalue on the circle or at 0: reflection is ill-posed there
    out = _reflected(Ad)
    assert out.dtype == float and out.shape == Ad.shape
    expected = np.where(np.abs(lam) >= 1.0, 1.0 / np.conj(lam), lam)
    got = np.linalg.eigvals(out)
    assert np.all(np.abs(got) < 1.0)
    # match as multisets
    for e in expected:
        k = int(np.argmin(np.abs(got - e)))
        assert abs(got[k] - e) <= 1e-6 * max(1.0, abs(e)), (expected, got)
        got = np.delete(got, k)
    if np.all(np.abs(lam) < 1.0):
        assert np.array_equal(out, Ad)  # nothing to reflect: the matrix itself


def test_a_defective_matrix_is_left_as_it_is():
    """A Jordan block outside the circle has no eigenvector basis to rebuild from: it is returned unchanged (and the
    basis is then judged, and rejected if unstable, as before)."""
    J = np.array([[1.2, 1.0], [0.0, 1.2]])
    assert np.array_equal(_reflected(J), J)


@pytest.fixture(scope="module")
def gen9():
    from retrofit_control.envmodels.identification import generate_data
    from retrofit_control.workflows.grid.export import grid_split

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        split = grid_split("ieee68", 9)
        ex = generate_data(split, 200.0, 0.05, excite=("u", "d"), snr_db=40.0, seed=0)
    return split, ex


def test_the_null_mode_constraint_gives_the_grid_a_basis(gen9):
    """Generator 9, 200 s, 40 dB: under "auto" no basis is accepted (the common angle is grounded); under "null"
    every draw and the posterior mean keep I − G_wv(0) Ḡ(0) w₀ = 0, and the accepted bases make the pre-existing
    network proven stable (their acceptance rule)."""
    split, ex = gen9
    G, E = split.subsystem, split.environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(IdentificationError, match="no basis order"):
            kernel_ensemble(ex.w, ex.v, ex.dt, feedthrough=E.D, subsystem=G, max_order=16)
        ens = kernel_ensemble(ex.w, ex.v, ex.dt, feedthrough=E.D, subsystem=G, max_order=16, dc_constraint="null",
                              estimate=None)
    con = ens.dc_constraint
    assert isinstance(con, NullModeConstraint) and str(con) == "null mode"
    assert ens.dc_test["null_mode"]["forced"] is True
    assert abs(con.w0[0]) > 0.99  # the angle δ: the common angle's trace in w = (δ, E)
    g = subsystem_dc_gain(G)
    for env in (ens.mean, ens.environment(ens.estimate.sample_markov(1, np.random.default_rng(3))[0], "draw")):
        assert np.allclose(g @ dc_gain(env) @ con.w0, con.w0, atol=1e-9)
    # the constraint is what makes the mean admissible: the same mean with D = D₀ grounds the common angle
    from retrofit_control.analysis.evaluation import evaluate_loop
    from retrofit_control.model.systems import Environment

    mean = ens.mean
    assert evaluate_loop(G, mean, None).status == "stable"
    assert evaluate_loop(G, Environment(mean.A, mean.B, mean.C, E.D), None).status == "unstable"


def test_null_needs_the_subsystem(gen9):
    split, ex = gen9
    with pytest.raises(ParameterError, match="needs the subsystem"):
        kernel_ensemble(ex.w, ex.v, ex.dt, feedthrough=split.environment.D, dc_constraint="null")
    with pytest.raises(ParameterError, match="dc_constraint must be one of"):
        kernel_ensemble(ex.w, ex.v, ex.dt, dc_constraint="grid")
    with pytest.raises(ParameterError, match="needs the subsystem"):
        kernel_ensemble(ex.w, ex.v, ex.dt, dc_constraint="auto-null")
    with pytest.raises(ParameterError, match="reflect must be"):
        kernel_ensemble(ex.w, ex.v, ex.dt, reflect="no")
