"""The study shape (workflows/study.py): stages driven on one runner, results independent of the backend."""

import math
from dataclasses import dataclass

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_stages, run_study


@dataclass(frozen=True)
class _Config:
    numbers: tuple[int, ...]


def _plan(config):
    """Stage 1: factorials; stage 2: the digit counts of the factorials that are even (decided from stage 1)."""
    first = yield list(config.numbers)
    second = yield [str(f) for f in first if f % 2 == 0]
    return {"factorials": first, "lengths": second}


def _results(config, value):
    return {"numbers": list(config.numbers), **value}


def _judge(task):
    return math.factorial(task) if isinstance(task, int) else len(task)


STUDY = Study("toy", _Config, _plan, _judge, _results, report="none")


@given(st.lists(st.integers(0, 30), max_size=12))
@settings(max_examples=40, deadline=None)
def test_stages_give_what_a_plain_loop_gives(numbers):
    out = run_study(STUDY, _Config(tuple(numbers)))
    facts = [math.factorial(n) for n in numbers]
    assert out["factorials"] == facts
    assert out["lengths"] == [len(str(f)) for f in facts if f % 2 == 0]
    assert out["timing"]["computed_tasks"] == len(facts) + len(out["lengths"])
    assert out["timing"]["cached_tasks"] == 0


def test_totals_grow_by_stage():
    seen = []
    run_stages(STUDY, _Config((0, 1, 2, 3)), StudyRunner(), total=seen.append)
    assert seen == [4, 6]  # 0! = 1! = 1 are odd; 2! and 3! are even


def test_cache_resumes_with_only_new_tasks(tmp_path):
    cfg = _Config((3, 4, 5))
    first = run_study(STUDY, cfg, runner=StudyRunner(cache=tmp_path / "cache"))
    again = run_study(STUDY, _Config((3, 4, 5, 6)), runner=StudyRunner(cache=tmp_path / "cache"))
    assert again["factorials"][:3] == first["factorials"]
    assert again["timing"]["cached_tasks"] == 6  # the three factorials and the three lengths
    assert again["timing"]["computed_tasks"] == 2  # 6! and its length


def test_wrong_configuration_and_local_judge_are_refused():
    with pytest.raises(ConfigError, match="takes a _Config"):
        run_study(STUDY, {"numbers": (1,)})

    def local(task):
        return task

    with pytest.raises(ConfigError, match="module-level"):
        Study("bad", _Config, _plan, local, _results)
    with pytest.raises(ConfigError, match="callable"):
        Study("bad", _Config, _plan, _judge, None)


def test_runner_options_when_no_runner_is_given(tmp_path):
    """run_study opens its own runner from jobs/cache/progress (and closes it); a given runner is left as it is."""
    ticks = []
    cfg = _Config((2, 3, 4))
    out = run_study(STUDY, cfg, cache=tmp_path / "c", progress=ticks.append)
    assert out["factorials"] == [2, 6, 24] and sum(ticks) == out["timing"]["computed_tasks"] == 6
    again = run_study(STUDY, cfg, cache=tmp_path / "c")
    assert again["timing"]["cached_tasks"] == 6 and again["timing"]["computed_tasks"] == 0
    with StudyRunner() as runner:
        run_study(STUDY, cfg, runner=runner, jobs=2)  # the runner's own options win
        assert runner.jobs == 1 and runner._entered
