"""The reproduction of Sections 2.3 and 4 (``retrofit reproduce``) as a study: one run over independent points.

Pure computation: no plotting, no command line.  :data:`STUDY` is the reproduction in the shape of
:mod:`retrofit_control.workflows.study`:

``configuration``
    :class:`~retrofit_control.workflows.reproduce.config.SweepConfig` (the paper's grids, or ``--quick``);
``tasks``
    :func:`~retrofit_control.workflows.reproduce.tasks.plan`: the no-model designs, then every other point
    longest first, the rows of the identification study among them;
``judge``
    :func:`~retrofit_control.workflows.reproduce.judge.compute_point` (one point);
``results``
    :func:`~retrofit_control.workflows.reproduce.results.results` (the tables, the claims of
    :mod:`~retrofit_control.workflows.reproduce.claims`);
``report``
    ``"reproduce"``: :func:`retrofit_control.reporting.report.write_reproduction` writes the figures,
    ``results.json``, ``results.csv`` and ``report.md``.

:func:`run_experiments` runs it and returns plain ``dict`` / ``list`` results (JSON-ready after
:func:`retrofit_control.workflows.results.to_jsonable`), plus the impulse responses the figures need.

Contents of a run:

* ``performance`` — for each (k_c, α, model): the H∞ design (eq. Jalp) for G⁺ (eq. defGpls), the
  retrofit controller of Theorem 3.3 (eq. ssK), ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of Theorem 3.2
  (eq. Tul2), the simple controller u = K̂(y, w) of eq. (worec) and the network without control
  (Fig. 8).  The design for model ``"none"`` (Ḡ_apx = 0) does not depend on k_c: it is computed once
  per α and reused.
* ``modeling_error`` — ‖Ḡ − Ḡ_apx‖∞ absolute and relative to ‖Ḡ‖∞ (eq. modeler, Fig. 7).
* ``sensitivity`` — the α = 0.2 / 0.01 no-model design for ε_n = ε_x = ε ∈ {1e-4, …, 1e-1} at
  k_c = 1, 4, 10: does the regularization decide the simple controller's stability (Fig. 4)?
* ``dc`` — ž at ω = 0 for balanced-truncation vs DC-matched models at α = 0.01, and the check of the
  formula ``‖ž(0)‖ = √6/ΣD_i · abs(Σd + Σu(0))``
  (:func:`~retrofit_control.workflows.reproduce.results.dc_check`).
* ``claims`` — each observation of Sections 2.3 and 4 judged from the numbers by a stated rule
  (:func:`~retrofit_control.workflows.reproduce.claims.judge_claims`).
* ``identification`` — the identification study (:mod:`~retrofit_control.workflows.reproduce.identification`:
  Ḡ_apx identified from simulated (w, v) records vs record length and order, stress cases, grounding), one
  task per row of its tables, with its own ``claims``
  (:func:`~retrofit_control.workflows.reproduce.claims.identification_claims`).
"""

from __future__ import annotations

from collections.abc import Callable

from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.reproduce.claims import (
    COMPARABLE_RTOL,
    IDENTIFICATION_CLAIMS,
    PAPER_CLAIM_IDS,
    PAPER_CLAIMS,
    identification_claims,
    judge_claim,
    judge_claims,
)
from retrofit_control.workflows.reproduce.config import (
    ALPHAS,
    DC_ALPHA,
    ERROR_MODELS,
    EXTRA_MODELS,
    FIG4_KC,
    FIG9_MODELS,
    FULL_KC,
    PAPER_MODELS,
    QUICK_KC,
    RESPONSE_ALPHA,
    RESPONSE_T,
    SweepConfig,
)
from retrofit_control.workflows.reproduce.judge import build_model, compute_point, model_order, network_for
from retrofit_control.workflows.reproduce.results import dc_check
from retrofit_control.workflows.reproduce.results import results as _results
from retrofit_control.workflows.reproduce.tasks import plan
from retrofit_control.workflows.study import Study, run_study

#: The reproduction in the study shape (:mod:`retrofit_control.workflows.study`).
STUDY = Study(name="reproduce", configuration=SweepConfig, tasks=plan, judge=compute_point, results=_results,
              report="reproduce")  # fmt: skip


def run_experiments(
    config: SweepConfig | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run every experiment of Sections 2.3 and 4 (Figs. 4, 7, 8, 9 and the extra tables): :data:`STUDY`.

    Parameters
    ----------
    config : SweepConfig, optional
        Defaults to the full sweep.
    jobs, scheduler : optional
        The runner's worker processes or Dask scheduler (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    progress : callable, optional
        Called with the number of finished points.
    total : callable, optional
        Called with the number of points known so far, before each stage runs.
    cache : path-like, optional
        A task cache folder (:mod:`retrofit_control.files.task_cache`): finished points are read back.
    runner : StudyRunner, optional
        Run the points on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        ``config``, ``performance``, ``modeling_error``, ``sensitivity``, ``dc``, ``dc_check``,
        ``claims``, ``warnings``, ``timing``, ``identification`` (the study's dict plus its ``claims``;
        ``None`` when ``config.identification`` is ``None``) and ``responses`` (numpy arrays; not JSON).
    """
    cfg = config or SweepConfig()
    return run_study(STUDY, cfg, runner=runner, total=total, jobs=jobs, scheduler=scheduler, cache=cache,
                     progress=progress)  # fmt: skip


__all__ = [
    "ALPHAS",
    "COMPARABLE_RTOL",
    "DC_ALPHA",
    "ERROR_MODELS",
    "EXTRA_MODELS",
    "FIG4_KC",
    "FIG9_MODELS",
    "FULL_KC",
    "IDENTIFICATION_CLAIMS",
    "PAPER_CLAIMS",
    "PAPER_CLAIM_IDS",
    "PAPER_MODELS",
    "QUICK_KC",
    "RESPONSE_ALPHA",
    "RESPONSE_T",
    "STUDY",
    "SweepConfig",
    "build_model",
    "compute_point",
    "dc_check",
    "identification_claims",
    "judge_claim",
    "judge_claims",
    "model_order",
    "network_for",
    "run_experiments",
]
