"""workflows.operators.case: the multi-operator check on the study shape gives a plain loop's rows on any runner."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from retrofit_control.analysis.multi_loops import evaluate_combination
from retrofit_control.files.multi_case import load_multi_case
from retrofit_control.linalg.lti import LTI
from retrofit_control.workflows.check import CHECK_CHUNK
from retrofit_control.workflows.operators.case import check_controllers, multi_check_config, multi_check_plan
from retrofit_control.workflows.parallel import StudyRunner

CASE = Path(__file__).resolve().parents[3] / "examples" / "operators" / "case.toml"


def _static(G, gain: float, seed: int) -> LTI:
    d = G.dims
    m = d.y + d.w + d.v
    return LTI(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((d.u, 0)),
               gain * np.random.default_rng(seed).standard_normal((d.u, m)))


def test_rows_equal_a_plain_loop_and_the_cache_reads_them_back(tmp_path):
    """Static controllers on the example's three operators together (gain 0.3), the
    case's rest and 3 random rests: the rows are evaluate_combination's verdicts in order, and a rerun with the
    same cache computes nothing."""
    case = load_multi_case(CASE)
    Ks = {op.name: _static(op.subsystem, 0.3, k) for k, op in enumerate(case.operators)}
    cfg = multi_check_config(case, Ks, 3, seed=1, all_subsets=False)
    assert len(next(multi_check_plan(cfg))) == math.ceil(len(cfg.rests) / CHECK_CHUNK)
    first = check_controllers(case, Ks, 3, seed=1, all_subsets=False, runner=StudyRunner(cache=tmp_path / "c"))
    again_runner = StudyRunner(cache=tmp_path / "c")
    again = check_controllers(case, Ks, 3, seed=1, all_subsets=False, runner=again_runner)
    assert again_runner.computed_tasks == 0 and again_runner.cached_tasks == len(next(multi_check_plan(cfg)))
    plain = [evaluate_combination(cfg.network.with_rest(R), {k: cfg.controllers[k] for k in s}, blocks=False)
             for _, _, R in cfg.rests for s in cfg.sets]
    assert [r.status for r in first.rows] == [c.status for c in plain] == [r.status for r in again.rows]
    assert [r.max_real for r in first.rows] == [float(c.max_real) for c in plain]
    assert first.summary() == again.summary()
    assert "stable" in {r.status for r in first.rows}
