"""``retrofit operators``: several operators' retrofit controllers on one network, as a study.

The study has the one shape of :mod:`retrofit_control.workflows.study` (:data:`STUDY`):

* configuration — :class:`~retrofit_control.workflows.operators.config.OperatorsConfig` (the grid of points,
  the exact-model case, the identification check; checked when built);
* tasks — :func:`~retrofit_control.workflows.operators.tasks.plan` (one stage: the exact-model case, the
  identification check and every point);
* judge — :func:`~retrofit_control.workflows.operators.judge_task.run_task` (one task, in its own modal-form cache:
  every state matrix of a point decomposed once);
* results — :func:`~retrofit_control.workflows.operators.results.results` (the claims of
  :mod:`~retrofit_control.workflows.operators.claims` judged on the points);
* report — ``reporting.operators_report.write_operators_report`` (the figures, ``report.md``, ``results.json``).

The computations: each operator's design (:mod:`~retrofit_control.workflows.operators.design`), a study
point (:mod:`~retrofit_control.workflows.operators.point`), the two experiments
(:mod:`~retrofit_control.workflows.operators.experiments`), and design/check from a case file with
``[[operator]]`` tables (:mod:`~retrofit_control.workflows.operators.case`).  :func:`run_operators_study`
runs the study on one runner.
"""

from __future__ import annotations

from retrofit_control.workflows.operators.claims import CLAIMS, IDENTITY_TOL, judge
from retrofit_control.workflows.operators.config import OMEGA, PLOT_OMEGA, OperatorsConfig
from retrofit_control.workflows.operators.design import (
    MODEL_SPECS,
    OperatorDesign,
    design_operator,
    design_operators,
    operator_model,
)
from retrofit_control.workflows.operators.experiments import exact_model_case, identification_check
from retrofit_control.workflows.operators.judge_task import run_task
from retrofit_control.workflows.operators.point import (
    block_response,
    claim_b,
    claim_c,
    cross_terms,
    mixed_assignments,
    network_point,
    operators_point,
    simple_counts,
)
from retrofit_control.workflows.operators.results import results, run_operators_study
from retrofit_control.workflows.operators.tasks import plan
from retrofit_control.workflows.study import Study

#: The several-operators study (:mod:`retrofit_control.workflows.study`).
STUDY = Study("operators", OperatorsConfig, plan, run_task, results, report="operators_report.write_operators_report")

__all__ = [
    "CLAIMS",
    "IDENTITY_TOL",
    "MODEL_SPECS",
    "OMEGA",
    "PLOT_OMEGA",
    "STUDY",
    "OperatorDesign",
    "OperatorsConfig",
    "block_response",
    "claim_b",
    "claim_c",
    "cross_terms",
    "design_operator",
    "design_operators",
    "exact_model_case",
    "identification_check",
    "judge",
    "mixed_assignments",
    "network_point",
    "operator_model",
    "operators_point",
    "run_operators_study",
    "simple_counts",
]
