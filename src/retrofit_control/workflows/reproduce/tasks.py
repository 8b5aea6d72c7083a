"""The staged tasks of the reproduction (Sections 2.3 and 4): the plan of
:data:`~retrofit_control.workflows.reproduce.STUDY`.

:func:`plan` is the study's ``tasks``: a generator of two stages of independent points, each computed by
:func:`~retrofit_control.workflows.reproduce.judge.compute_point`:

1. ``design`` — the no-model H∞ design (eq. Jalp with Ḡ_apx = 0) per α: it does not depend on k_c, so it
   is computed once and handed to every ``none`` point of the next stage;
2. every other point, longest first (:func:`task_cost`): the rows of the identification study
   (:mod:`~retrofit_control.workflows.reproduce.identification`), the regularization sensitivity, the
   modeling errors, the impulse responses, the steady-state points and the (k_c, α, model) points of
   Fig. 8.  The runner returns them in task order, whatever order they ran in.

The plan returns a :class:`Computed` for :func:`~retrofit_control.workflows.reproduce.results.results`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from retrofit_control.workflows.reproduce.config import DC_ALPHA, FIG4_KC, FIG9_MODELS, RESPONSE_ALPHA, SweepConfig
from retrofit_control.workflows.reproduce.identification import identification_tasks

#: The groups of the second stage, in the order of the results.
GROUPS = ("identification", "performance", "modeling_error", "sensitivity", "dc", "response")
#: Relative cost of one point of each kind (CPU of one point, measured by ``benchmarks/reproduce_floor.py``,
#: rounded); only the order of the queue depends on it.
KIND_COST = {"identification": 4.0, "sensitivity": 4.0, "modeling_error": 3.0, "response": 3.0, "dc": 1.5,
             "performance": 1.0, "design": 1.0}  # fmt: skip
#: Relative cost of the identification rows, by part (a row with a long record costs more, see :func:`task_cost`).
IDENTIFICATION_PART_COST = {"order": 1.5, "grounding": 1.0, "record_length": 1.0, "stress": 1.0,
                            "record_length_reference": 0.3}  # fmt: skip


@dataclass
class Computed:
    """What :func:`plan` returns: the tasks and results of each group, and the times of the stages.

    Parameters
    ----------
    tasks : dict
        Group name (:data:`GROUPS`) → its tasks.
    outputs : dict
        Group name → the judge's results, in task order.
    seconds : dict
        ``designs_seconds``, ``sweep_seconds``, ``total_seconds`` (wall time of the stages).
    """

    tasks: dict = field(default_factory=dict)
    outputs: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)


def task_cost(task: dict) -> float:
    """An estimate of a task's relative cost: the queue runs the longest first.

    Parameters
    ----------
    task : dict
        A task of :func:`plan`.

    Returns
    -------
    float
        :data:`KIND_COST` of its kind; for an identification row, :data:`IDENTIFICATION_PART_COST` of its
        part times (1 + record length / 1000 s); for a sensitivity point, the number of k_c it evaluates.
    """
    kind = task["kind"]
    cost = KIND_COST.get(kind, 1.0)
    if kind == "identification":
        length = task.get("length") or (task["case"][1] if "case" in task else 0.0)
        cost *= IDENTIFICATION_PART_COST.get(task["part"], 1.0) * (1.0 + float(length) / 1000.0)
    elif kind == "sensitivity":
        cost *= len(task["kcs"]) / 3.0
    return cost


def longest_first(tasks: list[dict]) -> tuple[list[dict], list[int]]:
    """``tasks`` sorted by decreasing :func:`task_cost` (ties in their order) and the permutation used.

    Parameters
    ----------
    tasks : list of dict
        The tasks of one stage.

    Returns
    -------
    tuple of (list of dict, list of int)
        The queue and ``order`` with ``queue[j] = tasks[order[j]]``.
    """
    order = sorted(range(len(tasks)), key=lambda i: -task_cost(tasks[i]))
    return [tasks[i] for i in order], order


def stage_tasks(cfg: SweepConfig) -> tuple[list[dict], dict]:
    """The design stage and the groups of the second stage (without the designs filled in).

    Parameters
    ----------
    cfg : SweepConfig
        The run's grids.

    Returns
    -------
    tuple of (list of dict, dict)
        The design tasks and group name → tasks.
    """
    eps = cfg.eps
    designs = [{"kind": "design", "alpha": a, "eps": eps} for a in cfg.alphas]
    if cfg.responses and RESPONSE_ALPHA not in cfg.alphas:
        designs.append({"kind": "design", "alpha": RESPONSE_ALPHA, "eps": eps})
    groups: dict = {g: [] for g in GROUPS}
    if cfg.identification:
        groups["identification"] = [{"kind": "identification", **t}
                                    for t in identification_tasks(cfg.identification, cfg.network)]  # fmt: skip
    # ‖T_zd‖∞ without control depends on k_c only: computed once per k_c with the modeling errors.
    groups["performance"] = [
        {"kind": "performance", "kc": kc, "alpha": a, "model": m, "eps": eps, "skip_no_control": True}
        for a in cfg.alphas
        for m in cfg.models
        for kc in cfg.kcs
    ]
    groups["modeling_error"] = [{"kind": "modeling_error", "kc": kc, "models": list(cfg.error_models)} for kc in cfg.kcs]
    groups["sensitivity"] = [
        {"kind": "sensitivity", "eps": e, "alpha": a, "kcs": list(cfg.sensitivity_kc)}
        for a in cfg.alphas
        for e in cfg.sensitivity_eps
    ]
    groups["dc"] = [
        {"kind": "dc", "kc": kc, "alpha": DC_ALPHA, "model": m, "eps": eps} for kc in cfg.dc_kc for m in cfg.dc_models
    ]
    if cfg.responses:
        groups["response"] = [
            {"kind": "response", "kc": kc, "alpha": RESPONSE_ALPHA, "model": "none", "eps": eps} for kc in FIG4_KC
        ] + [{"kind": "response", "kc": 10.0, "alpha": RESPONSE_ALPHA, "model": m, "eps": eps} for m in FIG9_MODELS]
    for task in designs + [t for g in groups.values() for t in g]:
        task["network"] = cfg.network
    return designs, groups


def plan(cfg: SweepConfig):
    """The study's staged tasks: the designs, then every other point longest first.

    Parameters
    ----------
    cfg : SweepConfig
        The run's grids.

    Yields
    ------
    list of dict
        The tasks of a stage (the runner sends back their results in the same order).

    Returns
    -------
    Computed
        The groups' tasks and results, and the stage times.
    """
    t_start = time.perf_counter()
    designs_tasks, groups = stage_tasks(cfg)
    designs = yield designs_tasks
    none_design = {t["alpha"]: k for t, k in zip(designs_tasks, designs)}
    for task in groups["performance"] + groups["response"]:
        if task["model"] == "none":
            task["design"] = none_design[task["alpha"]]
    t_designs = time.perf_counter()
    flat = [t for g in GROUPS for t in groups[g]]
    queue, order = longest_first(flat)
    ran = yield queue
    results: list = [None] * len(flat)
    for j, i in enumerate(order):
        results[i] = ran[j]
    t_end = time.perf_counter()
    out, k = Computed(tasks=groups), 0
    for g in GROUPS:
        out.outputs[g] = results[k : k + len(groups[g])]
        k += len(groups[g])
    out.seconds = {"designs_seconds": t_designs - t_start, "sweep_seconds": t_end - t_designs,
                   "total_seconds": t_end - t_start}  # fmt: skip
    return out


__all__ = ["GROUPS", "KIND_COST", "Computed", "longest_first", "plan", "stage_tasks", "task_cost"]
