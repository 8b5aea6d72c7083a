"""The plan of ``retrofit grid modes``: the grid split at the generator, the controller read, one task."""

from __future__ import annotations

import os

from retrofit_control.files.matrices import read_controller
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.workflows.grid.export import grid_split, nominal_system
from retrofit_control.workflows.grid.modes.config import ModesConfig
from retrofit_control.workflows.grid.modes.judge import ModesTask
from retrofit_control.workflows.study import Plan


def tasks(config: ModesConfig) -> Plan:
    """One stage of one :class:`~retrofit_control.workflows.grid.modes.judge.ModesTask`.

    Parameters
    ----------
    config : ModesConfig
        The study's configuration.

    Returns
    -------
    generator
        The stage; returns the task's result.

    Raises
    ------
    ConfigError
        No machine sits at that bus.
    InputFileError, ShapeError
        The controller file is missing, unreadable or does not fit the generator.
    """
    (out,) = yield [ModesTask(config, *_split_and_controller(config))]
    return out


@blas_pinned
def _split_and_controller(config: ModesConfig) -> tuple:
    """The split at the generator and the controller read (one BLAS thread: the tables' near-repeated modes are
    sensitive to rounding, and this is how they were always computed)."""
    source = config.source
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    split = grid_split(ps, config.generator)
    controller, shown = config.controller, None
    if isinstance(controller, str | os.PathLike):
        shown = os.fspath(controller)
        controller = read_controller(controller, split.subsystem, source=f"--controller {shown}")
    return split, controller, shown


__all__ = ["tasks"]
