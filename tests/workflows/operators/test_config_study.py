"""workflows.operators: the study's shape (STUDY), its configuration's refusals and its one stage of tasks."""

from __future__ import annotations

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.operators import STUDY, OperatorsConfig, run_task
from retrofit_control.workflows.operators.tasks import plan, study_tasks
from retrofit_control.workflows.study import Study


def test_the_study_has_the_one_shape():
    assert isinstance(STUDY, Study) and STUDY.configuration is OperatorsConfig and STUDY.judge is run_task
    full = OperatorsConfig.full()
    assert len(full.points) == 72 and len(OperatorsConfig.quick_config().points) == 4
    tasks = study_tasks(full)
    assert [k for k, _ in tasks[:2]] == ["exact", "identification"] and len(tasks) == 74
    assert [t for k, t in tasks[2:]] == full.tasks()


def test_the_plan_returns_the_stage_by_kind():
    cfg = OperatorsConfig(points=((2, 1.0, 0.2, "none"), (3, 4.0, 0.01, "bt8")), rows=3, cols=3)
    gen = plan(cfg)
    stage = next(gen)
    assert len(stage) == 4
    with pytest.raises(StopIteration) as stop:
        gen.send(["e", "i", "p1", "p2"])
    assert stop.value.value == {"exact": "e", "identification": "i", "points": ["p1", "p2"]}


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"points": ((5, 1.0, 0.2, "none"),)}, "points[0]: n_operators = 5"),
    ({"points": ((2, -1.0, 0.2, "none"),)}, "k_c = -1.0"),
    ({"points": ((2, 1.0, float("nan"), "none"),)}, "alpha = nan"),
    ({"points": ((2, 1.0, 0.2, "bt0"),)}, "unknown model 'bt0'"),
    ({"points": ((2, 1.0, 0.2),)}, "give (n_operators, k_c, alpha, model)"),
    ({"points": (), "rows": 0}, "rows = 0"),
    ({"points": (), "exact": (2, 4.0)}, "exact = (2, 4.0)"),
])
def test_bad_configurations_are_refused_before_any_work(kwargs, words):
    with pytest.raises(ConfigError) as exc:
        OperatorsConfig(**kwargs)
    assert words in str(exc.value)


def test_an_unknown_task_kind_is_refused():
    with pytest.raises(ConfigError, match="unknown task kind 'nope'"):
        run_task(("nope", {}))
