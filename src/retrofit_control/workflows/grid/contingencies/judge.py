"""The judge of ``retrofit grid contingencies``: one contingency of one generator (:func:`judge_contingency`).

Its environment with the generator's operating point held (:func:`contingency_environment`: admissible or why not,
Definition 2.1), the retrofit, simple and uncontrolled loops on it (:class:`Verdict`), and the standard N−1 of the
same contingency beside it (:func:`standard_n1`: power flow re-solved, G re-linearized; a check, not Theorem 3.3's
guarantee).  The rows (:class:`ContingencyRow`) are what the results tabulate.

A case read by ANDES (:class:`AndesContingencyTask`, :func:`judge_andes_contingency`) is loaded again with the branch
out of service and its power flow re-solved; its held variant is the nominal G with the new Ḡ (Theorem 3.3's
setting), its standard variant the new G with the new Ḡ, and the change of generator k's operating point is
reported as the compensation the held variant assumes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import networkx as nx
import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.errors import ConfigError, DataError, NumericalError
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.power.andes_case import closure_error, split_andes_generator
from retrofit_control.model.power.andes_contingency import contingency_grid, machine_operating_point
from retrofit_control.model.power.andes_split import installed_controller
from retrofit_control.model.power.dynamics import PowerSystem, operating_point
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.model.power.network import power_flow
from retrofit_control.model.systems import Environment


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
        Reactive power (p.u.) of the compensator that holds the generator's operating point (a case read by
        ANDES: abs(ΔP + jΔQ) of generator k's injection between the nominal and the post-contingency power flow,
        the compensation the held variant assumes, :attr:`point_change`).
    g_deviation : float
        Largest entry of abs(G − G_nominal) (0 up to rounding: G does not change).
    standard : StandardN1 or None
        The standard N−1 of the same contingency (module docstring).
    branch : tuple or None
        A case read by ANDES: (idx, from bus, to bus) of the branch out of service (``None`` otherwise).
    point_change : dict or None
        A case read by ANDES: the change of generator k's operating point between the nominal and the
        post-contingency power flow (``dP``, ``dQ`` into its bus, ``dV``, ``dtheta`` of its bus, ``ddelta`` of its
        rotor, ``dload_angle`` of δ − θ; p.u. and rad): what holding it would take.
    closure : float or None
        A case read by ANDES: the closure identity of the post-contingency split (relative, as
        :func:`~retrofit_control.model.power.andes_split.closure_error`).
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
    branch: tuple | None = None
    point_change: dict | None = None
    closure: float | None = None

    def as_json(self) -> dict:
        """JSON-safe row (non-finite numbers become ``None``; the keys of a case read by ANDES only where set)."""
        d = asdict(self)
        for k in ("branch", "point_change", "closure"):
            if d[k] is None:
                del d[k]
        if self.branch is not None:
            d["branch"] = [str(b) for b in self.branch]
        if self.point_change is not None:
            d["point_change"] = {k: finite_or_none(v) for k, v in self.point_change.items()}
        if self.closure is not None:
            d["closure"] = finite_or_none(self.closure)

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
class ContingencyTask:
    """One contingency of one generator: the post-contingency grid, the nominal operating point and split, the
    controllers.

    Attributes
    ----------
    name, kind : str
        As :class:`ContingencyRow`.
    grid : Grid
        The grid after the contingency.
    nominal : PowerSystem
        The nominal operating point.
    generator : int
        Machine index of the retrofitted generator.
    scale : numpy.ndarray
        The nominal split's state scaling.
    G_ref : Subsystem
        The nominal G (the one the controllers were designed for).
    controllers : tuple
        (retrofit controller, simple controller or ``None``), LTI u = K(y, w, v).
    """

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


def standard_n1(task: ContingencyTask, *, angle_reference: str = "generator") -> StandardN1:
    """The standard N−1 of a task: the power flow re-solved (nothing held), G re-linearized, the loops judged.

    Parameters
    ----------
    task : object
        One item of :func:`~retrofit_control.workflows.grid.contingencies.tasks.contingency_tasks`.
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


def contingency_environment(task: ContingencyTask) -> tuple[ContingencyRow, Environment | None]:
    """The post-contingency environment Ḡ of a task (generator's operating point held), or why there is none.

    Parameters
    ----------
    task : object
        One item of :func:`~retrofit_control.workflows.grid.contingencies.tasks.contingency_tasks` (the nominal G
        is its ``G_ref``).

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


@dataclass(frozen=True)
class AndesContingencyTask:
    """One contingency of a case read by ANDES (it pickles: the case's files and the branch, no ANDES object).

    Attributes
    ----------
    name, kind : str
        As :class:`ContingencyRow`.
    case : AndesCase
        The case's files.
    generator : str
        The machine, ``"idx:NAME"`` (its ANDES idx).
    G_ref : Subsystem
        The nominal G (the one the controllers were designed for).
    scale_ref : numpy.ndarray
        The nominal split's scaling of G's states (physical = scaling × realization).
    point_ref : dict
        Generator k's nominal operating point
        (:func:`~retrofit_control.model.power.andes_contingency.machine_operating_point`).
    controllers : tuple
        (retrofit controller, simple controller or ``None``), LTI u = K(y, w, v).
    branch : tuple, optional
        (idx, from bus, to bus) of the branch out of service.
    load_step : float, optional
        Relative load step at the largest load.
    """

    name: str
    kind: str
    case: object
    generator: str
    G_ref: object
    scale_ref: np.ndarray
    point_ref: dict
    controllers: tuple
    branch: tuple | None = None
    load_step: float | None = None


def physical_subsystem(G, scale: np.ndarray) -> dict:
    """G's matrices in physical state coordinates (x_phys = scale × x), and whether its y and z read physical states.

    Parameters
    ----------
    G : Subsystem
        A split's G, realized in balanced coordinates.
    scale : numpy.ndarray
        Its state scaling (:attr:`~retrofit_control.model.power.andes_split.AndesSplit.scaling`, G's part).

    Returns
    -------
    dict
        ``A``, ``B``, ``L``, ``W``, ``Gamma``, ``C``, ``S`` in physical coordinates, and ``physical``: C and S are
        0/1 selections there (y, z are physical deviations; w = Γx, u, v enter unscaled), so a controller of
        (y, w, v) designed on one split reads the same signals on another.
    """
    t = np.asarray(scale, dtype=float)
    out = {"A": G.A * t[:, None] / t[None, :], "B": G.B * t[:, None], "L": G.L * t[:, None], "W": G.W * t[:, None],
           "Gamma": G.Gamma / t[None, :], "C": G.C / t[None, :], "S": G.S / t[None, :]}  # fmt: skip
    out["physical"] = all(np.allclose(out[k], np.round(out[k]), rtol=0, atol=1e-12) for k in ("C", "S"))
    return out


def _andes_change(G, t, G_ref, t_ref) -> float:
    """Largest relative change of G's physical A, B, L, W against the nominal G's (the state names are the same)."""
    a, b = physical_subsystem(G, t), physical_subsystem(G_ref, t_ref)
    num = max(float(np.max(np.abs(a[k] - b[k]), initial=0.0)) for k in ("A", "B", "L", "W"))
    den = max(float(np.max(np.abs(b[k]), initial=0.0)) for k in ("A", "B", "L", "W"))
    return num / den if den > 0 else num


def _status(adm) -> str:
    return adm.verdict.status if adm.verdict is not None else ("stable" if adm.admissible else "unstable")


def _identical(G, t, G_ref, t_ref) -> bool:
    """Whether a split's G and scaling are bitwise the nominal ones (the nominal task: its held and standard loops
    are then the same loops, judged once)."""
    keys = ("A", "B", "L", "W", "Gamma", "S", "C")
    return (G.labels == G_ref.labels and np.array_equal(t, t_ref)
            and all(np.array_equal(getattr(G, k), getattr(G_ref, k)) for k in keys))  # fmt: skip


def judge_andes_contingency(task: AndesContingencyTask) -> ContingencyRow:
    """One contingency of a case read by ANDES: the held variant (the nominal G with the post-contingency Ḡ,
    Definition 2.1) and the standard one (the post-contingency G and Ḡ), both with the same controllers.

    The case is loaded with the branch out of service (or the load stepped) and its power flow re-solved
    (:func:`~retrofit_control.model.power.andes_contingency.load_andes_contingency`), the DAE split again at generator k
    (:func:`~retrofit_control.model.power.andes_case.split_andes_generator`).  Its signals y, w, v, u, d, z must be
    those of the nominal split (same labels, y and z physical states in both realizations,
    :func:`physical_subsystem`), so that the controller of (y, w, v) designed on the nominal G reads the same signals.

    * held: G of the nominal split with the new Ḡ (w → v): Theorem 3.3's setting, a guarantee where the
      pre-existing grid (G, Ḡ') is proven stable.  That loop is the grid only if generator k's operating point is
      held; :attr:`ContingencyRow.point_change` is how far it moved (the compensation it assumes).
    * standard (:attr:`ContingencyRow.standard`): the new G with the new Ḡ, the grid as it is; a check.  The
      controllers read it as installed: w formed from y with the nominal Γ
      (:func:`~retrofit_control.model.power.andes_split.installed_controller`), not the new split's Γx.

    Parameters
    ----------
    task : AndesContingencyTask
        One item of :func:`~retrofit_control.workflows.grid.contingencies.tasks.andes_contingency_tasks`.

    Returns
    -------
    ContingencyRow
        Inadmissible (not judged, with its reason) when the outage islands buses, the power flow does not converge,
        or the pre-existing grid is not proven stable; the standard variant is judged where its own pre-existing
        grid is.

    Raises
    ------
    DataError
        The post-contingency split has other signals than the nominal one.
    """
    base = {"branch": task.branch}
    grid, reason = contingency_grid(task.case, task.kind, task.branch, task.load_step)
    if grid is None:
        return ContingencyRow(task.name, task.kind, False, reason, standard=StandardN1(False, reason), **base)
    split = split_andes_generator(grid, task.generator)
    G2, E = split.subsystem, split.environment
    t2 = split.scaling[: G2.n]
    if G2.labels != task.G_ref.labels or not (physical_subsystem(G2, t2)["physical"]
                                               and physical_subsystem(task.G_ref, task.scale_ref)["physical"]):
        raise DataError(f"{task.name}: generator {task.generator}'s signals after the contingency differ from the "
                        "nominal split's; the controller cannot be carried over (please report the case)")  # fmt: skip
    point = machine_operating_point(grid, split.machine)
    ref = task.point_ref
    change = {"dP": point["P"] - ref["P"], "dQ": point["Q"] - ref["Q"], "dV": point["V"] - ref["V"],
              "dtheta": point["theta"] - ref["theta"], "ddelta": point["delta"] - ref["delta"],
              "dload_angle": point["load_angle"] - ref["load_angle"]}  # fmt: skip
    base.update(point_change=change, closure=closure_error(split), compensation=float(np.hypot(change["dP"], change["dQ"])))
    K, S = task.controllers
    mv = grid.measurement_verdict
    if mv is not None and mv.status != "stable":
        reason = f"measurement-only states {mv.status}"
        return ContingencyRow(task.name, task.kind, False, reason, standard=StandardN1(True, reason, mv.status), **base)
    # the standard N−1: the grid as it is after the contingency (G changes: a check)
    g_change = _andes_change(G2, t2, task.G_ref, task.scale_ref)
    pre = check_admissible(G2, E, raise_error=False)
    status = _status(pre)
    if status != "stable":
        std = StandardN1(True, f"pre-existing grid {status} (max Re λ = {pre.max_real:.3g})", status, g_change=g_change)
    else:  # the controllers as installed: w formed from y with the nominal Γ (installed_controller)
        Ki, Si = installed_controller(K, task.G_ref), installed_controller(S, task.G_ref)
        std = StandardN1(True, "", status, _verdict(G2, E, Ki), _verdict(G2, E, Si) if S is not None else None,
                         _verdict(G2, E, None), g_change)  # fmt: skip
    # held: the nominal G with the new environment (Definition 2.1, Theorem 3.3); where the new G is the nominal one
    # bit for bit (the nominal task), the held loops are the standard loops: their verdicts are reused, not recomputed
    G = task.G_ref
    same = std.retrofit is not None and _identical(G2, t2, G, task.scale_ref)
    adm = pre if same else check_admissible(G, E, raise_error=False)
    if not adm.admissible:
        reason = f"pre-existing grid {_status(adm)} (max Re λ = {adm.max_real:.3g})"
        return ContingencyRow(task.name, task.kind, False, reason, standard=std, **base)
    if same:
        return ContingencyRow(task.name, task.kind, True, retrofit=std.retrofit, simple=std.simple, none=std.none,
                              standard=std, **base)  # fmt: skip
    return ContingencyRow(task.name, task.kind, True, retrofit=_verdict(G, E, K),
                          simple=_verdict(G, E, S) if S is not None else None, none=_verdict(G, E, None),
                          standard=std, **base)  # fmt: skip


def judge_contingency(task: ContingencyTask) -> ContingencyRow:
    """The judge of the study: one contingency (its environment, Definition 2.1, and the three loops), with its
    standard N−1 beside it.

    Parameters
    ----------
    task : ContingencyTask or AndesContingencyTask
        One item of :func:`~retrofit_control.workflows.grid.contingencies.tasks.contingency_tasks` (a GUILDA grid) or
        of :func:`~retrofit_control.workflows.grid.contingencies.tasks.andes_contingency_tasks` (a case read by
        ANDES: :func:`judge_andes_contingency`).

    Returns
    -------
    ContingencyRow
    """
    if isinstance(task, AndesContingencyTask):
        return judge_andes_contingency(task)
    row, E = contingency_environment(task)
    row = replace(row, standard=standard_n1(task))
    if E is None:
        return row
    G, (K, S) = task.G_ref, task.controllers
    return replace(row, retrofit=_verdict(G, E, K), simple=_verdict(G, E, S) if S is not None else None,
                   none=_verdict(G, E, None))


__all__ = [
    "AndesContingencyTask",
    "ContingencyRow",
    "ContingencyTask",
    "StandardN1",
    "Verdict",
    "contingency_environment",
    "islanded",
    "judge_andes_contingency",
    "judge_contingency",
    "physical_subsystem",
    "standard_n1",
]
