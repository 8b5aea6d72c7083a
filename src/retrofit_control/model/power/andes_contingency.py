"""Contingencies of a grid read by ANDES: a branch out of service, or the largest load stepped, and the power flow
re-solved (the N−1 of ``retrofit grid contingencies`` on a ``.raw`` + ``.dyr``, ``.xlsx`` or ``.json`` case).

:func:`load_andes_contingency` loads the case as :func:`~retrofit_control.model.power.andes_case.load_andes_grid`
does (the same code: power flow, ``TDS.init``, Jacobians and their reduction) after changing the set-up ANDES
system: ANDES 2.0's ``Line.set_status(idx, 0)`` (which propagates the effective status ``ue`` that its
connectivity check and network equations read) before ``PFlow.run()``, or ``p0``/``q0`` of the largest PQ load
scaled.  An outage that islands buses, and a power flow that does not converge, raise with a short ``reason``
attribute (what the N−1 table prints).  :func:`andes_lines` lists the branches in service, :func:`largest_andes_load`
the load of the load step, :func:`machine_operating_point` what holding a machine's operating point would keep.

This module never imports ANDES (it reads the attributes of the ANDES ``System`` that
:mod:`~retrofit_control.model.power.andes_case` made; the import-linter contract "andes only in
model.power.andes_case").
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from retrofit_control.errors import ConfigError, DataError, InadmissibleEnvironmentError
from retrofit_control.model.power.andes_case import load_andes_grid as _load_case
from retrofit_control.model.power.andes_reduction import AndesCase, AndesGrid
from retrofit_control.model.power.andes_split import Machine


def andes_lines(grid: AndesGrid) -> tuple[tuple[object, object, object], ...]:
    """The in-service branches of a loaded case (ANDES's ``Line`` model: lines and transformers), in case order.

    Parameters
    ----------
    grid : AndesGrid
        From :func:`load_andes_grid`.

    Returns
    -------
    tuple of (idx, from bus, to bus)
        ANDES's idx of each branch in service and its buses' idx.
    """
    line = grid.system.Line
    return tuple((idx, line.bus1.v[k], line.bus2.v[k]) for k, idx in enumerate(line.idx.v) if line.u.v[k])


def largest_andes_load(grid: AndesGrid) -> tuple[object, object, float]:
    """The in-service PQ load of the largest active power: the load of the load step (:func:`load_andes_contingency`).

    Parameters
    ----------
    grid : AndesGrid
        From :func:`load_andes_grid`.

    Returns
    -------
    (idx, bus, p0)
        Its ANDES idx, its bus and its active power (p.u. on the system base).

    Raises
    ------
    DataError
        The case has no PQ load in service.
    """
    pq = grid.system.PQ
    on = [k for k in range(pq.n) if pq.u.v[k]]
    if not on:
        raise DataError(f"{grid.name}: the case has no PQ load in service; a load step needs one (use --load-step 0)")
    k = max(on, key=lambda i: float(pq.p0.v[i]))
    return pq.idx.v[k], pq.bus.v[k], float(pq.p0.v[k])


def _islanded_buses(ss) -> list:
    """Bus idx outside the largest island of the system's in-service branches (ANDES's connectivity check)."""
    ss.connectivity(info=False)
    islands = [list(i) for i in ss.Bus.islands] or [list(range(ss.Bus.n))]
    main = set(max(islands, key=len))
    return [ss.Bus.idx.v[i] for i in range(ss.Bus.n) if i not in main]


def load_andes_contingency(
    case: str | os.PathLike | AndesCase,
    *,
    outage: object = None,
    load_step: float | None = None,
    dyr: str | os.PathLike | None = None,
) -> AndesGrid:
    """:func:`load_andes_grid` of the case after a contingency: one branch out of service, or the largest load scaled.

    The branch's status ``u`` is set to 0 on the set-up system (ANDES 2.0's ``Line.set_status``, which propagates
    the effective status), the connectivity checked, then the power flow solved, the dynamics initialized and
    the Jacobians taken exactly as :func:`load_andes_grid` does.  The load step scales ``p0`` and ``q0`` of
    :func:`largest_andes_load` by ``1 + load_step`` before the power flow (ANDES converts the loads to constant
    impedances at the new operating point, ``PQ.config.p2z``).

    Parameters
    ----------
    case : path-like or AndesCase
        The case (as :func:`load_andes_grid`).
    outage : object, optional
        ANDES idx of the branch taken out of service (:func:`andes_lines`).
    load_step : float, optional
        Relative load step at the largest load (above −1).
    dyr : path-like, optional
        The ``.dyr`` of a ``.raw`` case.

    Returns
    -------
    AndesGrid
        The grid at the post-contingency operating point.

    Raises
    ------
    ConfigError
        No such branch (or it is out of service already), both or neither contingency given, a load step of −100 %
        or less.
    InadmissibleEnvironmentError
        The outage islands buses (``reason``: ``"islands bus(es) …"``).
    DataError
        The post-contingency power flow does not converge (``reason``: ``"no power flow solution"``), or as
        :func:`load_andes_grid`.
    """
    if (outage is None) == (load_step is None):
        raise ConfigError("load_andes_contingency: give either outage=LINE_IDX or load_step=FRACTION")
    if load_step is not None and not (np.isfinite(load_step) and load_step > -1):
        raise ConfigError(f"load_step {load_step!r}: give a fraction above -1, e.g. 0.1")

    def change(ss):
        if outage is not None:
            line = ss.Line
            uid = [k for k, i in enumerate(line.idx.v) if i == outage or str(i) == str(outage)]
            if not uid or not line.u.v[uid[0]]:
                listing = ", ".join(str(i) for k, i in enumerate(line.idx.v) if line.u.v[k])
                raise ConfigError(f"outage {outage!r}: no branch in service with that idx; the branches are {listing}")
            line.set_status(line.idx.v[uid[0]], 0)
            cut = _islanded_buses(ss)
            if cut:
                shown = ", ".join(map(str, cut[:6])) + (" …" if len(cut) > 6 else "")
                err = InadmissibleEnvironmentError(f"{Path(ss.files.case).name} without branch {outage}: the outage "
                                                   f"islands bus(es) {shown}; it is no environment of the grid")  # fmt: skip
                err.reason = f"islands bus(es) {shown}"
                raise err
        else:
            pq = ss.PQ
            k = max((i for i in range(pq.n) if pq.u.v[i]), key=lambda i: float(pq.p0.v[i]), default=None)
            if k is None:
                raise DataError("the case has no PQ load in service; a load step needs one (use --load-step 0)")
            pq.p0.v[k] *= 1 + load_step
            pq.q0.v[k] *= 1 + load_step

    what = f" without branch {outage}" if outage is not None else f" with its largest load {load_step:+.0%}"
    return _load_case(case, dyr, change, what)


def machine_operating_point(grid: AndesGrid, machine: Machine) -> dict:
    """A machine's operating point in a loaded case: what the held variant of an outage would have to keep.

    Parameters
    ----------
    grid : AndesGrid
        From :func:`load_andes_grid` or :func:`load_andes_contingency`.
    machine : Machine
        The machine.

    Returns
    -------
    dict
        ``P``, ``Q`` (electrical power into its bus, p.u. on the system base), ``V`` (terminal voltage, p.u.),
        ``theta`` (its bus angle, rad, in the power flow's frame), ``delta`` (rotor angle, rad, same frame) and
        ``load_angle`` (δ − θ, rad: frame-free).
    """
    ss = grid.system
    mdl = ss.models[machine.model]
    k = mdl.idx2uid(machine.idx)
    b = ss.Bus.idx2uid(machine.bus)
    out = {"P": float(mdl.Pe.v[k]) if hasattr(mdl, "Pe") else float("nan"),
           "Q": float(mdl.Qe.v[k]) if hasattr(mdl, "Qe") else float("nan"),
           "V": float(ss.Bus.v.v[b]), "theta": float(ss.Bus.a.v[b]),
           "delta": float(mdl.delta.v[k]) if hasattr(mdl, "delta") else float("nan")}  # fmt: skip
    out["load_angle"] = out["delta"] - out["theta"]
    return out


def contingency_grid(case: AndesCase, kind: str, branch=None, load_step: float | None = None):
    """The case after one contingency of an N−1 sweep, or why it cannot be judged.

    ``kind = "nominal"`` loads the case as it is (:func:`~retrofit_control.model.power.andes_case.load_andes_grid`);
    otherwise the branch ``branch`` (``(idx, from bus, to bus)``) is taken out, or the largest load stepped by
    ``load_step`` (:func:`load_andes_contingency`).  A contingency that islands buses, has no power flow or whose
    dynamics ANDES cannot initialize is answered with its ``reason`` instead of raising.

    Parameters
    ----------
    case : AndesCase
        The case.
    kind : str
        ``"nominal"``, ``"outage"`` or ``"load step"``.
    branch : tuple, optional
        The branch out of service (its idx first).
    load_step : float, optional
        The relative load step.

    Returns
    -------
    (AndesGrid or None, str)
        The loaded grid and ``""``, or ``None`` and the reason the contingency is set aside.

    Raises
    ------
    DataError, InadmissibleEnvironmentError
        A failure that is not a property of the contingency (no ``reason``): a bad case.
    """
    from retrofit_control.model.power.andes_case import load_andes_grid

    try:
        if kind == "nominal":
            return load_andes_grid(case), ""
        return load_andes_contingency(case, outage=None if branch is None else branch[0], load_step=load_step), ""
    except (InadmissibleEnvironmentError, DataError) as exc:
        reason = getattr(exc, "reason", None)
        if reason is None:
            raise
        return None, reason


__all__ = ["andes_lines", "contingency_grid", "largest_andes_load", "load_andes_contingency", "machine_operating_point"]
