"""linalg/scaling.py: balancing changes nothing it cannot improve, and what it changes is the same system."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.scaling import BALANCE_SPREAD, balanced, balancing


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(2, 8), spread=st.sampled_from([1e8, 1e40, 1e150]))
@example(seed=95, n=2, spread=1e8)  # t spreads over 2^24.3, of which A's own entries (8.5 apart) make 2^20 balanced
def test_a_scaled_realization_is_balanced_back_to_the_same_system(seed, n, spread):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) - 3 * np.eye(n)
    B, C = rng.standard_normal((n, 2)), rng.standard_normal((2, n))
    t = spread ** rng.uniform(-1, 1, n)
    As, Bs, Cs = A * (t[None, :] / t[:, None]), B / t[:, None], C * t[None, :]
    Ab, Bb, Cb, d = balanced(As, Bs, Cs)
    if d is None:  # only when the scaling was mild: t beyond the spread is no more than A's own imbalance
        off = np.abs(A[~np.eye(n, dtype=bool)])
        assert np.ptp(np.log2(t)) < np.log2(BALANCE_SPREAD) + 2 * n + np.log2(off.max() / off.min())
        return
    assert np.all(np.log2(d) == np.round(np.log2(d)))  # powers of two: an exact similarity
    assert np.allclose(Ab, As * (d[None, :] / d[:, None]), rtol=0, atol=0)
    ev = np.sort_complex(np.linalg.eigvals(A))
    assert np.allclose(np.sort_complex(np.linalg.eigvals(Ab)), ev, rtol=1e-8, atol=1e-8)
    s = 1j * 0.7
    G = C @ np.linalg.solve(s * np.eye(n) - A, B)
    Gb = Cb @ np.linalg.solve(s * np.eye(n) - Ab, Bb)
    assert np.allclose(Gb, G, rtol=1e-8, atol=1e-10)
    assert np.abs(Ab).max() < 1e8 * np.abs(A).max()


def test_well_scaled_realizations_are_returned_unchanged():
    A = np.array([[-1.0, 4.0], [-0.5, -2.0]])
    B, C = np.ones((2, 1)), np.ones((1, 2))
    out = balanced(A, B, C)
    assert out[0] is A and out[1] is B and out[2] is C and out[3] is None
    lti = LTI(A, B, C, np.zeros((1, 1)))
    assert lti.balanced() is lti


def test_input_and_output_scales_are_equalized():
    A = -np.eye(2)
    Ab, Bb, Cb, d = balanced(A, np.ones((2, 1)) * 1e150, np.ones((1, 2)) * 1e-150)
    assert d is not None and np.allclose(Ab, A)
    assert 0.1 < np.linalg.norm(Bb) / np.linalg.norm(Cb) < 10


@pytest.mark.parametrize("A", [np.zeros((0, 0)), np.zeros((3, 3)), np.eye(3)])
def test_trivial_matrices_need_no_balancing(A):
    assert balancing(A) is None
