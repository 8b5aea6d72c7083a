"""A grid split at one generator, written as a case that ``retrofit design`` and ``retrofit check`` take.

:func:`grid_split` loads a grid (built-in name or CSV folder), solves its power flow and splits the
linearization at the machine of a bus (:func:`~retrofit_control.model.power.linearize.split_at_generator`).
:func:`export_case` writes ``subsystem.npz`` (arrays A, B, L, W, Gamma, S, C, eq. timesys, plus the state
names and bus as metadata and the signal names with units, ``labels_z = ["Δω13 [pu]"]`` and so on),
``environment.npz`` (A, B, C, D of Ḡ : w → v, eq. envsys), ``case.toml`` and, for an identified model,
``data.npz`` (w, v, dt, the known feedthrough, and the excitation u and d: the instruments of
``retrofit identify --method iv``), into one folder atomically.

Design defaults for the grid (z = Δω in per unit, d = ΔP_m in per unit): α = 0.05 — with the paper's
α = 0.2 the control cost dominates a z of order 1e-3 and the designs barely act — and the balanced
truncation of order 8.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from retrofit_control.envmodels.reduction import GROUNDED_MARGIN
from retrofit_control.errors import ConfigError
from retrofit_control.files.atomic import atomic_write_bytes, atomic_write_text, staged_directory
from retrofit_control.files.matrices import environment_arrays, npz_bytes, subsystem_arrays
from retrofit_control.files.model_kinds import IDENTIFIED_DC_CONSTRAINTS, IDENTIFIED_METHOD_KEYS
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid, load_grid
from retrofit_control.model.power.linearize import GridSplit, split_at_generator
from retrofit_control.synthesis.antiwindup import ANTI_WINDUP, RideThrough

#: Control weight α of the grid designs (see the module docstring).
GRID_ALPHA = 0.05
#: Default environment model of an exported case.
GRID_MODEL = "balanced_truncation"
GRID_ORDER = 8
#: ``--model`` choices of ``retrofit grid export``.
MODEL_CHOICES = ("none", "static", "balanced_truncation", "dc_matched", "grounded", "identified")
#: The ``--model`` choices that reduce the environment to ``--order`` states.
REDUCED_MODELS = ("balanced_truncation", "dc_matched", "grounded")
#: The identification experiment of ``--model identified``: record length, sample time, SNR, seed.
IDENT_DURATION, IDENT_DT, IDENT_SNR_DB = 200.0, 0.05, 40.0


def generator_index(grid: Grid, bus_number: int) -> int:
    """Machine index of the generator at bus ``bus_number``.

    Parameters
    ----------
    grid : Grid
        The grid.
    bus_number : int
        Bus number of the generator (e.g. 1..16 for IEEE 68-bus).

    Raises
    ------
    ConfigError
        No machine sits at that bus.
    """
    buses = [grid.generator_bus_number(k) for k in range(grid.n_generators)]
    if int(bus_number) not in buses:
        raise ConfigError(
            f"--generator {bus_number}: {grid.name} has no generator at bus {bus_number}; generators are at buses "
            f"{', '.join(map(str, buses))}"
        )
    return buses.index(int(bus_number))


def nominal_system(source: str | os.PathLike | Grid = "ieee68") -> PowerSystem:
    """The grid (a built-in name, a CSV folder or a :class:`Grid`) at its power-flow equilibrium.

    Parameters
    ----------
    source : str, path-like or Grid
        A built-in grid name (``"ieee68"``), a folder of grid CSV files, or a :class:`Grid`.

    Raises
    ------
    ConfigError
        ``source`` is a case read by ANDES: the caller takes that route
        (:mod:`~retrofit_control.workflows.grid.andes`), so a step that reaches here has no ANDES route yet.
    """
    from retrofit_control.model.power.andes_case import is_andes_case

    if is_andes_case(source):
        raise ConfigError(f"{source}: a case read by ANDES; this step runs on the package's own grid engine only "
                          "(ieee68 or a folder of grid CSV files). Use retrofit grid export on the ANDES case and "
                          "retrofit design/check on the exported case.toml")  # fmt: skip
    grid = source if isinstance(source, Grid) else load_grid(source)
    return operating_point(grid)


def grid_split(
    source: str | os.PathLike | Grid | PowerSystem,
    generator: int,
    *,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
) -> GridSplit:
    """The linearized grid split at the machine of bus ``generator`` (G: that machine, Ḡ: the rest).

    Parameters
    ----------
    source : str, path-like, Grid or PowerSystem
        ``"ieee68"``, a folder of grid CSV files, a grid or an operating point.
    generator : int
        Bus number of the machine (1–16 for the IEEE 68-bus system).
    y, z : sequence of str, optional
        States measured by y and weighted in z (default all seven and ``("omega",)``).

    Returns
    -------
    GridSplit
    """
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    return split_at_generator(ps, generator_index(ps.grid, generator), y=y, z=z)


@dataclass(frozen=True)
class ExportedCase:
    """What :func:`export_case` wrote.

    Attributes
    ----------
    folder : pathlib.Path
    files : tuple of str
        File names written.
    split : GridSplit
    model : str
        The ``--model`` asked for (``case.toml``'s ``[model] kind`` unless a choice was made).
    choice : dict or None
        ``choose=True``: the prediction-based choice (``choice.json``; its ``chosen`` and ``kind``).
    checks : dict or None
        A case read by ANDES: the split's checks (``closure``, ``input_u``, ``input_d``: relative errors) and the
        steps' ``seconds`` (:func:`~retrofit_control.workflows.grid.andes.andes_split`); ``None`` for a GUILDA grid.
    """

    folder: Path
    files: tuple
    split: GridSplit
    model: str
    choice: dict | None = None
    checks: dict | None = None


#: Models whose G⁺ is kept Hurwitz, so that the exported ``[actuator]`` asks for model-recovery anti-windup.
HURWITZ_MODELS = ("grounded", "static")


def _interface_lines(split: GridSplit) -> list[str]:
    """``[interface]``: v read through abs(V_k) and the bus angle (rotation-invariant, first-order identical)."""
    ps = split.system
    V0 = complex(ps.V0[int(ps.generators.bus[split.generator])])
    return ["", "[interface]                   # how the controller reads v on the grid (synthesis.antiwindup docs)",
            'v = "polar"                   # v = Δabs(V)·e^{jθ₀} + jV₀·Δθ: identical to first order, exact under rotation',
            f"v0 = [{V0.real!r}, {V0.imag!r}]  # (Re, Im) of V_k at the operating point"]  # fmt: skip


def _actuator_lines(model: str, limit: float, anti_windup: str | None, ride_through) -> list[str]:
    aw = anti_windup or ("model_recovery" if model in HURWITZ_MODELS else "none")
    lines = ["", "[actuator]                    # the exciter limit the controller runs behind",
             f"limit = {limit!r}", f'anti_windup = "{aw}"']  # fmt: skip
    if ride_through is not None:
        lines += [f"ride_through_voltage = {ride_through.voltage!r}  # u = 0 while abs(V_k) is below (p.u.) ...",
                  f"ride_through_hold = {ride_through.hold!r}     # ... and this many seconds after"]  # fmt: skip
    return lines


def _chosen_model_lines(choice: dict) -> list[str]:
    """``[model]`` of the prediction-based choice: the kind, method and order the chosen candidate implies."""
    label, why = choice["chosen"], " ".join(str(choice["reason"]).split())
    lines = [f"# the prediction-based choice (retrofit grid export --choose, choice.json): {label!r}",
             f"#   {why}"]  # fmt: skip
    if label == "none":
        lines += ["# THE PREDICTION ADVISES NO CONTROLLER; the static model D0 is written for reference only",
                  'kind = "static"']  # fmt: skip
    elif label == "static":
        lines.append('kind = "static"')
    elif choice["kind"] == "identified":
        lines += ['kind = "identified"', 'file = "data.npz"             # w, v recorded on the running grid',
                  f'method = "{choice["method"]}"', f"order = {choice['order']}"]  # fmt: skip
        if choice.get("dc_constraint"):
            lines.append(f'dc_constraint = "{choice["dc_constraint"]}"')
    else:
        lines += [f"# identified by method {choice['method']!r} at order {choice['order']} (no case key for it): "
                  "its A, B, C, D", 'kind = "file"', 'file = "model.npz"']  # fmt: skip
    return lines


def case_toml(header: Sequence[str], model: str, order: int, method: str, alpha: float, *,
              interface: Sequence[str] = (), actuator: Sequence[str] | None = None,
              choice: dict | None = None, grid: Sequence[str] = ()) -> str:  # fmt: skip
    """The ``case.toml`` of an exported grid case (IEEE 68-bus or a case read by ANDES): the header comment, the
    ``[subsystem]``, ``[environment]``, ``[model]`` and ``[module_controller]`` tables, then ``interface``,
    ``actuator`` and ``grid`` lines.

    Parameters
    ----------
    header : sequence of str
        The comment lines that describe the split (without the trailing blank line).
    model : str
        ``[model] kind`` (one of :data:`MODEL_CHOICES`).
    order : int
        ``[model] order`` of a reduced or identified model.
    method : str
        ``[module_controller] method`` (``"hinf"`` or ``"h2"``).
    alpha : float
        ``[module_controller] alpha``, the control weight α of eq. (Jalp).
    interface : sequence of str
        The ``[interface]`` lines (empty: none, e.g. ANDES's v is polar already).
    actuator : sequence of str, optional
        The ``[actuator]`` lines (``None``: no limit).
    choice : dict, optional
        ``model = "identified"`` with ``--choose``: the ``[model]`` the choice implies.
    grid : sequence of str
        The ``[grid]`` lines (:func:`grid_lines`; empty: none).

    Returns
    -------
    str
        The file's text.
    """
    lines = [
        *header,
        "",
        "[subsystem]",
        'file = "subsystem.npz"',
        "",
        "[environment]                 # the true environment, used to evaluate (and for the reduced models)",
        'file = "environment.npz"',
        "",
        "[model]",
        f'kind = "{model}"',
    ]
    if model in REDUCED_MODELS:
        lines.append(f"order = {order}")
    if model == "grounded":
        lines.append(f"margin = {GROUNDED_MARGIN:g}                 # G⁺'s spectral abscissa is −margin (rad/s)")
    if model == "identified" and choice is not None:
        lines[-1:] = _chosen_model_lines(choice)
    elif model == "identified":
        lines += ['file = "data.npz"             # w, v recorded on the running grid, excited through u and d',
                  f"order = {order}"]  # fmt: skip
    lines += ["", "[module_controller]", f'method = "{method}"', f"alpha = {alpha:g}"]
    return "\n".join(lines + list(interface) + list(actuator or []) + list(grid) + [""])


def grid_lines(source: str, generator: int | str, *, y: Sequence[str] | None = None, dyr: str | None = None) -> list[str]:
    """The ``[grid]`` table of an exported case (:mod:`retrofit_control.files.grid_table`): the grid it was split from.

    Parameters
    ----------
    source : str
        A built-in grid name, or the absolute path of the CSV folder or of the ANDES case file.
    generator : int or str
        The machine's bus number (an ANDES idx as ``"idx:NAME"``).
    y : sequence of str, optional
        The machine states y measures (GUILDA grids).
    dyr : str, optional
        The absolute path of the ``.dyr`` of a ``.raw`` ANDES case.

    Returns
    -------
    list of str
    """
    import json

    lines = ["", "[grid]                        # the grid this case was split from (retrofit design simulates its fault)",
             f"source = {json.dumps(str(source), ensure_ascii=False)}"]  # fmt: skip
    if dyr is not None:
        lines.append(f"dyr = {json.dumps(str(dyr), ensure_ascii=False)}")
    lines.append(f"generator = {json.dumps(generator)}                # bus number of the machine G is")
    if y is not None:
        lines.append(f"y = [{', '.join(json.dumps(s) for s in y)}]  # the machine states y measures")
    return lines


def _grid_source(source) -> str | None:
    """``[grid] source`` of a GUILDA ``source``: the built-in name or the CSV folder's absolute path (``None`` for a
    ``Grid`` or ``PowerSystem`` object, which names no file)."""
    from retrofit_control.model.power.grid import BUILTIN_GRIDS

    if isinstance(source, str) and source in BUILTIN_GRIDS:
        return source
    if isinstance(source, str | os.PathLike):
        return str(Path(source).expanduser().resolve())
    return None


def _case_toml(split: GridSplit, source_label: str, model: str, order: int, method: str, alpha: float,
               actuator: list[str] | None = None, choice: dict | None = None, source: str | None = None) -> str:  # fmt: skip
    """:func:`case_toml` of a GUILDA grid split (its header, ``[interface]`` and, with ``source``, ``[grid]``)."""
    if split.subsystem.dims.u != 1:  # pragma: no cover - a machine has one AVR input
        raise ConfigError("a grid subsystem has one input u")
    header = [
        f"# {source_label} split at the generator of bus {split.bus_number} (retrofit grid export).",
        f"# G: that machine with its AVR and PSS, states {', '.join(split.state_names)} (balanced realization;",
        "#    y, w, z read the physical states); v = (Re V, Im V) of its bus, w = (delta, E), u = u_avr,",
        f"#    d = ΔP_m, z = {', '.join(split.z_states)}, y = {', '.join(split.y_states)}.",
        f"# environment: the other {split.system.grid.n_generators - 1} machines and the network, "
        f"{split.environment.n_states} states.",
    ]
    grid = [] if source is None else grid_lines(source, split.bus_number, y=split.y_states)
    return case_toml(header, model, order, method, alpha, interface=_interface_lines(split), actuator=actuator,
                     choice=choice, grid=grid)


def export_case(
    source: str | os.PathLike | Grid | PowerSystem,
    generator: int,
    out: str | os.PathLike,
    *,
    model: str = GRID_MODEL,
    order: int = GRID_ORDER,
    method: str = "hinf",
    alpha: float = GRID_ALPHA,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    seed: int = 0,
    dyr: str | os.PathLike | None = None,
    limit: float | None = None,
    anti_windup: str | None = None,
    ride_through: RideThrough | None = None,
    choose: bool = False,
    n_draws: int | None = None,
) -> ExportedCase:
    """Write the case of the grid split at the generator of bus ``generator`` into ``out`` (module docstring).

    Every case gets ``[interface] v = "polar"`` with ``v0`` = V_k at the operating point: the
    rotation-invariant reading the grid simulations use (the linear case is the same either way).
    A grid named by a built-in name or a CSV folder also gets ``[grid]`` (:func:`grid_lines`: the name or the folder's
    absolute path, the bus, y), last, so that ``retrofit design`` can simulate the grid's fault.

    Parameters
    ----------
    source : str, path-like, Grid or PowerSystem
        The grid.
    generator : int
        Bus number of the machine.
    out : path-like
        Output folder (created; files of the same name replaced, all at once).
    model : str
        ``[model] kind``: one of :data:`MODEL_CHOICES`.
    order : int
        Order of the reduced model (balanced truncation, DC-matched, grounded) or of the identified model.
    method : str
        ``"hinf"`` or ``"h2"``.
    alpha : float
        Control weight α of eq. (Jalp).
    y, z : sequence of str, optional
        See :func:`grid_split`.
    seed : int
        Seed of the identification experiment (``model = "identified"``).
    dyr : path-like, optional
        The ``.dyr`` of a PSS/E ``.raw`` ``source``.  A ``.raw``, ``.xlsx`` or ``.json`` ``source`` is a case read
        by ANDES (:func:`~retrofit_control.workflows.grid.andes.export_andes_case`).
    limit : float, optional
        Write ``[actuator] limit`` (abs(u_avr) ≤ limit, per unit); ``None``: no ``[actuator]`` table.
    anti_windup : str, optional
        ``[actuator] anti_windup`` (default ``"model_recovery"`` for the models of :data:`HURWITZ_MODELS`,
        ``"none"`` otherwise).
    ride_through : RideThrough, optional
        ``[actuator] ride_through_voltage`` and ``ride_through_hold``.
    choose : bool
        ``model = "identified"`` only: run the prediction-based choice
        (:func:`~retrofit_control.workflows.identification_choice.identification_choice`, candidates at
        ``order``) on the recorded data and make the case use the chosen model (``[model]`` as the choice
        implies: ``"identified"`` with its method and order for era/n4sid, ``"file"`` with ``model.npz`` for
        iv/kernel, ``"static"`` for static and, with a comment that no controller is advised, for none); the
        choice is written to ``choice.json``.  False: identified at ``order``, no choice.
    n_draws : int, optional
        Posterior draws of the choice (default that of ``identification_choice``).

    Returns
    -------
    ExportedCase

    Raises
    ------
    ConfigError
        Unknown model or method, an order out of range, or no generator at that bus.
    """
    from retrofit_control.model.power.andes_case import is_andes_case

    if is_andes_case(source):
        from retrofit_control.workflows.grid.andes import export_andes_case

        return export_andes_case(source, generator, out, dyr=dyr, model=model, order=order, method=method, alpha=alpha,
                                 y=y, z=z, seed=seed, limit=limit, anti_windup=anti_windup, ride_through=ride_through)
    if model not in MODEL_CHOICES:
        raise ConfigError(f"--model {model!r} is unknown; use one of {', '.join(MODEL_CHOICES)}")
    if method not in ("hinf", "h2"):
        raise ConfigError(f"--method {method!r} is unknown; use hinf or h2")
    split = grid_split(source, generator, y=y, z=z)
    E = split.environment
    if model in (*REDUCED_MODELS, "identified") and not 1 <= order <= E.n_states:
        raise ConfigError(f"--order {order}: choose an order from 1 to {E.n_states} (the environment's states)")
    if not (np.isfinite(alpha) and alpha > 0):
        raise ConfigError(f"--alpha {alpha!r}: give a positive number")
    actuator = None
    if limit is not None:
        if not (np.isfinite(limit) and limit > 0):
            raise ConfigError(f"--limit {limit!r}: give abs(u) ≤ limit as a positive number (per unit, e.g. 0.1)")
        if anti_windup is not None and anti_windup not in ANTI_WINDUP:
            raise ConfigError(f"--anti-windup {anti_windup!r} is unknown; use one of {', '.join(ANTI_WINDUP)}")
        actuator = _actuator_lines(model, float(limit), anti_windup, ride_through)
    elif anti_windup is not None or ride_through is not None:
        raise ConfigError("--anti-windup and --ride-through need --limit (the actuator limit they act behind)")
    if choose and model != "identified":
        raise ConfigError(f"--choose chooses among identified models; use --model identified (got --model {model})")
    label = split.system.grid.name
    files = ["subsystem.npz", "environment.npz", "case.toml"]
    choice = None
    with staged_directory(out) as stage:
        ex = _write_case_arrays(stage, split, {"bus": np.array(split.bus_number)}, model, seed, files)
        if choose:  # model == "identified" (checked above), so ex is the recorded experiment
            choice, chosen_model = _choose(split, ex, order, method, alpha, seed, n_draws)
            if chosen_model is not None:
                atomic_write_bytes(stage / "model.npz", npz_bytes({"A": chosen_model.A, "B": chosen_model.B,
                                                                   "C": chosen_model.C, "D": chosen_model.D}))
                files.append("model.npz")
            atomic_write_text(stage / "choice.json", _json_text(choice))
            files.append("choice.json")
            if limit is not None:
                kind = "static" if choice["kind"] == "static" else "identified"
                actuator = _actuator_lines(kind, float(limit), anti_windup, ride_through)
        atomic_write_text(stage / "case.toml", _case_toml(split, label, model, order, method, alpha, actuator, choice,
                                                          _grid_source(source)))
    return ExportedCase(folder=Path(out), files=tuple(files), split=split, model=model, choice=choice)


def _write_case_arrays(stage: Path, split, meta: dict, model: str, seed: int, files: list[str]):
    """Write ``subsystem.npz`` and ``environment.npz`` of ``split`` (a GUILDA or ANDES split) into ``stage`` and,
    for ``model = "identified"``, record the identification experiment into ``data.npz`` (appended to ``files``).

    ``meta`` holds the metadata arrays written between ``state_names`` and ``scaling`` (``bus``, and for an ANDES
    split ``generator``).  Returns the experiment, or None when ``model`` is not ``"identified"``.
    """
    G, E = split.subsystem, split.environment
    sub = {**subsystem_arrays(G), "state_names": np.array(split.state_names, dtype=str), **meta,
           "scaling": split.scaling[: G.n]}  # fmt: skip
    atomic_write_bytes(stage / "subsystem.npz", npz_bytes(sub))
    atomic_write_bytes(stage / "environment.npz", npz_bytes(environment_arrays(E)))
    if model != "identified":
        return None
    from retrofit_control.envmodels.identification import generate_data

    ex = generate_data(split, IDENT_DURATION, IDENT_DT, excite=("u", "d"), snr_db=IDENT_SNR_DB, seed=seed)
    data = {"w": ex.w, "v": ex.v, "dt": np.array(ex.dt), "feedthrough": E.D, "u": ex.u, "d": ex.d}
    atomic_write_bytes(stage / "data.npz", npz_bytes(data))
    files.append("data.npz")
    return ex


def _json_text(doc: dict) -> str:
    import json

    from retrofit_control.envmodels.identification.report import jsonable

    return json.dumps(jsonable(doc), indent=1, ensure_ascii=False, allow_nan=False) + "\n"


def _choose(split: GridSplit, ex, order: int, method: str, alpha: float, seed: int, n_draws: int | None):
    """The choice on the exported record: (choice.json's dict with the case keys it implies, the model for
    ``model.npz`` or None)."""
    import warnings

    from retrofit_control.errors import IdentificationError
    from retrofit_control.workflows.identification_choice import N_DRAWS, identification_choice

    G, E = split.subsystem, split.environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation,
                                        orders=(int(order),), alpha=alpha, method=method, seed=seed,
                                        n_draws=int(n_draws or N_DRAWS))  # fmt: skip
        except IdentificationError as exc:  # no_control: the pre-existing network by the stand-in alone
            nc = getattr(exc, "no_control", None)
            return {"chosen": "none", "reason": f"nothing predicted ({exc}); no controller", "kind": "static",
                    "no_control": None if nc is None else {"level": nc.level, **nc.as_json()["stand_in"]}}, None
    doc = {**out["choice"], "posterior": out["posterior"], "notes": out["notes"], "settings": out["settings"]}
    label = doc["chosen"]
    if label in ("none", "static"):
        return {**doc, "kind": "static"}, None
    cand_method, cand_order = label.split(" ")[0], int(label.split(" ")[1])
    dcc = out["posterior"]["dc_constraint"]
    if cand_method in IDENTIFIED_METHOD_KEYS and dcc in (None, *IDENTIFIED_DC_CONSTRAINTS):  # the case redoes it
        return {**doc, "kind": "identified", "method": cand_method, "order": cand_order, "dc_constraint": dcc}, None
    # a method or a constraint (the null mode) that [model] kind = "identified" cannot redo: the model itself
    return {**doc, "kind": "file", "method": cand_method, "order": cand_order}, out["_candidates"][label]


__all__ = [
    "HURWITZ_MODELS",
    "GRID_ALPHA",
    "GRID_MODEL",
    "GRID_ORDER",
    "MODEL_CHOICES",
    "REDUCED_MODELS",
    "ExportedCase",
    "case_toml",
    "export_case",
    "generator_index",
    "grid_lines",
    "grid_split",
    "nominal_system",
]
