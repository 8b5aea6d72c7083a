"""The plan of ``retrofit grid operators``: the grid at its operating point, the owners' buses checked, one task."""

from __future__ import annotations

from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.workflows.grid.export import generator_index, nominal_system
from retrofit_control.workflows.grid.operators.config import OperatorsConfig
from retrofit_control.workflows.grid.operators.judge import OperatorsTask
from retrofit_control.workflows.study import Plan


def tasks(config: OperatorsConfig) -> Plan:
    """One stage of one :class:`~retrofit_control.workflows.grid.operators.judge.OperatorsTask`.

    Parameters
    ----------
    config : OperatorsConfig
        The study's configuration.

    Returns
    -------
    generator
        The stage; returns the task's result.

    Raises
    ------
    ConfigError
        No generator at one of the buses (before any design).
    """
    source = config.source
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    for b in config.generators:
        generator_index(ps.grid, b)  # an unknown bus is refused before any design
    (out,) = yield [OperatorsTask(ps, config)]
    return out


__all__ = ["tasks"]
