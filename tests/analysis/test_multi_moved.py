"""analysis.multi split below 600 lines and workflows.operators made a package: every public name is still
importable where users imported it, and is the object defined in the module that now holds it."""

from __future__ import annotations

import importlib
import inspect

import pytest

#: The public names of analysis.multi before the split.
MULTI = ("Combination", "CrossTerm", "CombinationVerdict", "block", "combination_loop", "cross_term",
         "environment_change", "evaluate_combination", "evaluate_subsets", "frequency_response", "loop_verdict",
         "operator_experiment", "operator_performance", "port_map", "relative_response_change", "subsets")
#: The public names of workflows.operators and workflows.operators_study before the package.
OPERATORS = ("MODEL_SPECS", "OMEGA", "OperatorDesign", "block_response", "claim_b", "claim_c", "cross_terms",
             "design_operator", "design_operators", "mixed_assignments", "operator_model", "network_point",
             "operators_point", "simple_counts", "CLAIMS", "IDENTITY_TOL", "OperatorsConfig", "exact_model_case",
             "identification_check", "judge", "run_operators_study")
HOMES = {"retrofit_control.analysis.multi": ("multi_loops", "multi_terms", "multi_experiments", "responses"),
         "retrofit_control.workflows.operators": ("claims", "config", "design", "experiments", "point", "results")}


@pytest.mark.parametrize(("facade", "names"), [("retrofit_control.analysis.multi", MULTI),
                                               ("retrofit_control.workflows.operators", OPERATORS)])
def test_every_former_name_is_the_defining_modules_object(facade, names):
    mod = importlib.import_module(facade)
    base = facade.rsplit(".", 1)[0] if facade.endswith(".multi") else facade
    homes = [importlib.import_module(f"{base}.{h}") for h in HOMES[facade]]
    for name in names:
        obj = getattr(mod, name)
        owners = [h for h in homes if name in getattr(h, "__all__", ()) and getattr(h, name) is obj]
        assert len(owners) == 1, (facade, name, [h.__name__ for h in owners])
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert obj.__module__ == owners[0].__name__, (name, obj.__module__)


def test_the_check_sees_a_name_that_is_not_there():
    """The check can fail: a name no module defines is not found, and judge is the claims' function, not a module."""
    mod = importlib.import_module("retrofit_control.workflows.operators")
    assert not hasattr(mod, "no_such_name") and callable(mod.judge)
