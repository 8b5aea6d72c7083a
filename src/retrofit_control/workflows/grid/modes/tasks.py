"""The plan of ``retrofit grid modes``: the grid split at the generator, the controller read, one task.

A GUILDA grid (``ieee68``, a folder of grid CSV files, a ``PowerSystem``) is split by
:func:`~retrofit_control.workflows.grid.export.grid_split`; a case read by ANDES (``.raw`` + ``.dyr``, ``.xlsx``,
``.json``: :func:`~retrofit_control.model.power.andes_case.is_andes_case`) by
:func:`~retrofit_control.workflows.grid.andes.andes_split`, which checks the closure identity and B and refuses a
pre-existing grid that is not proven stable.  :func:`split_names` reads what the judge needs of either split.
"""

from __future__ import annotations

import os
from dataclasses import replace

import numpy as np

from retrofit_control.files.matrices import read_controller
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.power.andes_case import AndesGrid, is_andes_case
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.linearize import linearize
from retrofit_control.workflows.grid.andes import andes_split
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
        No machine sits at that bus (or has that ANDES idx).
    DataError, InadmissibleEnvironmentError
        An ANDES case's split fails its checks, or its pre-existing grid is not proven stable.
    InputFileError, ShapeError
        The controller file is missing, unreadable or does not fit the generator.
    """
    (out,) = yield [_task(config)]
    return out


def split_names(split) -> tuple[str, tuple[str, ...]]:
    """The grid's name and the names of Ḡ's states of a split of either kind.

    Parameters
    ----------
    split : GridSplit or AndesSplit
        A GUILDA grid's split (:func:`~retrofit_control.model.power.linearize.split_at_generator`: the names are
        the linearized grid's) or an ANDES case's (:func:`~retrofit_control.model.power.andes_case.split_andes_generator`:
        the names are ANDES's, :attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.x_names`).

    Returns
    -------
    (str, tuple of str)
        The grid's name and Ḡ's state names in Ḡ's order (eq. envsys).
    """
    system = getattr(split, "system", None)  # a GridSplit holds its PowerSystem, an AndesSplit its AndesGrid
    if system is not None:
        name, names = system.grid.name, linearize(system).names
    else:
        name, names = split.grid.name, split.grid.x_names
    return name, tuple(str(names[i]) for i in split.environment_states)


@blas_pinned
def _task(config: ModesConfig) -> ModesTask:
    """The split at the generator and the controller read, as the task (one BLAS thread: the tables' near-repeated
    modes are sensitive to rounding, and this is how they were always computed)."""
    source = config.source
    if is_andes_case(source):
        split, _ = andes_split(source, config.generator)
        if isinstance(source, AndesGrid):  # the task names the case's files, not the loaded ANDES System
            config = replace(config, source=andes_case_of(source))
    else:
        split = grid_split(source if isinstance(source, PowerSystem) else nominal_system(source), config.generator)
    controller, shown = config.controller, None
    if isinstance(controller, str | os.PathLike):
        shown = os.fspath(controller)
        controller = read_controller(controller, split.subsystem, source=f"--controller {shown}")
    grid, environment_names = split_names(split)
    bus = split.bus_number
    bus = int(bus) if isinstance(bus, int | np.integer) else str(bus)
    return ModesTask(config, split.subsystem, split.environment, tuple(split.state_names), environment_names, grid,
                     bus, controller, shown)  # fmt: skip


__all__ = ["split_names", "tasks"]
