"""Environment models from data: identify Ḡ_apx : w → v from sampled records (Assumption 2.2).

An operator of the subsystem measures the interconnection signals w and v (Assumption 2.2) but does
not know the environment's model.  This package builds an approximate environment model Ḡ_apx from such
records, in continuous time and with feedthrough, ready for
:func:`~retrofit_control.synthesis.module_controller.design_hinf` and
:func:`~retrofit_control.synthesis.retrofit.retrofit_controller`.  Retrofit control keeps the network stable
whatever the model (Theorem 3.3), so a poor or even unstable identified model costs performance only.

Modules
-------
:mod:`.data`
    Record checks (:func:`as_experiments`), preprocessing (drift), simulated experiments
    (:func:`generate_data`, :class:`ExperimentData`).
:mod:`.era`
    ``method="era"``: least-squares ARX Markov parameters (:func:`arx_markov`) and the eigensystem
    realization algorithm.
:mod:`.kernel`
    ``method="kernel"``: kernel-regularized FIR impulse response (TC, DC, stable-spline priors,
    hyperparameters by marginal likelihood) and its posterior (:func:`kernel_impulse_response`,
    :class:`KernelEstimate`).
:mod:`.moesp`
    ``method="n4sid"``: the PO-MOESP subspace method, with B, D by least squares.
:mod:`.order`
    The order rule on the singular values (:func:`select_order`).
:mod:`.continuous`
    Discrete ↔ continuous time under a zero- or first-order hold (:func:`discrete_to_continuous`,
    :func:`continuous_to_discrete`).
:mod:`.steady_state`
    DC gain, momentum residual and the DC constraint (:func:`impose_dc_constraint`; a grid's common angle as
    :func:`null_mode_constraint`).
:mod:`.validation`
    Simulation, NRMSE fit, :func:`validate_model`, :func:`is_stable_model`.
:mod:`.identify`
    The driver :func:`identify_environment` and its result :class:`IdentifiedModel`.
:mod:`.report`
    :func:`~.report.validation_report`: held-out fit, σ_max of the model, the truth and the error, order, warnings.
:mod:`.experiment`
    :func:`~.experiment.design_experiment` and the data advice :func:`~.experiment.advise`.

Reading and writing files (data ``.npz``, model ``.npz``) is in :mod:`retrofit_control.files.identification`.
"""

from retrofit_control.envmodels.identification.continuous import (
    HOLDS,
    continuous_to_discrete,
    discrete_to_continuous,
)
from retrofit_control.envmodels.identification.data import (
    MIN_SAMPLES,
    ExperimentData,
    as_experiments,
    generate_data,
    preprocess_experiments,
    simulate_experiment,
)
from retrofit_control.envmodels.identification.era import DEFAULT_ARX_ORDER, DEFAULT_ERA_HORIZON, arx_markov
from retrofit_control.envmodels.identification.identify import (
    DEFAULT_RCOND,
    METHODS,
    IdentifiedModel,
    identify_environment,
)
from retrofit_control.envmodels.identification.kernel import KERNELS, KernelEstimate, kernel_impulse_response
from retrofit_control.envmodels.identification.order import GAP_RATIO, select_order
from retrofit_control.envmodels.identification.steady_state import (
    NullModeConstraint,
    dc_gain,
    impose_dc_constraint,
    momentum_residual,
    null_mode_constraint,
)
from retrofit_control.envmodels.identification.validation import (
    fit_nrmse,
    is_stable_model,
    simulate_environment,
    validate_model,
)

__all__ = [
    "DEFAULT_ARX_ORDER",
    "DEFAULT_ERA_HORIZON",
    "DEFAULT_RCOND",
    "GAP_RATIO",
    "HOLDS",
    "METHODS",
    "MIN_SAMPLES",
    "ExperimentData",
    "IdentifiedModel",
    "KERNELS",
    "KernelEstimate",
    "arx_markov",
    "as_experiments",
    "continuous_to_discrete",
    "dc_gain",
    "discrete_to_continuous",
    "fit_nrmse",
    "generate_data",
    "identify_environment",
    "impose_dc_constraint",
    "null_mode_constraint",
    "NullModeConstraint",
    "is_stable_model",
    "kernel_impulse_response",
    "momentum_residual",
    "preprocess_experiments",
    "select_order",
    "simulate_environment",
    "simulate_experiment",
    "validate_model",
]
