"""A case's installable module controller: band limit and reduced order after the design.

:func:`installable_module_controller` applies ``[module_controller] bandwidth`` and ``order`` / ``reduce``
(:mod:`retrofit_control.files.installable`) to the K̂ of the case; :func:`installable_report` is their part
of ``report.json``'s ``module_controller``.  The weights act in the design itself
(:func:`retrofit_control.workflows.design.design_case` passes them to the synthesis).

:func:`order_study` measures a case's K̂ at every order: reduced to r states (full order down to 0), each K̂ᵣ
proven to stabilize G⁺ or refused; at every accepted order γ̂⁺, ‖T_zd‖∞ with the case's environment and the
verdicts of ``retrofit check`` (:func:`~retrofit_control.workflows.check.check_controller`: the given and
random admissible environments), and on a grid the N−1 contingencies of
:mod:`~retrofit_control.workflows.grid.contingencies` (:func:`grid_order_study`).  By Theorem 3.3 every
accepted order keeps every admissible environment stable: the study is the evidence, with the three-valued
verdicts (stable, unstable, undecided) counted as they are.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.errors import ParameterError, RetrofitError, UnstabilizableError, prefixed
from retrofit_control.files.case import Case, load_case
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.synthesis.bandwidth import band_limited_module_controller
from retrofit_control.synthesis.module_controller import ModuleController, Regularization
from retrofit_control.synthesis.reduction import (
    DEFAULT_METHOD,
    DEFAULT_TOL,
    fastest_pole,
    limit_bandwidth,
    reduce_module_controller,
)
from retrofit_control.synthesis.retrofit import retrofit_controller

if TYPE_CHECKING:
    from retrofit_control.model.power.linearize import GridSplit
    from retrofit_control.workflows.check import CheckResult

# What `retrofit design` uses of this module is installable_module_controller and installable_report; the order
# study imports what else it needs (the checks, the grid export, the N-1 contingencies and with them networkx)
# when it runs.  Its defaults are those of the grid studies, kept here as numbers so that importing this module
# imports none of them (tests/system/test_startup_imports.py checks that they are the same):
_DEFAULT_LOAD_STEP = 0.1  # workflows.grid.contingencies.DEFAULT_LOAD_STEP
_GRID_ALPHA = 0.05  # workflows.grid.export.GRID_ALPHA
_GRID_MODEL = "balanced_truncation"  # workflows.grid.export.GRID_MODEL
_GRID_ORDER = 8  # workflows.grid.export.GRID_ORDER


def installable_module_controller(case: Case, khat: ModuleController) -> ModuleController:
    """K̂ band-limited (``bandwidth``), then reduced (``order`` or ``reduce = "auto"``), each re-verified.

    For ``hinf`` and ``h2`` the band limit is
    :func:`~retrofit_control.synthesis.bandwidth.band_limited_module_controller` (the design residualized, or a
    roll-off design residualized, whichever keeps γ̂⁺ smallest); for a K̂ from a file, residualization.

    Parameters
    ----------
    case : Case
        The case (its ``[module_controller]``).
    khat : ModuleController
        The designed (or loaded) K̂, stabilizing G⁺.

    Returns
    -------
    ModuleController
        ``khat`` itself when nothing is asked; otherwise with ``info["bandwidth"]`` and/or
        ``info["reduction"]`` (:class:`~retrofit_control.synthesis.reduction.Reduction`).

    Raises
    ------
    UnstabilizableError
        The band-limited or reduced K̂ does not stabilize G⁺ (the message names the key).
    """
    spec = case.module_controller.installable
    if spec is None:
        return khat
    G, M = case.subsystem, case.model.model
    band = None
    if spec.bandwidth is not None:
        mc = case.module_controller
        try:
            if mc.method in ("hinf", "h2"):  # the cheapest of residualization with and without a roll-off on u
                opts = {} if mc.method == "h2" else {"gap": mc.gap, **({} if mc.gamma_margin is None else
                                                                        {"gamma_margin": mc.gamma_margin})}
                khat = band_limited_module_controller(
                    G, M, omega_max=spec.bandwidth, method=mc.method,
                    alpha=spec.alpha if spec.alpha is not None else mc.alpha,
                    regularization=Regularization(mc.eps_n, mc.eps_x), weights=spec.weights, designed=khat, **opts)
            else:
                khat = limit_bandwidth(G, khat, M, omega_max=spec.bandwidth)
        except RetrofitError as exc:
            raise prefixed(case.where("module_controller", "bandwidth") + f" = {spec.bandwidth:g}", exc) from exc
        band = khat.info["reduction"]
    if spec.order is not None:
        key = "reduce" if spec.order == "auto" else "order"
        try:
            khat = reduce_module_controller(G, khat, M, order=spec.order, method=spec.reduce_method, tol=spec.reduce_tol)
        except RetrofitError as exc:
            raise prefixed(case.where("module_controller", key) + f" = {spec.order!r}", exc) from exc
    if band is not None:
        khat.info["bandwidth"] = band
    return khat


def installable_report(khat: ModuleController, case: Case) -> dict:
    """``report.json`` keys of ``module_controller``: ``fastest_pole``, ``reduction``, ``bandwidth``, ``weights``.

    Parameters
    ----------
    khat : ModuleController
        The K̂ of the design.
    case : Case

    Returns
    -------
    dict
        ``fastest_pole`` (rad/s, max abs(λ) of A_K); ``reduction`` (method, full_order, order, gamma_hat_full,
        gamma_hat, relative_loss, tol, stabilizes, reason) or ``None``; ``bandwidth`` (omega_max and the
        same numbers) or ``None``; ``weights`` (z_weights, u_weights, z_filter, u_filter) or ``None``.
    """
    spec = case.module_controller.installable
    red = khat.info.get("reduction")
    band = khat.info.get("bandwidth")
    out = {"fastest_pole": fastest_pole(khat), "reduction": None, "bandwidth": None, "weights": None}
    if spec is not None and spec.order is not None and red is not None:
        out["reduction"] = red.as_json()
    if band is not None:
        out["bandwidth"] = {"omega_max": spec.bandwidth if spec else None, **band.as_json(),
                            "candidates": khat.info.get("bandwidth_candidates")}
    w = khat.info.get("weights")
    if w is not None:
        out["weights"] = w.as_json()
    return out


# ----------------------------------------------------------------------------- every order of K̂
#: Verdict counts of a set of closed loops (three-valued, :mod:`retrofit_control.linalg.verdicts`).
VERDICTS = ("stable", "unstable", "undecided")
#: ``contingency_orders`` of :func:`order_study` besides a list of orders.
CONTINGENCY_ORDERS = ("accepted", "key")


@dataclass(frozen=True, eq=False)
class OrderRow:
    """One order of :func:`order_study`.

    Attributes
    ----------
    order : int
        The order asked of :func:`~retrofit_control.synthesis.reduction.reduce_module_controller`.
    verdict : str
        ``"stable"``: K̂ᵣ proven to stabilize G⁺ (eq. localstab), the order is accepted; ``"refused"``: the
        reduction did not give such a K̂ᵣ (``reason`` says whether it was proven unstable or undecided).
    reason : str
        Why an order was refused ("" when accepted).
    module_controller : ModuleController or None
        K̂ᵣ (``None`` when refused).
    gamma_hat : float
        γ̂⁺ = ‖T̂⁺_zd‖∞ of G⁺ closed with K̂ᵣ (``inf`` when refused).
    check : CheckResult or None
        ``retrofit check`` of K = K̂ᵣ ∘ XR: the case's environment (first, when the case has one) and the
        random admissible environments.
    contingencies : dict or None
        The N−1 counts at this order: ``stable``, ``unstable``, ``undecided`` (admissible contingencies),
        ``inadmissible``, ``worst_hinf`` and ``not_stable`` (names); ``None`` when not run at this order.
    """

    order: int
    verdict: str
    reason: str = ""
    module_controller: ModuleController | None = None
    gamma_hat: float = math.inf
    check: CheckResult | None = None
    contingencies: dict | None = None

    @property
    def accepted(self) -> bool:
        """K̂ᵣ is proven to stabilize G⁺."""
        return self.verdict == "stable"

    @property
    def states(self) -> int | None:
        """States of K̂ᵣ (``None`` when refused)."""
        return None if self.module_controller is None else self.module_controller.lti.n_states

    @property
    def given(self):
        """The check row of the case's environment (``None`` without one)."""
        rows = self.check.rows if self.check is not None else []
        return rows[0] if rows and rows[0].family == "given" else None

    @property
    def hinf(self) -> float:
        """‖T_zd‖∞ of the retrofit loop with the case's environment (``nan`` without one, ``inf`` unless stable)."""
        g = self.given
        return math.nan if g is None else (g.hinf if g.stable else math.inf)

    def random_counts(self) -> dict | None:
        """Verdict counts over the random admissible environments (``None`` when refused)."""
        if self.check is None:
            return None
        rows = [r for r in self.check.rows if r.family != "given"]
        return {k: sum(r.status == k for r in rows) for k in VERDICTS}

    def as_json(self) -> dict:
        """JSON-ready row (non-finite numbers become ``None``)."""
        g = self.given
        return {"order": self.order, "states": self.states, "verdict": self.verdict, "reason": self.reason,
                "gamma_hat": finite_or_none(self.gamma_hat), "hinf": finite_or_none(self.hinf),
                "given_verdict": None if g is None else g.status, "random": self.random_counts(),
                "contingencies": self.contingencies}


@dataclass(frozen=True, eq=False)
class OrderStudy:
    """The result of :func:`order_study`: one :class:`OrderRow` per order, full order first.

    Attributes
    ----------
    rows : list of OrderRow
    method : str
        The reduction method.
    tol : float
        Tolerance of ``order="auto"``.
    auto_order : int or None
        States of ``reduce_module_controller(..., order="auto")``.
    n_environments, seed : int
        The random admissible environments of every check.
    info : dict
        ``name`` of the case, ``generator_bus`` (grid), ``contingency_orders`` and ``seconds`` (wall time of
        the reductions, the checks and the N−1 sweep).
    """

    rows: list
    method: str
    tol: float
    auto_order: int | None
    n_environments: int
    seed: int
    info: dict = field(default_factory=dict)

    @property
    def full_order(self) -> int:
        """States of the full-order K̂."""
        return self.rows[0].order

    @property
    def accepted_orders(self) -> list[int]:
        """The orders whose K̂ᵣ is proven to stabilize G⁺, largest first."""
        return [r.order for r in self.rows if r.accepted]

    @property
    def smallest_order(self) -> int:
        """The smallest accepted order."""
        return min(self.accepted_orders)

    def as_json(self) -> dict:
        """JSON-ready study."""
        return {"method": self.method, "tol": self.tol, "full_order": self.full_order, "auto_order": self.auto_order,
                "smallest_order": self.smallest_order, "accepted_orders": self.accepted_orders,
                "n_environments": self.n_environments, "seed": self.seed, "info": self.info,
                "rows": [r.as_json() for r in self.rows]}


def _case_khat(case: Case) -> ModuleController:
    """The case's K̂ as designed (its ``order``, ``reduce`` and ``bandwidth`` keys are what the study varies)."""
    from retrofit_control.workflows.design import _module_controller  # design imports this module

    return _module_controller(case)


def _contingency_orders(contingency_orders) -> str | set[int]:
    """``contingency_orders`` checked: ``"accepted"``, ``"key"`` or a set of integer orders."""
    if isinstance(contingency_orders, str):
        if contingency_orders not in CONTINGENCY_ORDERS:
            raise ParameterError(f"order_study: contingency_orders = {contingency_orders!r} is unknown; use "
                                 f"{' or '.join(map(repr, CONTINGENCY_ORDERS))} or a list of orders")
        return contingency_orders
    try:
        wanted = set(contingency_orders)
    except TypeError:
        wanted = {None}
    if not wanted or not all(isinstance(r, int | np.integer) and not isinstance(r, bool) and r >= 0 for r in wanted):
        raise ParameterError(f"order_study: contingency_orders = {contingency_orders!r} is neither 'accepted', 'key' "
                             "nor a non-empty list of orders (integers ≥ 0)")
    return {int(r) for r in wanted}


def _orders_of(wanted: str | set[int], rows: list, auto: int) -> list[int]:
    """The accepted orders that ``wanted`` selects, largest first."""
    acc = [r.order for r in rows if r.accepted]
    if wanted == "accepted":
        return acc
    keep = {max(acc), min(acc), auto} if wanted == "key" else wanted
    return [r for r in acc if r in keep]


def _judge_orders(item: tuple) -> tuple[bool, str, list]:
    """One contingency for every controller: (admissible, reason, [(status, hinf) per controller])."""
    from retrofit_control.workflows.grid.contingencies import contingency_environment

    task, controllers = item
    row, E = contingency_environment(task)
    if E is None:
        return False, row.reason, []
    out = []
    for K in controllers:
        v = evaluate_loop(task.G_ref, E, K)
        out.append((v.status, float(v.hinf)))
    return True, "", out


def _contingency_counts(tasks: list, results: list, k: int) -> dict:
    counts = {key: 0 for key in VERDICTS}
    worst, not_stable, inadmissible = -math.inf, [], 0
    for task, (admissible, _, verdicts) in zip(tasks, results):
        if not admissible:
            inadmissible += 1
            continue
        status, hinf = verdicts[k]
        counts[status] += 1
        if status == "stable":
            worst = max(worst, hinf)
        else:
            not_stable.append(task.name)
    return {**counts, "inadmissible": inadmissible, "cases": len(tasks), "worst_hinf": finite_or_none(worst),
            "not_stable": not_stable}


def _check_split(split: GridSplit, case: Case) -> None:
    G, Gs = case.subsystem, split.subsystem
    same = all(getattr(G, k).shape == getattr(Gs, k).shape and np.allclose(getattr(G, k), getattr(Gs, k), rtol=1e-12,
                                                                           atol=1e-14)
               for k in ("A", "B", "L", "W", "Gamma", "S", "C"))
    if not same:
        raise ParameterError(f"order_study: contingencies is the split at bus {split.bus_number}, whose subsystem G "
                             "is not the case's; give the GridSplit the case was exported from (grid_order_study "
                             "does both)")


def order_study(
    case: Case | str | os.PathLike,
    module_controller: ModuleController | None = None,
    *,
    method: str = DEFAULT_METHOD,
    tol: float = DEFAULT_TOL,
    n_environments: int = 20,
    seed: int = 0,
    max_order: int = 8,
    contingencies: GridSplit | None = None,
    contingency_orders: str | Sequence[int] = "accepted",
    load_step: float = _DEFAULT_LOAD_STEP,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
) -> OrderStudy:
    """K̂ of a case at every order from full down to 0, each accepted order checked as ``retrofit check`` does.

    At every order r, :func:`~retrofit_control.synthesis.reduction.reduce_module_controller` (``order=r``,
    ``method``) gives K̂ᵣ proven to stabilize G⁺ (eq. localstab) or refuses it.  At every accepted order:
    γ̂⁺ = ‖T̂⁺_zd‖∞, and K = K̂ᵣ ∘ XR (eq. ssK) is checked by
    :func:`~retrofit_control.workflows.check.check_controller`: the case's environment (‖T_zd‖∞) and
    ``n_environments`` random admissible environments (Definition 2.1), each loop with its three-valued
    verdict.  With ``contingencies`` (the grid split the case was exported from), every N−1 contingency of
    :func:`~retrofit_control.workflows.grid.contingencies.contingency_tasks` (held operating point) is solved
    once and judged with K at each order of ``contingency_orders``.  Theorem 3.3: an accepted order keeps
    every admissible environment stable.

    Parameters
    ----------
    case : Case or path-like
        The case (or its case file).
    module_controller : ModuleController, optional
        The full-order K̂ (default: the case's design, before its ``order``/``reduce``/``bandwidth`` keys).
    method : str
        Reduction method (:data:`~retrofit_control.synthesis.reduction.METHODS`).
    tol : float
        Tolerance of ``order="auto"`` (reported as ``auto_order``).
    n_environments : int
        Random admissible environments of every check.
    seed : int
        Their seed (the same environments at every order).
    max_order : int
        Largest order of the random dynamic environments.
    contingencies : GridSplit, optional
        The nominal split at the case's generator (its G must be the case's).
    contingency_orders : "accepted", "key" or list of int
        The accepted orders judged on the contingencies: all, the full, ``"auto"`` and smallest accepted
        orders (``"key"``), or those listed.
    load_step : float
        Relative load step of the contingency set (0: none).
    jobs : int
        Worker processes of the contingency sweep.
    progress : callable, optional
        Called with 1 per finished contingency.

    Returns
    -------
    OrderStudy

    Raises
    ------
    ParameterError
        Unknown ``method``, ``contingency_orders``, a tolerance ≤ 0, or a split whose G is not the case's.
    UnstabilizableError
        The full-order K̂ does not stabilize G⁺.
    """
    from retrofit_control.workflows.check import check_controller

    wanted = _contingency_orders(contingency_orders)
    case = case if isinstance(case, Case) else load_case(case)
    G, M = case.subsystem, case.model.model
    t0 = time.perf_counter()
    khat = _case_khat(case) if module_controller is None else module_controller
    t_design = time.perf_counter() - t0
    if contingencies is not None:
        _check_split(contingencies, case)
    n = khat.lti.n_states
    rows, t_reduce, t_check = [], 0.0, 0.0
    for r in range(n, -1, -1):
        t0 = time.perf_counter()
        try:
            kr = reduce_module_controller(G, khat, M, order=r, method=method, tol=tol)
        except UnstabilizableError as exc:
            if r == n:
                raise
            rows.append(OrderRow(r, "refused", str(exc)))
            t_reduce += time.perf_counter() - t0
            continue
        t_reduce += time.perf_counter() - t0
        t0 = time.perf_counter()
        check = check_controller(case, retrofit_controller(G, kr, M), n_environments, seed, max_order=max_order)
        t_check += time.perf_counter() - t0
        rows.append(OrderRow(r, "stable", "", kr, kr.info["reduction"].gamma_hat, check))
    auto = reduce_module_controller(G, khat, M, order="auto", method=method, tol=tol).lti.n_states
    info = {"name": case.path.parent.name + "/" + case.path.name,
            "seconds": {"design": t_design, "reductions": t_reduce, "checks": t_check}}
    if contingencies is not None:
        from retrofit_control.workflows.grid.contingencies import contingency_tasks
        from retrofit_control.workflows.parallel import run_tasks

        judged = _orders_of(wanted, rows, auto)
        by_order = {r.order: r for r in rows}
        controllers = tuple(retrofit_controller(G, by_order[r].module_controller, M) for r in judged)
        tasks = contingency_tasks(contingencies, (None, None), load_step=load_step)
        t0 = time.perf_counter()
        results = run_tasks(_judge_orders, [(t, controllers) for t in tasks], jobs=jobs, progress=progress)
        info["seconds"]["contingencies"] = time.perf_counter() - t0
        info["generator_bus"] = contingencies.bus_number
        info["contingency_orders"] = judged
        counts = {r: _contingency_counts(tasks, results, k) for k, r in enumerate(judged)}
        rows = [OrderRow(r.order, r.verdict, r.reason, r.module_controller, r.gamma_hat, r.check, counts.get(r.order))
                for r in rows]
    return OrderStudy(rows, method, tol, auto, n_environments, seed, info)


def grid_order_study(
    source: str | os.PathLike = "ieee68",
    generator: int = 9,
    *,
    model: str = _GRID_MODEL,
    order: int = _GRID_ORDER,
    alpha: float = _GRID_ALPHA,
    **options,
) -> OrderStudy:
    """:func:`order_study` of a grid generator's exported case, with its N−1 contingencies.

    The case is what ``retrofit grid export`` writes (:func:`~retrofit_control.workflows.grid.export.export_case`,
    into a temporary folder removed afterwards), designed as ``retrofit design`` does; the contingencies are
    those of ``retrofit grid contingencies`` for the same generator.

    Parameters
    ----------
    source : str or path-like
        The grid (``"ieee68"`` or a folder of grid CSV files).
    generator : int
        Bus number of the retrofitted machine.
    model : str
        ``[model] kind`` of the exported case.
    order : int
        Its model order.
    alpha : float
        Its control weight α.
    **options
        Passed to :func:`order_study` (``method``, ``n_environments``, ``contingency_orders``, ``jobs``, …).

    Returns
    -------
    OrderStudy
    """
    from retrofit_control.workflows.grid.export import export_case, nominal_system

    ps = nominal_system(source)
    with tempfile.TemporaryDirectory(prefix="retrofit-orders-") as tmp:
        exported = export_case(ps, generator, Path(tmp) / "case", model=model, order=order, alpha=alpha)
        case = load_case(exported.folder / "case.toml")
        study = order_study(case, contingencies=exported.split, **options)
    study.info["name"] = f"{ps.grid.name} generator {exported.split.bus_number}"
    return study


def _cell(x: float, digits: int = 4) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _counts(c: dict | None) -> str:
    if c is None:
        return "—"
    return f"{c['stable']}/{c['unstable']}/{c['undecided']}"


def format_order_table(study: OrderStudy) -> str:
    """The study as a Markdown table: order, γ̂⁺, ‖T_zd‖∞ and the verdict counts (stable/unstable/undecided).

    Parameters
    ----------
    study : OrderStudy
        From :func:`order_study` or :func:`grid_order_study`.
    """
    grid = any(r.contingencies is not None for r in study.rows)
    head = ["order", "K̂ᵣ stabilizes G⁺", "γ̂⁺", "‖T_zd‖∞ (true Ḡ)", f"random Ḡ ({study.n_environments}, seed "
            f"{study.seed}): s/u/?"]
    if grid:
        head.append("N−1: s/u/? (inadmissible)")
        head.append("worst N−1 ‖T_zd‖∞")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in study.rows:
        mark = " (auto)" if r.order == study.auto_order and r.accepted else ""
        cells = [f"{r.order}{mark}", "proven" if r.accepted else "no: refused", _cell(r.gamma_hat), _cell(r.hinf),
                 _counts(r.random_counts())]
        if grid:
            c = r.contingencies
            cells.append("—" if c is None else f"{_counts(c)} ({c['inadmissible']})")
            cells.append("—" if c is None else _cell(c["worst_hinf"]))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


__all__ = [
    "CONTINGENCY_ORDERS",
    "VERDICTS",
    "OrderRow",
    "OrderStudy",
    "format_order_table",
    "grid_order_study",
    "installable_module_controller",
    "installable_report",
    "order_study",
]
