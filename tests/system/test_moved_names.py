"""The ANDES reader, the kernel estimator, the prediction, the identification choice and the benchmark suite,
split below 600 lines, keep their public names where users import them: every public name that moved is the
same object under the old module path, is documented once (in the new module's ``__all__``, not the old one's),
and the numpy-only ANDES modules load without ANDES."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys

import pytest

#: (old module, new module) → the public names that moved from the old one to the new one.
MOVED = {
    ("retrofit_control.model.power.andes_case", "retrofit_control.model.power.andes_reduction"): (
        "AndesGrid", "DEAD_TOL",
    ),
    ("retrofit_control.model.power.andes_case", "retrofit_control.model.power.andes_split"): (
        "SYMBOLS", "AndesSplit", "Machine", "closure_error", "refuse_unstable", "resolve_generator", "unstable_modes",
    ),
    ("retrofit_control.model.power.andes_case", "retrofit_control.model.power.andes_setpoints"): (
        "FD_STEP", "andes_state_matrix", "input_check", "parameter_columns", "split_andes_generator",
    ),
    ("retrofit_control.analysis.prediction", "retrofit_control.analysis.ensemble_table"): ("PerformancePrediction",),
    ("retrofit_control.analysis.modal_cache", "retrofit_control.linalg.modal_cache"): (
        "MAX_BYTES", "ModalCache", "active_cache", "modal_cache", "run_modal_form",
    ),
    ("retrofit_control.bench.suite", "retrofit_control.bench.sweep"): (
        "SWEEP_ALPHAS", "SWEEP_KC", "SWEEP_MODELS", "bench_sweep",
    ),
    ("retrofit_control.envmodels.identification.kernel", "retrofit_control.envmodels.identification.kernel_likelihood"): (
        "KERNELS", "kernel_matrix", "lagged_regression",
    ),
    ("retrofit_control.workflows.identification_choice", "retrofit_control.workflows.posterior_ensemble"): (
        "BASIS_ORDERS", "DC_CONSTRAINTS", "DC_Z", "Basis", "KernelEnsemble", "kernel_ensemble",
    ),
}  # fmt: skip


@pytest.mark.parametrize(("old", "new"), list(MOVED))
def test_moved_names_are_the_same_objects_under_the_old_path(old, new):
    old_module, new_module = importlib.import_module(old), importlib.import_module(new)
    for name in MOVED[old, new]:
        obj = getattr(new_module, name)
        assert getattr(old_module, name) is obj, f"{old}.{name} is not {new}.{name}"
        assert name in new_module.__all__ and name not in old_module.__all__, (old, new, name)
        if inspect.isclass(obj) or inspect.isfunction(obj):
            assert obj.__module__ == new, f"{new}.{name} is defined in {obj.__module__}"


def test_the_check_sees_a_name_that_did_not_move():
    """The check can fail: a name the old module defines itself is not the new module's."""
    old = importlib.import_module("retrofit_control.model.power.andes_case")
    new = importlib.import_module("retrofit_control.model.power.andes_split")
    assert not hasattr(new, "load_andes_grid") and old.load_andes_grid.__module__ == old.__name__


@pytest.mark.slow
def test_the_numpy_parts_of_the_andes_reader_import_without_andes():
    """andes_reduction and andes_split load in a fresh process with ANDES unloaded (their contract says the same)."""
    code = ("import sys, retrofit_control.model.power.andes_reduction, retrofit_control.model.power.andes_split; "
            "print('andes' in sys.modules, 'retrofit_control.model.power.andes_case' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
