"""ARX Markov parameters for ERA (envmodels/identification/era.py)."""

from __future__ import annotations

import numpy as np
import pytest

from identification_cases import random_env, sampled_response
from retrofit_control.envmodels.identification import (
    arx_markov,
)


def test_arx_markov_matches_control_markov():
    import control

    env = random_env(5, n=2, m=1, q=1, shift=3.0)  # fast decay: a short FIR suffices
    rng = np.random.default_rng(6)
    w = rng.standard_normal((800, 1))
    v = sampled_response(env, w, 0.2, "zoh")
    ours = arx_markov([(w, v)], 6, 15, rcond=1e-12)[0, 0]
    ref = np.asarray(control.markov(v.T, w.T, 15)).ravel()
    assert np.allclose(ours, ref, atol=1e-6)


def test_eigensys_realization_is_python_controls():
    """The ERA step without python-control gives python-control's realization, bit for bit, and its singular values."""
    import control
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from retrofit_control.envmodels.identification.era import eigensys_realization

    @settings(max_examples=25, deadline=None)
    @given(st.integers(0, 10_000), st.integers(1, 3), st.integers(1, 3), st.integers(2, 12))
    def check(seed, q, m, h_rows):
        rng = np.random.default_rng(seed)
        H = rng.standard_normal((q, m, 2 * h_rows + 2 + int(rng.integers(0, 3))))
        order = int(rng.integers(1, min(q, m) * h_rows + 1))
        (A, B, C, D), S = eigensys_realization(H, order, h_rows)
        ref, S_ref = control.eigensys_realization(H, order, m=h_rows, n=h_rows)
        for ours, theirs in zip((A, B, C, D, S), (ref.A, ref.B, ref.C, ref.D, S_ref)):
            np.testing.assert_array_equal(ours, np.asarray(theirs))

    check()


@pytest.mark.slow
def test_markov_realization_with_a_given_order_does_not_import_python_control():
    """A realization of a given order (the identification rows of ``retrofit reproduce``) needs no python-control."""
    import subprocess
    import sys

    code = ("import sys, numpy as np\n"
            "from retrofit_control.envmodels.identification.era import markov_realization\n"
            "H = np.random.default_rng(0).standard_normal((2, 2, 22))\n"
            "(A, B, C, D), S, r = markov_realization(H, 10, 4, 1e-2, 10)\n"
            "assert A.shape == (4, 4) and r == 4\n"
            "print('control' in sys.modules, 'scipy.signal' in sys.modules)\n")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False"]
