"""The configuration of ``retrofit grid contingencies``: the grid, the generator, its controllers, the load step."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from retrofit_control.errors import ConfigError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.power.andes_case import AndesCase
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import GridSplit

#: Relative size of the load step (at the bus with the largest load).
DEFAULT_LOAD_STEP = 0.1


@dataclass(frozen=True)
class ContingenciesConfig:
    """What ``retrofit grid contingencies`` judges, checked when built.

    Either the grid and the controllers' files (the command line), or a nominal split and the controllers
    themselves (the grid study and :func:`~retrofit_control.workflows.grid.contingencies.judge_contingencies`).

    Parameters
    ----------
    source : str, path-like, Grid, PowerSystem or AndesCase
        The grid (unused when ``split`` is given); a case read by ANDES is an ``AndesCase`` (or its file).
    generator : int or str
        Bus number of the retrofitted machine, or the ANDES idx of a machine of a case read by ANDES (unused when
        ``split`` is given).
    controller : path-like or LTI
        ``controller.npz``/``.mat`` of ``retrofit design`` on that generator's exported case, or the retrofit
        controller u = K(y, w, v).
    simple : path-like, LTI or None
        The simple controller (a file: default ``simple_controller.npz`` beside ``controller`` when present; an
        LTI with an LTI ``controller``; ``None``: not judged).
    load_step : float
        Relative load step at the largest load (0: none; above −1).
    split : GridSplit, optional
        The nominal split (its G is the one the controllers were designed for).

    Raises
    ------
    ConfigError
        A load step of −100 % or less, or not a finite number.
    """

    source: str | os.PathLike | Grid | PowerSystem | AndesCase | None = None
    generator: int | str | None = None
    controller: str | os.PathLike | LTI | None = None
    simple: str | os.PathLike | LTI | None = None
    load_step: float = DEFAULT_LOAD_STEP
    split: GridSplit | None = None

    def __post_init__(self) -> None:
        ls = self.load_step
        if not (isinstance(ls, int | float) and math.isfinite(ls) and -1 < ls):
            raise ConfigError(f"--load-step {ls!r}: give a fraction above -1, e.g. 0.1")
        if self.controller is None:
            raise ConfigError("--controller: give the controller.npz of retrofit design")


__all__ = ["DEFAULT_LOAD_STEP", "ContingenciesConfig"]
