"""N−1 for a set of owners (``retrofit grid operators``, the second stage): every single-branch outage and the load
step, judged with every owner's retrofit controller in place.

Each contingency (the list of the single-generator sweep,
:func:`~retrofit_control.workflows.grid.contingencies.contingency_tasks`: the nominal grid, every branch outage,
the load step) is judged in two variants:

**held** (:func:`~retrofit_control.workflows.grid.operators.held.held_operating_point`): every owner's machine keeps
its operating point, fictitious compensators at the owners' neighbours supplying what that takes, so that each G_i is
exactly the nominal G_i and only the rest of the grid R changes: the setting of Definition 2.1 for every owner at
once.  A contingency is set aside (inadmissible) when it islands the grid, has no held power flow, or leaves the
pre-existing grid (every G_i closed with the new R, no control) not proven stable; on every admissible one Theorem
3.3, applied owner after owner (the cascade of :mod:`retrofit_control.analysis.multi`), says the loop with all the
retrofit controllers is stable.

**standard** (:func:`standard_network`): the power flow re-solved as engineers solve it (nothing held, no
compensator), every G_i re-linearized at its new operating point, each owner measuring v_i in its own bus's frame
(:func:`~retrofit_control.workflows.grid.operators.held.own_frames`, the frame of the single-generator standard N−1),
and the controllers as designed on the base case.  G_i changes, so Theorem 3.3 does not apply: a check, not a
guarantee.

Per case (:class:`N1Row`): admissible or why not, the three-valued verdict of the loop with all the controllers in
each variant, each owner's own ‖T_{z_i d_i}‖∞ with all the controllers and without control, the compensation at each
owner's compensator, how much G_i moved (held: 0 up to rounding; standard: the relative change).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from retrofit_control.analysis.multi_loops import block, combination_loop, loop_verdict
from retrofit_control.errors import ConfigError, DataError, NumericalError
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.linalg.norms import modal_or_ab13dd_norm
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.grid import Grid
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.retrofit import controller_lti
from retrofit_control.workflows.grid.contingencies import contingency_tasks, islanded
from retrofit_control.workflows.grid.contingencies.config import DEFAULT_LOAD_STEP
from retrofit_control.workflows.grid.operators.held import (
    held_operating_point,
    own_frames,
    owners_network,
    standard_operating_point,
)


# ------------------------------------------------------------------------------------------------ the tasks
@dataclass(frozen=True)
class N1Task:
    """One contingency for the set of owners: the grid after it, the nominal point, the owners and their controllers.

    Attributes
    ----------
    name, kind : str
        ``"outage 17-36"``, ``"outage"`` (or ``"nominal"``, ``"load step"``).
    grid : Grid
        The grid after the contingency.
    nominal : PowerSystem
        The nominal operating point.
    generators : tuple of int
        Machine indices of the owners.
    scale : numpy.ndarray
        The nominal split's state scaling.
    subsystems : tuple of Subsystem
        The nominal G_i (the ones the controllers were designed for).
    names : tuple of str
        The owners' names.
    controllers : tuple of LTI
        Each owner's retrofit controller u_i = K_i(y_i, w_i, v_i) as its realization, in owner order (an LTI hashes
        the same whatever process made it: the task cache finds it again).
    """

    name: str
    kind: str
    grid: Grid
    nominal: PowerSystem
    generators: tuple
    scale: np.ndarray
    subsystems: tuple
    names: tuple
    controllers: tuple


def n1_tasks(
    system: PowerSystem,
    generators: Sequence[int],
    controllers: Sequence,
    *,
    names: Sequence[str] | None = None,
    outages: Sequence[int | str] | None = None,
    load_step: float = DEFAULT_LOAD_STEP,
) -> list[N1Task]:
    """The contingencies of the set of owners, as tasks of :func:`judge_n1`.

    The nominal grid, every single-branch outage (or those of ``outages``) and the load step at the largest load, as
    :func:`~retrofit_control.workflows.grid.contingencies.contingency_tasks` lists them.

    Parameters
    ----------
    system : PowerSystem
        The nominal operating point.
    generators : sequence of int
        Machine indices (0-based) of the owners.
    controllers : sequence
        Each owner's retrofit controller (designed on the nominal split of
        :func:`~retrofit_control.model.power.owners.split_at_generators`).
    names : sequence of str, optional
        The owners' names (default ``"generator <bus>"``).
    outages : sequence of int or str, optional
        Only these outages: branch indices (0-based rows of ``branch.csv``) or labels ``"17-36"`` (default all).
    load_step : float
        Relative load step at the largest load (0: none).

    Returns
    -------
    list of N1Task

    Raises
    ------
    ConfigError
        An outage that is not a branch of the grid.
    """
    owners = split_at_generators(system, list(generators))
    first = owners.splits[0]
    grid = system.grid
    keep = None if outages is None else {f"outage {label}" for label in check_outages(grid, outages)}
    names = tuple(names) if names is not None else owners.network.names
    common = {"nominal": system, "generators": tuple(int(k) for k in generators), "scale": first.state_scale,
              "subsystems": owners.network.subsystems, "names": names,
              "controllers": tuple(controller_lti(c) for c in controllers)}  # fmt: skip
    out = []
    for t in contingency_tasks(first, (None, None), load_step=load_step):
        if t.kind == "outage" and keep is not None and t.name not in keep:
            continue
        out.append(N1Task(t.name, t.kind, t.grid, **common))
    return out


def check_outages(grid: Grid, outages: Sequence[int | str] | None) -> list[str] | None:
    """The branch labels (``"17-36"``) of the outages asked for, or ``None`` for every branch.

    Parameters
    ----------
    grid : Grid
        The nominal grid.
    outages : sequence of int or str, optional
        Branch indices (0-based rows of ``branch.csv``) or labels ``"17-36"`` (either end first).

    Returns
    -------
    list of str or None

    Raises
    ------
    ConfigError
        An outage that is not a branch of the grid.
    """
    return None if outages is None else [_branch_label(grid, o) for o in outages]


def _branch_label(grid: Grid, outage: int | str) -> str:
    labels = [grid.branch_label(i) for i in range(grid.n_branches)]
    if isinstance(outage, int | np.integer) and not isinstance(outage, bool) and 0 <= outage < grid.n_branches:
        return labels[int(outage)]
    if isinstance(outage, str):
        s = outage.strip()
        if s in labels:
            return s
        a, _, b = s.partition("-")
        if f"{b}-{a}" in labels:
            return f"{b}-{a}"
    raise ConfigError(f"outages: {outage!r} is not a branch of {grid.name}; give a branch index 0..{grid.n_branches - 1} "
                      "or the bus numbers of its ends, e.g. '17-36'")  # fmt: skip


# ------------------------------------------------------------------------------------------------ the judge
@dataclass(frozen=True)
class N1Variant:
    """One variant (held or standard) of one contingency with every owner's controller.

    Attributes
    ----------
    preexisting : str
        Three-valued verdict of the grid without control (``""`` when there is no operating point).
    verdict : str
        Three-valued verdict of the loop with every retrofit controller (``""`` when not judged).
    max_real : float
        Largest real part of that loop's judged eigenvalues.
    own : tuple of float
        Each owner's ‖T_{z_i d_i}‖∞ with every controller (``inf`` when not stable).
    own_no_control : tuple of float
        Each owner's ‖T_{z_i d_i}‖∞ without control (``inf`` when not stable).
    g_change : float
        Largest change of any G_i's matrices A, B, L, W against the nominal G_i, relative to the nominal's largest
        entry (held: rounding; standard: what re-linearization changes).
    reason : str
        Why the loop was not judged ("" when it was).
    """

    preexisting: str = ""
    verdict: str = ""
    max_real: float = float("nan")
    own: tuple = ()
    own_no_control: tuple = ()
    g_change: float = float("nan")
    reason: str = ""


@dataclass(frozen=True)
class N1Row:
    """One contingency of the set of owners (:func:`judge_n1`).

    Attributes
    ----------
    name, kind : str
        As :class:`N1Task`.
    admissible : bool
        The held pre-existing grid (every G_i with the new R, no control) is proven stable.
    reason : str
        Why it is set aside ("" when admissible).
    held : N1Variant or None
        Every owner's operating point held (Theorem 3.3's setting).
    standard : N1Variant or None
        The power flow re-solved, every G_i re-linearized (a check).
    compensation : tuple of complex
        Each owner's compensator injection (per unit) in the held variant.
    compensation_buses : tuple of int
        Bus numbers of the compensators.
    """

    name: str
    kind: str
    admissible: bool
    reason: str = ""
    held: N1Variant | None = None
    standard: N1Variant | None = None
    compensation: tuple = ()
    compensation_buses: tuple = ()

    def as_json(self) -> dict:
        """JSON-safe row (non-finite numbers become ``None``, complex powers ``[P, Q]``)."""
        d = asdict(self)
        for k in ("held", "standard"):
            if d[k] is not None:
                v = d[k]
                v["max_real"] = finite_or_none(v["max_real"])
                v["g_change"] = finite_or_none(v["g_change"])
                v["own"] = [finite_or_none(x) for x in v["own"]]
                v["own_no_control"] = [finite_or_none(x) for x in v["own_no_control"]]
        d["compensation"] = [[float(s.real), float(s.imag)] for s in self.compensation]
        d["compensation_buses"] = list(self.compensation_buses)
        return d


def _g_change(net: MultiNetwork, subsystems: Sequence[Subsystem]) -> float:
    keys = ("A", "B", "L", "W")
    out = 0.0
    for G, G0 in zip(net.subsystems, subsystems):
        num = max(float(np.max(np.abs(getattr(G, k) - getattr(G0, k)), initial=0.0)) for k in keys)
        den = max(float(np.max(np.abs(getattr(G0, k)), initial=0.0)) for k in keys)
        out = max(out, num / den if den > 0 else num)
    return out


def judge_network(net: MultiNetwork, controllers: Sequence, g_change: float) -> N1Variant:
    """One variant of an N−1 row: the pre-existing network's verdict and, when it is stable, the loop with every
    owner's controller in place (the network of the G_i and the rest R closed with the K_i; where the held pairing
    is admissible Theorem 3.3 says that loop is stable), with each owner's ‖T_{z_i d_i}‖∞ with and without the
    controllers (one modal form per loop).

    Parameters
    ----------
    net : MultiNetwork
        The owners' network of the contingency (held: the nominal G_i with the outage's rest; standard: the outage's
        G_i' with it).
    controllers : sequence
        Each owner's retrofit controller u_i = K_i(y_i, w_i, v_i), in the owners' order.
    g_change : float
        The largest relative change of the G_i against the nominal ones (0 for held), reported as it is.

    Returns
    -------
    N1Variant
        ``preexisting`` and ``verdict`` (three-valued), the largest real part, the owners' norms (``own``,
        ``own_no_control``) and ``g_change``; a pre-existing network not proven stable gives its reason and no loop.
    """
    nz = net.slices("z")[-1].stop
    N = net.n_operators
    pre = combination_loop(net, None)
    pv = loop_verdict(pre.A, pre.C[:nz])
    pre_status = pv.verdict.status if pv.verdict is not None else ("stable" if pv.stable else "unstable")
    if pre_status != "stable":
        return N1Variant(preexisting=pre_status, max_real=pv.max_real, g_change=g_change,
                         reason=f"pre-existing grid {pre_status} (max Re λ = {pv.max_real:.3g})")  # fmt: skip
    own0 = tuple(modal_or_ab13dd_norm(pv.modal_form, block(pre, net, i, i)) for i in range(N))
    loop = combination_loop(net, dict(enumerate(controllers)))
    v = loop_verdict(loop.A, loop.C[:nz], (pre.A, pre.C[:nz]))
    status = v.verdict.status if v.verdict is not None else ("stable" if v.stable else "unstable")
    own = tuple(modal_or_ab13dd_norm(v.modal_form, block(loop, net, i, i)) if v.stable else float("inf")
                for i in range(N))  # fmt: skip
    return N1Variant(preexisting=pre_status, verdict=status, max_real=v.max_real, own=own, own_no_control=own0,
                     g_change=g_change)  # fmt: skip

def standard_network(task: N1Task, *, frame: str = "own") -> tuple[MultiNetwork | None, str]:
    """The owners' network of the standard N−1 of a task: power flow re-solved, every G_i re-linearized.

    Parameters
    ----------
    task : N1Task
        One item of :func:`n1_tasks`.
    frame : {"own", "common"}
        Where each owner measures v_i: in its own bus's frame (default, :func:`own_frames`) or all in the one common
        frame of :func:`standard_operating_point` (for comparison: a frame turned by the change of an owner's angle is
        a different G_i to its controller's rectifier).

    Returns
    -------
    (MultiNetwork or None, str)
        The network, or ``None`` and why there is none.

    Raises
    ------
    ConfigError
        An unknown ``frame``.
    """
    if frame not in ("own", "common"):
        raise ConfigError(f"frame {frame!r} is unknown; use 'own' or 'common'")
    try:
        ps = standard_operating_point(task.grid, task.generators, task.nominal)
    except NumericalError:
        return None, "no power flow solution"
    net = owners_network(ps, task.generators, task.scale, task.names)
    return (own_frames(net, ps, task.generators, task.nominal) if frame == "own" else net), ""


def judge_standard(task: N1Task, *, frame: str = "own") -> N1Variant:
    """The standard variant of a task: the pre-existing verdict and the loop with every controller, as the loop is.

    Parameters
    ----------
    task : N1Task
        One item of :func:`n1_tasks`.
    frame : {"own", "common"}
        Where each owner measures v_i (:func:`standard_network`).

    Returns
    -------
    N1Variant
        A check, not Theorem 3.3's guarantee (G_i changes); only the reason when the grid is islanded or has no
        power flow.
    """
    if islanded(task.grid):
        return N1Variant(reason="islanded")
    net, reason = standard_network(task, frame=frame)
    if net is None:
        return N1Variant(reason=reason)
    return judge_network(net, task.controllers, _g_change(net, task.subsystems))


def judge_n1(task: N1Task) -> N1Row:
    """One contingency of the set of owners, held and standard (module docstring).

    Parameters
    ----------
    task : N1Task
        One item of :func:`n1_tasks`.

    Returns
    -------
    N1Row
        Set aside (with its reason and, when solved, the held pre-existing verdict) or admissible with both variants.
    """
    cut = islanded(task.grid)
    if cut:
        shown = ", ".join(map(str, cut[:6])) + (" …" if len(cut) > 6 else "")
        return N1Row(task.name, task.kind, False, f"islands bus(es) {shown}")
    with modal_cache():
        standard = judge_standard(task)
        try:
            point = held_operating_point(task.grid, task.generators, task.nominal)
        except (NumericalError, DataError) as exc:
            reason = "no held power flow solution" if isinstance(exc, NumericalError) else str(exc)
            return N1Row(task.name, task.kind, False, reason, standard=standard)
        comp = tuple(complex(s) for s in point.compensation)
        buses = tuple(int(task.grid.bus_numbers[c]) for c in point.compensation_buses)
        actual = owners_network(point.system, task.generators, task.scale, task.names)
        net = MultiNetwork(subsystems=tuple(task.subsystems), rest=actual.rest, names=actual.names, info=actual.info)
        held = judge_network(net, task.controllers, _g_change(actual, task.subsystems))
    return N1Row(task.name, task.kind, held.preexisting == "stable", held.reason, held, standard, comp, buses)


__all__ = [
    "N1Row",
    "N1Task",
    "N1Variant",
    "check_outages",
    "judge_n1",
    "judge_network",
    "judge_standard",
    "n1_tasks",
    "standard_network",
]
