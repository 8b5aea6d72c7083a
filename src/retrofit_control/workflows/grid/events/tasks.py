"""The plan of ``retrofit grid events``: one stage of one task per (generator, event)."""

from __future__ import annotations

import time

from retrofit_control.errors import ConfigError
from retrofit_control.model.power.andes_case import is_andes_case
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.workflows.grid.events.config import EventsConfig
from retrofit_control.workflows.grid.events.judge import EventTask
from retrofit_control.workflows.grid.export import nominal_system
from retrofit_control.workflows.study import Plan


def tasks(config: EventsConfig) -> Plan:
    """The grid at its operating point, the generators checked, one stage of every (generator, event).

    Parameters
    ----------
    config : EventsConfig
        The study's configuration.

    Returns
    -------
    generator
        One stage of :class:`~retrofit_control.workflows.grid.events.judge.EventTask`; returns ``(system, chosen
        buses, the tasks' records, the start time)``.  A case read by ANDES is planned by
        :func:`~retrofit_control.workflows.grid.events.andes.andes_tasks`.

    Raises
    ------
    ConfigError
        No generator at a bus of ``config.generators``.
    """
    t0 = time.perf_counter()
    source = config.source
    if is_andes_case(source):  # ANDES's own simulation with the controller in its loop (events.andes)
        from retrofit_control.workflows.grid.events.andes import andes_tasks

        return (yield from andes_tasks(config))
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    grid = ps.grid
    buses = [grid.generator_bus_number(k) for k in range(grid.n_generators)]
    chosen = list(buses) if config.generators is None else [int(b) for b in config.generators]
    unknown = [b for b in chosen if b not in buses]
    if unknown:
        raise ConfigError(f"no generator at bus(es) {unknown}; generators are at buses {', '.join(map(str, buses))}")
    keep = set(config.arrays_for)
    done = yield [EventTask(ps, buses.index(b), e, tuple(config.variants), tuple(float(x) for x in config.limits),
                            config.alpha, b in keep) for b in chosen for e in config.events]  # fmt: skip
    return ps, chosen, done, t0


__all__ = ["tasks"]
