"""The results of ``retrofit grid events``: the records per generator and event, the settings, and per variant and
limit how many faults it passes "no harm" at and the ΔP_m benefit it keeps (:func:`summarize`)."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from retrofit_control.envmodels.reduction import GROUNDED_MARGIN
from retrofit_control.version import __version__
from retrofit_control.workflows.grid.events.config import (
    LIMITS,
    NO_HARM,
    PM_FRACTION,
    PM_RAMP_SECONDS,
    RIDE_THROUGH_VOLTAGE,
    T_END,
    T_EVENT,
    VARIANTS,
    EventsConfig,
    Variant,
)
from retrofit_control.workflows.results import to_jsonable


def summarize(generators: list[dict], variants: Sequence[Variant] = VARIANTS, limits: Sequence[float] = LIMITS) -> dict:
    """Per variant and limit: how many faults it passes "no harm" at, and the ΔP_m benefit it keeps.

    Parameters
    ----------
    generators : list of dict
        ``results["generators"]`` of :func:`~retrofit_control.workflows.grid.events.run_events`.
    variants : sequence of Variant
        The variants run.
    limits : sequence of float
        The limits run.

    Returns
    -------
    dict
        ``{variant: {limit: {"faults": n, "no_harm": n, "failing": [bus, ...], "worst_peak_ratio": x,
        "pm_step_kept_min": x, "pm_step_kept_geomean": x, "pm_ramp_kept_min": x, ...}}}``.
    """
    out: dict = {}
    for v in variants:
        per: dict = {}
        for lim in limits:
            key = str(lim)
            faults, passed, failing, worst = 0, 0, [], 0.0
            kept: dict = {"pm_step": [], "pm_ramp": []}
            for g in generators:
                for ev, rec in g["events"].items():
                    m = rec.get("runs", {}).get("variants", {}).get(v.name, {}).get(key)
                    if not m or "skipped" in m:
                        continue
                    if ev == "fault":
                        faults += 1
                        ok = "failed" not in m and m.get("no_harm", False)
                        passed += int(ok)
                        if not ok:
                            failing.append(g["bus"])
                        if "worst_peak_ratio" in m:
                            worst = max(worst, m["worst_peak_ratio"])
                    elif "failed" in m:
                        kept[ev].append(0.0)  # the limited run itself failed: nothing kept
                    elif "benefit_kept" in m:
                        kept[ev].append(m["benefit_kept"])
            row = {"faults": faults, "no_harm": passed, "failing": failing, "worst_peak_ratio": worst}
            for ev, vals in kept.items():
                a = np.asarray(vals, dtype=float)
                row[f"{ev}_kept_n"] = int(a.size)
                row[f"{ev}_kept_min"] = float(np.min(a)) if a.size else None
                row[f"{ev}_kept_geomean"] = float(np.exp(np.mean(np.log(np.maximum(a, 1e-300))))) if a.size else None
            per[key] = row
        out[v.name] = per
    return out


def results(config: EventsConfig, value: tuple) -> dict:
    """The study's results from the records of :func:`~retrofit_control.workflows.grid.events.judge.event_task`.

    Parameters
    ----------
    config : EventsConfig
        The study's configuration.
    value : tuple
        What :func:`~retrofit_control.workflows.grid.events.tasks.tasks` returned: ``(system, buses, records,
        start)`` (``start``: :func:`time.perf_counter` when the plan began).

    Returns
    -------
    dict
        JSON-ready except ``"_arrays"`` (:func:`~retrofit_control.workflows.grid.events.run_events`).
    """
    if isinstance(value[0], str):  # "andes": a case read by ANDES
        from retrofit_control.workflows.grid.events.andes import andes_results

        return andes_results(config, value)
    ps, chosen, done, t0 = value
    variants, limits, events = config.variants, config.limits, config.events
    gens: dict = {}
    arrays: dict = {}
    for rec in done:
        g = gens.setdefault(rec["bus"], {"bus": rec["bus"], "index": rec["index"], "designs": rec["designs"],
                                         "certificates": {}, "events": {}})  # fmt: skip
        g["certificates"].update(rec.pop("certificates", {}))
        arr = rec.pop("_arrays", None)
        if arr:
            for name, tr in arr.items():
                for key, val in tr.items():
                    arrays[f"{rec['bus']}__{rec['event']}__{name}__{key}"] = val
        g["events"][rec["event"]] = {k: v for k, v in rec.items() if k not in ("bus", "index", "designs")}
    glist = [gens[b] for b in chosen]
    out = {
        "retrofit_control_version": __version__,
        "grid": ps.grid.name,
        "alpha": config.alpha,
        "events": list(events),
        "limits": [float(x) for x in limits],
        "variants": [
            {
                "name": v.name,
                "label": v.label,
                "model": v.model,
                "interface": v.interface,
                "anti_windup": v.anti_windup,
                "ride_through_hold": v.hold,
            }
            for v in variants
        ],
        "ride_through_voltage": RIDE_THROUGH_VOLTAGE,
        "grounded_margin": GROUNDED_MARGIN,
        "pm_fraction": PM_FRACTION,
        "pm_ramp_seconds": PM_RAMP_SECONDS,
        "t_event": T_EVENT,
        "t_end": T_END,
        "no_harm": dict(NO_HARM),
        "generators": glist,
        "summary": summarize(glist, variants, limits),
        "timing": {"total_seconds": time.perf_counter() - t0},
    }
    out = to_jsonable(out)
    out["_arrays"] = arrays
    return out


__all__ = ["results", "summarize"]
