"""The results of the reproduction: plain dicts from what :func:`~retrofit_control.workflows.reproduce.tasks.plan`
computed (the study's ``results``).

:func:`results` puts the points back into the tables of ``results.json`` (performance, modeling errors,
sensitivity, steady state, the identification study), fills in the no-control norm once per k_c, collects
the warnings, checks the steady-state formula (:func:`dc_check`) and judges the claims
(:mod:`~retrofit_control.workflows.reproduce.claims`).  The impulse responses stay numpy arrays (for the
figures; ``results.json`` leaves them out).  No file is written here.
"""

from __future__ import annotations

from dataclasses import asdict

from retrofit_control.analysis.evaluation import no_control_hinf
from retrofit_control.defaults import EPS_N, EPS_X
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.oscillators import paper_network
from retrofit_control.workflows.reproduce.claims import identification_claims, judge_claims
from retrofit_control.workflows.reproduce.config import SweepConfig
from retrofit_control.workflows.reproduce.identification import assemble_identification
from retrofit_control.workflows.reproduce.tasks import Computed


def results(cfg: SweepConfig, computed: Computed) -> dict:
    """The reproduction's results from its computed points.

    Parameters
    ----------
    cfg : SweepConfig
        The run's grids.
    computed : Computed
        What the plan returned.

    Returns
    -------
    dict
        ``config``, ``regularization``, ``performance``, ``modeling_error``, ``sensitivity``, ``dc``,
        ``dc_check``, ``warnings``, ``timing``, ``identification`` (the study's dict plus its ``claims``;
        ``None`` when ``cfg.identification`` is ``None``), ``responses`` (numpy arrays; not JSON) and
        ``claims``.
    """
    out_of = computed.outputs
    identification = None
    if cfg.identification:
        identification = assemble_identification(cfg.identification, computed.tasks["identification"],
                                                 out_of["identification"])  # fmt: skip
        identification["claims"] = identification_claims(identification)
    performance = out_of["performance"]
    modeling = [row for rows in out_of["modeling_error"] for row in rows]
    sensitivity = [row for rows in out_of["sensitivity"] for row in rows]
    dc = out_of["dc"]
    nc = {row["kc"]: row["no_control_hinf"] for row in modeling}
    for row in performance:
        if row["no_control_hinf"] is None and not row.get("error"):
            if row["kc"] not in nc:  # no modeling-error rows (empty error_models): once per k_c here
                net = paper_network(row["kc"], **cfg.network)
                nc[row["kc"]] = finite_or_none(no_control_hinf(net.subsystem, net.environment))
            row["no_control_hinf"] = nc[row["kc"]]
    n_points = sum(len(computed.tasks[g]) for g in computed.tasks if g != "identification")
    out = {
        "config": {
            k: ([list(e) for e in v] if k == "subsystem_edges" else list(v) if isinstance(v, tuple) else v)
            for k, v in asdict(cfg).items()
        },
        "regularization": {"eps_n": cfg.eps, "eps_x": cfg.eps, "defaults": {"eps_n": EPS_N, "eps_x": EPS_X}},
        "performance": performance,
        "modeling_error": modeling,
        "sensitivity": sensitivity,
        "dc": dc,
        "dc_check": dc_check(dc),
        "warnings": collect_warnings(performance, modeling, dc),
        "timing": {
            "points": n_points,
            **computed.seconds,
            "identification_seconds": identification["seconds"] if identification else None,
        },
        "identification": identification,
        "responses": out_of["response"],
    }
    out["claims"] = judge_claims(out)
    return out


def collect_warnings(performance: list[dict], modeling: list[dict], dc: list[dict]) -> list[dict]:
    """The warnings of the points, one entry per (model, message) with the k_c where it was raised.

    Parameters
    ----------
    performance, modeling, dc : list of dict
        The rows of the performance, modeling-error and steady-state tables.

    Returns
    -------
    list of dict
        ``model``, ``message``, ``kc`` (list), in the order first seen.
    """
    seen: dict[tuple, dict] = {}
    for rows in (performance, modeling, dc):
        for r in rows:
            for w in r.get("warnings", []):
                key = (r["model"], w)
                if key not in seen:
                    seen[key] = {"model": r["model"], "message": w, "kc": []}
                if r["kc"] not in seen[key]["kc"]:
                    seen[key]["kc"].append(r["kc"])
    return list(seen.values())


def dc_check(dc_rows: list[dict], rtol: float = 1e-6) -> dict:
    """Check ``‖ž(0)‖ = √6/ΣD_i · abs(Σd + Σu(0))`` on every (k_c, model, d channel).

    The formula says: at ω = 0 the upstream part (G⁺ with K̂) is at rest (ẑ(0) = 0), so z(0) = ž(0)
    and the whole network, which conserves momentum, drifts at the common speed
    (Σd + Σu)/ΣD_i over all nodes, seen by the √6-norm of the six speeds in z.

    Parameters
    ----------
    dc_rows : list of dict
        The ``dc`` points of the sweep (``zcheck0_norm`` and ``formula`` per d channel).
    rtol : float, optional
        Tolerance relative to max(1, ‖ž(0)‖).

    Returns
    -------
    dict
        ``holds`` (every case within ``rtol`` relative to max(1, ‖ž(0)‖)), ``max_abs_error``, ``cases``.
    """
    if not dc_rows:
        return {"holds": None, "max_abs_error": None, "cases": 0, "rtol": rtol}
    errs = []
    for r in dc_rows:
        for lhs, rhs in zip(r["zcheck0_norm"], r["formula"]):
            errs.append(abs(lhs - rhs) / max(1.0, abs(lhs)))
    return {"holds": bool(max(errs) <= rtol), "max_abs_error": float(max(errs)), "cases": len(errs), "rtol": rtol}


__all__ = ["collect_warnings", "dc_check", "results"]
