"""N−1 for a set of owners on a case read by ANDES (``retrofit grid operators CASE --generators ...``, the second
stage): every in-service branch out of service and the load step, judged with every owner's retrofit controller.

Each task (:class:`AndesN1Task`) carries the case's files, the branch (or the load step), every owner's nominal G_i
and their controllers as LTI realizations (so that the task pickles and hashes the same after a round trip: the task
cache finds it again).  The worker (:func:`judge_andes_n1`) loads the case after the contingency, ANDES re-solves the
power flow (:func:`~retrofit_control.model.power.andes_contingency.load_andes_contingency`), splits the DAE again at
every owner's machine (:func:`~retrofit_control.model.power.andes_owners.split_andes_owners`: G_1' … G_N' and the rest
R'), and judges two networks of owners with the three-valued loop verdict of the GUILDA stage
(:mod:`~retrofit_control.workflows.grid.operators.n1`):

* **held**: the nominal G_i (the ones the controllers were designed for) with the outage's rest R', Theorem 3.3's
  setting owner after owner where the pre-existing pairing (every nominal G_i with R', no control) is proven stable;
  a case whose pairing is not is set aside with the reason.  As for one generator
  (:func:`~retrofit_control.workflows.grid.contingencies.judge.judge_andes_contingency`) this pairing is not the
  grid's consistent linearization: it is the grid only if every owner's operating point were held, and
  :attr:`AndesN1Row.point_change` is how far each one moved (the compensation the pairing assumes).
* **standard**: the outage's G_i' with R' and the same controllers (the grid as it is; G_i changes, a check), each
  read as installed: w_i formed from y_i with the nominal Γ_i
  (:func:`~retrofit_control.model.power.andes_split.installed_controller`), not the outage split's Γ_i'x, a signal
  no device has (fed that, the controllers drove the common-angle mode: Kundur's standard loops were unstable in
  12 of 13 outages with four owners; installed, 13 of 13 are stable).

The signals y, w, v, u, d, z of every owner must be those of its nominal split (same labels, y and z physical
states in both realizations, :func:`~retrofit_control.workflows.grid.contingencies.judge.physical_subsystem`), so
that each controller reads the same signals after the contingency.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ConfigError, DataError
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.power.andes_case import split_andes_generator
from retrofit_control.model.power.andes_contingency import contingency_grid, machine_operating_point
from retrofit_control.model.power.andes_owners import AndesOwners, owners_closure_error, split_andes_owners
from retrofit_control.model.power.andes_split import installed_controller
from retrofit_control.synthesis.retrofit import controller_lti
from retrofit_control.workflows.grid.contingencies.config import DEFAULT_LOAD_STEP
from retrofit_control.workflows.grid.contingencies.judge import physical_subsystem
from retrofit_control.workflows.grid.operators.n1 import N1Row, N1Variant, judge_network


@dataclass(frozen=True)
class AndesN1Task:
    """One contingency of a case read by ANDES for the set of owners (it pickles: files, arrays, LTIs, no ANDES object).

    Attributes
    ----------
    name, kind : str
        ``"outage Line_3 (3-101)"``, ``"outage"`` (or ``"nominal"``, ``"load step"``).
    case : AndesCase
        The case's files.
    generators : tuple of str
        Each owner's machine, ``"idx:NAME"`` (its ANDES idx), in owner order.
    subsystems : tuple of Subsystem
        The nominal G_i (the ones the controllers were designed for).
    scales : tuple of numpy.ndarray
        Each nominal split's scaling of G_i's states (physical = scaling × realization).
    points : tuple of dict
        Each owner's nominal operating point
        (:func:`~retrofit_control.model.power.andes_contingency.machine_operating_point`).
    names : tuple of str
        The owners' names.
    controllers : tuple of LTI
        Each owner's retrofit controller u_i = K_i(y_i, w_i, v_i) as its realization, in owner order.
    branch : tuple, optional
        (idx, from bus, to bus) of the branch out of service.
    load_step : float, optional
        Relative load step at the largest PQ load.
    """

    name: str
    kind: str
    case: object
    generators: tuple
    subsystems: tuple
    scales: tuple
    points: tuple
    names: tuple
    controllers: tuple
    branch: tuple | None = None
    load_step: float | None = None


@dataclass(frozen=True)
class AndesN1Row(N1Row):
    """One contingency of a case read by ANDES for the set of owners: the keys of
    :class:`~retrofit_control.workflows.grid.operators.n1.N1Row` and those of the case.

    ``compensation`` is each owner's ΔP + jΔQ (p.u., into its bus) between the nominal and the post-contingency power
    flow, the compensation the held pairing assumes, and ``compensation_buses`` the owners' buses (where it would
    sit); ``held.g_change`` is 0 (the nominal G_i are paired as they are).

    Attributes
    ----------
    name, kind : str
        As :class:`AndesN1Task`.
    admissible : bool
        The held pre-existing pairing (every nominal G_i with the new R', no control) is proven stable.
    reason : str
        Why it is set aside ("" when admissible).
    held : N1Variant or None
        The nominal G_i with the new R' (Theorem 3.3's setting).
    standard : N1Variant or None
        The new G_i' with the new R' (a check).
    compensation : tuple of complex
        Each owner's ΔP + jΔQ (p.u.): what holding its operating point would take.
    compensation_buses : tuple
        The owners' buses.
    branch : tuple or None
        (idx, from bus, to bus) of the branch out of service.
    point_change : tuple of dict
        Per owner, the change of its operating point (``dP``, ``dQ`` into its bus, ``dV``, ``dtheta`` of its bus,
        ``ddelta`` of its rotor, ``dload_angle`` of δ − θ; p.u. and rad): what holding it would take.
    closure : float or None
        The closure identity of the post-contingency owners' network
        (:func:`~retrofit_control.model.power.andes_owners.owners_closure_error`).
    """

    branch: tuple | None = None
    point_change: tuple = ()
    closure: float | None = None

    def as_json(self) -> dict:
        """JSON-safe row (as :meth:`N1Row.as_json`; ``branch`` as strings, non-finite numbers as ``None``)."""
        d = super().as_json()
        d["branch"] = None if self.branch is None else [str(b) for b in self.branch]
        d["point_change"] = [{k: finite_or_none(v) for k, v in p.items()} for p in self.point_change]
        d["closure"] = None if self.closure is None else finite_or_none(self.closure)
        d["compensation_buses"] = [b if isinstance(b, int | str) else str(b) for b in self.compensation_buses]
        return d


def andes_outage_keys(lines: Sequence[tuple], outages: Sequence[int | str] | None) -> list | None:
    """The ANDES idx of the branches asked for, or ``None`` for every branch in service.

    Parameters
    ----------
    lines : sequence of (idx, from bus, to bus)
        The branches in service (:func:`~retrofit_control.model.power.andes_contingency.andes_lines`).
    outages : sequence of int or str, optional
        Branch idx (``"Line_3"``) or the buses of its ends (``"3-101"``, either end first).

    Returns
    -------
    list or None

    Raises
    ------
    ConfigError
        An outage that is not a branch in service.
    """
    if outages is None:
        return None
    out = []
    for o in outages:
        s = str(o).strip()
        a, _, b = s.partition("-")
        hit = [ln[0] for ln in lines if str(ln[0]) == s or {str(ln[1]), str(ln[2])} == {a.strip(), b.strip()}]
        if not hit:
            shown = ", ".join(f"{ln[0]} ({ln[1]}-{ln[2]})" for ln in lines)
            raise ConfigError(f"outages: {o!r} is not a branch in service of the case; give a branch's idx or the "
                              f"buses of its ends, e.g. '{lines[0][1]}-{lines[0][2]}' (the branches: {shown})")  # fmt: skip
        out.append(hit[0])
    return out


def andes_n1_tasks(
    owners: AndesOwners,
    case: object,
    controllers: Sequence,
    lines: Sequence[tuple],
    points: Sequence[dict],
    *,
    names: Sequence[str] | None = None,
    largest_load: tuple | None = None,
    outages: Sequence[int | str] | None = None,
    load_step: float = DEFAULT_LOAD_STEP,
) -> list[AndesN1Task]:
    """The contingencies of the set of owners on a case read by ANDES, as tasks of :func:`judge_andes_n1`.

    The nominal case, every branch in service out of service (or those of ``outages``) and the load step at the
    largest PQ load, as :func:`~retrofit_control.workflows.grid.contingencies.tasks.andes_contingency_tasks` lists
    them for one generator.

    Parameters
    ----------
    owners : AndesOwners
        The nominal owners (:func:`~retrofit_control.model.power.andes_owners.split_andes_owners`; portable or not).
    case : AndesCase
        The case's files (what the tasks carry and load again).
    controllers : sequence
        Each owner's retrofit controller, in owner order.
    lines : sequence of (idx, from bus, to bus)
        The branches in service (:func:`~retrofit_control.model.power.andes_contingency.andes_lines`).
    points : sequence of dict
        Each owner's nominal operating point
        (:func:`~retrofit_control.model.power.andes_contingency.machine_operating_point`).
    names : sequence of str, optional
        The owners' names (default the network's).
    largest_load : tuple, optional
        (idx, bus, p0) of the load of the load step
        (:func:`~retrofit_control.model.power.andes_contingency.largest_andes_load`; ``None``: no load step).
    outages : sequence of int or str, optional
        Only these outages (:func:`andes_outage_keys`; default every branch in service).
    load_step : float
        Relative load step at the largest PQ load (0: none).

    Returns
    -------
    list of AndesN1Task

    Raises
    ------
    ConfigError
        An outage that is not a branch in service.
    """
    keep = andes_outage_keys(lines, outages)
    net = owners.network
    common = {"case": case, "generators": tuple(f"idx:{s.machine.idx}" for s in owners.splits),
              "subsystems": net.subsystems, "scales": tuple(s.scaling[: s.subsystem.n] for s in owners.splits),
              "points": tuple(dict(p) for p in points), "names": tuple(names) if names is not None else net.names,
              "controllers": tuple(controller_lti(c) for c in controllers)}  # fmt: skip
    out = [AndesN1Task("nominal", "nominal", **common)]
    for branch in lines:
        if keep is None or branch[0] in keep:
            out.append(AndesN1Task(f"outage {branch[0]} ({branch[1]}-{branch[2]})", "outage", branch=tuple(branch),
                                   **common))  # fmt: skip
    if load_step and largest_load is not None:
        idx, bus, _ = largest_load
        out.append(AndesN1Task(f"load {idx} (bus {bus}) {load_step:+.0%}", "load step", load_step=load_step, **common))
    return out


def _physical_change(net: MultiNetwork, task: AndesN1Task, scales: Sequence[np.ndarray]) -> float:
    """Largest relative change of any G_i' against the nominal G_i, in physical coordinates (the same state names)."""
    out = 0.0
    for G, t, G0, t0 in zip(net.subsystems, scales, task.subsystems, task.scales, strict=True):
        a, b = physical_subsystem(G, t), physical_subsystem(G0, t0)
        num = max(float(np.max(np.abs(a[k] - b[k]), initial=0.0)) for k in ("A", "B", "L", "W"))
        den = max(float(np.max(np.abs(b[k]), initial=0.0)) for k in ("A", "B", "L", "W"))
        out = max(out, num / den if den > 0 else num)
    return out


def judge_andes_n1(task: AndesN1Task) -> AndesN1Row:
    """One contingency of a case read by ANDES for the set of owners, held and standard (module docstring).

    Parameters
    ----------
    task : AndesN1Task
        One item of :func:`andes_n1_tasks`.

    Returns
    -------
    AndesN1Row
        Set aside with its reason (islanding, no power flow, measurement-only states not proven stable, or the held
        pre-existing pairing not proven stable; the standard variant judged where it can be) or admissible with both.

    Raises
    ------
    DataError
        An owner's split after the contingency has other signals than the nominal one.
    """
    base = {"branch": task.branch}
    grid, reason = contingency_grid(task.case, task.kind, task.branch, task.load_step)
    if grid is None:
        return AndesN1Row(task.name, task.kind, False, reason, standard=N1Variant(reason=reason), **base)
    splits = [split_andes_generator(grid, g) for g in task.generators]
    scales = [s.scaling[: s.subsystem.n] for s in splits]
    for s, t, G0, t0, who in zip(splits, scales, task.subsystems, task.scales, task.names, strict=True):
        if s.subsystem.labels != G0.labels or not (physical_subsystem(s.subsystem, t)["physical"]
                                                   and physical_subsystem(G0, t0)["physical"]):
            raise DataError(f"{task.name}: {who}'s signals after the contingency differ from the nominal split's; "
                            "its controller cannot be carried over (please report the case)")  # fmt: skip
    changes = []
    for s, ref in zip(splits, task.points, strict=True):
        p = machine_operating_point(grid, s.machine)
        changes.append({f"d{k}": p[k] - ref[k] for k in ("P", "Q", "V", "theta", "delta", "load_angle")})
    owners = split_andes_owners(grid, splits)
    base.update(point_change=tuple(changes), closure=owners_closure_error(owners),
                compensation=tuple(complex(c["dP"], c["dQ"]) for c in changes), compensation_buses=owners.buses)  # fmt: skip
    mv = grid.measurement_verdict
    if mv is not None and mv.status != "stable":
        reason = f"measurement-only states {mv.status}"
        return AndesN1Row(task.name, task.kind, False, reason, standard=N1Variant(preexisting=mv.status, reason=reason),
                          **base)  # fmt: skip
    actual = owners.network
    held_net = MultiNetwork(subsystems=tuple(task.subsystems), rest=actual.rest, names=tuple(task.names),
                            info=dict(actual.info))  # fmt: skip
    std_net = MultiNetwork(subsystems=actual.subsystems, rest=actual.rest, names=tuple(task.names),
                           info=dict(actual.info))  # fmt: skip
    # the controllers as installed: w formed from y with the nominal Γ_i (installed_controller), not the outage's Γ_i'x
    installed = tuple(installed_controller(K, G0) for K, G0 in zip(task.controllers, task.subsystems, strict=True))
    with modal_cache():
        standard = judge_network(std_net, installed, _physical_change(actual, task, scales))
        held = judge_network(held_net, task.controllers, 0.0)
    return AndesN1Row(task.name, task.kind, held.preexisting == "stable", held.reason, held, standard, **base)


__all__ = ["AndesN1Row", "AndesN1Task", "andes_n1_tasks", "andes_outage_keys", "judge_andes_n1"]
