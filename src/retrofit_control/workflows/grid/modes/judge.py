"""The judge of ``retrofit grid modes``: the modes of the loops of one split (:func:`judge_modes`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.small_signal import kept_eigenvalues, loop_modes
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.version import __version__
from retrofit_control.workflows.grid.modes.config import TOP_STATES, ModesConfig


@dataclass(frozen=True)
class ModesTask:
    """The one task of the study: G and Ḡ of the split with their state names, the controller to judge (read) and the
    options; numpy arrays and names only, so that it pickles for a worker and hashes for the task cache whichever
    kind of split it came from (a GUILDA grid's or an ANDES case's, whose split holds the ANDES ``System``).

    Attributes
    ----------
    config : ModesConfig
        The options (``n_modes``, ``band_hz``, ``order``, ``alpha``).
    subsystem : Subsystem
        G of the split (eq. timesys).
    environment : Environment
        Ḡ of the split (eq. envsys).
    subsystem_names, environment_names : tuple of str
        The names of G's and of Ḡ's states, in their order.
    grid : str
        The grid's name.
    bus : int or str
        The generator's bus.
    controller : object or None
        The controller (an LTI or a retrofit controller; ``None``: the default design).
    shown : str or None
        The controller's file as the user gave it.
    """

    config: ModesConfig
    subsystem: Subsystem
    environment: Environment
    subsystem_names: tuple
    environment_names: tuple
    grid: str
    bus: object
    controller: object
    shown: str | None


@blas_pinned
def judge_modes(task: ModesTask) -> dict:
    """The small-signal tables of the task's split (module docstring of :mod:`retrofit_control.workflows.grid.modes`).

    Parameters
    ----------
    task : ModesTask
        G, Ḡ and their names, the controller and the options.

    Returns
    -------
    dict
        The results without ``timing`` (:func:`~retrofit_control.workflows.grid.modes.grid_modes`).
    """
    cfg, controller, shown = task.config, task.controller, task.shown
    n_modes, band_hz, order, alpha = cfg.n_modes, cfg.band_hz, cfg.order, cfg.alpha
    G, E = task.subsystem, task.environment
    sn, en = task.subsystem_names, task.environment_names
    loops = {"no control": loop_modes(G, E, subsystem_names=sn, environment_names=en, name="no control")}
    if controller is None:
        model = balanced_truncation(E, order).model
        Kh = design_hinf(G, model, alpha=alpha)
        loops["retrofit"] = loop_modes(G, E, retrofit_controller(G, Kh, model), subsystem_names=sn,
                                       environment_names=en, name="retrofit")  # fmt: skip
        loops["simple"] = loop_modes(G, E, simple_controller(G, Kh), subsystem_names=sn, environment_names=en,
                                     name="simple")  # fmt: skip
        design = {"model": f"balanced truncation of order {order}", "method": "hinf", "alpha": alpha,
                  "module_controller_states": Kh.lti.n_states}  # fmt: skip
    else:
        loops["controller"] = loop_modes(G, E, controller, subsystem_names=sn, environment_names=en, name="controller")
        design = {"model": f"the controller of {shown}" if shown else "given controller"}
    pre = np.array([m.eigenvalue for m in loops["no control"].modes])
    kept = {name: kept_eigenvalues(pre, np.array([m.eigenvalue for m in lm.modes]))
            for name, lm in loops.items() if name != "no control"}
    tables = {name: lm.table(n_modes, band_hz=band_hz, top=TOP_STATES) for name, lm in loops.items()}
    return {
        "grid": task.grid,
        "generator_bus": task.bus,
        "subsystem_name": G.name,
        "states": {"subsystem": G.n, "environment": E.n_states},
        "design": design,
        "band_hz": list(band_hz) if band_hz is not None else None,
        "loops": tables,
        "generator_share_no_control": [row["share"]["subsystem"] for row in tables["no control"]],
        "preexisting_kept": kept,
        "retrofit_control_version": __version__,
    }


__all__ = ["ModesTask", "judge_modes"]
