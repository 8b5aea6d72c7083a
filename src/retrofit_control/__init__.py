"""retrofit_control: retrofit controllers with approximate environment models.

Implements *Retrofit Control with Approximate Environment Modeling* (Ishizaki, Kawaguchi, Sasahara,
Imura).  The flow of the package is one-directional:

network model (:mod:`.oscillators`) → partition (:class:`Subsystem`, :class:`Environment`) →
environment model (:mod:`.environment_models`) → module-controller design (:mod:`.module_controller`)
→ retrofit controller (:mod:`.retrofit`) → evaluation (:mod:`.evaluation`, :mod:`.norms`).
"""

from __future__ import annotations

from retrofit_control.errors import (
    ConfigError,
    DataError,
    InadmissibleEnvironmentError,
    InputFileError,
    NonFiniteError,
    ParameterError,
    RetrofitError,
    ShapeError,
    SynthesisError,
    UnstabilizableError,
)
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.interconnect import Admissibility, check_admissible, preexisting_system
from retrofit_control.model.systems import Environment, Subsystem

__all__ = [
    "LTI",
    "Admissibility",
    "ConfigError",
    "DataError",
    "Environment",
    "InadmissibleEnvironmentError",
    "InputFileError",
    "NonFiniteError",
    "ParameterError",
    "RetrofitError",
    "ShapeError",
    "Subsystem",
    "SynthesisError",
    "UnstabilizableError",
    "check_admissible",
    "hinf_norm",
    "preexisting_system",
]

__version__ = "0.1.0"
