"""The topology study behind ``retrofit topologies``: which subsystem graphs make the paper's claims true.

The paper's figure of its 36-node network (Fig. 3) is missing, so the subsystem's internal edges are a
guess (topology A, :data:`~retrofit_control.model.oscillators.PAPER_SUBSYSTEM_EDGES`).  The claims that
depend on them (3–7 and 11 of :data:`~retrofit_control.workflows.reproduce.claims.PAPER_CLAIMS`,
:data:`STUDY_CLAIMS`) are judged over every connected labelled graph on nodes 1..6 (26,704;
:func:`~retrofit_control.model.topologies.connected_subsystem_graphs`) with the paper's ports, in several
environment families (the grid, seeded random geometric graphs), with the same rules as
``retrofit reproduce`` (:func:`~retrofit_control.workflows.reproduce.claims.judge_claim`).

The study has the one shape of a study (:class:`~retrofit_control.workflows.study.Study`, :data:`STUDY`):

* configuration: :class:`~retrofit_control.workflows.topologies.config.TopologiesConfig`;
* tasks: :func:`~retrofit_control.workflows.topologies.tasks.topology_tasks`, staged so that the enumeration
  fits a budget — a **first pass** over every graph (the no-model design, eq. Jalp with Ḡ_apx = 0, α = 0.2,
  once per graph, and the simple loop u = K̂(y, w), eq. worec, at k_c = 1, 4, 10 in each family: claim 3,
  Fig. 4), the **full claims** (the quick grid of ``retrofit reproduce --quick``) on the graphs that pass
  claim 3, topology A and a seeded sample of those that fail, and the **robustness** to the regularization
  (:data:`ROBUST_EPS`; on topology A the simple loop's margin is the regularization's, Re λ ≈ −0.77 ε);
* judge: :func:`~retrofit_control.workflows.topologies.judge.compute_topology_task` (one task);
* results: :func:`~retrofit_control.workflows.topologies.results.topology_results` (the shares, the joint
  set, the **candidate** — the graph that satisfies the most study claims, by :func:`candidate_key`);
* report: :func:`retrofit_control.reporting.topologies_report.write_topologies`.
"""

from __future__ import annotations

from collections.abc import Callable

from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study
from retrofit_control.workflows.topologies.config import (
    ENVIRONMENT_CLAIMS,
    ENVIRONMENTS,
    QUICK_ENVIRONMENTS,
    ROBUST_EPS,
    STUDY_CLAIMS,
    THEOREM_CLAIMS,
    TOPOLOGY_A,
    TopologiesConfig,
    claim_number,
)
from retrofit_control.workflows.topologies.judge import (
    compute_topology_task,
    environment_claims,
    first_pass,
    full_claims,
    model_point_counts,
    structural_null_modes,
)
from retrofit_control.workflows.topologies.results import candidate_key, held, summarize, topology_results
from retrofit_control.workflows.topologies.tasks import study_graphs, topology_tasks

#: The topology study in the one shape of a study.
STUDY = Study(
    name="topologies",
    configuration=TopologiesConfig,
    tasks=topology_tasks,
    judge=compute_topology_task,
    results=topology_results,
    report="topologies_report.write_topologies",
)


def run_topology_study(
    config: TopologiesConfig | None = None,
    *,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    scheduler: str | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Judge the topology-dependent claims over subsystem graphs and environment families (:data:`STUDY`).

    Parameters
    ----------
    config : TopologiesConfig, optional
        Default: every connected graph, :data:`ENVIRONMENTS`.
    jobs : int
        Worker processes (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    progress : callable, optional
        Called with the number of finished tasks.
    total : callable, optional
        Called with the number of tasks known so far, each time a stage adds tasks.
    scheduler, cache : optional
        A Dask scheduler and a task cache folder (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        ``config``, ``graphs`` (one entry per graph: ``edges``, ``n_edges``, ``first_pass`` (ε → the
        :func:`first_pass` environments), ``full`` (environment → ``"main"`` / ε → claims id → holds)),
        ``environments`` (family → claims 8–10 and modeling errors), ``shares``, ``joint``, ``candidate``,
        ``topology_a``, ``conflicts``, ``timing``.
    """
    cfg = config or TopologiesConfig()
    return run_study(STUDY, cfg, runner=runner, total=total, jobs=jobs, scheduler=scheduler, cache=cache,
                     progress=progress)  # fmt: skip


__all__ = [
    "ENVIRONMENTS",
    "ENVIRONMENT_CLAIMS",
    "QUICK_ENVIRONMENTS",
    "ROBUST_EPS",
    "STUDY",
    "STUDY_CLAIMS",
    "THEOREM_CLAIMS",
    "TOPOLOGY_A",
    "TopologiesConfig",
    "candidate_key",
    "claim_number",
    "compute_topology_task",
    "environment_claims",
    "first_pass",
    "full_claims",
    "held",
    "model_point_counts",
    "run_topology_study",
    "structural_null_modes",
    "study_graphs",
    "summarize",
    "topology_results",
    "topology_tasks",
]
