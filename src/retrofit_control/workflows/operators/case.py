"""Design and check from a multi-operator case file (``retrofit design`` / ``retrofit check`` with ``[[operator]]``).

:func:`design_multi_case` designs each operator's controllers from its own subsystem and model (as
``retrofit design`` does for one) and, with ``[rest]``, evaluates every subset of them;
:func:`check_controllers` closes several controllers at once with the given and random admissible rests
of the network (Definition 2.1 for the whole network: the pre-existing network stable), as a study of the one
shape (:data:`MULTI_CHECK_STUDY`: configuration :class:`MultiCheckConfig`, tasks the rests of the network in
chunks, judge one loop verdict per rest and set of controllers, results a :class:`MultiCheckResult`) on a
:class:`~retrofit_control.workflows.parallel.StudyRunner`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.multi_loops import evaluate_combination, evaluate_subsets, subsets
from retrofit_control.errors import ConfigError, RetrofitError, prefixed
from retrofit_control.files.matrices import CONTROLLER_ARRAYS, load_matrices, read_controller
from retrofit_control.files.multi_case import MultiCase, OperatorCase
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal_cache import modal_cache
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    module_controller_from_matrices,
)
from retrofit_control.synthesis.retrofit import (
    RetrofitController,
    SimpleController,
    controller_lti,
    retrofit_controller,
    simple_controller,
)
from retrofit_control.version import __version__
from retrofit_control.workflows.check import CheckResult, CheckRow, check_counts, chunk_plan, run_check
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Plan, Study


# ------------------------------------------------------------------------------------ design
@dataclass(frozen=True, eq=False)
class OperatorResult:
    """One operator's design from a multi-operator case.

    Attributes
    ----------
    name : str
    module_controller : ModuleController
    controller : RetrofitController
    simple : SimpleController
    """

    name: str
    module_controller: ModuleController
    controller: RetrofitController
    simple: SimpleController


@dataclass(frozen=True, eq=False)
class MultiDesignResult:
    """Everything :func:`design_multi_case` computed.

    Attributes
    ----------
    case : MultiCase
    operators : tuple of OperatorResult
    retrofit, simple : list of Combination or None
        Every subset of the retrofit / simple controllers on the case's network (``None`` without ``[rest]``).
    warnings : list of str
        Warnings of the model builders (prefixed with the operator) and of the evaluation.
    """

    case: MultiCase
    operators: tuple[OperatorResult, ...]
    retrofit: list | None
    simple: list | None
    warnings: list[str] = field(default_factory=list)

    def report(self) -> dict:
        """The content of ``report.json`` (JSON-safe)."""
        names = self.case.names

        def comb(c) -> dict:
            return {"controllers": [names[k] for k in c.members], "stable": bool(c.stable),
                    "max_real": finite_or_none(c.max_real), "hinf": finite_or_none(c.hinf) if c.stable else None,
                    "norms": [[finite_or_none(x) for x in r] for r in c.norms] if np.all(np.isfinite(c.norms)) else None}

        ops = []
        for oc, r in zip(self.case.operators, self.operators):
            mc = r.module_controller
            ops.append({
                "name": r.name, "subsystem": {"file": oc.file, **oc.subsystem.dims.as_dict()},
                "model": {"kind": oc.model_kind, "order": oc.model.order, "file": oc.model.file, **oc.model.info},
                "module_controller": {"method": mc.method, "states": mc.n_states, "gamma": finite_or_none(mc.gamma),
                                      "j_alpha": finite_or_none(mc.j_alpha), "alpha": finite_or_none(mc.alpha)},
                "controller": {"states": r.controller.n_states, "file": f"controller_{r.name}.npz",
                               "simple_controller_file": f"simple_controller_{r.name}.npz"},
            })
        return {
            "retrofit_control_version": __version__, "case": str(self.case.path), "operators": ops,
            "rest": {"file": self.case.rest_file, "states": self.case.rest.n_states} if self.case.rest is not None else None,
            "evaluation": None if self.retrofit is None else {
                "retrofit": [comb(c) for c in self.retrofit], "simple": [comb(c) for c in self.simple],
                "all_retrofit_subsets_stable": all(c.stable for c in self.retrofit),
                "norms_rows_are": "z of each operator", "norms_columns_are": "d of each operator",
            },
            "warnings": list(self.warnings),
        }


def _module_controller(case: MultiCase, op: OperatorCase) -> ModuleController:
    spec = op.module_controller
    G, model = op.subsystem, op.model.model
    where = f"{display_path(case.path)}: [[operator]] {op.name}: [module_controller] method = {spec.method!r}"
    try:
        if spec.method == "hinf":
            reg = Regularization(spec.eps_n, spec.eps_x)
            return design_hinf(G, model, alpha=spec.alpha, regularization=reg, gap=spec.gap)
        if spec.method == "h2":
            return design_h2(G, model, alpha=spec.alpha, regularization=Regularization(spec.eps_n, spec.eps_x))
        mats = load_matrices(spec.file, CONTROLLER_ARRAYS)
        return module_controller_from_matrices(G, mats["A"], mats["B"], mats["C"], mats["D"], model=model, method="file")
    except RetrofitError as exc:
        raise prefixed(where, exc) from exc


def design_multi_case(case: MultiCase) -> MultiDesignResult:
    """Each operator's retrofit controller from its own G_i and Ḡ_apx,i; with ``[rest]`` every subset evaluated.

    Parameters
    ----------
    case : MultiCase
        From :func:`~retrofit_control.files.multi_case.load_multi_case`.

    Returns
    -------
    MultiDesignResult

    Raises
    ------
    UnstabilizableError, SynthesisError, ShapeError, InputFileError
        As for one operator (the message names the operator).
    """
    results = []
    for op in case.operators:
        khat = _module_controller(case, op)
        results.append(OperatorResult(op.name, khat, retrofit_controller(op.subsystem, khat, op.model.model),
                                      simple_controller(op.subsystem, khat)))
    warns = [f"{op.name}: {w}" for op in case.operators for w in op.model.warnings]
    retro = simple = None
    if case.network is not None:
        retro = evaluate_subsets(case.network, {k: r.controller for k, r in enumerate(results)})
        simple = evaluate_subsets(case.network, {k: r.simple for k, r in enumerate(results)}, blocks=False)
        if not all(c.stable for c in retro):
            warns.append("a subset of the retrofit controllers was judged unstable (claim A says it cannot be)")
    return MultiDesignResult(case, tuple(results), retro, simple, warns)


# ------------------------------------------------------------------------------------- check
@dataclass(frozen=True)
class MultiCheckRow(CheckRow):
    """One rest of the network and one set of controllers of a multi-operator check.

    Attributes
    ----------
    name, family : str
        How the rest of the network was obtained (``family`` is ``"given"`` for the case's ``[rest]``).
    order : int
        Number of states of the rest of the network.
    stable : bool
        The network with these controllers is internally stable.
    max_real : float
        Largest real part of the closed-loop eigenvalues that z can see.
    hinf : float
        ‖T_zd‖∞ (inf when unstable, nan when not computed).
    eigenvalue : complex
        The closed-loop eigenvalue with real part ``max_real``.
    verdict : str
        Three-valued verdict of :func:`retrofit_control.analysis.multi.loop_verdict` (empty: from ``stable``).
    reason : str
        How it was reached.
    certified : bool
        Whether the certified path was needed.
    controllers : tuple of str
        The operators whose controllers are closed.
    """

    controllers: tuple = ()

    def as_json(self) -> dict:
        """:meth:`CheckRow.as_json` plus ``"controllers"``."""
        return {**super().as_json(), "controllers": list(self.controllers)}


@dataclass(frozen=True)
class MultiCheckResult(CheckResult):
    """:class:`~retrofit_control.workflows.check.CheckResult` of several controllers.

    Attributes
    ----------
    rows : list of MultiCheckRow
        The case's rest (if any) first, then the random ones; per rest, one row per checked set of controllers.
    seed : int
        Seed of the random rests of the network.
    sample_time, method : None
        Of :class:`~retrofit_control.workflows.check.CheckResult`; always ``None`` here (continuous-time
        controllers only: a discrete-time controller file is refused).
    operators : tuple of str
        Every operator of the case.
    assigned : dict
        Operator name → the controller's source (file name or ``"object"``).
    """

    operators: tuple = ()
    assigned: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """:meth:`CheckResult.summary` plus ``operators``, ``controllers`` and per-subset counts."""
        s = super().summary()
        per: dict[str, dict] = {}
        for r in self.rows:
            key = "+".join(r.controllers)
            p = per.setdefault(key, {"controllers": list(r.controllers), "environments": 0, "stable": 0})
            p["environments"] += 1
            p["stable"] += int(r.stable)
        return {**s, "operators": list(self.operators), "controllers": dict(self.assigned), "subsets": list(per.values())}


def assign_controllers(case: MultiCase, specs: Sequence[str]) -> dict[str, str]:
    """Operator name → controller file from ``--controller`` values: ``FILE`` (in operator order, one per
    operator) or ``NAME=FILE`` (any operators).

    Parameters
    ----------
    case : MultiCase
        The case whose operator names the values refer to.
    specs : sequence of str
        The ``--controller`` values.

    Returns
    -------
    dict
        Operator name → controller file.

    Raises
    ------
    ConfigError
        Mixed forms, unknown (``NAME=FILE`` with a name that is no operator) or repeated names, or a count of
        plain files other than the number of operators.
    """
    names = case.names
    for s in specs:  # NAME=FILE with a name that is no operator (and no file of that name): say so
        name = s.split("=", 1)[0]
        if "=" in s and name not in names and not os.path.lexists(s) and name and os.sep not in name:
            raise ConfigError(
                f"--controller {s}: the case has no operator named {name!r}; its operators are {', '.join(names)}"
            )
    named = [s for s in specs if "=" in s and s.split("=", 1)[0] in names]
    plain = [s for s in specs if s not in named]
    if named and plain:
        raise ConfigError("give every --controller as NAME=FILE or none of them (then one per operator, in order "
                          f"{', '.join(names)})")
    if plain:
        if len(plain) != len(names):
            raise ConfigError(
                f"{len(plain)} controller file(s) for {len(names)} operators ({', '.join(names)}); give one per operator "
                "in that order, or NAME=FILE for some of them"
            )
        return dict(zip(names, plain))
    out: dict[str, str] = {}
    for s in named:
        name, f = s.split("=", 1)
        if name in out:
            raise ConfigError(f"--controller {s}: operator {name!r} already has a controller ({out[name]})")
        out[name] = f
    return out


def check_controllers(
    case: MultiCase,
    controllers: Mapping[str, str | os.PathLike | LTI | RetrofitController | SimpleController],
    n_environments: int = 20,
    seed: int = 0,
    *,
    all_subsets: bool = False,
    max_order: int = 8,
    jobs: int = 1,
    scheduler: str | None = None,
    cache: str | os.PathLike | None = None,
    runner: StudyRunner | None = None,
) -> MultiCheckResult:
    """Definition 2.1 for several controllers at once: is the network stable with all of them (or every
    non-empty subset) under the case's rest and ``n_environments`` random admissible rests of the network?

    The random rests are random admissible environments of all subsystems stacked
    (:func:`~retrofit_control.model.random_environments.random_environments`, seeded, with ``[rest]`` as the
    reference): maps w = (w_1, …, w_N) → v = (v_1, …, v_N) that keep the network without control stable.

    Parameters
    ----------
    case : MultiCase
    controllers : mapping
        Operator name → controller (a ``.npz``/``.mat`` file or an object), u_i = K_i(y_i, w_i, v_i).
    n_environments : int
    seed : int
    all_subsets : bool
        Check every non-empty subset of the controllers, not only all of them together.
    max_order : int
        Largest order of the random dynamic rests.
    jobs, scheduler, cache : optional
        The rests are judged in chunks of :data:`~retrofit_control.workflows.check.CHECK_CHUNK`, tasks of a
        :class:`~retrofit_control.workflows.parallel.StudyRunner` (local processes, a Dask cluster, a task
        cache); the rows are the serial run's whatever the backend.
    runner : StudyRunner, optional
        Run the chunks on this runner instead.

    Returns
    -------
    MultiCheckResult

    Raises
    ------
    ConfigError
        Unknown operator name.
    ParameterError
        ``n_environments`` or ``seed`` out of range, or ``n_environments = 0`` without ``[rest]``.
    InputFileError, ShapeError, NonFiniteError
        A controller file is unreadable or does not fit its operator's subsystem.
    """
    config = multi_check_config(case, controllers, n_environments, seed, all_subsets=all_subsets, max_order=max_order)
    return run_check(MULTI_CHECK_STUDY, config, jobs=jobs, scheduler=scheduler, cache=cache, runner=runner)


@dataclass(frozen=True, eq=False)
class MultiCheckConfig:
    """What a multi-operator check closes: the network, the controllers, the sets of them and the rests.

    Attributes
    ----------
    network : MultiNetwork
        The case's network (its ``[rest]``, or none), the rests replaced in turn.
    controllers : dict
        Operator index → controller (LTI).
    sets : tuple of tuple of int
        The sets of controllers closed on every rest (all of them, or every non-empty subset).
    rests : tuple of (str, str, Environment)
        ``(name, family, R)``: the case's rest (family ``"given"``) first, then the random ones.
    seed : int
        Seed of the random rests.
    assigned : dict
        Operator name → the controller's source.
    """

    network: MultiNetwork
    controllers: dict
    sets: tuple
    rests: tuple
    seed: int = 0
    assigned: dict = field(default_factory=dict)


def multi_check_config(
    case: MultiCase,
    controllers: Mapping[str, str | os.PathLike | LTI | RetrofitController | SimpleController],
    n_environments: int = 20,
    seed: int = 0,
    *,
    all_subsets: bool = False,
    max_order: int = 8,
) -> MultiCheckConfig:
    """The configuration of :func:`check_controllers`: the controllers read and fitted, the rests drawn.

    Parameters
    ----------
    case : MultiCase
        The case (its operators and, if any, its ``[rest]``).
    controllers : mapping
        Operator name → controller (a ``.npz``/``.mat`` file or an object).
    n_environments : int
        Number of random admissible rests of the network.
    seed : int
        Their seed.
    all_subsets : bool
        Every non-empty subset of the controllers, not only all of them together.
    max_order : int
        Largest order of the random dynamic rests.

    Returns
    -------
    MultiCheckConfig

    Raises
    ------
    ConfigError
        Unknown operator name.
    ParameterError
        ``n_environments`` or ``seed`` out of range, or nothing to check.
    """
    names = case.names
    n_environments, seed = check_counts(n_environments, seed, case.rest is not None, what="[rest]",
                                        random="random admissible rest of the network")
    Ks: dict[int, LTI] = {}
    assigned = {}
    for name, c in controllers.items():
        if name not in names:
            raise ConfigError(f"unknown operator {name!r} for a controller; the operators are {', '.join(names)}")
        k = names.index(name)
        if isinstance(c, str | os.PathLike):
            K = _load_operator_controller(c, case.operators[k])
            assigned[name] = display_path(c)
        else:
            K = controller_lti(c)
            assigned[name] = "object"
        Ks[k] = K
    base = case.network or MultiNetwork(case.subsystems, _zero_rest(case), names)
    stacked = base.stacked()
    rests = []
    if case.rest is not None:
        rests.append((case.rest_file or "rest", "given", case.rest))
    for re_ in random_environments(stacked, n_environments, seed=seed, reference=case.rest, max_order=max_order):
        rests.append((re_.environment.name, re_.family, re_.environment))
    sets = tuple(s for s in subsets(sorted(Ks)) if s) if all_subsets else (tuple(sorted(Ks)),)
    return MultiCheckConfig(base, Ks, sets, tuple(rests), seed, assigned)


def multi_check_plan(config: MultiCheckConfig) -> Plan:
    """The tasks of a multi-operator check: the rests in chunks of :data:`~retrofit_control.workflows.check.CHECK_CHUNK`.

    Parameters
    ----------
    config : MultiCheckConfig
        The check.

    Returns
    -------
    generator
        One stage of ``(network, controllers, sets, [(name, family, R), ...])`` tasks
        (:func:`multi_check_chunk`); returns every row, in order.
    """
    return chunk_plan((config.network, config.controllers, config.sets), config.rests)


def multi_check_chunk(task: tuple) -> list[MultiCheckRow]:
    """The judge of a multi-operator check: one loop verdict per rest of a chunk and set of controllers.

    Parameters
    ----------
    task : tuple
        ``(network, controllers, sets, [(name, family, R), ...])``.

    Returns
    -------
    list of MultiCheckRow
        Per rest, one row per set (:func:`~retrofit_control.analysis.multi_loops.evaluate_combination`).
    """
    base, Ks, sets, rests = task
    names = base.names
    rows = []
    with modal_cache():
        for rname, family, R in rests:
            net = base.with_rest(R)
            for s in sets:
                c = evaluate_combination(net, {k: Ks[k] for k in s}, blocks=False)
                v = c.verdict
                rows.append(MultiCheckRow(rname, family, R.n_states, bool(c.stable), float(c.max_real), float(c.hinf),
                                          c.worst_eigenvalue, verdict=c.status, reason="" if v is None else v.reason,
                                          certified=bool(v is not None and v.certified),
                                          controllers=tuple(names[k] for k in s)))
    return rows


def multi_check_results(config: MultiCheckConfig, rows: list) -> dict:
    """The results of a multi-operator check: ``{"check": MultiCheckResult, **its summary, "rows": [...]}``.

    Parameters
    ----------
    config : MultiCheckConfig
        The check.
    rows : list of MultiCheckRow
        The rows, rest by rest.

    Returns
    -------
    dict
        The :class:`MultiCheckResult` under ``"check"``, and the JSON of ``retrofit check --json``.
    """
    res = MultiCheckResult(rows=list(rows), seed=config.seed, operators=tuple(config.network.names),
                           assigned=dict(config.assigned))
    return {"check": res, **res.summary(), "rows": [r.as_json() for r in rows]}


#: ``retrofit check`` on a case with ``[[operator]]`` tables, as a study (:mod:`retrofit_control.workflows.study`).
MULTI_CHECK_STUDY = Study("check (several operators)", MultiCheckConfig, multi_check_plan, multi_check_chunk,
                          multi_check_results)


def _zero_rest(case: MultiCase):
    from retrofit_control.model.systems import Environment

    nv = sum(G.dims.v for G in case.subsystems)
    nw = sum(G.dims.w for G in case.subsystems)
    return Environment.zero(nv, nw, name="no rest")


def _load_operator_controller(path, op: OperatorCase) -> LTI:
    """The controller file of one operator, through the one reader of controller files (``feedback_sign``)."""
    return read_controller(path, op.subsystem, source=f"{display_path(path)} (controller of operator {op.name})")


__all__ = [
    "MULTI_CHECK_STUDY",
    "MultiCheckConfig",
    "MultiCheckResult",
    "MultiCheckRow",
    "MultiDesignResult",
    "OperatorResult",
    "assign_controllers",
    "check_controllers",
    "design_multi_case",
    "multi_check_chunk",
    "multi_check_config",
    "multi_check_plan",
    "multi_check_results",
]
