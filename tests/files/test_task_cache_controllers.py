"""Task cache keys of tasks that carry the package's controllers (files/task_cache.py): the same key after a pickle
round trip, so that a resumed study finds the tasks whose controller it read back from the cache."""

import functools
import pickle
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from retrofit_control.files.task_cache import canonical_bytes, task_key
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import RetrofitController, retrofit_controller, simple_controller
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study


@functools.lru_cache(maxsize=1)
def _design():
    """K̂ (no model, α = 0.2) and its retrofit and simple controllers for the paper's subsystem."""
    G = paper_network(1.0).subsystem
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        K_hat = design_hinf(G, None, alpha=0.2)
    return G, K_hat, retrofit_controller(G, K_hat, None), simple_controller(G, K_hat)


def _key(obj):
    return task_key(_judge, {"controller": obj, "k_c": 4.0})


@pytest.mark.parametrize("which", [1, 2, 3])
def test_key_survives_a_pickle_round_trip(which):
    K = _design()[which]
    back = pickle.loads(pickle.dumps(K))
    assert _key(back) == _key(K)
    assert _key(pickle.loads(pickle.dumps(back))) == _key(K)
    # the pickles themselves differ (an object seen twice is written once): what the key must not depend on
    assert canonical_bytes(back) == canonical_bytes(K)


def test_key_survives_use_and_changes_with_the_content():
    G, K_hat, K, _ = _design()
    before = _key(K)
    K.n_states, repr(K), K.to_statespace()  # what a judge reads (python-control imported and used)
    assert _key(K) == before
    changed = RetrofitController(LTI(K.lti.A * (1 + 1e-12), K.lti.B, K.lti.C, K.lti.D, inputs=K.lti.inputs,
                                     outputs=K.lti.outputs), K.module_controller, K.model, K.stabilization)
    assert _key(changed) != before
    assert _key(RetrofitController(K.lti, K.module_controller, K.model, K.stabilization)) == before


@dataclass(frozen=True)
class _Config:
    kcs: tuple[float, ...]


def _plan(config):
    """Stage 1: the retrofit controller (a task's result, stored in the cache); stage 2: one task per k_c carrying it."""
    (K,) = yield ["design"]
    gains = yield [{"controller": K, "k_c": kc} for kc in config.kcs]
    return {"gains": gains}


def _judge(task):
    if task == "design":
        return _design()[2]
    return float(task["k_c"] * np.linalg.norm(task["controller"].lti.D))


STUDY = Study("controller-tasks", _Config, _plan, _judge, lambda config, value: value, report="none")


def test_a_study_whose_tasks_carry_a_controller_resumes_without_computing(tmp_path):
    cfg = _Config((1.0, 4.0, 10.0))
    first = run_study(STUDY, cfg, runner=StudyRunner(cache=tmp_path / "cache"))
    assert first["timing"]["computed_tasks"] == 4
    again = run_study(STUDY, cfg, runner=StudyRunner(cache=tmp_path / "cache"))
    assert again["gains"] == first["gains"]
    assert again["timing"]["computed_tasks"] == 0  # the controller read back from the cache keys its tasks alike
    assert again["timing"]["cached_tasks"] == 4
