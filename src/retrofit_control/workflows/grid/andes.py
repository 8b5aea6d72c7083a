"""``retrofit grid export CASE.raw --dyr CASE.dyr`` (or ``CASE.xlsx`` / ``CASE.json``): a grid read by ANDES.

The same files as for the IEEE 68-bus grid (:mod:`~retrofit_control.workflows.grid.export`): ``subsystem.npz``
(A, B, L, W, Gamma, S, C; ``state_names``, ``bus``, ``scaling``, ``labels_<group>``), ``environment.npz`` (A,
B, C, D of Ḡ : w → v) and ``case.toml``, from :func:`~retrofit_control.model.power.andes_case.split_andes_generator`.
Before anything is written the split is checked, and refused when a check fails:

* the closure identity: G closed with Ḡ gives back the grid's state matrix (relative 1e-9);
* B: the u column against a nonlinear finite difference of ANDES's equations (relative 1e-6; measured 1e-13
  and below);
* the pre-existing grid (Definition 2.1) with the package's three-valued verdict
  (:func:`~retrofit_control.model.interconnect.check_admissible`): an unstable or undecided grid is
  refused with :class:`~retrofit_control.errors.InadmissibleEnvironmentError` naming its modes
  (:func:`~retrofit_control.model.power.andes_split.refuse_unstable`).  The verdict is of the split's own
  pre-existing loop (G closed with Ḡ, as every later verdict reads it): a split at another machine is another
  realization, equal to the grid's state matrix only within the closure identity's rounding, so it is judged again;
  the same split made again (``grid export`` after a check) finds its verdict in
  :func:`~retrofit_control.linalg.verdicts.network_verdict`'s memo (keyed on the loop's matrices).

The design defaults are the grid's (α = 0.05, balanced truncation of order 8, H∞).  v is the terminal bus
voltage in polar coordinates already, so no ``[interface]`` table is written.
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from retrofit_control.errors import ConfigError, DataError
from retrofit_control.files.atomic import atomic_write_text, staged_directory
from retrofit_control.model.power.andes_case import (
    MATPOWER_HINT,
    AndesCase,
    AndesGrid,
    AndesSplit,
    closure_error,
    input_check,
    is_andes_case,
    load_andes_grid,
    refuse_unstable,
    split_andes_generator,
)
from retrofit_control.synthesis.antiwindup import ANTI_WINDUP
from retrofit_control.workflows.grid.export import (
    GRID_ALPHA,
    GRID_MODEL,
    GRID_ORDER,
    MODEL_CHOICES,
    REDUCED_MODELS,
    ExportedCase,
    _actuator_lines,
    _write_case_arrays,
    case_toml,
    grid_lines,
)

#: Largest relative closure error accepted (G with Ḡ against the grid's state matrix).
CLOSURE_TOL = 1e-9
#: Largest relative error of B against the nonlinear finite difference.
INPUT_TOL = 1e-6


def grid_source(source: object, dyr: str | os.PathLike | None = None) -> object:
    """``GRID`` (with ``--dyr``) of a ``retrofit grid`` verb as the grid workflows take it.

    A ``.raw``, ``.xlsx`` or ``.json`` file becomes an :class:`~retrofit_control.model.power.andes_case.AndesCase`
    (read by ANDES); an ``AndesCase`` or a loaded ``AndesGrid`` is returned as it is; anything else (``ieee68``, a
    folder of grid CSV files, a ``PowerSystem``) is a GUILDA grid and is returned unchanged.

    Parameters
    ----------
    source : object
        The grid.
    dyr : path-like, optional
        The ``.dyr`` of a PSS/E ``.raw`` ``source``.

    Returns
    -------
    object
        An ``AndesCase``/``AndesGrid``, or ``source``.

    Raises
    ------
    ConfigError
        ``dyr`` is given with a grid that is not read by ANDES.
    """
    if isinstance(source, AndesCase | AndesGrid):
        if dyr is not None and isinstance(source, AndesCase) and source.dyr is None:
            return AndesCase(source.path, dyr)
        return source
    if is_andes_case(source):
        return AndesCase(source, dyr)
    if isinstance(source, str | os.PathLike) and Path(source).suffix.lower() == ".m":
        raise ConfigError(f"{source}: {MATPOWER_HINT}")
    if dyr is not None:
        raise ConfigError(f"--dyr {dyr}: only a PSS/E case read by ANDES (CASE.raw) has dynamic data in a .dyr file; "
                          f"{source} is a GUILDA grid (ieee68 or a folder of grid CSV files): drop --dyr")  # fmt: skip
    return source


def andes_split(
    source: str | os.PathLike | AndesCase | AndesGrid,
    generator: object,
    *,
    dyr: str | os.PathLike | None = None,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    check: bool = True,
) -> tuple[AndesSplit, dict]:
    """Load an ANDES case (or take a loaded one), split it at a machine and check the split (module docstring).

    Parameters
    ----------
    source : path-like, AndesCase or AndesGrid
        ``CASE.raw`` (with ``dyr``), ``CASE.xlsx`` or ``CASE.json`` (or an ``AndesCase`` naming them), or a grid
        from :func:`~retrofit_control.model.power.andes_case.load_andes_grid`.
    generator : int or str
        Bus number of the machine, or its ANDES idx (``idx:NAME`` forces the idx).
    dyr : path-like, optional
        The ``.dyr`` file of a ``.raw`` case.
    y, z : sequence of str, optional
        G's states measured by y and weighted in z (ANDES names; default all states and the machine's ω).
    check : bool
        Check the closure identity, B and the pre-existing stability (refusing a failure; the verdict of a grid
        already proven stable by a split at another machine is reused, module docstring).

    Returns
    -------
    (AndesSplit, dict)
        The split and the checks: ``closure``, ``input_u``, ``input_d`` (relative errors), ``seconds`` per step
        (``load``, ``split``, ``checks``, ``verdict``).

    Raises
    ------
    DataError
        The closure identity or B fails its tolerance.
    InadmissibleEnvironmentError
        The pre-existing grid is not proven stable.
    """
    t0 = time.perf_counter()
    grid = source if isinstance(source, AndesGrid) else load_andes_grid(source, dyr)
    t1 = time.perf_counter()
    split = split_andes_generator(grid, generator, y=y, z=z)
    t2 = time.perf_counter()
    info: dict = {"seconds": {"load": t1 - t0, "split": t2 - t1}}
    if not check:
        return split, info
    info["closure"] = closure_error(split)
    info["input_u"] = input_check(split, "u")
    info["input_d"] = input_check(split, "d") if split.inputs["d"] is not None else None
    t3 = time.perf_counter()
    info["seconds"]["checks"] = t3 - t2
    who = f"{grid.name} at {split.machine.model} {split.machine.idx} (bus {split.bus_number})"
    if not info["closure"] <= CLOSURE_TOL:
        raise DataError(f"{who}: G closed with Ḡ differs from the grid's state matrix by {info['closure']:.2e} "
                        f"(relative; tolerance {CLOSURE_TOL:g}); the split is wrong, please report the case")  # fmt: skip
    if not info["input_u"] <= INPUT_TOL:
        raise DataError(f"{who}: B differs from the finite difference of ANDES's equations by {info['input_u']:.2e} "
                        f"(relative; tolerance {INPUT_TOL:g}); the operating point may sit on a limit")  # fmt: skip
    refuse_unstable(split)  # the same split again: network_verdict's memo (module docstring)
    info["seconds"]["verdict"] = time.perf_counter() - t3
    return split, info


def _andes_grid_lines(source, dyr, generator, split: AndesSplit) -> list[str]:
    """``[grid]`` of an ANDES export: the case file's and the ``.dyr``'s absolute paths and the machine (its bus
    number, or the ``idx:NAME`` the user gave)."""
    if isinstance(source, AndesGrid):
        path, extra = source.files[0], (source.files[1] if len(source.files) > 1 else None)
    elif isinstance(source, AndesCase):
        path, extra = source.path, source.dyr
    else:
        path, extra = Path(source), None
    dyr = dyr if dyr is not None else extra
    gen = generator if isinstance(generator, str) and generator.startswith("idx:") else split.bus_number
    try:
        gen = int(gen)
    except (TypeError, ValueError):
        gen = str(gen)
    return grid_lines(str(Path(path).expanduser().resolve()), gen,
                      dyr=None if dyr is None else str(Path(dyr).expanduser().resolve()))  # fmt: skip


def _case_toml(split: AndesSplit, info: dict, model: str, order: int, method: str, alpha: float,
               actuator: list[str] | None, grid_table: list[str] = ()) -> str:  # fmt: skip
    """:func:`~retrofit_control.workflows.grid.export.case_toml` of an ANDES split (its header, ``[grid]``; no
    ``[interface]``)."""
    G, grid, m = split.subsystem, split.grid, split.machine
    u, d = split.inputs["u"], split.inputs["d"]
    header = [
        f"# {grid.name} (read by ANDES) split at {m.model} {m.idx}, bus {m.bus} (retrofit grid export).",
        f"# G: the machine with {', '.join(f'{a} {b}' for a, b in m.devices[1:]) or 'no controls'}, {G.n} states "
        "(balanced realization; y, w, z read the physical states);",
        f"#    v = {', '.join(G.labels['v'])}; w = {', '.join(G.labels['w'])};",
        f"#    u = {u[0]} {u[1]} {u[2]}, d = {'none' if d is None else f'{d[0]} {d[1]} {d[2]}'}, "
        f"z = {', '.join(split.z_states)}.",
        f"# environment: the rest of the grid, {split.environment.n_states} states.",
        f"# checks: closure {info.get('closure', float('nan')):.1e}, B {info.get('input_u', float('nan')):.1e} "
        "(relative); pre-existing grid proven stable.",
    ]
    return case_toml(header, model, order, method, alpha, actuator=actuator, grid=grid_table)


def export_andes_case(
    source: str | os.PathLike | AndesCase | AndesGrid,
    generator: object,
    out: str | os.PathLike,
    *,
    dyr: str | os.PathLike | None = None,
    model: str = GRID_MODEL,
    order: int = GRID_ORDER,
    method: str = "hinf",
    alpha: float = GRID_ALPHA,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    seed: int = 0,
    limit: float | None = None,
    anti_windup: str | None = None,
    ride_through=None,
) -> ExportedCase:
    """Write the case of an ANDES grid split at one machine into ``out`` (module docstring).

    Parameters
    ----------
    source : path-like or AndesGrid
        The ANDES case (see :func:`andes_split`).
    generator : int or str
        Bus number or ANDES idx of the machine.
    out : path-like
        Output folder (created; files of the same name replaced, all at once).
    dyr : path-like, optional
        The ``.dyr`` of a ``.raw`` case.
    model : str
        ``[model] kind``: one of :data:`~retrofit_control.workflows.grid.export.MODEL_CHOICES`.
    order : int
        Order of the reduced or identified model.
    method : str
        ``"hinf"`` or ``"h2"``.
    alpha : float
        Control weight α of eq. (Jalp).
    y, z : sequence of str, optional
        See :func:`andes_split`.
    seed : int
        Seed of the identification experiment (``model = "identified"``).
    limit : float, optional
        ``[actuator] limit`` (abs(u) ≤ limit, per unit).
    anti_windup : str, optional
        ``[actuator] anti_windup``.
    ride_through : RideThrough, optional
        ``[actuator]`` ride-through.

    Returns
    -------
    ExportedCase
        ``split`` is the :class:`~retrofit_control.model.power.andes_split.AndesSplit`, ``checks`` the split's
        checks and the steps' timings (also in :data:`LAST_CHECKS` until the next export, for older callers).

    Raises
    ------
    ConfigError
        Unknown model or method, an order out of range, no such machine.
    InadmissibleEnvironmentError
        The pre-existing grid is not proven stable.
    """
    if model not in MODEL_CHOICES:
        raise ConfigError(f"--model {model!r} is unknown; use one of {', '.join(MODEL_CHOICES)}")
    if method not in ("hinf", "h2"):
        raise ConfigError(f"--method {method!r} is unknown; use hinf or h2")
    if not (np.isfinite(alpha) and alpha > 0):
        raise ConfigError(f"--alpha {alpha!r}: give a positive number")
    if (anti_windup is not None or ride_through is not None) and limit is None:
        raise ConfigError("--anti-windup and --ride-through need --limit (the actuator limit they act behind)")
    if anti_windup is not None and anti_windup not in ANTI_WINDUP:
        raise ConfigError(f"--anti-windup {anti_windup!r} is unknown; use one of {', '.join(ANTI_WINDUP)}")
    split, info = andes_split(source, generator, dyr=dyr, y=y, z=z)
    E = split.environment
    if model in (*REDUCED_MODELS, "identified") and not 1 <= order <= E.n_states:
        raise ConfigError(f"--order {order}: choose an order from 1 to {E.n_states} (the environment's states)")
    actuator = None
    if limit is not None:
        if not (np.isfinite(limit) and limit > 0):
            raise ConfigError(f"--limit {limit!r}: give abs(u) ≤ limit as a positive number (per unit, e.g. 0.1)")
        actuator = _actuator_lines(model, float(limit), anti_windup, ride_through)
    t0 = time.perf_counter()
    meta = {"bus": np.array(str(split.bus_number)), "generator": np.array(f"{split.machine.model} {split.machine.idx}")}
    files = ["subsystem.npz", "environment.npz", "case.toml"]
    with staged_directory(out) as stage:
        _write_case_arrays(stage, split, meta, model, seed, files)
        table = _andes_grid_lines(source, dyr, generator, split)
        atomic_write_text(stage / "case.toml", _case_toml(split, info, model, order, method, alpha, actuator, table))
    info["seconds"]["write"] = time.perf_counter() - t0
    LAST_CHECKS.clear()
    LAST_CHECKS.update(info)
    return ExportedCase(folder=Path(out), files=tuple(files), split=split, model=model, checks=dict(info))


#: The checks and step timings of the last :func:`export_andes_case` (``closure``, ``input_u``, ``input_d``,
#: ``seconds``); :attr:`~retrofit_control.workflows.grid.export.ExportedCase.checks` carries the same per export.
LAST_CHECKS: dict = {}


__all__ = ["CLOSURE_TOL", "INPUT_TOL", "LAST_CHECKS", "andes_split", "export_andes_case", "grid_source"]
