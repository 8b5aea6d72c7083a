"""The tasks of ``retrofit grid contingencies``: the nominal environment, every single-branch outage and a load step
of one generator (:func:`contingency_tasks`), and the plan of the study (:func:`tasks`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from retrofit_control.errors import InputFileError
from retrofit_control.files.matrices import read_controller
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.andes_case import AndesCase, AndesGrid, AndesSplit, is_andes_case
from retrofit_control.model.power.andes_contingency import andes_lines, largest_andes_load, machine_operating_point
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import GridSplit, split_at_generator
from retrofit_control.workflows.grid.andes import andes_split
from retrofit_control.workflows.grid.contingencies.config import DEFAULT_LOAD_STEP, ContingenciesConfig
from retrofit_control.workflows.grid.contingencies.judge import AndesContingencyTask, ContingencyTask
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


def andes_contingency_tasks(
    split: AndesSplit, case: AndesCase, controllers: tuple, *, load_step: float = DEFAULT_LOAD_STEP
) -> list[AndesContingencyTask]:
    """The nominal case, every in-service branch out of service, and the load step of a case read by ANDES, as tasks
    of :func:`~retrofit_control.workflows.grid.contingencies.judge.judge_andes_contingency`.

    Parameters
    ----------
    split : AndesSplit
        The nominal split (its G is the one the controllers were designed for).
    case : AndesCase
        The case's files (what the tasks carry and load again).
    controllers : tuple
        (retrofit controller, simple controller or ``None``).
    load_step : float
        Relative load step at the largest PQ load (0: none).
    """
    G = split.subsystem
    common = {"case": case, "generator": f"idx:{split.machine.idx}", "G_ref": G, "scale_ref": split.scaling[: G.n],
              "point_ref": machine_operating_point(split.grid, split.machine), "controllers": controllers}  # fmt: skip
    out = [AndesContingencyTask("nominal", "nominal", **common)]
    for branch in andes_lines(split.grid):
        out.append(AndesContingencyTask(f"outage {branch[0]} ({branch[1]}-{branch[2]})", "outage", branch=branch,
                                        **common))  # fmt: skip
    if load_step:
        idx, bus, _ = largest_andes_load(split.grid)
        out.append(AndesContingencyTask(f"load {idx} (bus {bus}) {load_step:+.0%}", "load step", load_step=load_step,
                                        **common))  # fmt: skip
    return out


def _controllers(config: ContingenciesConfig, G) -> tuple:
    """(retrofit, simple, controller file or None, simple file or None) of the configuration, read for ``G``."""
    K, S, simple, path = config.controller, config.simple, None, None
    if not isinstance(K, LTI):
        path = Path(K)
        if not path.is_file():
            raise InputFileError(
                f"--controller {display_path(path)}: file not found; give controller.npz of retrofit design"
            )
        K = _load_lti(path, G, "--controller")
        simple = S
        if simple is None:
            cand = path.parent / "simple_controller.npz"
            simple = cand if cand.is_file() else None
        S = _load_lti(Path(simple), G, "--simple") if simple is not None else None
    return K, S, path, simple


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
    split = config.split
    if split is None and is_andes_case(config.source):
        case = andes_case_of(config.source)
        split, _ = andes_split(config.source if isinstance(config.source, AndesGrid) else case, config.generator)
        K, S, path, simple = _controllers(config, split.subsystem)
        rows = yield andes_contingency_tasks(split, case, (K, S), load_step=config.load_step)
        return split, rows, path, simple
    if split is None:
        source = config.source
        ps = source if isinstance(source, PowerSystem) else nominal_system(source)
        split = split_at_generator(ps, generator_index(ps.grid, config.generator))
    K, S, path, simple = _controllers(config, split.subsystem)
    rows = yield contingency_tasks(split, (K, S), load_step=config.load_step)
    return split, rows, path, simple


__all__ = ["andes_contingency_tasks", "contingency_tasks", "largest_load_bus", "tasks"]
