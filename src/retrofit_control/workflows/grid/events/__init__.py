"""The grid study split honestly: the machine's own disturbance, where a retrofit controller should help,
and grid-side faults, where it must do no harm — with actuator limits, ride-through and anti-windup.

By the theory a retrofit controller answers d = ΔP_m,k, the disturbance at its own machine (‖T_zd‖∞ of
Theorem 3.3's cascade); a grid-side fault has d = 0, so everything it commands there answers the
linearization error.  Per generator k where a design exists (:func:`generator_events`):

* **events**: a ΔP_m,k step and a ramp of :data:`PM_FRACTION` of the machine's P_m (the ramp over
  :data:`PM_RAMP_SECONDS`), and a three-phase fault at the strongest neighbour bus cleared by tripping an
  adjacent branch (:func:`fault_scenarios`: the first
  admissible trip after which the uncontrolled grid keeps synchronism);
* **controllers**: none; the unlimited linear retrofit controllers (references of the ΔP_m benefit); and
  every variant of :data:`VARIANTS` at every limit of :data:`LIMITS` (built by
  :func:`~retrofit_control.synthesis.antiwindup.saturated_controller`): BT 8 behind the limit as before
  (rectangular interface, no anti-windup), BT 8 with the polar interface, BT 8 polar with ride-through,
  and the certified variant — the grounded model (σ = 0.01, G⁺ proven Hurwitz) with model-recovery
  anti-windup and the polar interface, with and without ride-through (holds of 1 s, 0.3 s and 2 s);
* **metrics** (:func:`event_metrics`): peak abs(Δω) of k and the worst ratio over all machines against no
  control, the final frequency offset, the drift of δ_k, the time saturated or held; for the ΔP_m events
  the benefit (no-control peak / controlled peak) and the share of the unlimited linear benefit it keeps;
  for faults the "no harm" verdict (:data:`NO_HARM`).

:func:`run_events` runs it over generators (``retrofit grid events``), in parallel per (generator, event).

The study's shape (:class:`~retrofit_control.workflows.study.Study`): :mod:`.config` (:class:`Variant`,
:data:`VARIANTS`, the sizes and tolerances, :class:`EventsConfig`), :mod:`.tasks` (one stage: a task per generator
and event), :mod:`.judge` (one event at one generator: :func:`event_task`), :mod:`.results` (:func:`summarize`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.workflows.grid.events import results, tasks
from retrofit_control.workflows.grid.events.config import (
    EVENTS,
    LIMITS,
    MODELS,
    NO_HARM,
    PM_FRACTION,
    PM_RAMP_SECONDS,
    RIDE_THROUGH_HOLD,
    RIDE_THROUGH_VOLTAGE,
    VARIANTS,
    EventsConfig,
    Variant,
)
from retrofit_control.workflows.grid.events.judge import (
    EventTask,
    event_metrics,
    event_task,
    fault_scenarios,
    first_synchronous_fault,
    keeps_synchronism,
)
from retrofit_control.workflows.grid.events.results import summarize
from retrofit_control.workflows.grid.export import GRID_ALPHA
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study

#: ``retrofit grid events`` as a study.
STUDY = Study("grid events", EventsConfig, tasks.tasks, event_task, results.results, "grid_events_report.write_events")


def run_events(
    source: str | os.PathLike | Grid | PowerSystem = "ieee68",
    *,
    generators: Sequence[int] | None = None,
    events: Sequence[str] = EVENTS,
    variants: Sequence[Variant] = VARIANTS,
    limits: Sequence[float] = LIMITS,
    arrays_for: Sequence[int] = (),
    alpha: float = GRID_ALPHA,
    jobs: int = 2,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """ΔP_m events and grid-side faults at every generator with every variant (module docstring).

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
    jobs : int
        Worker processes (one task per generator and event).
    progress : callable, optional
        Called with 1 per finished task.
    total : callable, optional
        Called with the number of tasks once known.
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready except ``"_arrays"``: ``generators`` (per generator ``bus``, ``index``, ``designs``,
        ``certificates`` and ``events`` → per event its scenario and ``runs``: ``none``, ``linear`` (per
        model) and ``variants`` (per variant and limit) of :func:`event_metrics`), ``summary``
        (:func:`summarize`), the settings and the timing.
    """
    config = EventsConfig(source, generators=generators, events=tuple(events), variants=tuple(variants),
                          limits=tuple(limits), arrays_for=tuple(arrays_for), alpha=alpha)  # fmt: skip
    return run_study(STUDY, config, runner=runner, total=total, jobs=jobs, progress=progress)


__all__ = [
    "EVENTS",
    "LIMITS",
    "MODELS",
    "NO_HARM",
    "PM_FRACTION",
    "PM_RAMP_SECONDS",
    "RIDE_THROUGH_HOLD",
    "RIDE_THROUGH_VOLTAGE",
    "STUDY",
    "VARIANTS",
    "EventTask",
    "EventsConfig",
    "Variant",
    "event_metrics",
    "event_task",
    "fault_scenarios",
    "first_synchronous_fault",
    "keeps_synchronism",
    "run_events",
    "summarize",
]
