"""Modules split below 600 lines keep their public names where users import them.

linalg.modal → modal_norm, linalg.norms → hidden_modes, linalg.null_modes → zero_structure,
synthesis.module_controller → conditioning, design_checks, stabilization, synthesis.reduction →
reduction_methods: every public name that moved is the same object under the old module path (re-exported,
or given lazily by the old module's ``__getattr__`` where the new module imports the old one).
"""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

#: old module → new module: every public name of the new module that was first defined in the old one.
MOVED = {
    ("retrofit_control.linalg.modal", "retrofit_control.linalg.modal_norm"): (
        "FLAT_FRACTION", "FLAT_TOL", "MAX_EVALUATIONS", "MAX_SPLIT", "MODAL_ACCURACY", "MODAL_CHECK",
        "PartialFractions", "RTOL", "VERIFY_CONDITION", "modal_hinf_norm", "modal_peak_estimate",
        "partial_fractions",
    ),
    ("retrofit_control.linalg.norms", "retrofit_control.linalg.hidden_modes"): (
        "COUPLING_TOL", "MARGINAL_TOL", "ModeReport", "remove_hidden_marginal_modes", "stability_up_to_hidden_modes",
    ),
    ("retrofit_control.linalg.null_modes", "retrofit_control.linalg.zero_structure"): (
        "ZeroStructure", "singularity_bound", "zero_structure",
    ),
    ("retrofit_control.synthesis.module_controller", "retrofit_control.synthesis.conditioning"): (
        "CONDITION_WARN", "STIFF_RATIO", "conditioning_warning", "controller_conditioning", "loop_conditioning",
        "stiffness",
    ),
    ("retrofit_control.synthesis.module_controller", "retrofit_control.synthesis.design_checks"): (
        "STIFF_SCALE", "check_alpha", "check_gap", "check_performance_channels", "check_stabilizable",
    ),
    ("retrofit_control.synthesis.module_controller", "retrofit_control.synthesis.stabilization"): (
        "NOT_STABILIZING", "StabilizationProof", "prove_stabilizing", "stabilization_verdict", "stabilizes",
    ),
    ("retrofit_control.synthesis.reduction", "retrofit_control.synthesis.reduction_methods"): (
        "METHODS", "closed_loop_weights", "coprime_weight", "left_coprime_factors", "reduce_realization",
        "split_modes", "weighted_gramians",
    ),
}


@pytest.mark.parametrize(("old", "new"), list(MOVED))
def test_moved_names_are_the_same_objects_under_the_old_path(old, new):
    old_module, new_module = importlib.import_module(old), importlib.import_module(new)
    for name in MOVED[old, new]:
        assert getattr(old_module, name) is getattr(new_module, name), (old, name)
    public = {n for n, v in vars(new_module).items() if not n.startswith("_") and getattr(v, "__module__", new) == new
              and callable(v)}
    unlisted = public - set(MOVED[old, new])
    assert not unlisted, f"{new} defines public names the test does not list: {unlisted}"


def test_an_unknown_name_is_still_an_attribute_error():
    """The lazy ``__getattr__`` of the old modules gives only the names that moved."""
    for old in ("retrofit_control.linalg.modal", "retrofit_control.linalg.null_modes",
                "retrofit_control.synthesis.module_controller"):
        with pytest.raises(AttributeError, match="no_such_name"):
            importlib.import_module(old).no_such_name  # noqa: B018
        with pytest.raises(ImportError):
            exec(f"from {old} import no_such_name", {})


def test_from_import_of_a_moved_name_in_a_fresh_process():
    """``from old import name`` works before anything imported the new module (the lazy path)."""
    code = ("import sys\nfrom retrofit_control.linalg.modal import modal_hinf_norm\n"
            "from retrofit_control.synthesis.module_controller import prove_stabilizing\n"
            "print(modal_hinf_norm.__module__, prove_stabilizing.__module__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["retrofit_control.linalg.modal_norm", "retrofit_control.synthesis.stabilization"]
