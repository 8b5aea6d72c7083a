"""Check a controller: the computation behind ``retrofit check``.

:func:`check_controller` closes any controller u = K(y, w, v) with the case's subsystem and with the
given and random admissible environments (Definition 2.1); by Theorem 3.3 a retrofit controller (eq.
ssK) keeps every one of them stable.  Nothing is written here: ``retrofit check --json`` writes
:meth:`CheckRow.as_json` and :meth:`CheckResult.summary`.

A check with many environments is a study of the one shape (:mod:`retrofit_control.workflows.study`,
:data:`CHECK_STUDY`): the configuration is :class:`CheckConfig` (the subsystem, the controller and the
environments, drawn and checked when it is built by :func:`check_config`), the tasks are the environments
(:func:`check_plan`: chunks of :data:`CHECK_CHUNK`), the judge is one loop verdict per environment
(:func:`check_chunk`), and the results are :func:`check_results` (a :class:`CheckResult` and its JSON).
It runs on a :class:`~retrofit_control.workflows.parallel.StudyRunner` (local processes, a Dask cluster, a
task cache).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.defaults import RANGES
from retrofit_control.errors import ParameterError
from retrofit_control.files.case import Case
from retrofit_control.files.matrices import load_controller
from retrofit_control.linalg.checks import expect_type, finite_or_none, number_in_range
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.random_environments import random_environments
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController, controller_lti
from retrofit_control.synthesis.sampled import as_sampled_controller
from retrofit_control.workflows.parallel import StudyRunner
from retrofit_control.workflows.study import Plan, Study, run_study

#: Environments per task of a check: fixed, so that a task cache is reused whatever the number of workers.
CHECK_CHUNK = 5


@dataclass(frozen=True)
class CheckRow:
    """One environment of a check.

    Attributes
    ----------
    name, family : str
        How the environment was obtained (``family`` is ``"given"`` for the case's environment).
    order : int
    stable : bool
        The closed loop with the controller is proven internally stable.
    max_real : float
        Largest real part of the closed-loop eigenvalues judged (all but the proven null mode).
    hinf : float
        ‖T_zd‖∞ (inf when unstable).
    eigenvalue : complex
        The closed-loop eigenvalue with real part ``max_real``.
    verdict : str
        ``"stable"``, ``"unstable"`` or ``"undecided"`` (empty: from ``stable``).
    reason : str
        How the verdict was reached, or why it could not be.
    certified : bool
        The verdict needed the certified (ball-arithmetic) path.
    """

    name: str
    family: str
    order: int
    stable: bool
    max_real: float
    hinf: float
    eigenvalue: complex = complex("nan")
    verdict: str = ""
    reason: str = ""
    certified: bool = False

    @property
    def status(self) -> str:
        """The three-valued verdict."""
        return self.verdict or ("stable" if self.stable else "unstable")

    def as_json(self) -> dict:
        """The row as written by ``retrofit check --json`` (non-finite numbers become ``None``)."""
        lam = self.eigenvalue
        return {
            "verdict": self.status,
            "reason": self.reason,
            "certified": bool(self.certified),
            "name": self.name,
            "family": self.family,
            "order": self.order,
            "stable": self.stable,
            "max_real": finite_or_none(self.max_real),
            "eigenvalue": [lam.real, lam.imag] if math.isfinite(lam.real) else None,
            "hinf": finite_or_none(self.hinf) if self.stable else None,
        }


@dataclass(frozen=True)
class CheckResult:
    """Result of :func:`check_controller`.

    Attributes
    ----------
    rows : list of CheckRow
        The given environment (if any) first, then the random ones.
    n_environments : int
        Number of admissible environments checked.
    n_stable : int
    worst_max_real : float
        Largest real part of a visible closed-loop eigenvalue over all environments.
    worst_hinf : float
        Largest ‖T_zd‖∞ over the stable loops.
    seed : int
    sample_time : float or None
        Ts of a discrete-time controller (its sampled-data loops were judged); ``None`` for continuous time.
    method : str or None
        Its discretization method, as recorded.
    """

    rows: list
    seed: int
    sample_time: float | None = None
    method: str | None = None

    @property
    def n_environments(self) -> int:
        """Number of admissible environments checked."""
        return len(self.rows)

    @property
    def n_stable(self) -> int:
        """How many closed loops are stable."""
        return sum(r.stable for r in self.rows)

    @property
    def n_unstable(self) -> int:
        """How many closed loops are proven unstable."""
        return sum(r.status == "unstable" for r in self.rows)

    @property
    def n_undecided(self) -> int:
        """How many closed loops could not be decided (neither proven stable nor proven unstable)."""
        return sum(r.status == "undecided" for r in self.rows)

    @property
    def passed(self) -> bool:
        """Every loop is proven stable."""
        return self.n_stable == self.n_environments

    @property
    def outcome(self) -> str:
        """``"pass"`` (all proven stable), ``"fail"`` (some proven unstable) or ``"undecided"`` (the rest)."""
        if self.passed:
            return "pass"
        return "fail" if self.n_unstable else "undecided"

    @property
    def worst_max_real(self) -> float:
        """Largest closed-loop real part over all environments."""
        return max((r.max_real for r in self.rows), default=-math.inf)

    @property
    def worst_hinf(self) -> float:
        """Largest ‖T_zd‖∞ over the stable loops."""
        return max((r.hinf for r in self.rows if r.stable), default=math.nan)

    def summary(self) -> dict:
        """JSON-safe summary: counts, worst eigenvalue real part, worst norm, per-family counts."""
        fam: dict[str, dict] = {}
        for r in self.rows:
            f = fam.setdefault(r.family, {"environments": 0, "stable": 0, "worst_max_real": -math.inf, "worst_hinf": None,
                                          "unstable": 0, "undecided": 0, "verdict": "stable", "reason": ""})
            f["environments"] += 1
            f["stable"] += int(r.stable)
            f[r.status] = f.get(r.status, 0) + (r.status != "stable")
            rank = {"stable": 0, "undecided": 1, "unstable": 2}
            if rank[r.status] > rank[f["verdict"]] or (r.status != "stable" and not f["reason"]):
                f["verdict"], f["reason"] = r.status, f"{r.name}: {r.reason}"
            f["worst_max_real"] = max(f["worst_max_real"], r.max_real)
            if r.stable and math.isfinite(r.hinf):  # a sampled-data row has no norm (nan)
                f["worst_hinf"] = max(f["worst_hinf"] or 0.0, r.hinf)
        for f in fam.values():
            f["worst_max_real"] = finite_or_none(f["worst_max_real"])
            f["worst_hinf"] = finite_or_none(f["worst_hinf"])
        worst = max(self.rows, key=lambda r: r.max_real, default=None)
        lam = worst.eigenvalue if worst is not None else complex("nan")
        return {
            "passed": self.passed,
            "environments": self.n_environments,
            "stable": self.n_stable,
            "destabilized": self.n_unstable,
            "unstable": self.n_unstable,
            "undecided": self.n_undecided,
            "verdict": self.outcome,
            "worst_max_real": finite_or_none(self.worst_max_real),
            "worst_eigenvalue": [finite_or_none(lam.real), finite_or_none(lam.imag)] if worst is not None else None,
            "worst_environment": worst.name if worst is not None else None,
            "worst_hinf": finite_or_none(self.worst_hinf),
            "seed": self.seed,
            "sampled": None if self.sample_time is None else {"dt": self.sample_time, "method": self.method},
            "families": fam,
        }


def check_counts(n_environments, seed, given: bool, *, what: str = "environment",
                 random: str = "random admissible environment") -> tuple[int, int]:
    """``n_environments`` and ``seed`` of a check, validated; zero random ones only when the case gives one.

    Parameters
    ----------
    n_environments, seed : int
    given : bool
        Whether the case gives its own environment (``what``).
    what, random : str
        The case's own environment and a random one, for the message.

    Returns
    -------
    (int, int)

    Raises
    ------
    ParameterError
        Out of range, or ``n_environments = 0`` without ``given`` (nothing would be checked).
    """
    n_environments = number_in_range(n_environments, "n_environments", RANGES["environments"], integer=True)
    seed = number_in_range(seed, "seed", RANGES["seed"], integer=True)
    if n_environments == 0 and not given:
        raise ParameterError(
            f"n_environments = 0 and the case has no {what}: nothing would be checked; give at least one {random}"
        )
    return n_environments, seed


def check_controller(
    case: Case,
    controller: str | os.PathLike | LTI | RetrofitController | SimpleController,
    n_environments: int = 20,
    seed: int = 0,
    *,
    max_order: int = 8,
    jobs: int = 1,
    scheduler: str | None = None,
    cache: str | os.PathLike | None = None,
    runner: StudyRunner | None = None,
) -> CheckResult:
    """Empirical check of Definition 2.1: is the loop stable under every admissible environment tried?

    Each loop gets a three-valued verdict (:func:`~retrofit_control.analysis.evaluation.evaluate_loop`):
    proven stable, proven unstable, or undecided with the reason; the whole loop is judged (an unstable
    controller state that nothing drives or reads makes it unstable), only the pre-existing network's proven
    null mode is set aside.

    The controller (any u = +K(y, w, v), inputs ordered (y, w, v)) is closed with G and with the case's
    environment (if any) and with ``n_environments`` random admissible environments
    (:func:`~retrofit_control.model.random_environments.random_environments`, seeded).  By Theorem 3.3 a
    retrofit controller (eq. ssK) passes whatever the environments; the simple controller of eq.
    (worec) usually does not.

    A discrete-time controller (a file with an array ``dt``, such as ``controller_discrete.npz`` of
    ``retrofit design --sample-time``, or a :class:`~retrofit_control.synthesis.sampled.SampledController`) is
    judged on the sampled-data loop at its sample time
    (:func:`~retrofit_control.analysis.sampled.sampled_verdict`: continuous G and Ḡ, sampled y, w, v, held u);
    Theorem 3.3 does not cover it, so this check is the evidence.  Its rows' ``max_real`` is ``ln ρ / Ts``.

    Parameters
    ----------
    case : Case
    controller : path-like, LTI, RetrofitController, SimpleController or SampledController
        A ``.npz``/``.mat`` file (arrays A, B, C, D; with ``dt``: discrete time) or a controller object.
    n_environments : int
        Number of random admissible environments.
    seed : int
        Seed of the random environments.
    max_order : int
        Largest order of the random dynamic environments.
    jobs, scheduler, cache : optional
        The loops are judged in chunks of :data:`CHECK_CHUNK` environments, tasks of a
        :class:`~retrofit_control.workflows.parallel.StudyRunner` (local processes, a Dask cluster, a task
        cache); the rows are the serial run's whatever the backend.
    runner : StudyRunner, optional
        Run the chunks on this runner instead.

    Returns
    -------
    CheckResult

    Raises
    ------
    ParameterError
        ``n_environments`` or ``seed`` out of range, or ``n_environments = 0`` for a case without an
        environment (nothing would be checked).
    """
    config = check_config(case, controller, n_environments, seed, max_order=max_order)
    return run_check(CHECK_STUDY, config, jobs=jobs, scheduler=scheduler, cache=cache, runner=runner)


def run_check(
    study: Study,
    config: Any,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    cache: str | os.PathLike | None = None,
    runner: StudyRunner | None = None,
) -> Any:
    """Run a check study on ``runner``, or on a runner of ``jobs``, ``scheduler`` and ``cache`` opened and closed here.

    Parameters
    ----------
    study : Study
        :data:`CHECK_STUDY` or :data:`~retrofit_control.workflows.operators.case.MULTI_CHECK_STUDY`.
    config : object
        Its configuration.
    jobs, scheduler, cache : optional
        The runner's (:class:`~retrofit_control.workflows.parallel.StudyRunner`), when ``runner`` is not given.
    runner : StudyRunner, optional
        Run the chunks on this runner instead (left open).

    Returns
    -------
    CheckResult or MultiCheckResult
        The ``"check"`` entry of the study's results.
    """
    return run_study(study, config, runner=runner, jobs=jobs, scheduler=scheduler, cache=cache)["check"]


@dataclass(frozen=True, eq=False)
class CheckConfig:
    """What a check closes: the subsystem, the controller and the environments (in row order).

    Attributes
    ----------
    subsystem : Subsystem
        G of the case.
    controller : LTI or SampledController
        u = +K(y, w, v) (a sampled controller: its sampled-data loops are judged).
    environments : tuple of (str, str, Environment)
        ``(name, family, Ḡ)``: the case's environment (family ``"given"``) first, then the random ones.
    seed : int
        Seed of the random environments.
    """

    subsystem: Any
    controller: Any
    environments: tuple
    seed: int = 0


def check_config(
    case: Case,
    controller: str | os.PathLike | LTI | RetrofitController | SimpleController,
    n_environments: int = 20,
    seed: int = 0,
    *,
    max_order: int = 8,
) -> CheckConfig:
    """The configuration of a check: the controller read and fitted to the case, the environments drawn.

    Parameters
    ----------
    case : Case
        The case (its subsystem and, if any, its environment).
    controller : path-like, LTI, RetrofitController, SimpleController or SampledController
        As :func:`check_controller`.
    n_environments : int
        Number of random admissible environments.
    seed : int
        Seed of the random environments.
    max_order : int
        Largest order of the random dynamic environments.

    Returns
    -------
    CheckConfig

    Raises
    ------
    ParameterError
        ``n_environments`` or ``seed`` out of range, or nothing to check.
    """
    expect_type(case, Case, "case", owner="check_controller")
    n_environments, seed = check_counts(n_environments, seed, case.environment is not None)
    if isinstance(controller, str | os.PathLike):
        K = load_controller(controller, case, sampled=True)  # a file with dt: the sampled-data loop
    else:
        K = as_sampled_controller(controller) or controller_lti(controller)
    G = case.subsystem
    envs: list[tuple[str, str, Environment]] = []
    if case.environment is not None:
        envs.append((case.files["environment"] or "environment", "given", case.environment))
    for re_ in random_environments(G, n_environments, seed=seed, reference=case.environment, max_order=max_order):
        envs.append((re_.environment.name, re_.family, re_.environment))
    return CheckConfig(G, K, tuple(envs), seed)


def check_plan(config: CheckConfig) -> Plan:
    """The tasks of a check: the environments in chunks of :data:`CHECK_CHUNK`; returns every row, in order.

    Parameters
    ----------
    config : CheckConfig
        The check.

    Returns
    -------
    generator
        One stage of ``(G, K, [(name, family, Ḡ), ...])`` tasks (:func:`check_chunk`).
    """
    return chunk_plan((config.subsystem, config.controller), config.environments)


def chunk_plan(head: tuple, environments: Sequence) -> Plan:
    """The one stage of a check: ``(*head, chunk)`` tasks, the environments in chunks of :data:`CHECK_CHUNK`.

    Parameters
    ----------
    head : tuple
        What every task carries before its chunk (the subsystem and the controller, or the network, the
        controllers and the sets of them).
    environments : sequence
        The environments (or rests), in row order.

    Returns
    -------
    generator
        One stage of tasks; returns the rows of every chunk, in order.
    """
    envs = list(environments)
    parts = yield [(*head, envs[i : i + CHECK_CHUNK]) for i in range(0, len(envs), CHECK_CHUNK)]
    return [row for part in parts for row in part]


def check_chunk(task: tuple) -> list[CheckRow]:
    """The judge of a check: one loop verdict per environment of a chunk ``(G, K, [(name, family, Ḡ), ...])``.

    Parameters
    ----------
    task : tuple
        The subsystem, the controller and the chunk's environments.

    Returns
    -------
    list of CheckRow
        One row per environment (:func:`~retrofit_control.analysis.evaluation.evaluate_loop`).
    """
    G, K, envs = task
    rows = []
    for name, family, E in envs:
        v = evaluate_loop(G, E, K)
        rows.append(CheckRow(name, family, E.n_states, v.stable, float(v.max_real), float(v.hinf), v.worst_eigenvalue,
                             verdict=v.status, reason=v.reason, certified=bool(v.verdict and v.verdict.certified)))
    return rows


def check_results(config: CheckConfig, rows: list) -> dict:
    """The results of a check: ``{"check": CheckResult, **its summary, "rows": [row JSON …]}``.

    Parameters
    ----------
    config : CheckConfig
        The check.
    rows : list of CheckRow
        The rows, in environment order.

    Returns
    -------
    dict
        The :class:`CheckResult` under ``"check"``, and the JSON of ``retrofit check --json``.
    """
    K = config.controller
    Ts = getattr(K, "sample_time", None)
    res = CheckResult(rows=list(rows), seed=config.seed, sample_time=Ts, method=getattr(K, "method", None) if Ts else None)
    return {"check": res, **res.summary(), "rows": [r.as_json() for r in rows]}


#: ``retrofit check`` with many environments, as a study (:mod:`retrofit_control.workflows.study`).
CHECK_STUDY = Study("check", CheckConfig, check_plan, check_chunk, check_results)

__all__ = ["CHECK_CHUNK", "CHECK_STUDY", "CheckConfig", "CheckResult", "CheckRow", "check_chunk", "check_config",
           "check_controller", "check_counts", "check_plan", "check_results", "chunk_plan", "run_check"]
