"""analysis.modal_cache: one eigendecomposition per distinct matrix inside a block, the same forms as without."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.modal_cache import ModalCache, active_cache, modal_cache, run_modal_form
from retrofit_control.linalg.modal import modal_form


def _pool(seed: int, k: int, n: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.standard_normal((n, n)) - 3 * np.eye(n) for _ in range(k)]


def _same(a, b) -> bool:
    return (a is None and b is None) or (np.array_equal(a.lam, b.lam) and np.array_equal(a.V, b.V)
                                         and np.array_equal(a.W, b.W) and a.condition == b.condition)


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


def test_nested_blocks_share_the_outer_cache_and_outside_nothing_is_kept():
    A = _pool(2, 1, 5)[0]
    with modal_cache() as outer:
        run_modal_form(A)
        with modal_cache() as inner:
            assert inner is outer
            run_modal_form(A)
    assert outer.stats() == {"decompositions": 1, "reused": 1, "kept": 1}
    assert run_modal_form(A) is not run_modal_form(A)  # no cache outside a block
