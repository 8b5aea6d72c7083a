"""BLAS thread pinning: one thread for the small dense problems of this package (SB10FD, AB13DD, Schur forms)."""


from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


_CONTROLLER: Any = None
#: Depth of the pinned blocks entered (process-wide, like the BLAS thread count itself): only the outermost
#: block sets and restores the limit, so that the nested pinned calls of a pinned computation (a verdict
#: inside a loop evaluation inside a study task) cost nothing (entering threadpoolctl's limit costs about
#: 0.2 ms each time).
_DEPTH = 0
_LOCK = threading.Lock()


def _limit_blas_threads() -> Any:
    """Pin BLAS to one thread: small dense problems (SB10AD, AB13DD) run much faster so.

    The threadpoolctl controller is created once per process (scanning the loaded libraries costs
    about 0.4 ms; re-using the controller makes entering the limit about 0.01 ms).  It sees only the
    libraries loaded when it is made, so slycot (which brings its own OpenBLAS, and is otherwise imported on
    the first SLICOT call) is imported first: its BLAS is pinned too.
    """
    global _CONTROLLER
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # pragma: no cover
        return None
    if _CONTROLLER is None:
        from retrofit_control.linalg.slicot import _slycot

        _slycot()
        _CONTROLLER = ThreadpoolController()
    return _CONTROLLER.limit(limits=1, user_api="blas")


class _Pinned:
    """The context of :func:`single_blas_thread`: the limit set by the outermost block only."""

    __slots__ = ("_limit",)

    def __init__(self) -> None:
        self._limit = None

    def __enter__(self):
        global _DEPTH
        with _LOCK:
            if _DEPTH == 0:
                limit = _limit_blas_threads()
                self._limit = None if limit is None else limit.__enter__()
            _DEPTH += 1
        return self

    def __exit__(self, *exc) -> None:
        global _DEPTH
        with _LOCK:
            _DEPTH -= 1
            limit, self._limit = self._limit, None
        if limit is not None:
            limit.__exit__(*exc)


def single_blas_thread() -> Any:
    """Context manager pinning BLAS to one thread (a no-op without threadpoolctl).

    Nested blocks are free: only the outermost one sets the limit and restores the previous one on exit.

    Examples
    --------
    >>> with single_blas_thread():
    ...     pass
    """
    return _Pinned()


def call_pinned(func: Callable[[T], R], task: T) -> R:
    """Return ``func(task)`` with BLAS on one thread (a picklable helper for worker processes).

    Parameters
    ----------
    func : callable
        A function of one argument.
    task : object
        Its argument.
    """
    with single_blas_thread():
        return func(task)


def blas_pinned(func: Callable[..., R]) -> Callable[..., R]:
    """Decorator: run ``func`` with BLAS on one thread (see :func:`single_blas_thread`).

    For the small dense problems of this package (SB10AD, AB13DD, Schur forms of up to a few hundred
    states) one thread is much faster than two: a 20-state SB10AD run was measured 10× slower on two
    OpenBLAS threads, and worse when the cores are shared.

    Parameters
    ----------
    func : callable
        The function to wrap.
    """
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with single_blas_thread():
            return func(*args, **kwargs)

    return wrapper
