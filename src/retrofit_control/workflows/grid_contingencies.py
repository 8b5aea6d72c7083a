"""N−1 contingencies as the environments of a retrofitted generator.

Every single-branch outage, and a load step, changes the environment Ḡ of generator k.  For each one the
post-contingency operating point is solved with generator k's operating point held (its bus keeps its
voltage phasor and injection; a shunt compensator at its strongest neighbour supplies the reactive power
that takes, :func:`~retrofit_control.model.power.network.power_flow` with ``hold``), so that G, linearized
there, is exactly the nominal G and only Ḡ changes: the setting of Definition 2.1.  A contingency is

* inadmissible, and not judged, when it islands the grid, has no power flow, or leaves the pre-existing
  grid (G closed with the new Ḡ, no control) unstable;
* otherwise admissible: the loops with the retrofit controller, with the simple controller of the same
  K̂ (eq. worec) and without control are judged (stability up to marginal modes hidden from z, ‖T_zd‖∞).

By Theorem 3.3 the retrofit loop is stable on every admissible contingency.

**The standard N−1** is reported beside it (``ContingencyRow.standard``): the power flow re-solved as engineers
solve it (no held operating point, no compensator), G re-linearized at the new operating point of generator k,
and the same controllers evaluated on that loop as it really is (the angle reference, arbitrary, placed where
generator k's bus voltage keeps its nominal angle).  G changes there (``g_change``: the largest
relative change of its matrices), so Definition 2.1 and Theorem 3.3 do not apply: the standard variant is a
check, not a guarantee.  The compensation the held variant needs (``compensation``, p.u. of reactive power) says
how far the two are apart.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import networkx as nx
import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.errors import ConfigError, InputFileError, NumericalError
from retrofit_control.files.matrices import read_controller
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import GridSplit, split_at_generator
from retrofit_control.model.power.network import power_flow
from retrofit_control.model.systems import Environment
from retrofit_control.workflows.grid_export import generator_index, nominal_system
from retrofit_control.workflows.parallel import StudyRunner, run_tasks

#: Relative size of the load step (at the bus with the largest load).
DEFAULT_LOAD_STEP = 0.1


@dataclass(frozen=True)
class Verdict:
    """One closed loop of a contingency: ``stable`` and ‖T_zd‖∞ (``inf`` when unstable), largest visible Re λ.

    Attributes
    ----------
    stable : bool
        Whether the closed loop is stable.
    hinf : float
        ‖T_zd‖∞ of the loop (``inf`` when unstable).
    max_real : float
        Largest real part of the loop's visible eigenvalues.
    status : str
        The three-valued verdict: ``"stable"`` (proven), ``"unstable"`` (proven) or ``"undecided"``.
    """

    stable: bool
    hinf: float
    max_real: float
    status: str = ""


@dataclass(frozen=True)
class StandardN1:
    """The standard N−1 of one contingency: re-solved power flow, G re-linearized, the loops as they are.

    Attributes
    ----------
    solved : bool
        The power flow converged (and the grid is not islanded).
    reason : str
        Why there is no result ("" when there is).
    preexisting : str
        Three-valued verdict of the re-linearized grid without control (``"stable"``, ``"unstable"``,
        ``"undecided"``; ``""`` when not solved).
    retrofit, simple, none : Verdict or None
        The loops with the re-linearized G and Ḡ (a check, not Theorem 3.3's guarantee).
    g_change : float
        Largest relative change of G's matrices A, B, L, W against the nominal G.
    """

    solved: bool
    reason: str = ""
    preexisting: str = ""
    retrofit: Verdict | None = None
    simple: Verdict | None = None
    none: Verdict | None = None
    g_change: float = 0.0


@dataclass(frozen=True)
class ContingencyRow:
    """One environment of the sweep.

    Attributes
    ----------
    name : str
        ``"nominal"``, ``"outage 17-36"`` or ``"load 17 +10%"``.
    kind : str
        ``"nominal"``, ``"outage"`` or ``"load step"``.
    admissible : bool
    reason : str
        Why it is inadmissible ("" when admissible).
    retrofit, simple, none : Verdict or None
        The loops (``None`` when inadmissible, or no simple controller was given).
    compensation : float
        Reactive power (p.u.) of the compensator that holds the generator's operating point.
    g_deviation : float
        Largest entry of abs(G − G_nominal) (0 up to rounding: G does not change).
    standard : StandardN1 or None
        The standard N−1 of the same contingency (module docstring).
    """

    name: str
    kind: str
    admissible: bool
    reason: str = ""
    retrofit: Verdict | None = None
    simple: Verdict | None = None
    none: Verdict | None = None
    compensation: float = 0.0
    g_deviation: float = 0.0
    standard: StandardN1 | None = None

    def as_json(self) -> dict:
        """JSON-safe row (non-finite numbers become ``None``)."""
        d = asdict(self)

        def safe(v):
            return {kk: (finite_or_none(x) if isinstance(x, float) else x) for kk, x in v.items()}

        for k in ("retrofit", "simple", "none"):
            if d[k] is not None:
                d[k] = safe(d[k])
        if d["standard"] is not None:
            for k in ("retrofit", "simple", "none"):
                if d["standard"][k] is not None:
                    d["standard"][k] = safe(d["standard"][k])
            d["standard"]["g_change"] = finite_or_none(self.standard.g_change)
        d["compensation"] = finite_or_none(self.compensation)
        d["g_deviation"] = finite_or_none(self.g_deviation)
        return d


@dataclass(frozen=True)
class ContingencySweep:
    """The rows of :func:`contingency_sweep`, with the generator and the controllers' files.

    Attributes
    ----------
    generator_bus : int
        Bus number of the retrofitted generator.
    rows : list of ContingencyRow
        The nominal environment, the outages in branch order, then the load step.
    controller : str
        File of the retrofit controller (as displayed).
    simple_controller : str or None
        File of the simple controller (``None`` when none was judged).
    info : dict
        Settings of the sweep (load step, how the operating point is held).
    """

    generator_bus: int
    rows: list
    controller: str
    simple_controller: str | None
    info: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """Counts: cases, admissible, inadmissible, stable loops per controller, worst norms."""
        adm = [r for r in self.rows if r.admissible]

        def count(key):
            return sum(1 for r in adm if getattr(r, key) is not None and getattr(r, key).stable)

        def worst(key):
            vals = [getattr(r, key).hinf for r in adm if getattr(r, key) is not None and getattr(r, key).stable]
            return finite_or_none(max(vals)) if vals else None

        return {
            "generator_bus": self.generator_bus,
            "cases": len(self.rows),
            "admissible": len(adm),
            "inadmissible": len(self.rows) - len(adm),
            "retrofit_stable": count("retrofit"),
            "simple_stable": count("simple") if self.simple_controller else None,
            "simple_failures": (len(adm) - count("simple")) if self.simple_controller else None,
            "none_stable": count("none"),
            "worst_retrofit_hinf": worst("retrofit"),
            "worst_simple_hinf": worst("simple"),
            "worst_none_hinf": worst("none"),
            "max_g_deviation": finite_or_none(max((r.g_deviation for r in adm), default=0.0)),
            "standard": self.standard_summary(),
        }

    def standard_summary(self) -> dict:
        """Counts of the standard N−1 (re-solved power flow, G re-linearized): a check, not a guarantee."""
        solved = [r.standard for r in self.rows if r.standard is not None and r.standard.solved]
        pre = [s for s in solved if s.preexisting == "stable"]

        def by_status(key):
            out = {"stable": 0, "unstable": 0, "undecided": 0}
            for s in pre:
                v = getattr(s, key)
                if v is not None:
                    out[v.status or ("stable" if v.stable else "unstable")] += 1
            return out

        vals = [s.retrofit.hinf for s in pre if s.retrofit is not None and s.retrofit.stable]
        return {"solved": len(solved), "preexisting_stable": len(pre), "retrofit": by_status("retrofit"),
                "simple": by_status("simple") if self.simple_controller else None, "none": by_status("none"),
                "worst_retrofit_hinf": finite_or_none(max(vals)) if vals else None,
                "max_g_change": finite_or_none(max((s.g_change for s in solved), default=0.0)),
                "max_compensation": finite_or_none(max((abs(r.compensation) for r in self.rows), default=0.0))}

    def as_json(self) -> dict:
        """Summary and rows (JSON-safe)."""
        return {"summary": self.summary(), "controller": self.controller, "simple_controller": self.simple_controller,
                "info": self.info, "rows": [r.as_json() for r in self.rows]}  # fmt: skip


def _load_lti(path: Path, G, what: str) -> LTI:
    """A controller file through the one reader of controller files (``feedback_sign`` honoured)."""
    return read_controller(path, G, source=f"{what} {display_path(path)}")


def islanded(grid: Grid) -> list[int]:
    """Bus numbers outside the largest island (empty when the grid is connected).

    Parameters
    ----------
    grid : Grid
        The grid (e.g. after an outage).
    """
    g = nx.Graph()
    g.add_nodes_from(range(grid.n_buses))
    g.add_edges_from(zip(grid.branch_from.tolist(), grid.branch_to.tolist()))
    main = max(nx.connected_components(g), key=len)
    return [int(grid.bus_numbers[i]) for i in range(grid.n_buses) if i not in main]


@dataclass(frozen=True)
class _Task:
    name: str
    kind: str
    grid: Grid
    nominal: PowerSystem
    generator: int
    scale: np.ndarray
    G_ref: object
    controllers: tuple


def _verdict(G, E, K) -> Verdict:
    v = evaluate_loop(G, E, K)
    return Verdict(bool(v.stable), float(v.hinf), float(v.max_real), v.status)


def _relative_change(G, G_ref) -> float:
    num = max(float(np.max(np.abs(getattr(G, k) - getattr(G_ref, k)), initial=0.0)) for k in ("A", "B", "L", "W"))
    den = max(float(np.max(np.abs(getattr(G_ref, k)), initial=0.0)) for k in ("A", "B", "L", "W"))
    return num / den if den > 0 else num


def standard_n1(task: _Task, *, angle_reference: str = "generator") -> StandardN1:
    """The standard N−1 of a task: the power flow re-solved (nothing held), G re-linearized, the loops judged.

    Parameters
    ----------
    task : object
        One item of :func:`contingency_tasks`.
    angle_reference : {"generator", "slack"}
        Where the (arbitrary) angle reference of the re-solved power flow is put: generator k's bus keeps its
        nominal voltage angle (default: the frame the controller measures v in), or the slack bus's angle is 0
        as the power flow returns it (v = (Re V, Im V) is then measured in a frame turned by the change of k's
        angle: for comparison only).

    Returns
    -------
    StandardN1
        A check of the loops as they are after the contingency (G changes: not Theorem 3.3's setting).
    """
    if islanded(task.grid):
        return StandardN1(False, "islanded")
    try:
        flow = power_flow(task.grid)
    except NumericalError:
        return StandardN1(False, "no power flow solution")
    # the angle reference is arbitrary (the grid's equations are invariant under a common rotation): put it where
    # generator k's bus voltage has its nominal angle, so that G changes only by what the contingency changes there
    if angle_reference not in ("generator", "slack"):
        raise ConfigError(f"angle_reference {angle_reference!r} is unknown; use 'generator' or 'slack'")
    bus = int(task.nominal.grid.generators.bus[task.generator])
    turn = 1.0
    if angle_reference == "generator":
        turn = np.exp(1j * (np.angle(task.nominal.flow.V[bus]) - np.angle(flow.V[bus])))
    try:
        ps = operating_point(task.grid, replace(flow, V=flow.V * turn))
    except NumericalError:
        return StandardN1(False, "no operating point at the re-solved power flow")
    split = split_at_generator(ps, task.generator, scale=task.scale)
    G, E = split.subsystem, split.environment
    change = _relative_change(G, task.G_ref)
    pre = check_admissible(G, E, raise_error=False)
    status = pre.verdict.status if pre.verdict is not None else ("stable" if pre.admissible else "unstable")
    if status != "stable":
        return StandardN1(True, f"pre-existing grid {status} (max Re λ = {pre.max_real:.3g})", status, g_change=change)
    K, S = task.controllers
    return StandardN1(True, "", status, _verdict(G, E, K), _verdict(G, E, S) if S is not None else None,
                      _verdict(G, E, None), change)


def contingency_environment(task: _Task) -> tuple[ContingencyRow, Environment | None]:
    """The post-contingency environment Ḡ of a task (generator's operating point held), or why there is none.

    Parameters
    ----------
    task : object
        One item of :func:`contingency_tasks` (the nominal G is its ``G_ref``).

    Returns
    -------
    (ContingencyRow, Environment or None)
        The row without loop verdicts (inadmissible, with its reason, when the environment is ``None``:
        islanded, no power flow, or a pre-existing grid that is not stable, Definition 2.1) and Ḡ for the
        nominal G (``task.G_ref``) when admissible.
    """
    cut = islanded(task.grid)
    if cut:
        shown = ", ".join(map(str, cut[:6])) + (" …" if len(cut) > 6 else "")
        return ContingencyRow(task.name, task.kind, False, f"islands bus(es) {shown}"), None
    try:
        ps = operating_point(task.grid, hold_generator=task.generator, reference=task.nominal)
    except NumericalError:
        return ContingencyRow(task.name, task.kind, False, "no power flow solution"), None
    split = split_at_generator(ps, task.generator, scale=task.scale)
    G, E = task.G_ref, split.environment
    dev = max(float(np.max(np.abs(getattr(split.subsystem, k) - getattr(G, k)))) for k in ("A", "B", "L", "W"))
    comp = float(ps.flow.compensation_power.imag)
    adm = check_admissible(G, E, raise_error=False)
    if not adm.admissible:
        return ContingencyRow(task.name, task.kind, False, f"pre-existing grid unstable (max Re λ = {adm.max_real:.3g})",
                              compensation=comp, g_deviation=dev), None  # fmt: skip
    return ContingencyRow(task.name, task.kind, True, compensation=comp, g_deviation=dev), E


def _judge(task: _Task) -> ContingencyRow:
    row, E = contingency_environment(task)
    row = replace(row, standard=standard_n1(task))
    if E is None:
        return row
    G, (K, S) = task.G_ref, task.controllers
    return replace(row, retrofit=_verdict(G, E, K), simple=_verdict(G, E, S) if S is not None else None,
                   none=_verdict(G, E, None))


def largest_load_bus(grid: Grid) -> int:
    """Index of the bus with the largest P_load (the bus of the load step).

    Parameters
    ----------
    grid : Grid
        The grid.
    """
    return int(np.argmax(np.where(grid.load, grid.p_load, -np.inf)))


def contingency_tasks(split: GridSplit, controllers: tuple, *, load_step: float = DEFAULT_LOAD_STEP) -> list[_Task]:
    """The nominal environment, every single-branch outage and the load step, as tasks of :func:`_judge`.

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
    tasks = [_Task("nominal", "nominal", grid, **common)]
    for i in range(grid.n_branches):
        tasks.append(_Task(f"outage {grid.branch_label(i)}", "outage", grid.without_branches([i]), **common))
    if load_step:
        b = largest_load_bus(grid)
        name = f"load {int(grid.bus_numbers[b])} {load_step:+.0%}"
        tasks.append(_Task(name, "load step", grid.with_load_scaled(b, 1 + load_step), **common))
    return tasks


def judge_contingencies(
    split: GridSplit,
    controller: LTI,
    simple: LTI | None = None,
    *,
    load_step: float = DEFAULT_LOAD_STEP,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> list[ContingencyRow]:
    """Judge the controllers on every contingency of generator ``split.generator`` (module docstring).

    Parameters
    ----------
    split : GridSplit
        The nominal split (its G is the one the controllers were designed for).
    controller, simple : LTI
        u = K(y, w, v) (inputs ordered y, w, v); the simple controller is optional.
    load_step : float
        Relative load step at the largest load (0: none).
    jobs : int
        Worker processes.
    progress : callable, optional
        Called with 1 per finished contingency.
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, task cache and progress) instead.

    Returns
    -------
    list of ContingencyRow
        The nominal environment first, then the outages in branch order, then the load step.
    """
    tasks = contingency_tasks(split, (controller, simple), load_step=load_step)
    return run_tasks(_judge, tasks, jobs=jobs, progress=progress, runner=runner)


def contingency_sweep(
    source: str | os.PathLike | Grid | PowerSystem,
    generator: int,
    controller: str | os.PathLike,
    *,
    simple: str | os.PathLike | None = None,
    load_step: float = DEFAULT_LOAD_STEP,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    runner: StudyRunner | None = None,
) -> ContingencySweep:
    """``retrofit grid contingencies``: read the controllers and judge them on every contingency.

    Parameters
    ----------
    source : str, path-like, Grid or PowerSystem
        The grid.
    generator : int
        Bus number of the retrofitted machine.
    controller : path-like
        ``controller.npz``/``.mat`` of ``retrofit design`` on that generator's exported case.
    simple : path-like, optional
        The simple controller (default: ``simple_controller.npz`` beside ``controller`` when present).
    load_step, jobs, progress, runner
        As :func:`judge_contingencies`.

    Returns
    -------
    ContingencySweep

    Raises
    ------
    InputFileError, ShapeError, NonFiniteError
        A controller file is missing, unreadable, or does not fit the generator's subsystem.
    ConfigError
        No generator at that bus, or a load step of −100 % or less.
    """
    ps = source if isinstance(source, PowerSystem) else nominal_system(source)
    split = split_at_generator(ps, generator_index(ps.grid, generator))
    path = Path(controller)
    if not path.is_file():
        raise InputFileError(f"--controller {display_path(path)}: file not found; give controller.npz of retrofit design")
    K = _load_lti(path, split.subsystem, "--controller")
    if simple is None:
        cand = path.parent / "simple_controller.npz"
        simple = cand if cand.is_file() else None
    S = _load_lti(Path(simple), split.subsystem, "--simple") if simple is not None else None
    if not (isinstance(load_step, int | float) and math.isfinite(load_step) and -1 < load_step):
        raise ConfigError(f"--load-step {load_step!r}: give a fraction above -1, e.g. 0.1")
    rows = judge_contingencies(split, K, S, load_step=load_step, jobs=jobs, progress=progress, runner=runner)
    return ContingencySweep(
        generator_bus=split.bus_number,
        rows=rows,
        controller=display_path(path),
        simple_controller=display_path(simple) if simple is not None else None,
        info={"load_step": load_step, "hold": "generator operating point held, compensator at its strongest neighbour"},
    )


def _fmt(v: Verdict | None) -> str:
    if v is None:
        return "—"
    if v.stable:
        return f"{v.hinf:.4g}"
    return "UNDECIDED" if v.status == "undecided" else "UNSTABLE"


def format_table(sweep: ContingencySweep) -> str:
    """The printed table: one line per contingency.

    Parameters
    ----------
    sweep : ContingencySweep
        The sweep to print.
    """
    head = (f"{'contingency':<18} {'admissible':<10} {'retrofit':>10} {'simple':>10} {'no control':>10} "
            f"{'std retro':>10} {'std none':>10}  note")
    lines = [f"generator at bus {sweep.generator_bus}: ‖T_zd‖∞ per contingency (held operating point; std: standard "
             "N−1, re-solved power flow and G re-linearized, a check)", head, "-" * len(head)]  # fmt: skip
    for r in sweep.rows:
        note = r.reason if not r.admissible else (f"compensator {r.compensation:+.3f} p.u." if r.kind != "nominal" else "")
        std = r.standard
        if std is not None and std.retrofit is not None:
            scols = f"{_fmt(std.retrofit):>10} {_fmt(std.none):>10}"
        else:
            scols = f"{'—':>10} {'—':>10}"
            if std is not None and std.reason:
                note = (note + "; " if note else "") + f"std: {std.reason}"
        cols = f"{_fmt(r.retrofit):>10} {_fmt(r.simple):>10} {_fmt(r.none):>10} {scols}"
        lines.append(f"{r.name:<18} {str(r.admissible):<10} {cols}  {note}")
    return "\n".join(lines)


__all__ = [
    "DEFAULT_LOAD_STEP",
    "ContingencyRow",
    "ContingencySweep",
    "StandardN1",
    "Verdict",
    "contingency_environment",
    "contingency_sweep",
    "contingency_tasks",
    "format_table",
    "islanded",
    "judge_contingencies",
    "largest_load_bus",
    "standard_n1",
]
