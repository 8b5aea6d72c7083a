"""linalg.modal_cache: one eigendecomposition per distinct matrix inside a block, the same forms (bit for bit) as
without; bounded in bytes, keyed by content; the syntheses, norms and the cascade go through it."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from retrofit_control.linalg import modal
from retrofit_control.linalg.modal import modal_form
from retrofit_control.linalg.modal_cache import (
    ModalCache,
    active_cache,
    content_key,
    modal_cache,
    process_cache,
    run_eigvals,
    run_modal_form,
)
from strategies import cases


def _pool(seed: int, k: int, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.standard_normal((n, n)) - 3 * np.eye(n) for _ in range(k)]


def _same(a, b) -> bool:
    return (a is None and b is None) or (np.array_equal(a.lam, b.lam) and np.array_equal(a.V, b.V)
                                         and np.array_equal(a.W, b.W) and a.condition == b.condition
                                         and a.scale == b.scale)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**31), st.lists(st.integers(0, 5), min_size=1, max_size=30), st.integers(1, 9))
def test_each_distinct_matrix_is_decomposed_once_and_the_forms_are_the_plain_ones(seed, picks, n):
    """Inside a block: as many decompositions as distinct matrices (copies count as the same matrix), every form
    equal to a fresh modal_form; after the block nothing is active."""
    pool = _pool(seed, 6, n)
    with modal_cache() as cache:
        forms = [run_modal_form(pool[p].copy()) for p in picks]
        assert active_cache() is cache
    assert active_cache() is None
    assert cache.misses == len(set(picks)) and cache.hits == len(picks) - len(set(picks))
    for p, f in zip(picks, forms):
        assert _same(f, modal_form(pool[p]))


def test_a_changed_entry_is_a_new_matrix_and_the_bound_evicts():
    """The key is the content: one changed entry is decomposed anew; a bound below one entry keeps only the last
    one (and the answers stay right)."""
    A = _pool(1, 1, 6)[0]
    B = A.copy()
    B[2, 3] += 1e-12
    with modal_cache() as cache:
        run_modal_form(A)
        run_modal_form(B)
        assert cache.misses == 2
    small = ModalCache(max_bytes=1)
    for M in (A, B, A):
        assert _same(small.modal_form(M), modal_form(M))
    assert len(small) == 1 and small.misses == 3


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**31), st.integers(2, 12), st.lists(st.integers(0, 7), min_size=1, max_size=40))
def test_the_bytes_held_stay_under_the_bound_and_count_what_is_kept(seed, n, picks):
    """LRU by bytes: after every look-up the cache holds at most its bound (one entry always), and ``nbytes`` is
    the sum of the kept matrices and their forms' arrays."""
    pool = _pool(seed, 8, n)
    one = pool[0].nbytes + sum(a.nbytes for a in (modal_form(pool[0]).lam, modal_form(pool[0]).V,
                                                  modal_form(pool[0]).W))
    cache = ModalCache(max_bytes=int(2.5 * one))
    for p in picks:
        assert _same(cache.modal_form(pool[p]), modal_form(pool[p]))
        assert cache.nbytes <= cache.max_bytes and len(cache) <= 2
        held = sum(A.nbytes + (0 if f is None else f.lam.nbytes + f.V.nbytes + f.W.nbytes)
                   for A, f, _ in cache._entries.values())
        assert held == cache.nbytes


def test_the_key_is_the_bytes_with_shape_and_dtype_never_the_object():
    A = _pool(3, 1, 4)[0]
    assert content_key("eigvals", A) == content_key("eigvals", A.copy())
    assert content_key("eigvals", A) != content_key("eigvals", np.ascontiguousarray(A.reshape(2, 8)))
    assert content_key("eigvals", A) != content_key("eigvals", A.view(np.int64))  # same bytes, other dtype
    assert content_key("eigvals", A) != content_key("modal_form", A)
    with modal_cache() as cache:
        lam = run_eigvals(A)
        again = run_eigvals(A.copy())
        ints = run_eigvals(np.ascontiguousarray(np.round(A * 100).astype(np.int64)))
    assert again is lam and not lam.flags.writeable and cache.misses == 2
    assert np.array_equal(lam, np.linalg.eigvals(A)) and ints.shape == (4,)


def test_modal_form_itself_uses_the_block_and_its_condition_bound_is_applied_per_call():
    """One decomposition serves modal_form with any max_condition (the bound is applied to the stored form), and
    the shared arrays are read-only; outside a block every call decomposes anew."""
    rng = np.random.default_rng(5)
    V = np.eye(5) + 1e-7 * rng.standard_normal((5, 5))
    V[:, 1] = V[:, 0] + 1e-9 * rng.standard_normal(5)  # nearly parallel eigenvectors: condition number ≫ 1e6
    A = V @ np.diag(-np.arange(1.0, 6.0)) @ np.linalg.inv(V)
    assert modal_form(A) is None and modal_form(A, max_condition=np.inf) is not None
    with modal_cache() as cache:
        assert modal_form(A) is None
        loose = modal_form(A, max_condition=np.inf)
        assert cache.misses == 1 and cache.hits == 1
        assert not loose.V.flags.writeable
    assert _same(loose, modal.decompose(np.asarray(A, dtype=float)))
    assert modal_form(A, max_condition=np.inf) is not modal_form(A, max_condition=np.inf)


def test_the_process_cache_and_a_block_share_their_decompositions():
    """cached_modal_form (process-wide) and a block's modal_form decompose a matrix once between them."""
    A = _pool(11, 1, 7)[0] + 0.125 * np.eye(7)
    process_cache().clear()
    with modal_cache() as cache:
        mf = modal_form(A)
        assert modal.cached_modal_form(A) is mf and cache.misses == 1
    B = _pool(12, 1, 7)[0]
    first = modal.cached_modal_form(B)
    with modal_cache() as cache:
        assert modal_form(B) is first and cache.misses == 0 and cache.hits == 1


def test_nested_blocks_share_the_outer_cache_and_outside_nothing_is_kept():
    A = _pool(2, 1, 5)[0]
    with modal_cache() as outer:
        run_modal_form(A)
        with modal_cache() as inner:
            assert inner is outer
            run_modal_form(A)
    assert outer.stats() == {"decompositions": 1, "reused": 1, "kept": 1}
    assert run_modal_form(A) is not run_modal_form(A)  # no cache outside a block


def _design(case):
    from retrofit_control.synthesis.hinf import design_hinf

    return design_hinf(case.G, case.model, alpha=0.2)


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(cases(max_n=4))
def test_a_design_repeated_in_a_block_decomposes_nothing_new_and_is_bit_for_bit_the_same(case):
    """Random retrofit problems (tests/strategies.py): the H∞ design inside a block equals the one outside bit for
    bit (γ, J_α, the controller's matrices), and the same design again in the block (operators with the same G
    and Ḡ_apx) makes no new eigendecomposition."""
    assume(case is not None)
    from retrofit_control.errors import RetrofitError

    try:
        plain = _design(case)
    except RetrofitError:
        assume(False)
    with modal_cache() as cache:
        first = _design(case)
        made = cache.misses
        again = _design(case)
        assert cache.misses == made and cache.hits > 0
    for k in (first, again):
        assert k.gamma == plain.gamma and k.j_alpha == plain.j_alpha and k.iterations == plain.iterations
        for a, b in zip((k.lti.A, k.lti.B, k.lti.C, k.lti.D), (plain.lti.A, plain.lti.B, plain.lti.C, plain.lti.D)):
            assert np.array_equal(a, b)
