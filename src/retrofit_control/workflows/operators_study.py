"""The study behind ``retrofit operators``: several operators on an enlarged oscillator network.

:func:`run_operators_study` runs the grid of :class:`OperatorsConfig` (points of
:func:`~retrofit_control.workflows.operators.operators_point`, in parallel through
:func:`~retrofit_control.workflows.parallel.run_tasks`), the exact-model counterexample
(:func:`exact_model_case`) and the identification before/after check of claim B
(:func:`identification_check`), and judges the claims
(:data:`retrofit_control.workflows.operators_claims.CLAIMS`).  Each claim row says what the
cascade argument predicts (``expected``) and what was measured (``holds``); hypotheses that the cascade
says are false are listed with the counterexamples found.
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.multi import (
    evaluate_combination,
    operator_experiment,
    operator_performance,
    relative_response_change,
)
from retrofit_control.envmodels.identification import identify_environment, validate_model
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.workflows.operators import (
    OMEGA,
    cross_terms,
    design_operator,
    design_operators,
    operators_point,
)
from retrofit_control.workflows.operators_claims import CLAIMS, IDENTITY_TOL, judge
from retrofit_control.workflows.parallel import StudyRunner, run_tasks
from retrofit_control.workflows.results import to_jsonable

#: Frequencies of the identification figure's spectra.
PLOT_OMEGA = np.geomspace(1e-2, 30.0, 300)


@dataclass(frozen=True)
class OperatorsConfig:
    """The grid of the study.

    Attributes
    ----------
    points : tuple of (n_operators, k_c, α, model)
        The study points (model: an :func:`~retrofit_control.workflows.operators.operator_model` spec).
    rows, cols : int
        The grid of the rest of the network.
    exact : tuple (n_operators, k_c, α)
        The network of the exact-model counterexample.
    identification : dict
        Settings of :func:`identification_check`.
    quick : bool
    """

    points: tuple
    rows: int = 6
    cols: int = 7
    exact: tuple = (4, 4.0, 0.2)
    identification: dict = field(default_factory=dict)
    quick: bool = False

    @classmethod
    def full(cls) -> OperatorsConfig:
        """N ∈ {2, 3, 4} × k_c ∈ {1, 4, 10} × α ∈ {0.2, 0.01} × models {none, static, bt2, bt8}: 72 points."""
        pts = tuple((n, kc, a, m) for n in (2, 3, 4) for kc in (1.0, 4.0, 10.0) for a in (0.2, 0.01)
                    for m in ("none", "static", "bt2", "bt8"))
        return cls(points=pts, identification={"durations": (300.0, 1000.0), "ambient": (0.0, 0.5, 1.0), "seeds": (1, 2)})

    @classmethod
    def quick_config(cls) -> OperatorsConfig:
        """Four points: N = 4 and N = 3 at k_c = 4 with 8-state models (α = 0.2, 0.01), N = 3 static, N = 2 none."""
        pts = ((4, 4.0, 0.2, "bt8"), (3, 4.0, 0.01, "bt8"), (3, 10.0, 0.2, "static"), (2, 1.0, 0.2, "none"))
        return cls(points=pts, identification={"durations": (300.0,), "ambient": (0.0, 0.5), "seeds": (1, 2)}, quick=True)

    def tasks(self) -> list[dict]:
        """The point tasks of :func:`~retrofit_control.workflows.operators.operators_point`."""
        return [{"n_operators": n, "kc": kc, "alpha": a, "model": m, "rows": self.rows, "cols": self.cols}
                for n, kc, a, m in self.points]


# ------------------------------------------------------------------------- counterexample
@blas_pinned
def exact_model_case(n_operators: int = 4, kc: float = 4.0, alpha: float = 0.2, *, rows: int = 6, cols: int = 7) -> dict:
    """Operator 1 uses its exact environment (Δ_1 = 0): its own gap γ̌⁺_1 vanishes, its cross terms do not.

    Parameters
    ----------
    n_operators : int
        Number of operators N of :func:`~retrofit_control.model.multi_oscillators.operators_network`.
    kc : float
        Coupling k_c of each subsystem to the grid.
    alpha : float
        Control weight of operator 1's design.
    rows, cols : int
        The grid of the rest of the network.

    Returns
    -------
    dict
        Operator 1's design numbers, its own ‖T_{z_1 d_1}‖∞ and γ̂⁺, γ̌⁺, and every cross term (split).
    """
    net = operators_network(kc, n_operators, rows=rows, cols=cols)
    env = net.environment_of(0)
    d = design_operator(net.subsystems[0], env, alpha=alpha, name=net.names[0], model_spec="exact")

    perf = operator_performance(net, 0, {0: d.retrofit})
    base = evaluate_combination(net, {})
    own = {"hinf": finite_or_none(perf.hinf), "gamma_hat": finite_or_none(perf.gamma_hat),
           "gamma_check": finite_or_none(perf.gamma_check), "bounds_hold": perf.bounds_hold}
    return {"n_operators": n_operators, "kc": kc, "alpha": alpha, "operator": net.names[0],
            "model_order": env.n_states, "own": own,
            "cross_terms": cross_terms(net, {0: d.retrofit}, base.norms, split=False)}


# ----------------------------------------------------------------------- identification (B)
def _ident(ex, feedthrough, order):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify_environment(ex.w, ex.v, ex.dt, order=order, feedthrough=feedthrough).model


@blas_pinned
def identification_check(
    n_operators: int = 4,
    kc: float = 4.0,
    alpha: float = 0.2,
    model: str = "bt8",
    *,
    operator: int = 0,
    durations: tuple = (300.0,),
    ambient: tuple = (0.0, 0.5),
    seeds: tuple = (1, 2),
    order: int = 8,
    snr_db: float = 40.0,
    rows: int = 6,
    cols: int = 7,
) -> dict:
    """Claim B with data: operator i identifies Ḡ_i from (w_i, v_i) before and after the others install controllers.

    The others' controllers are designed first (``model``, ``alpha``); "after" means all of them, retrofit,
    or — for contrast — the largest set of their simple controllers that keeps the network stable.  Each
    experiment excites u_i and d_i (white, unit variance) for ``duration`` seconds, optionally with the
    others' disturbances as unmeasured white noise of standard deviation ``ambient``, and identifies an
    ``order``-state model by ERA with the feedthrough known.  Models are compared on :data:`OMEGA`
    (:func:`~retrofit_control.analysis.multi.relative_response_change`, well defined for unstable models too):
    the model identified *before* against the one identified *after*, against one identified before from
    another seed (the statistical spread), and against the true environment before and after; its NRMSE fit
    is measured on noise-free 100 s validation records taken before and after.

    Parameters
    ----------
    n_operators : int
        Number of operators N of :func:`~retrofit_control.model.multi_oscillators.operators_network`.
    kc : float
        Coupling k_c of each subsystem to the grid.
    alpha : float
        Control weight of the others' designs.
    model : str
        :func:`~retrofit_control.workflows.operators.operator_model` spec of the others' designs.
    operator : int
        i, the operator that identifies (0-based).
    durations : tuple of float
        Record lengths (s) of the experiments.
    ambient : tuple of float
        Standard deviations of the others' disturbances during the experiments (0: none).
    seeds : tuple of int
        Experiment seeds: the first for the comparison before/after, the last for the seed spread.
    order : int
        State dimension of the identified models.
    snr_db : float
        Measurement signal-to-noise ratio of w_i and v_i (dB).
    rows, cols : int
        The grid of the rest of the network.

    Returns
    -------
    dict
        ``rows`` (one per duration, ambient level and "after" scenario) and ``spectra`` (σ̄ on :data:`OMEGA`
        of the true and identified models of the first duration without ambient noise, for the figure).
    """
    net = operators_network(kc, n_operators, rows=rows, cols=cols)
    designs = design_operators(net, model, alpha=alpha)
    i = operator
    others = [k for k in range(n_operators) if k != i]
    scenarios = {"retrofit": {k: designs[k].retrofit for k in others}}
    best: tuple = ()
    for r in range(len(others), 0, -1):
        for sub in itertools.combinations(others, r):
            if evaluate_combination(net, {k: designs[k].simple for k in sub}, blocks=False, norm=False).stable:
                best = sub
                break
        if best:
            break
    if best:
        scenarios["simple"] = {k: designs[k].simple for k in best}
    true_before = net.environment_of(i)
    D = true_before.D
    s1, s2 = seeds[0], seeds[-1]
    rows_, spectra = [], {}
    val_before = operator_experiment(net, i, {}, 100.0, seed=10_001, snr_db=None)
    for T in durations:
        for amb in ambient:
            ex_b = operator_experiment(net, i, {}, T, seed=s1, snr_db=snr_db, ambient=amb)
            m_b = _ident(ex_b, D, order)
            m_b2 = _ident(operator_experiment(net, i, {}, T, seed=s2, snr_db=snr_db, ambient=amb), D, order)
            for label, ctrl in scenarios.items():
                ex_a = operator_experiment(net, i, ctrl, T, seed=s1, snr_db=snr_db, ambient=amb)
                m_a = _ident(ex_a, D, order)
                true_after = net.environment_of(i, ctrl)
                val_after = operator_experiment(net, i, ctrl, 100.0, seed=10_001, snr_db=None)
                rec = max(float(np.max(np.abs(ex_a.w - ex_b.w)) / np.max(np.abs(ex_b.w))),
                          float(np.max(np.abs(ex_a.v - ex_b.v)) / np.max(np.abs(ex_b.v))))
                rows_.append({
                    "duration": T, "ambient": amb, "after": label,
                    "others": [net.names[k] for k in ctrl],
                    "true_change": relative_response_change(true_after.as_lti(), true_before.as_lti(), OMEGA),
                    "record_change": rec,
                    "model_change": relative_response_change(m_a.as_lti(), m_b.as_lti(), OMEGA),
                    "seed_spread": relative_response_change(m_b2.as_lti(), m_b.as_lti(), OMEGA),
                    "error_before": relative_response_change(m_b.as_lti(), true_before.as_lti(), OMEGA),
                    "error_after": relative_response_change(m_b.as_lti(), true_after.as_lti(), OMEGA),
                    "fit_before_model_before": float(validate_model(m_b, val_before.w, val_before.v, 0.1)["fit_mean"]),
                    "fit_before_model_after": float(validate_model(m_b, val_after.w, val_after.v, 0.1)["fit_mean"]),
                })
                if T == durations[0] and amb == ambient[0]:
                    def sig(sys):
                        return [float(np.linalg.norm(x, 2)) for x in sys.as_lti().freqresp(PLOT_OMEGA)]

                    spectra.setdefault("true before", sig(true_before))
                    spectra.setdefault("identified before", sig(m_b))
                    spectra[f"true after ({label} others)"] = sig(true_after)
                    spectra[f"identified after ({label} others)"] = sig(m_a)
    return {"operator": net.names[i], "n_operators": n_operators, "kc": kc, "alpha": alpha, "model": model,
            "order": order, "snr_db": snr_db, "seeds": list(seeds), "omega": PLOT_OMEGA.tolist(), "rows": rows_,
            "spectra": spectra, "simple_others": [net.names[k] for k in best]}


@blas_pinned
def _identification_task(kw: dict) -> dict:
    return identification_check(**kw)


@blas_pinned
def _exact_task(kw: dict) -> dict:
    return exact_model_case(**kw)


def _dispatch(task: tuple) -> dict:
    kind, kw = task
    if kind == "point":
        return operators_point(kw)
    if kind == "exact":
        return _exact_task(kw)
    return _identification_task(kw)


def run_operators_study(
    config: OperatorsConfig | None = None,
    *,
    jobs: int = 1,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
    scheduler: str | None = None,
    cache: str | None = None,
    runner: StudyRunner | None = None,
) -> dict:
    """Run the study: every point, the exact-model case and the identification check; judge the claims.

    Parameters
    ----------
    config : OperatorsConfig, optional
        Default :meth:`OperatorsConfig.full`.
    jobs : int
        Worker processes (:func:`~retrofit_control.workflows.parallel.run_tasks`).
    progress, total : callable, optional
        ``progress(k)`` after each finished task; ``total(n)`` once with the number of tasks.
    scheduler, cache : optional
        A Dask scheduler and a task cache folder (:class:`~retrofit_control.workflows.parallel.StudyRunner`).
    runner : StudyRunner, optional
        Run the tasks on this runner (its jobs, scheduler, cache and progress) instead.

    Returns
    -------
    dict
        JSON-ready: ``settings``, ``points``, ``exact``, ``identification``, ``claims``, ``timing``.
    """
    cfg = config or OperatorsConfig.full()
    t0 = time.perf_counter()
    n, kc, a = cfg.exact
    tasks = [("exact", {"n_operators": n, "kc": kc, "alpha": a, "rows": cfg.rows, "cols": cfg.cols}),
             ("identification", {**cfg.identification, "rows": cfg.rows, "cols": cfg.cols})]
    tasks += [("point", t) for t in cfg.tasks()]
    if total is not None:
        total(len(tasks))
    runner = runner or StudyRunner(jobs=jobs, scheduler=scheduler, cache=cache, progress=progress)
    runner_start = runner.timing()
    results = run_tasks(_dispatch, tasks, runner=runner)
    exact, ident, points = results[0], results[1], results[2:]
    claims = judge(points, ident, exact)
    return to_jsonable({
        "settings": {"quick": cfg.quick, "rows": cfg.rows, "cols": cfg.cols, "points": [list(p) for p in cfg.points],
                     "exact": list(cfg.exact), "identification": dict(cfg.identification), "identity_tol": IDENTITY_TOL,
                     "omega": [float(OMEGA[0]), float(OMEGA[-1]), len(OMEGA)]},
        "points": points, "exact": exact, "identification": ident, "claims": claims,
        "timing": {"total_seconds": time.perf_counter() - t0, **runner.timing(since=runner_start)},
    })


__all__ = [
    "CLAIMS",
    "IDENTITY_TOL",
    "OperatorsConfig",
    "exact_model_case",
    "identification_check",
    "judge",
    "run_operators_study",
]
