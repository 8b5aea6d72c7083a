"""LTI (linalg/lti.py): series connection and signal names."""

import pytest

from retrofit_control.linalg.lti import LTI, series


def test_lti_series_signal_names():
    first = LTI([[-1.0]], [[1.0]], [[2.0]], [[0.5]], inputs=("a",), outputs=("b",))
    second = LTI([[-3.0]], [[1.0]], [[1.0]], [[1.0]], inputs=("b",), outputs=("c",))
    s = series(first, second)
    w = 0.4
    assert s.freqresp(w)[0, 0] == pytest.approx(second.freqresp(w)[0, 0] * first.freqresp(w)[0, 0])
    assert s.inputs == ("a",) and s.outputs == ("c",)


def test_freqresp_is_python_controls_tb05ad():
    """Several frequencies (one Hessenberg reduction, a banded solve per ω) equal python-control's TB05AD path
    and a dense solve per frequency, to 1e-12 of the largest response, on random systems (stable or not)."""
    import control
    import numpy as np
    from hypothesis import given, settings
    from hypothesis import strategies as st

    @settings(max_examples=25, deadline=None)
    @given(st.integers(0, 10_000), st.integers(1, 30), st.integers(1, 4), st.integers(1, 4), st.integers(2, 40))
    def check(seed, n, m, p, n_omega):
        rng = np.random.default_rng(seed)
        A = rng.standard_normal((n, n)) * rng.uniform(0.1, 10.0)
        A -= rng.uniform(-1.0, 2.0) * np.eye(n)
        B, C, D = rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m))
        omega = np.sort(rng.uniform(0.0, 1.0, n_omega)) * 10.0 ** rng.uniform(-3, 3)
        ours = LTI(A, B, C, D).freqresp(omega)
        ref = np.moveaxis(np.asarray(control.ss(A, B, C, D)(1j * omega, squeeze=False)), -1, 0)
        dense = np.stack([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D for w in omega])
        assert ours.shape == (n_omega, p, m)
        scale = np.max(np.abs(ref))
        assert np.max(np.abs(ours - ref)) <= 1e-12 * scale
        assert np.max(np.abs(ours - dense)) <= 1e-12 * scale

    check()


def test_freqresp_at_a_pole_on_the_axis_is_infinite_and_the_rest_exact():
    """TB05AD refuses ω = 1 for the undamped oscillator (an eigenvalue ±j): that frequency is infinite, the others
    equal the dense solve."""
    import numpy as np

    A, B, C, D = np.array([[0.0, 1.0], [-1.0, 0.0]]), np.array([[0.0], [1.0]]), np.array([[1.0, 0.0]]), np.zeros((1, 1))
    omega = np.array([0.5, 1.0, 2.0])
    with np.errstate(all="ignore"):
        out = LTI(A, B, C, D).freqresp(omega)
    assert not np.isfinite(out[1, 0, 0])
    for k in (0, 2):
        assert out[k, 0, 0] == pytest.approx(1.0 / (1.0 - omega[k] ** 2), rel=1e-12)
