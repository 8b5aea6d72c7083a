"""The configuration of ``retrofit grid events``: the retrofit variants, limits, events and their sizes, the "no
harm" tolerances (:class:`Variant`, :data:`VARIANTS` and the constants), and :class:`EventsConfig`."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

from retrofit_control.errors import ConfigError
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.synthesis.antiwindup import RideThrough
from retrofit_control.workflows.grid.export import GRID_ALPHA


@dataclass(frozen=True)
class Variant:
    """A retrofit controller as it would be put on the machine.

    Attributes
    ----------
    name : str
        Key in the results.
    model : str
        ``"bt8"`` (balanced truncation of order 8) or ``"grounded"`` (grounded reduction of order 8, σ =
        :data:`~retrofit_control.envmodels.reduction.GROUNDED_MARGIN`).
    interface : str
        ``"polar"`` or ``"rectangular"`` (:mod:`retrofit_control.analysis.grid_simulation`).
    anti_windup : str
        ``"model_recovery"`` or ``"none"``.
    hold : float or None
        Ride-through: u = 0 while abs(V_k) < :data:`RIDE_THROUGH_VOLTAGE` and ``hold`` seconds after it
        recovers (``None``: no ride-through).
    label : str
        For tables and figures.
    """

    name: str
    model: str
    interface: str
    anti_windup: str
    hold: float | None
    label: str

    @property
    def ride_through(self) -> RideThrough | None:
        """The :class:`~retrofit_control.synthesis.antiwindup.RideThrough` of the variant (or ``None``)."""
        return None if self.hold is None else RideThrough(voltage=RIDE_THROUGH_VOLTAGE, hold=self.hold)


#: Ride-through threshold on abs(V_k) (per unit) and the holds after recovery (s) of the ride-through variants.
#: The command released after the hold enlarges the first inter-area swing of the other machines: by 12.5 % at
#: generator 15 with 0.3 s, up to 1.4 % at three generators with 1 s, at none beyond 1 % with 2 s (measured,
#: docs/power-systems.md).
RIDE_THROUGH_VOLTAGE, RIDE_THROUGH_HOLD, SHORT_HOLD, LONG_HOLD = 0.8, 1.0, 0.3, 2.0
#: The retrofit variants compared with no control (module docstring).
VARIANTS = (
    Variant("bt8_rectangular", "bt8", "rectangular", "none", None, "BT 8, rectangular (as before)"),
    Variant("bt8_polar", "bt8", "polar", "none", None, "BT 8, polar"),
    Variant("bt8_polar_rt", "bt8", "polar", "none", RIDE_THROUGH_HOLD, "BT 8, polar + ride-through"),
    Variant("grounded_mr_polar", "grounded", "polar", "model_recovery", None, "grounded + MR, polar"),
    Variant("grounded_mr_polar_rt", "grounded", "polar", "model_recovery", RIDE_THROUGH_HOLD,
            "grounded + MR, polar + ride-through"),
    Variant("grounded_mr_polar_rt_short", "grounded", "polar", "model_recovery", SHORT_HOLD,
            "grounded + MR, polar + ride-through (0.3 s hold)"),
    Variant("grounded_mr_polar_rt_2s", "grounded", "polar", "model_recovery", LONG_HOLD,
            "grounded + MR, polar + ride-through (2 s hold)"),
)  # fmt: skip
#: The models of the designs (H∞, α = GRID_ALPHA), order 8.
MODELS = ("bt8", "grounded")
#: Limits abs(u_avr) ≤ ū (per unit) of every variant.
LIMITS = (0.1, 0.05)
#: Size of the ΔP_m step and ramp, as a fraction of the machine's P_m; the ramp's duration (s).
PM_FRACTION, PM_RAMP_SECONDS = 0.1, 5.0
#: Start of every event and end of every run (s).
T_EVENT, T_END = 1.0, 20.0
#: The ΔP_m events and the fault, in order.
EVENTS = ("pm_step", "pm_ramp", "fault")
#: "No harm" against a fault: peak abs(Δω) of every machine within 1 % of no control, and the final
#: frequency offset of k and the drift of δ_k not beyond the uncontrolled run's by more than 1 % (plus
#: 1e-6 p.u. and 0.01 rad absolute).
NO_HARM = {"peak_ratio": 1.01, "relative": 1.01, "offset_abs": 1e-6, "drift_abs": 0.01}
#: Tolerances of the runs (the study's fault runs use the same).
RTOL, ATOL = 1e-5, 1e-7
#: Right-hand-side evaluations after which a run gives up (a 20 s run takes 1,500–3,000; a loop driven far out of
#: its linear range takes ever smaller steps instead of failing).
MAX_EVALUATIONS = 40_000
#: Largest spread of the machines' Δω at the end of an uncontrolled fault run that counts as "in synchronism".
SYNC_TOL = 1e-4


@dataclass(frozen=True)
class EventsConfig:
    """What ``retrofit grid events`` runs, checked when built (the generators are checked against the grid by
    :func:`~retrofit_control.workflows.grid.events.tasks.tasks`).

    Parameters
    ----------
    source : str, path-like, Grid or PowerSystem
        The grid (``"ieee68"``) or its operating point.
    generators : sequence of int, optional
        Bus numbers of the generators (default all).
    events : sequence of str
        Of :data:`EVENTS`.
    variants : sequence of Variant
        Of :data:`VARIANTS` (or others).
    limits : sequence of float
        Limits abs(u) ≤ ū (per unit).
    arrays_for : sequence of int
        Bus numbers whose trajectories are kept (``"_arrays"``, for figures and ``events.npz``).
    alpha : float
        Control weight of the H∞ designs.

    Raises
    ------
    ConfigError
        An unknown event.
    """

    source: str | os.PathLike | Grid | PowerSystem = "ieee68"
    generators: Sequence[int] | None = None
    events: Sequence[str] = EVENTS
    variants: Sequence[Variant] = VARIANTS
    limits: Sequence[float] = LIMITS
    arrays_for: Sequence[int] = ()
    alpha: float = GRID_ALPHA

    def __post_init__(self) -> None:
        bad = [e for e in self.events if e not in EVENTS]
        if bad:
            raise ConfigError(f"unknown event(s) {bad}; use {', '.join(EVENTS)}")


__all__ = [
    "EVENTS",
    "LIMITS",
    "MODELS",
    "NO_HARM",
    "PM_FRACTION",
    "PM_RAMP_SECONDS",
    "RIDE_THROUGH_HOLD",
    "RIDE_THROUGH_VOLTAGE",
    "VARIANTS",
    "EventsConfig",
    "Variant",
]
