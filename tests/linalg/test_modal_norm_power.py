"""σ̄ of large stacks by power iterations with a Kato–Temple bracket (linalg/modal_norm.py: _sigma_max,
_power_bracket), against numpy's SVD: an upper bound, within 2⁻⁴⁵ relative, whatever the singular values' spread."""

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import modal_norm
from retrofit_control.linalg.modal import modal_form
from retrofit_control.linalg.modal_norm import POWER_MIN, POWER_RTOL, modal_hinf_norm


def _stack(rng, n: int, p: int, m: int, spread: float) -> np.ndarray:
    """``n`` complex p × m matrices with singular values 1, spread, spread², … (spread = 1: all equal)."""
    k = min(p, m)
    out = np.empty((n, p, m), dtype=complex)
    for i in range(n):
        U, _ = np.linalg.qr(rng.standard_normal((p, k)) + 1j * rng.standard_normal((p, k)))
        V, _ = np.linalg.qr(rng.standard_normal((m, k)) + 1j * rng.standard_normal((m, k)))
        s = rng.uniform(0.1, 10.0) * spread ** np.arange(k)
        out[i] = (U * s) @ V.conj().T
    return out


@given(st.integers(0, 2**31), st.sampled_from([0.0, 0.05, 0.4, 0.8, 0.99, 1.0]), st.integers(2, 12),
       st.integers(2, 21))
@settings(max_examples=30, deadline=None)
@example(seed=0, spread=0.99, m=4, p=9)  # no bracket (close σ's): eigvalsh's σ 4.5 ε below the SVD's
def test_sigma_max_of_a_large_stack_is_an_upper_bound_within_the_bracket(seed, spread, m, p):
    rng = np.random.default_rng(seed)
    G = _stack(rng, POWER_MIN + 3, p, m, spread)
    exact = np.linalg.svd(G, compute_uv=False)[:, 0]
    got = modal_norm._sigma_max(G)
    # from above, the rounding of the SVD and (where no bracket is found) of eigvalsh on GᴴG aside: the two
    # differ by up to a few ε (4.5 ε at the example above)
    assert np.all(got >= exact * (1 - 16 * np.finfo(float).eps))
    assert np.all(got <= exact * (1 + POWER_RTOL))
    # a small stack: eigvalsh as before, the same values to rounding
    assert np.allclose(modal_norm._sigma_max(G[:3]), exact[:3], rtol=1e-13, atol=0)


def test_bracket_declines_where_the_top_singular_values_coincide():
    rng = np.random.default_rng(3)
    G = _stack(rng, POWER_MIN, 21, 12, 1.0)  # every σ equal: θ > tr/2 never holds, eigvalsh decides
    H = np.conj(np.swapaxes(G, 1, 2)) @ G
    assert not np.any(np.isfinite(modal_norm._power_bracket(H)))
    assert np.allclose(modal_norm._sigma_max(G), np.linalg.svd(G, compute_uv=False)[:, 0], rtol=1e-13, atol=0)


@given(st.integers(0, 2**31))
@settings(max_examples=12, deadline=None)
def test_certified_norm_with_the_bracket_matches_a_dense_svd_sweep(seed):
    """modal_hinf_norm with every stack of two or more matrices bracketed (POWER_MIN lowered) against a dense sweep
    of exact responses: never below the sweep, and attained (the exact response at its frequency reaches it)."""
    rng = np.random.default_rng(seed)
    n, p, m = 8, 5, 3
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + rng.uniform(0.05, 1.0)) * np.eye(n)
    B, C, D = rng.standard_normal((n, m)), rng.standard_normal((p, n)), 0.1 * rng.standard_normal((p, m))
    mf = modal_form(A)
    saved = modal_norm.POWER_MIN
    modal_norm.POWER_MIN = 2
    try:
        out = modal_hinf_norm(mf, B, C, D, A=A)
    finally:
        modal_norm.POWER_MIN = saved
    if out is None:  # declined (flat or ill-conditioned): nothing to compare
        return
    w = np.concatenate([np.linspace(0.0, 50.0, 3000), [out[1]] if np.isfinite(out[1]) else []])
    G = C @ np.linalg.solve(1j * w[:, None, None] * np.eye(n) - A, B) + D
    sweep = np.linalg.svd(G, compute_uv=False)[:, 0]
    assert out[0] >= np.max(sweep[:-1]) * (1 - 1e-9)
    if np.isfinite(out[1]):
        assert abs(sweep[-1] - out[0]) <= 1e-9 * out[0]
