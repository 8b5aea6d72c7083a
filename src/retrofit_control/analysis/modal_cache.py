"""Modal forms decomposed once per run: a content-keyed cache that lives only inside ``with modal_cache():``.

A study task (one point of ``retrofit operators``, a chunk of ``retrofit check``) decomposes the same state
matrix several times when it is left to the functions it calls: the loop of one operator's controller is
judged (:func:`~retrofit_control.analysis.multi_loops.loop_verdict`) and split into cross terms
(:func:`~retrofit_control.analysis.multi_terms.cross_term`); the series realizations of one operator's cross
terms share their state matrix for every observed operator.  :func:`run_modal_form` is
:func:`~retrofit_control.linalg.modal.modal_form` looked up by the matrix's content in the cache of the
innermost active :func:`modal_cache` (a :class:`ModalCache`): computed the first time, returned after
(a hit is confirmed by comparing the stored matrix, so a hash collision cannot return a wrong form).
Outside a ``with modal_cache():`` block it decomposes every time, so nothing is kept between runs: the
cache is a local of the task, bounded in bytes (least recently used entries are dropped), and released at
the end of the block.

The decomposition is deterministic (the same matrix gives the same eigenvalues and eigenvectors), so a
cached form is the form a new decomposition would give: results do not depend on the cache.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

from retrofit_control.linalg.modal import ModalForm, modal_form

#: Default bound of one cache: the matrices and their modal forms (V and V⁻¹, complex), in bytes.
MAX_BYTES = 96 * 2**20

_ACTIVE: ContextVar[ModalCache | None] = ContextVar("retrofit_modal_cache", default=None)


def _key(A: np.ndarray) -> tuple:
    return (A.shape, hashlib.blake2b(A.tobytes(), digest_size=16).digest())


def _size(A: np.ndarray, mf: ModalForm | None) -> int:
    return A.nbytes + (0 if mf is None else mf.lam.nbytes + mf.V.nbytes + mf.W.nbytes)


class ModalCache:
    """Modal forms of the state matrices seen in one run, keyed by content (least recently used dropped).

    Parameters
    ----------
    max_bytes : int
        Bound of the stored matrices and forms (at least one entry is always kept).

    Attributes
    ----------
    hits, misses : int
        Look-ups answered from the cache, and decompositions made (``misses`` is the number of
        eigendecompositions of the run that went through :func:`run_modal_form`).
    """

    def __init__(self, max_bytes: int = MAX_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self.hits = 0
        self.misses = 0
        self._entries: OrderedDict[tuple, tuple[np.ndarray, ModalForm | None, int]] = OrderedDict()
        self._bytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    def modal_form(self, A: np.ndarray) -> ModalForm | None:
        """:func:`~retrofit_control.linalg.modal.modal_form` of ``A``, decomposed at most once while it is kept.

        Parameters
        ----------
        A : numpy.ndarray
            Real square state matrix.

        Returns
        -------
        ModalForm or None
            Shared between callers: its arrays are read-only.
        """
        A = np.ascontiguousarray(A, dtype=float)
        key = _key(A)
        hit = self._entries.get(key)
        if hit is not None and np.array_equal(hit[0], A):
            self._entries.move_to_end(key)
            self.hits += 1
            return hit[1]
        self.misses += 1
        mf = modal_form(A)
        if mf is not None:
            for arr in (mf.lam, mf.V, mf.W):
                arr.setflags(write=False)
        size = _size(A, mf)
        if hit is not None:  # a collision of the 128-bit hash: keep the newer matrix
            self._bytes -= hit[2]
        self._entries[key] = (A.copy(), mf, size)
        self._entries.move_to_end(key)
        self._bytes += size
        while self._bytes > self.max_bytes and len(self._entries) > 1:
            _, (_, _, dropped) = self._entries.popitem(last=False)
            self._bytes -= dropped
        return mf

    def stats(self) -> dict:
        """``{"decompositions": misses, "reused": hits, "kept": entries}`` (JSON-ready)."""
        return {"decompositions": self.misses, "reused": self.hits, "kept": len(self._entries)}


@contextmanager
def modal_cache(max_bytes: int = MAX_BYTES) -> Iterator[ModalCache]:
    """Activate a :class:`ModalCache` for the block (nested blocks share the outer one).

    Parameters
    ----------
    max_bytes : int
        Bound of a new cache (ignored when one is active already).

    Yields
    ------
    ModalCache
        The active cache (its ``hits`` and ``misses`` count the block's look-ups).
    """
    outer = _ACTIVE.get()
    if outer is not None:
        yield outer
        return
    cache = ModalCache(max_bytes)
    token = _ACTIVE.set(cache)
    try:
        yield cache
    finally:
        _ACTIVE.reset(token)


def active_cache() -> ModalCache | None:
    """The cache of the innermost active :func:`modal_cache` block, or ``None``."""
    return _ACTIVE.get()


def run_modal_form(A: np.ndarray) -> ModalForm | None:
    """The modal form of ``A`` through the active cache (decomposed once per run), or a new one outside a run.

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.

    Returns
    -------
    ModalForm or None
        As :func:`~retrofit_control.linalg.modal.modal_form` (``None``: nearly defective).
    """
    cache = _ACTIVE.get()
    return modal_form(A) if cache is None else cache.modal_form(A)


__all__ = ["MAX_BYTES", "ModalCache", "active_cache", "modal_cache", "run_modal_form"]
