"""The plan of ``retrofit grid operators``: the grid at its operating point, the owners' buses checked, one task."""

from __future__ import annotations

from dataclasses import replace

from retrofit_control.model.power.andes_case import AndesGrid, is_andes_case, load_andes_grid
from retrofit_control.model.power.andes_contingency import andes_lines, largest_andes_load, machine_operating_point
from retrofit_control.model.power.andes_owners import AndesOwners, split_andes_owners
from retrofit_control.model.power.andes_reduction import andes_case_of
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.workflows.grid.andes import andes_split
from retrofit_control.workflows.grid.export import generator_index, nominal_system
from retrofit_control.workflows.grid.operators.andes_n1 import andes_n1_tasks, andes_outage_keys
from retrofit_control.workflows.grid.operators.config import OperatorsConfig
from retrofit_control.workflows.grid.operators.judge import OperatorsTask
from retrofit_control.workflows.grid.operators.n1 import check_outages, n1_tasks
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
        The stage of the designs, then (``config.n1``) the stage of the N−1 contingencies
        (:func:`~retrofit_control.workflows.grid.operators.n1.n1_tasks`); returns the first task's result with the
        N−1 rows under ``"_n1"``.

    Raises
    ------
    ConfigError
        No generator at one of the buses, or an outage that is not a branch (before any design).
    """
    source, andes = config.source, None
    if is_andes_case(source):  # a case read by ANDES: split here, the task carries its owners (model.power.andes_owners)
        source, config, andes = _andes_owners(config)
        if config.n1:  # its N−1 stage: the outages checked against the case's branches before any design
            andes_outage_keys(andes["lines"], config.outages)
    ps = source if isinstance(source, PowerSystem | AndesOwners) else nominal_system(source)
    for b in config.generators if isinstance(ps, PowerSystem) else ():  # an ANDES case's machines: resolved above
        generator_index(ps.grid, b)  # an unknown bus is refused before any design
    n1 = config.n1 and isinstance(ps, PowerSystem)  # the N−1 stage: a grid of model.power (outages of its branches)
    if n1:
        check_outages(ps.grid, config.outages)
    (out,) = yield [OperatorsTask(ps, config)]
    # the owners' retrofit controllers (a task cached before "_case" existed holds them under "_retrofit")
    retrofit = out["_case"]["retrofit"] if "_case" in out else out.pop("_retrofit", None)
    if n1 and retrofit is not None:  # the second stage: every contingency with all the owners' retrofit controllers
        gens = [generator_index(ps.grid, b) for b in config.generators]
        out["_n1"] = yield n1_tasks(ps, gens, retrofit, names=out.get("operators"), outages=config.outages)
    elif andes is not None and config.n1 and retrofit is not None:  # the same stage on the case read by ANDES
        out["_n1"] = yield andes_n1_tasks(ps, andes["case"], retrofit, andes["lines"], andes["points"],
                                          names=out.get("operators"), largest_load=andes["load"],
                                          outages=config.outages)  # fmt: skip
    return out


def _andes_owners(config: OperatorsConfig) -> tuple[AndesOwners, OperatorsConfig, dict]:
    """A case read by ANDES split at the owners' machines, each single split checked by
    :func:`~retrofit_control.workflows.grid.andes.andes_split` (closure identity, B, the pre-existing grid proven
    stable), as the task carries it (:meth:`~retrofit_control.model.power.andes_owners.AndesOwners.portable`), the
    configuration naming the case's files rather than a loaded grid (both pickle and hash for the task cache), and
    what the N−1 stage needs of the loaded case (``case``, ``lines``, ``load``, ``points``;
    :mod:`~retrofit_control.workflows.grid.operators.andes_n1`)."""
    source = config.source
    grid = source if isinstance(source, AndesGrid) else load_andes_grid(source)
    splits = [andes_split(grid, g)[0] for g in config.generators]
    if isinstance(source, AndesGrid):
        config = replace(config, source=andes_case_of(source))
    case = andes_case_of(config.source)
    pq = grid.system.PQ
    load = largest_andes_load(grid) if any(pq.u.v[k] for k in range(pq.n)) else None
    andes = {"case": case, "lines": andes_lines(grid), "load": load,
             "points": [machine_operating_point(grid, s.machine) for s in splits]}  # fmt: skip
    return split_andes_owners(grid, splits).portable(), config, andes


__all__ = ["tasks"]
