"""workflows.check on the study shape: the rows are a plain loop of one verdict per environment, whatever the runner."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.files.case import load_case
from retrofit_control.linalg.lti import LTI
from retrofit_control.workflows.check import CHECK_CHUNK, CHECK_STUDY, check_config, check_controller, check_plan
from retrofit_control.workflows.parallel import StudyRunner

CASE = Path(__file__).resolve().parents[2] / "examples" / "chain" / "case.toml"


@pytest.mark.parametrize("gain", [0.0, 3.0])
def test_rows_equal_a_plain_loop_of_verdicts(gain):
    """A static controller u = gain·(y, w, v) on the chain example (some random environments destabilized at
    gain 3): the study's rows are the verdicts of evaluate_loop on each environment, in order."""
    case = load_case(CASE)
    d = case.subsystem.dims
    m = d.y + d.w + d.v
    D = gain * np.random.default_rng(0).standard_normal((d.u, m))
    K = LTI(np.zeros((0, 0)), np.zeros((0, m)), np.zeros((d.u, 0)), D)
    cfg = check_config(case, K, 12, seed=3)
    res = check_controller(case, K, 12, seed=3, runner=StudyRunner())
    plain = [evaluate_loop(cfg.subsystem, E, cfg.controller) for _, _, E in cfg.environments]
    assert [r.status for r in res.rows] == [v.status for v in plain]
    assert [r.name for r in res.rows] == [name for name, _, _ in cfg.environments]
    for r, v in zip(res.rows, plain):
        assert r.max_real == float(v.max_real) and (r.hinf == float(v.hinf) or math.isnan(r.hinf))
    stage = next(check_plan(cfg))
    assert len(stage) == math.ceil(len(cfg.environments) / CHECK_CHUNK)
    assert CHECK_STUDY.judge.__name__ == "check_chunk"
