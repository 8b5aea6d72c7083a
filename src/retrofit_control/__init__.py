"""retrofit_control: retrofit controllers with approximate environment models.

Implements *Retrofit Control with Approximate Environment Modeling* (Ishizaki, Kawaguchi, Sasahara,
Imura).  ``import retrofit_control as rc`` gives the names a user needs; each is imported on first use,
so ``import retrofit_control`` and ``retrofit --help`` stay fast.

The package flows one way, one subpackage per stage (each imports only the ones below it):

============================  ===================================================================
:mod:`.linalg`                LTI realizations, modal forms, certified H∞ norms, stability, SLICOT
:mod:`.model`                 Subsystem G, Environment Ḡ, interconnections, oscillator networks
:mod:`.envmodels`             approximate environment models Ḡ_apx: reduction, identification
:mod:`.synthesis`             module controller K̂ (H∞, H2), retrofit and simple controllers
:mod:`.analysis`              closed loops, the cascade of Theorem 3.3, bounds, simulation
:mod:`.files`                 case files, matrix files, identification data, atomic writers
:mod:`.workflows`             design and check from a case, the paper's reproduction, studies
:mod:`.reporting`             figures and Markdown (the only package that imports matplotlib)
:mod:`.bench`, :mod:`.cli`    the benchmark suite and the ``retrofit`` command
============================  ===================================================================

Exceptions and warnings are in :mod:`retrofit_control.errors`; defaults in :mod:`retrofit_control.defaults`.

Examples
--------
>>> import retrofit_control as rc
>>> net = rc.paper_network(kc=1.0)
>>> khat = rc.design_hinf(net.subsystem, None, alpha=0.2)
>>> K = rc.retrofit_controller(net.subsystem, khat)
>>> rc.evaluate_retrofit(net.subsystem, net.environment, K).stable
True

Every function that takes a system also takes a :class:`control.StateSpace` (an environment, a model,
a controller; a subsystem via :meth:`Subsystem.from_statespace`), and every controller it returns is a
labelled :class:`control.StateSpace` acting as **u = +K(y, w, v)** (positive feedback).
"""

from __future__ import annotations

import importlib
from typing import Any

from retrofit_control.version import __version__

#: Public name → module that defines it.
_API: dict[str, str] = {
    # data model
    "LTI": "retrofit_control.linalg.lti",
    "Subsystem": "retrofit_control.model.systems",
    "Environment": "retrofit_control.model.systems",
    "Dims": "retrofit_control.model.systems",
    "preexisting_system": "retrofit_control.model.interconnect",
    "check_admissible": "retrofit_control.model.interconnect",
    "plus_subsystem": "retrofit_control.model.interconnect",
    "hinf_norm": "retrofit_control.linalg.norms",
    "hinf_peak": "retrofit_control.linalg.norms",
    # network builders
    "oscillator_network": "retrofit_control.model.oscillators",
    "paper_network": "retrofit_control.model.oscillators",
    "random_environments": "retrofit_control.model.random_environments",
    # environment models
    "static_model": "retrofit_control.envmodels.reduction",
    "balanced_truncation": "retrofit_control.envmodels.reduction",
    "dc_matched_reduction": "retrofit_control.envmodels.reduction",
    "grounded_reduction": "retrofit_control.envmodels.reduction",
    "modeling_error_hinf": "retrofit_control.envmodels.reduction",
    "identify_environment": "retrofit_control.envmodels.identification",
    # design
    "ModuleController": "retrofit_control.synthesis.module_controller",
    "Regularization": "retrofit_control.synthesis.module_controller",
    "design_hinf": "retrofit_control.synthesis.hinf",
    "design_h2": "retrofit_control.synthesis.h2",
    # controllers
    "RetrofitController": "retrofit_control.synthesis.retrofit",
    "SimpleController": "retrofit_control.synthesis.retrofit",
    "retrofit_controller": "retrofit_control.synthesis.retrofit",
    "simple_controller": "retrofit_control.synthesis.retrofit",
    "reduce_module_controller": "retrofit_control.synthesis.reduction",
    "limit_bandwidth": "retrofit_control.synthesis.reduction",
    "band_limited_module_controller": "retrofit_control.synthesis.bandwidth",
    "Weights": "retrofit_control.synthesis.weights",
    "FrequencyWeight": "retrofit_control.synthesis.weights",
    "StateSpaceWeight": "retrofit_control.synthesis.weights",
    # limits, ride-through and anti-windup (docs/guide/limits.md)
    "saturated_controller": "retrofit_control.synthesis.antiwindup",
    "SaturatedRetrofitController": "retrofit_control.synthesis.antiwindup",
    "RideThrough": "retrofit_control.synthesis.antiwindup",
    "simulate_saturated": "retrofit_control.analysis.saturation",
    # digital implementation (docs/guide/sampled.md)
    "discretize_controller": "retrofit_control.synthesis.sampled",
    "SampledController": "retrofit_control.synthesis.sampled",
    "sampled_verdict": "retrofit_control.analysis.sampled",
    "stable_sample_time": "retrofit_control.analysis.sampled",
    # evaluation
    "closed_loop": "retrofit_control.analysis.closed_loop",
    "interconnect_controller": "retrofit_control.analysis.pycontrol",
    "cascade": "retrofit_control.analysis.cascade",
    "evaluate_retrofit": "retrofit_control.analysis.evaluation",
    "evaluate_loop": "retrofit_control.analysis.evaluation",
    "simulate": "retrofit_control.analysis.simulation",
    # several operators (docs/operators.md)
    "MultiNetwork": "retrofit_control.model.multi",
    "multi_oscillator_network": "retrofit_control.model.multi_oscillators",
    "operators_network": "retrofit_control.model.multi_oscillators",
    "evaluate_combination": "retrofit_control.analysis.multi_loops",
    "load_multi_case": "retrofit_control.files.multi_case",
    # cases and files
    "load_case": "retrofit_control.files.case",
    "design_case": "retrofit_control.workflows.design",
    "check_controller": "retrofit_control.workflows.check",
    "save_controller": "retrofit_control.files.matrices",
    "load_controller": "retrofit_control.files.matrices",
    # power grids (docs/power-systems.md)
    "load_grid": "retrofit_control.model.power.grid",
    "grid_split": "retrofit_control.workflows.grid.export",
    "export_case": "retrofit_control.workflows.grid.export",
    "contingency_sweep": "retrofit_control.workflows.grid.contingencies",
}

#: Modules reachable as attributes (``rc.errors.ShapeError``).
_MODULES = ("errors", "defaults")

__all__ = sorted(_API) + list(_MODULES) + ["__version__"]


def __getattr__(name: str) -> Any:
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
