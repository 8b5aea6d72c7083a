"""The small-signal report of a grid split at one generator: modes of the grid without control, with the retrofit
controller and with the simple controller; participation factors and the generator's share (``retrofit grid modes``).

:func:`grid_modes` splits the grid at the generator of a bus (:func:`~retrofit_control.workflows.grid.export.grid_split`;
a case read by ANDES, ``.raw`` + ``.dyr``, ``.xlsx`` or ``.json``, by
:func:`~retrofit_control.workflows.grid.andes.andes_split`, which checks the closure identity and B and refuses a
pre-existing grid that is not proven stable), designs the default grid case (H∞ on G⁺ with the balanced truncation of
order 8 of Ḡ, α = :data:`~retrofit_control.workflows.grid.export.GRID_ALPHA`, as ``retrofit grid export`` writes it)
unless a controller is given, and tabulates the least damped oscillatory modes of each loop
(:func:`retrofit_control.analysis.small_signal.loop_modes`): frequency, damping ratio, the states that participate
most, and the share of the generator's states, of the rest of the grid and of the controller.

What the table shows is Theorem 3.2's cascade: the retrofit loop's spectrum is the pre-existing grid's together with
the upstream block's (G⁺ closed with K̂); :func:`grid_modes` measures both (``preexisting_kept``: the largest
relative distance of a pre-existing eigenvalue to the retrofit loop's). A retrofit controller therefore does not
move the grid's inter-area modes; it shapes the response d → z through the upstream block. The simple controller
(same K̂, no rectifier, eq. worec) does move them.

The study's shape (:class:`~retrofit_control.workflows.study.Study`): :mod:`.config` (:class:`ModesConfig`,
:func:`check_band`), :mod:`.tasks` (the split and the controller read; one task), :mod:`.judge` (the loops' modes:
:func:`judge_modes`), :mod:`.results`.
"""

from __future__ import annotations

from retrofit_control.workflows.grid.export import GRID_ALPHA, GRID_ORDER
from retrofit_control.workflows.grid.modes import results, tasks
from retrofit_control.workflows.grid.modes.config import N_MODES, TOP_STATES, ModesConfig, check_band
from retrofit_control.workflows.grid.modes.judge import ModesTask, judge_modes
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Study, run_study

#: ``retrofit grid modes`` as a study.
STUDY = Study("grid modes", ModesConfig, tasks.tasks, judge_modes, results.results, "grid_modes_report.write_modes")


def grid_modes(
    source: object = "ieee68",
    generator: int | str = 13,
    *,
    controller=None,
    n_modes: int = N_MODES,
    band_hz: tuple[float, float] | None = None,
    order: int = GRID_ORDER,
    alpha: float = GRID_ALPHA,
    runner: StudyRunner | None = None,
) -> dict:
    """The small-signal tables of the grid split at the generator of bus ``generator`` (module docstring).

    Parameters
    ----------
    source : str, path-like, PowerSystem, AndesCase or AndesGrid
        ``"ieee68"``, a folder of grid CSV files, or a case read by ANDES (``CASE.xlsx``, ``CASE.json``, an
        :class:`~retrofit_control.model.power.andes_reduction.AndesCase` naming ``CASE.raw`` and its ``.dyr``, or
        the loaded grid).
    generator : int or str
        Bus number of the generator (of an ANDES case: or the machine's idx, ``idx:NAME``).
    controller : RetrofitController, LTI, path-like or None
        The controller to judge (inputs (y, w, v) of the split's G, u = +K(y, w, v)), or its file (``controller.npz``
        of ``retrofit design``); default: the retrofit and simple controllers of the default grid design.
    n_modes : int
        Least damped oscillatory modes listed per loop.
    band_hz : (float, float), optional
        Only modes in this frequency band (Hz), e.g. the inter-area band (0.1, 1.0).
    order : int
        Order of the balanced truncation of the default design.
    alpha : float
        α of the default design.
    runner : StudyRunner, optional
        Where the task runs (default: in this process).

    Returns
    -------
    dict
        ``grid``, ``generator_bus``, ``loops`` (name → rows of
        :meth:`~retrofit_control.analysis.small_signal.LoopModes.table`),
        ``generator_share_no_control`` (the generator's share in each least damped mode of the grid),
        ``preexisting_kept`` (cascade check, see the module docstring), ``timing``.

    Raises
    ------
    ConfigError
        ``n_modes`` is not a positive integer, or no machine sits at that bus.
    DataError, InadmissibleEnvironmentError
        An ANDES case's split fails its checks, or its pre-existing grid is not proven stable.
    """
    config = ModesConfig(source, generator, controller=controller, n_modes=n_modes, band_hz=band_hz, order=order,
                         alpha=alpha)  # fmt: skip
    return run_study(STUDY, config, runner=runner)


__all__ = ["N_MODES", "STUDY", "TOP_STATES", "ModesConfig", "ModesTask", "check_band", "grid_modes", "judge_modes"]
