"""The configuration of ``retrofit grid study``: its models, bands, counts and tolerances, and
:class:`GridStudyConfig`."""

from __future__ import annotations

import os
from dataclasses import dataclass

from retrofit_control.errors import ConfigError
from retrofit_control.model.power.grid import Grid
from retrofit_control.workflows.grid.events.config import VARIANTS
from retrofit_control.workflows.grid.export import GRID_ALPHA

#: Models whose modeling error is reported for every generator.
ERROR_MODELS = ("static", "bt2", "bt4", "bt8", "bt16")
#: Models of the retrofit designs (full study, quick study).
DESIGN_MODELS = ("none", "static", "bt4", "bt8", "bt16")
QUICK_DESIGN_MODELS = ("static", "bt8")
#: The model of the headline numbers, the N−1 sweeps and the fault simulation.
HEADLINE_MODEL = "bt8"
#: The inter-area band (Hz) and how many of its least damped modes are reported.
INTER_AREA_BAND = (0.1, 1.0)
N_MODES = 3
#: Generators with an N−1 sweep (full study, quick study).
N1_GENERATORS, QUICK_N1_GENERATORS = 4, 2
#: Limit on abs(u_avr) of the controllers in the nonlinear runs (a PSS-like output limiter, per unit): the linear
#: designs ask for far more than the exciter gives during a fault (unlimited, the runs stall in ever smaller steps).
FAULT_U_LIMIT = 0.1
#: Tolerances of the study's fault runs (the reported metrics agree with rtol = 1e-6 to 4 digits, 1.6× faster).
FAULT_RTOL, FAULT_ATOL = 1e-5, 1e-7
#: The quick study's subset of :func:`~retrofit_control.workflows.grid.events.run_events` at the fault's generator
#: (the full study runs every event, variant and limit there).
QUICK_EVENTS = {
    "events": ("pm_step", "fault"),
    "variants": tuple(v for v in VARIANTS if v.name in ("bt8_polar_rt", "grounded_mr_polar_rt")),
    "limits": (0.1,),
}
#: Fault durations (s) of the synchronism scan (full study only).
FAULT_DURATIONS = (0.07, 0.15, 0.2, 0.25, 0.3, 0.35)


@dataclass(frozen=True)
class GridStudyConfig:
    """What ``retrofit grid study`` runs, checked when built.

    Parameters
    ----------
    source : str, path-like or Grid
        The grid.
    quick : bool
        Design models :data:`QUICK_DESIGN_MODELS`, :data:`QUICK_N1_GENERATORS` N−1 sweeps, no duration scan, the
        events of :data:`QUICK_EVENTS`.
    alpha : float
        Control weight α of the designs.

    Raises
    ------
    ConfigError
        α is not a positive number.
    """

    source: str | os.PathLike | Grid = "ieee68"
    quick: bool = False
    alpha: float = GRID_ALPHA

    def __post_init__(self) -> None:
        if not (isinstance(self.alpha, int | float) and self.alpha > 0):
            raise ConfigError(f"alpha = {self.alpha!r}: give the control weight as a positive number (e.g. 0.05)")

    @property
    def design_models(self) -> tuple[str, ...]:
        """The models of the retrofit designs (:data:`QUICK_DESIGN_MODELS` or :data:`DESIGN_MODELS`)."""
        return QUICK_DESIGN_MODELS if self.quick else DESIGN_MODELS


__all__ = [
    "DESIGN_MODELS",
    "ERROR_MODELS",
    "FAULT_DURATIONS",
    "FAULT_U_LIMIT",
    "HEADLINE_MODEL",
    "INTER_AREA_BAND",
    "QUICK_DESIGN_MODELS",
    "QUICK_EVENTS",
    "GridStudyConfig",
]
