"""The results of ``retrofit grid operators``: the judge's dict as it is, and the N−1 stage's rows with their summary
(:func:`n1_summary`; ``timing`` is added by the runner)."""

from __future__ import annotations

from collections.abc import Sequence

from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.workflows.grid.operators.config import OperatorsConfig
from retrofit_control.workflows.grid.operators.n1 import N1Row

_STATUSES = ("stable", "unstable", "undecided")


def _reason_kind(reason: str) -> str:
    for kind in ("islands", "no held power flow", "pre-existing grid unstable", "pre-existing grid undecided"):
        if reason.startswith(kind):
            return kind
    return reason


def _worst(values) -> float | None:
    vals = [v for v in values if v is not None]
    return finite_or_none(max(vals)) if vals else None


def n1_summary(rows: Sequence[N1Row], names: Sequence[str]) -> dict:
    """The counts and worst cases of the N−1 stage for the set of owners.

    Parameters
    ----------
    rows : sequence of N1Row
        The contingencies (:func:`~retrofit_control.workflows.grid.operators.n1.judge_n1`).
    names : sequence of str
        The owners' names, in owner order.

    Returns
    -------
    dict
        ``cases``, ``admissible``, ``set_aside`` (count per reason: islands, no held power flow, pre-existing grid
        not proven stable), ``held`` (verdicts of the loop with every retrofit controller on the admissible cases:
        Theorem 3.3's setting, ``proven_unstable`` and ``undecided`` decide the exit status), ``standard`` (power
        flow ``solved``, ``preexisting_stable``, verdicts of the loop on those: a check), ``owners`` (per owner: the
        nominal ‖T_{z_i d_i}‖∞ with every controller, the worst over the admissible held cases with every
        controller and without control, the same for the standard variant), ``compensation`` (largest abs(S_c),
        abs(P_c), abs(Q_c) in p.u. over the cases), ``held_g_change`` and ``standard_g_change`` (largest relative
        change of any G_i).
    """
    adm = [r for r in rows if r.admissible]
    set_aside: dict[str, int] = {}
    for r in rows:
        if not r.admissible:
            set_aside[_reason_kind(r.reason)] = set_aside.get(_reason_kind(r.reason), 0) + 1
    held = {s: sum(1 for r in adm if r.held.verdict == s) for s in _STATUSES}
    solved = [r.standard for r in rows if r.standard is not None and r.standard.preexisting]
    std_pre = [v for v in solved if v.preexisting == "stable"]
    standard = {"solved": len(solved), "preexisting_stable": len(std_pre),
                **{s: sum(1 for v in std_pre if v.verdict == s) for s in _STATUSES}}  # fmt: skip
    nominal = next((r for r in rows if r.kind == "nominal" and r.admissible), None)
    owners = []
    for i, name in enumerate(names):
        owners.append({
            "owner": name,
            "nominal": finite_or_none(nominal.held.own[i]) if nominal is not None else None,
            "nominal_no_control": finite_or_none(nominal.held.own_no_control[i]) if nominal is not None else None,
            "held_worst": _worst(r.held.own[i] for r in adm if r.held.own),
            "held_worst_no_control": _worst(r.held.own_no_control[i] for r in adm if r.held.own_no_control),
            "standard_worst": _worst(v.own[i] for v in std_pre if v.own),
            "standard_worst_no_control": _worst(v.own_no_control[i] for v in std_pre if v.own_no_control),
        })  # fmt: skip
    comps = [s for r in rows for s in r.compensation]
    return {
        "cases": len(rows),
        "admissible": len(adm),
        "set_aside": set_aside,
        "held": {**held, "proven_unstable": held["unstable"]},
        "standard": standard,
        "owners": owners,
        "compensation": {"max_abs": _worst(abs(s) for s in comps), "max_p": _worst(abs(s.real) for s in comps),
                         "max_q": _worst(abs(s.imag) for s in comps)},
        "held_g_change": _worst(r.held.g_change for r in adm),
        "standard_g_change": _worst(v.g_change for v in solved),
    }  # fmt: skip


def results(config: OperatorsConfig, value: dict) -> dict:
    """The study's results: the dict of :func:`~retrofit_control.workflows.grid.operators.judge.judge_operators`,
    with the N−1 stage's ``n1`` (rows) and ``n1_summary`` when it ran.

    Parameters
    ----------
    config : OperatorsConfig
        The study's configuration.
    value : dict
        The judge's result (the N−1 rows under ``"_n1"`` when that stage ran).

    Returns
    -------
    dict
        JSON-ready, but for ``"_case"`` (the owners' network and controllers, for the writer; keys with ``_`` are
        not written to ``results.json``).
    """
    out = dict(value)
    out.pop("_retrofit", None)  # of a task cached before "_case" existed
    rows = out.pop("_n1", None)
    if rows is not None:
        out["n1"] = [r.as_json() for r in rows]
        out["n1_summary"] = n1_summary(rows, out["operators"])
    return out


__all__ = ["n1_summary", "results"]
