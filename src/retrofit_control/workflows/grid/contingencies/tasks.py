"""The tasks of ``retrofit grid contingencies``: the nominal environment, every single-branch outage and a load step
of one generator (:func:`contingency_tasks`), and the plan of the study (:func:`tasks`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from retrofit_control.errors import InputFileError
from retrofit_control.files.matrices import read_controller
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import GridSplit, split_at_generator
from retrofit_control.workflows.grid.contingencies.config import DEFAULT_LOAD_STEP, ContingenciesConfig
from retrofit_control.workflows.grid.contingencies.judge import ContingencyTask
from retrofit_control.workflows.grid.export import generator_index, nominal_system
from retrofit_control.workflows.study import Plan


def _load_lti(path: Path, G, what: str) -> LTI:
    """A controller file through the one reader of controller files (``feedback_sign`` honoured)."""
    return read_controller(path, G, source=f"{what} {display_path(path)}")


def largest_load_bus(grid: Grid) -> int:
    """Index of the bus with the largest P_load (the bus of the load step).

    Parameters
    ----------
    grid : Grid
        The grid.
    """
    return int(np.argmax(np.where(grid.load, grid.p_load, -np.inf)))


def contingency_tasks(
    split: GridSplit, controllers: tuple, *, load_step: float = DEFAULT_LOAD_STEP
) -> list[ContingencyTask]:
    """The nominal environment, every single-branch outage and the load step, as tasks of
    :func:`~retrofit_control.workflows.grid.contingencies.judge.judge_contingency`.

    Parameters
    ----------
    split : GridSplit
        The nominal split (its G is the one the controllers were designed for).
    controllers : tuple
        (retrofit controller, simple controller or ``None``).
    load_step : float
        Relative load step at the largest load (0: none).
    """
    ps = split.system
    grid = ps.grid
    common = {"nominal": ps, "generator": split.generator, "scale": split.state_scale, "G_ref": split.subsystem,
              "controllers": controllers}  # fmt: skip
    tasks = [ContingencyTask("nominal", "nominal", grid, **common)]
    for i in range(grid.n_branches):
        tasks.append(ContingencyTask(f"outage {grid.branch_label(i)}", "outage", grid.without_branches([i]), **common))
    if load_step:
        b = largest_load_bus(grid)
        name = f"load {int(grid.bus_numbers[b])} {load_step:+.0%}"
        tasks.append(ContingencyTask(name, "load step", grid.with_load_scaled(b, 1 + load_step), **common))
    return tasks


def tasks(config: ContingenciesConfig) -> Plan:
    """The plan of ``retrofit grid contingencies``: the controllers read, one stage of every contingency.

    Parameters
    ----------
    config : ContingenciesConfig
        The study's configuration.

    Returns
    -------
    generator
        One stage (:func:`contingency_tasks`); returns ``(split, rows, controller file, simple file or None)``.

    Raises
    ------
    InputFileError, ShapeError, NonFiniteError
        A controller file is missing, unreadable, or does not fit the generator's subsystem.
    ConfigError
        No generator at that bus.
    """
    split, K, S, simple = config.split, config.controller, config.simple, None
    path = None
    if split is None:
        source = config.source
        ps = source if isinstance(source, PowerSystem) else nominal_system(source)
        split = split_at_generator(ps, generator_index(ps.grid, config.generator))
    if not isinstance(K, LTI):
        path = Path(K)
        if not path.is_file():
            raise InputFileError(
                f"--controller {display_path(path)}: file not found; give controller.npz of retrofit design"
            )
        K = _load_lti(path, split.subsystem, "--controller")
        simple = S
        if simple is None:
            cand = path.parent / "simple_controller.npz"
            simple = cand if cand.is_file() else None
        S = _load_lti(Path(simple), split.subsystem, "--simple") if simple is not None else None
    rows = yield contingency_tasks(split, (K, S), load_step=config.load_step)
    return split, rows, path, simple


__all__ = ["contingency_tasks", "largest_load_bus", "tasks"]
