"""Eigendecompositions made once per run: a content-keyed cache that lives only inside ``with modal_cache():``.

A study task (one point of ``retrofit operators``, a chunk of ``retrofit check``) decomposes the same state
matrix several times when it is left to the functions it calls: the H∞ synthesis decomposes each loop G⁺–K̂
of its γ iteration (:func:`~retrofit_control.synthesis.hinf.design_hinf`), J_α (eq. Jalp) the same loop
again, the cascade of Theorem 3.3 its upstream part, which is that loop once more
(:class:`~retrofit_control.analysis.cascade.Cascade`); the loop of one operator's controller is judged
(:func:`~retrofit_control.analysis.multi_loops.loop_verdict`) and split into cross terms
(:func:`~retrofit_control.analysis.multi_terms.cross_term`); operators with the same subsystem and model
design the same controller.  Inside a ``with modal_cache():`` block every
:func:`~retrofit_control.linalg.modal.modal_form` (and every :func:`run_eigvals`) is looked up by the matrix's
content in the block's :class:`ModalCache`: decomposed the first time, returned after.

The key is the content: a hash (BLAKE2b, 128 bits) of the matrix's bytes with its shape and dtype, never the
object's identity, and a hit is confirmed by comparing the stored matrix, so a hash collision cannot return
a wrong form.  The cache is bounded in bytes (the matrices and their forms; least recently used entries are
dropped) and released at the end of the block; outside a block nothing is kept (except the small
process-wide cache of :func:`~retrofit_control.linalg.modal.cached_modal_form`, bounded the same way).

The decomposition is deterministic (the same LAPACK call on the same matrix gives the same eigenvalues and
eigenvectors), so a cached form is bit for bit the form a new decomposition would give: results do not
depend on the cache.  The shared arrays are read-only.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

import numpy as np

#: Default bound of one block's cache: the matrices and their decompositions (V and V⁻¹, complex), in bytes.
#: The largest point of ``retrofit operators`` (four operators on the 6 × 7 network) keeps 173 MB when nothing
#: is dropped; at 96 MB the loops of the designs were dropped before the cascades read them again.
MAX_BYTES = 256 * 2**20

#: Bound of the process-wide cache of :func:`~retrofit_control.linalg.modal.cached_modal_form`, in bytes.
PROCESS_MAX_BYTES = 32 * 2**20

_ACTIVE: ContextVar[ModalCache | None] = ContextVar("retrofit_modal_cache", default=None)


def content_key(kind: str, A: np.ndarray) -> tuple:
    """The key of ``A`` in a :class:`ModalCache`: ``(kind, shape, dtype, BLAKE2b-128 of the bytes)``.

    Parameters
    ----------
    kind : str
        What is stored for the matrix (``"modal_form"``, ``"eigvals"``): one matrix has one entry per kind.
    A : numpy.ndarray
        A C-contiguous array.

    Returns
    -------
    tuple
    """
    return (kind, A.shape, A.dtype.str, hashlib.blake2b(A.tobytes(), digest_size=16).digest())


def _arrays(value) -> list[np.ndarray]:
    """The arrays a stored value holds (a ModalForm, an array, a tuple of them, or None)."""
    if value is None:
        return []
    if isinstance(value, np.ndarray):
        return [value]
    if isinstance(value, tuple):
        return [a for v in value for a in _arrays(v)]
    if dataclasses.is_dataclass(value):
        return [getattr(value, f.name) for f in dataclasses.fields(value)
                if isinstance(getattr(value, f.name), np.ndarray)]
    return []


class ModalCache:
    """Decompositions of the matrices seen in one run, keyed by content (least recently used dropped).

    Parameters
    ----------
    max_bytes : int
        Bound of the stored matrices and decompositions (at least one entry is always kept).

    Attributes
    ----------
    hits, misses : int
        Look-ups answered from the cache, and decompositions made (``misses`` is the number of
        eigendecompositions of the run that went through the cache).
    """

    def __init__(self, max_bytes: int = MAX_BYTES) -> None:
        self.max_bytes = int(max_bytes)
        self.hits = 0
        self.misses = 0
        self._entries: OrderedDict[tuple, tuple[np.ndarray, object, int]] = OrderedDict()
        self._bytes = 0

    def __len__(self) -> int:
        return len(self._entries)

    @property
    def nbytes(self) -> int:
        """Bytes held: the stored matrices and their decompositions."""
        return self._bytes

    def peek(self, key: tuple, A: np.ndarray):
        """``(True, value)`` for a stored ``A`` (marked as recently used, not counted), else ``(False, None)``.

        Parameters
        ----------
        key : tuple
            :func:`content_key` of ``A``.
        A : numpy.ndarray
            The matrix, compared with the stored one.
        """
        hit = self._entries.get(key)
        if hit is not None and hit[0].dtype == A.dtype and np.array_equal(hit[0], A):
            self._entries.move_to_end(key)
            return True, hit[1]
        return False, None

    def store(self, key: tuple, A: np.ndarray, value) -> None:
        """Keep ``value`` (its arrays made read-only) for ``A``, dropping the least recently used beyond the bound.

        Parameters
        ----------
        key : tuple
            :func:`content_key` of ``A``.
        A : numpy.ndarray
            The matrix (a copy is kept).
        value : object
            Its decomposition: a ModalForm, an array, a tuple of them, or None.
        """
        arrays = _arrays(value)
        for arr in arrays:
            arr.setflags(write=False)
        size = A.nbytes + sum(a.nbytes for a in arrays)
        old = self._entries.pop(key, None)
        if old is not None:  # a collision of the 128-bit hash: keep the newer matrix
            self._bytes -= old[2]
        self._entries[key] = (A.copy(), value, size)
        self._bytes += size
        while self._bytes > self.max_bytes and len(self._entries) > 1:
            _, (_, _, dropped) = self._entries.popitem(last=False)
            self._bytes -= dropped

    def lookup(self, kind: str, A: np.ndarray, compute: Callable[[np.ndarray], object]):
        """The stored ``kind`` of ``A``, or ``compute(A)`` stored (one decomposition per matrix while it is kept).

        Parameters
        ----------
        kind : str
            What ``compute`` returns (part of the key).
        A : numpy.ndarray
            The matrix.
        compute : callable
            The decomposition, called on ``A`` made C-contiguous (the same values).

        Returns
        -------
        object
            Shared between callers: its arrays are read-only.
        """
        A = np.ascontiguousarray(A)
        key = content_key(kind, A)
        found, value = self.peek(key, A)
        if found:
            self.hits += 1
            return value
        if kind == "modal_form" and self is not _PROCESS:  # kept by cached_modal_form already
            found, value = _PROCESS.peek(key, A)
            if found:
                self.hits += 1
                self.store(key, A, value)
                return value
        self.misses += 1
        value = compute(A)
        self.store(key, A, value)
        return value

    def modal_form(self, A: np.ndarray):
        """:func:`~retrofit_control.linalg.modal.modal_form` of ``A`` through this cache.

        Parameters
        ----------
        A : numpy.ndarray
            Real square state matrix.

        Returns
        -------
        ModalForm or None
            Shared between callers: its arrays are read-only.
        """
        from retrofit_control.linalg import modal  # that module imports this one

        return modal.accepted_form(self.lookup("modal_form", np.asarray(A, dtype=float), modal.decompose),
                                   modal.MAX_CONDITION)

    def eigvals(self, A: np.ndarray) -> np.ndarray:
        """``numpy.linalg.eigvals(A)`` through this cache.

        Parameters
        ----------
        A : numpy.ndarray
            Square matrix.

        Returns
        -------
        numpy.ndarray
            Read-only.
        """
        return self.lookup("eigvals", np.asarray(A), np.linalg.eigvals)

    def clear(self) -> None:
        """Drop every entry (the counters are kept)."""
        self._entries.clear()
        self._bytes = 0

    def stats(self) -> dict:
        """``{"decompositions": misses, "reused": hits, "kept": entries}`` (JSON-ready)."""
        return {"decompositions": self.misses, "reused": self.hits, "kept": len(self._entries)}


#: The process-wide cache of :func:`~retrofit_control.linalg.modal.cached_modal_form` (the pre-existing block of
#: the cascade, the same for every design under one environment).
_PROCESS = ModalCache(PROCESS_MAX_BYTES)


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


def process_cache() -> ModalCache:
    """The process-wide cache of :func:`~retrofit_control.linalg.modal.cached_modal_form` (bounded by
    :data:`PROCESS_MAX_BYTES`)."""
    return _PROCESS


def run_modal_form(A: np.ndarray):
    """The modal form of ``A`` through the active cache (decomposed once per run), or a new one outside a run.

    The same as :func:`~retrofit_control.linalg.modal.modal_form`, which consults the active cache itself.

    Parameters
    ----------
    A : numpy.ndarray
        Real square state matrix.

    Returns
    -------
    ModalForm or None
        As :func:`~retrofit_control.linalg.modal.modal_form` (``None``: nearly defective).
    """
    from retrofit_control.linalg.modal import modal_form  # that module imports this one

    return modal_form(A)


def run_eigvals(A: np.ndarray) -> np.ndarray:
    """``numpy.linalg.eigvals(A)`` through the active cache (computed once per run), or computed outside a run.

    Parameters
    ----------
    A : numpy.ndarray
        Square matrix.

    Returns
    -------
    numpy.ndarray
        The eigenvalues (read-only inside a run).
    """
    cache = _ACTIVE.get()
    return np.linalg.eigvals(A) if cache is None else cache.eigvals(A)


__all__ = [
    "MAX_BYTES",
    "PROCESS_MAX_BYTES",
    "ModalCache",
    "active_cache",
    "content_key",
    "modal_cache",
    "process_cache",
    "run_eigvals",
    "run_modal_form",
]
