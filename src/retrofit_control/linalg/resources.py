"""Memory available to this process, and the refusal of jobs that would not fit.

A job whose size is known before it starts (a matrix file's arrays, the dense design of an n-state
system, the regressors of an identification) is refused with :class:`~retrofit_control.errors.ResourceLimitError`
and an estimate of what it needs, instead of running into a ``MemoryError`` (or the kernel's OOM killer)
part-way.  The memory available is the smaller of the system's available memory (``MemAvailable`` of
``/proc/meminfo``, or the physical memory where that is unknown) and what the address-space limit
(``RLIMIT_AS``, e.g. ``ulimit -v``) leaves above the process's current size.
"""

from __future__ import annotations

import math
import os

from retrofit_control.errors import ResourceLimitError

#: Fraction of the available memory a job may plan to use (the rest is headroom for the interpreter,
#: temporary copies and the libraries' work space).
USABLE_FRACTION = 0.8
#: Bytes of one float64 number.
FLOAT = 8


def available_memory() -> float:
    """Bytes this process can still allocate (an estimate; ``inf`` when nothing is known).

    Returns
    -------
    float
        ``min(MemAvailable, RLIMIT_AS − current address-space size)``, each part skipped when unknown.
    """
    avail = math.inf
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024
                    break
    except OSError:
        try:
            avail = float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            pass
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY:
            avail = min(avail, max(0.0, float(soft) - _address_space()))
    except (ImportError, OSError, ValueError):
        pass
    return avail


def _address_space() -> float:
    """The process's current virtual size in bytes (0 where unknown)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            return float(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0.0


def format_bytes(n: float) -> str:
    """``n`` bytes in a human unit, e.g. ``"3.2 GB"``.

    Parameters
    ----------
    n : float
        Bytes.

    Returns
    -------
    str

    Examples
    --------
    >>> format_bytes(3.2e9), format_bytes(512)
    ('3.2 GB', '512 B')
    """
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.1f} {unit}"
    return f"{n:.0f} B"


def require_memory(nbytes: float, what: str, hint: str) -> None:
    """Refuse a job that needs more than :data:`USABLE_FRACTION` of :func:`available_memory`.

    Parameters
    ----------
    nbytes : float
        The job's estimated peak memory.
    what : str
        The job, starting with who asks, e.g. ``"subsystem.npz: the H∞ design of 20000 states"``.
    hint : str
        How to make it fit, e.g. ``"reduce the subsystem or the environment model"``.

    Raises
    ------
    ResourceLimitError
        The job does not fit; the message gives the estimate and the memory available.
    """
    avail = available_memory()
    if nbytes > USABLE_FRACTION * avail:
        raise ResourceLimitError(
            f"{what} needs about {format_bytes(nbytes)} of memory, more than this machine offers "
            f"({format_bytes(avail)} available); {hint}"
        )


#: Peak memory of a dense design and its evaluation, in float64 numbers per square of the largest state
#: dimension involved (SB10FD's Hamiltonians and Riccati solutions, eigenvectors, Schur forms, modal caches):
#: measured 140–200 on oscillator chains of 50–200 subsystem states (the 200-state design and evaluation:
#: 1.0 GB and 79 s), rounded up.
DESIGN_FACTOR = 250
#: The same for one eigen/Schur analysis of an n-state matrix (stability verdicts, norms).
ANALYSIS_FACTOR = 30


def require_dense(n: int, what: str, *, factor: float, hint: str) -> None:
    """Refuse a dense job on ``n``-state matrices that needs more than the memory available.

    Parameters
    ----------
    n : int
        The largest state dimension of the job.
    what : str
        The job, for the message.
    factor : float
        Peak float64 numbers per n² (:data:`DESIGN_FACTOR`, :data:`ANALYSIS_FACTOR`).
    hint : str
        How to make it fit.

    Raises
    ------
    ResourceLimitError
    """
    require_memory(dense_bytes(n, n, copies=factor), what, hint)


def dense_bytes(*shape: int, copies: float = 1.0) -> float:
    """Bytes of ``copies`` float64 arrays of ``shape``.

    Parameters
    ----------
    *shape : int
        The array's dimensions.
    copies : float
        How many such arrays.

    Returns
    -------
    float

    Examples
    --------
    >>> dense_bytes(1000, 1000)
    8000000.0
    """
    return float(copies) * FLOAT * math.prod(int(s) for s in shape)


__all__ = [
    "ANALYSIS_FACTOR",
    "DESIGN_FACTOR",
    "USABLE_FRACTION",
    "available_memory",
    "dense_bytes",
    "format_bytes",
    "require_dense",
    "require_memory",
]
