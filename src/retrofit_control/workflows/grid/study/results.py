"""The results of ``retrofit grid study``: ``results.json``'s dict and the fault trajectories (``"_arrays"``)."""

from __future__ import annotations

import numpy as np

from retrofit_control.version import __version__
from retrofit_control.workflows.grid.study.config import (
    ERROR_MODELS,
    HEADLINE_MODEL,
    INTER_AREA_BAND,
    GridStudyConfig,
)
from retrofit_control.workflows.grid.study.judge import inter_area_modes
from retrofit_control.workflows.results import to_jsonable


def results(config: GridStudyConfig, value: dict) -> dict:
    """The study's results from what :func:`~retrofit_control.workflows.grid.study.tasks.tasks` returned.

    Parameters
    ----------
    config : GridStudyConfig
        The study's configuration.
    value : dict
        The plan's value (grid, linearization, per-generator records, ranking, N−1 rows, fault, events, timing,
        arrays).

    Returns
    -------
    dict
        JSON-ready except the key ``"_arrays"`` (fault trajectories, written to ``fault.npz``).
    """
    gens, n1 = value["gens"], value["n1"]
    eig = np.linalg.eigvals(value["lin"].A)
    out = {
        "retrofit_control_version": __version__,
        "grid": value["grid"].name,
        "quick": bool(config.quick),
        "alpha": config.alpha,
        "design_models": list(config.design_models),
        "error_models": list(ERROR_MODELS),
        "headline_model": HEADLINE_MODEL,
        "inter_area_band_hz": list(INTER_AREA_BAND),
        "preexisting_modes": inter_area_modes(eig, n=5),
        "generators": [{k: v for k, v in g.items() if not k.startswith("_")} for g in gens],
        "ranking": [gens[k]["bus"] for k in value["ranked"]],
        "n1": {str(gens[k]["bus"]): [r.as_json() for r in rows] for k, rows in n1.items()},
        "fault": value["fault"],
        "events": value["events"],
        "timing": value["timing"],
    }
    if "checks" in value:  # a case read by ANDES: its engine and the split's checks at every machine
        out["engine"] = value["engine"]
        out["checks"] = value["checks"]
    out = to_jsonable(out)
    out["_arrays"] = value["arrays"]
    return out


__all__ = ["results"]
