"""The grid studies in the one study shape (``workflows.grid.<study>``: config, tasks, judge, results, ``STUDY``):
each ``STUDY`` is a :class:`~retrofit_control.workflows.study.Study` whose judge the workers can import, and each
configuration refuses a bad option when it is built, before any grid is read."""

import importlib

import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.study import Study

STUDIES = ("study", "contingencies", "events", "modes", "operators")


@pytest.mark.parametrize("name", STUDIES)
def test_every_grid_study_has_the_shape(name):
    package = importlib.import_module(f"retrofit_control.workflows.grid.{name}")
    study = package.STUDY
    assert isinstance(study, Study) and study.name == f"grid {name}"
    for part in ("config", "tasks", "judge", "results"):
        importlib.import_module(f"retrofit_control.workflows.grid.{name}.{part}")
    judge_module = importlib.import_module(study.judge.__module__)
    assert getattr(judge_module, study.judge.__name__) is study.judge  # importable by name on a worker
    assert study.configuration.__module__ == f"retrofit_control.workflows.grid.{name}.config"


@pytest.mark.parametrize(("name", "kwargs", "words"), [
    ("study", {"alpha": 0.0}, "alpha"),
    ("contingencies", {"controller": "K.npz", "load_step": -1.0}, "--load-step"),
    ("events", {"events": ("pm_step", "earthquake")}, "unknown event"),
    ("modes", {"n_modes": 0}, "--modes"),
    ("modes", {"band_hz": (1.0, 0.1)}, "--band"),
    ("operators", {"generators": "13"}, "--generators"),
])  # fmt: skip
def test_configurations_refuse_bad_options_before_any_work(name, kwargs, words, monkeypatch):
    from retrofit_control.workflows.grid import export

    def never(*args, **kw):
        raise AssertionError("the grid was read although an option was bad")

    monkeypatch.setattr(export, "nominal_system", never)
    study = importlib.import_module(f"retrofit_control.workflows.grid.{name}").STUDY
    with pytest.raises(ConfigError, match=words):
        study.configuration(**kwargs)


def test_the_grid_study_judge_dispatches_every_stage():
    """Every task type the grid study's stages yield has its function (a missing one would fail on the workers)."""
    from retrofit_control.workflows.grid.contingencies.judge import ContingencyTask, judge_contingency
    from retrofit_control.workflows.grid.events.judge import EventTask, event_task
    study_judge = importlib.import_module("retrofit_control.workflows.grid.study.judge")

    table = study_judge._JUDGES
    assert table[ContingencyTask] is judge_contingency and table[EventTask] is event_task
    assert {t.__name__ for t in table} == {"GeneratorTask", "SplitTask", "ContingencyTask", "AndesContingencyTask",
                                           "FaultTask", "DurationTask", "EventTask", "AndesEventTask"}
    with pytest.raises(KeyError):
        study_judge.judge_task(object())
