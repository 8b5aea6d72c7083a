"""analysis.responses: dense frequency responses and the relative change, against an independent inverse."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.responses import frequency_response, relative_response_change, response_change
from retrofit_control.linalg.lti import LTI

OMEGA = np.geomspace(1e-2, 30.0, 7)


def _system(seed: int, n: int, p: int, m: int) -> LTI:
    rng = np.random.default_rng(seed)
    return LTI(rng.standard_normal((n, n)) - 2 * np.eye(n), rng.standard_normal((n, m)), rng.standard_normal((p, n)),
               rng.standard_normal((p, m)))


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31), st.integers(1, 8), st.integers(1, 3), st.integers(1, 3))
def test_response_and_change_against_an_explicit_inverse(seed, n, p, m):
    a, b = _system(seed, n, p, m), _system(seed + 1, n, p, m)

    def by_inverse(s):
        return np.stack([s.C @ np.linalg.inv(1j * w * np.eye(n) - s.A) @ s.B + s.D for w in OMEGA])

    Ra, Rb = by_inverse(a), by_inverse(b)
    assert np.allclose(frequency_response(a, OMEGA), Ra, rtol=1e-8, atol=1e-10)
    scale = max(1.0, max(np.linalg.norm(x, 2) for x in Rb))
    expected = max(np.linalg.norm(x - y, 2) for x, y in zip(Ra, Rb)) / scale
    assert np.isclose(relative_response_change(a, b, OMEGA), expected, rtol=1e-7)
    assert response_change(frequency_response(a, OMEGA), frequency_response(a, OMEGA)) == 0.0
