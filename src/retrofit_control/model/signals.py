"""Signal names: the one matcher used wherever two systems meet (an environment or a controller and G).

Where both sides carry names, signals are connected **by name**: an environment whose inputs are G's w
signals in another order is reordered (:func:`retrofit_control.model.convert.as_environment` with
``subsystem=``), and so is a controller whose inputs are G's (y, w, v) or whose outputs are G's u in
another order (:func:`~retrofit_control.model.convert.as_controller`, and the controller-file reader); a
name that G does not have, or a missing one, is refused with a :class:`~retrofit_control.errors.ShapeError`
naming the signals.  The port checks of :class:`~retrofit_control.model.systems.Subsystem` refuse names in
another order wherever nothing reordered them.

Unnamed systems and **default names** (``w[0]``, ``v[1]`` of
:func:`~retrofit_control.model.systems.signal_names`, python-control's ``u[0]``, ``y[0]``) connect by
position, as before: a side with default names carries no names, unless its names are exactly G's in
another order.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from retrofit_control.errors import ShapeError

_DEFAULT = re.compile(r"^(.*)\[(\d+)\]$")


def default_names(names: Sequence[str]) -> bool:
    """True when ``names`` are positional defaults: runs of ``prefix[0]``, ``prefix[1]``, … (each index its
    position within the run of its prefix), as :func:`~retrofit_control.model.systems.signal_names` and
    python-control name unnamed signals.  An empty sequence counts as default (unnamed).

    Parameters
    ----------
    names : sequence of str
        Signal names.

    Returns
    -------
    bool

    Examples
    --------
    >>> default_names(["y[0]", "y[1]", "w[0]", "v[0]"]), default_names(["theta1", "theta2"])
    (True, False)
    """
    prefix, count = None, 0
    for name in names:
        m = _DEFAULT.match(str(name))
        if m is None:
            return False
        if m.group(1) != prefix:
            prefix, count = m.group(1), 0
        if int(m.group(2)) != count:
            return False
        count += 1
    return True


def match_signals(
    given: Sequence[str], wanted: Sequence[str], *, what: str, owner: str, target: str
) -> tuple[int, ...] | None:
    """Where each wanted signal is among the given ones, matched by name; ``None`` to connect by position.

    * ``given`` unnamed (empty), or a side with default names (:func:`default_names`) whose names are not
      exactly the other's: ``None`` (positional, as for unnamed systems);
    * ``given`` holds exactly the names of ``wanted`` (each once): the positions ``p`` with
      ``given[p[i]] == wanted[i]`` (the identity when the order is the same);
    * both sides carry names that differ: refused, naming the signals missing and unknown.

    Parameters
    ----------
    given : sequence of str
        The names on the system to connect (an environment's w inputs, a controller's inputs, …).
    wanted : sequence of str
        The names it must connect to (G's signals, in G's order).
    what : str
        What ``given`` are, for the message (e.g. ``"inputs (w)"``).
    owner : str
        The system, for the message (the argument or the file).
    target : str
        What ``wanted`` are, for the message (e.g. ``"the w signals of subsystem"``).

    Returns
    -------
    tuple of int or None

    Raises
    ------
    ShapeError
        Both sides carry names and they are not the same set, or ``given`` names a signal twice.
    """
    given, wanted = [str(n) for n in given], [str(n) for n in wanted]
    if not given:
        return None
    dup = sorted({n for n in given if given.count(n) > 1})
    if sorted(given) == sorted(wanted) and not dup:
        where = {n: i for i, n in enumerate(given)}
        return tuple(where[n] for n in wanted)
    if default_names(given) or default_names(wanted):
        return None
    if dup:
        raise ShapeError(f"{owner}: its {what} name {dup} more than once; each signal needs its own name")
    missing = [n for n in wanted if n not in given]
    unknown = [n for n in given if n not in wanted]
    detail = "; ".join(p for p in (f"missing {missing}" if missing else "", f"unknown {unknown}" if unknown else "") if p)
    raise ShapeError(
        f"{owner}: its {what} are named {given}, but {target} are {wanted} ({detail}); signals are connected by "
        "name: name them like the subsystem's signals (in any order), or leave them unnamed to connect by position"
    )


def is_identity(order: tuple[int, ...] | None) -> bool:
    """True for ``None`` (positional) or the identity permutation.

    Parameters
    ----------
    order : tuple of int or None
        From :func:`match_signals`.

    Returns
    -------
    bool
    """
    return order is None or tuple(order) == tuple(range(len(order)))


__all__ = ["default_names", "is_identity", "match_signals"]
