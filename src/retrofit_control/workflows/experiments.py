"""The numerical experiments of Sections 2.3 and 4 as a sweep of independent points (issue 3).

Pure computation: no plotting, no command line.  Every point is a plain ``dict`` task handled by the
module-level :func:`compute_point`, so :func:`retrofit_control.parallel.run_tasks` can ship it to
worker processes.  :func:`run_experiments` builds the task lists, runs them and returns plain
``dict`` / ``list`` results (JSON-ready after :func:`to_jsonable`), plus the impulse responses the
figures need.

Contents of a run (see :class:`SweepConfig`):

* ``performance`` — for each (k_c, α, model): the H∞ design (eq. Jalp) for G⁺ (eq. defGpls), the
  retrofit controller of Theorem 3.3 (eq. ssK), ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of Theorem 3.2
  (eq. Tul2), the simple controller u = K̂(y, w) of eq. (worec) and the network without control
  (Fig. 8).  The design for model ``"none"`` (Ḡ_apx = 0) does not depend on k_c: it is computed once
  per α and reused.
* ``modeling_error`` — ‖Ḡ − Ḡ_apx‖∞ absolute and relative to ‖Ḡ‖∞ (eq. modeler, Fig. 7).
* ``sensitivity`` — the α = 0.2 / 0.01 no-model design for ε_n = ε_x = ε ∈ {1e-4, …, 1e-1} at
  k_c = 1, 4, 10: does the regularization decide the simple controller's stability (Fig. 4)?
* ``dc`` — ž at ω = 0 for balanced-truncation vs DC-matched models at α = 0.01, and the check of the
  formula ‖ž(0)‖ = √6/ΣD_i · |Σd + Σu(0)|.
* ``claims`` — each observation of Sections 2.3 and 4 judged from the numbers by a stated rule.
* ``identification`` — the identification study of issue 6
  (:func:`retrofit_control.identification_study.run_identification_study`: Ḡ_apx identified from
  simulated (w, v) records vs record length and order, stress cases, grounding), run as one more point
  of the sweep, with its own ``claims`` (:func:`identification_claims`).

Model names: ``"none"``, ``"static"``, ``"bt<n>"`` (balanced truncation of order n), ``"dc<n>"``
(DC-matched singular-perturbation reduction of order n).
"""

from __future__ import annotations

import math
import re
import time
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from retrofit_control.analysis.evaluation import (
    cascade,
    evaluate_controller,
    evaluate_retrofit,
    no_control_hinf,
    simulate,
)
from retrofit_control.envmodels.reduction import (
    ReducedModel,
    balanced_truncation,
    dc_matched_reduction,
    hankel_singular_values,
    static_model,
)
from retrofit_control.errors import RetrofitError
from retrofit_control.linalg.norms import NormFallbackWarning, hinf_norm, remove_hidden_marginal_modes
from retrofit_control.model.interconnect import modeling_error
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import DEFAULT_EPS_N, DEFAULT_EPS_X, ModuleController, Regularization
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.parallel import run_tasks

#: The paper's four model families of Fig. 8 (columns).
PAPER_MODELS = ("none", "static", "bt2", "bt8")
#: Extra models of the full sweep.
EXTRA_MODELS = ("bt4", "dc8")
#: Models of the modeling-error figure (Fig. 7): orders 0, 2, 4, 8 and the DC-matched ones.
ERROR_MODELS = ("static", "bt2", "bt4", "bt8", "dc2", "dc8")
#: Full k_c grid: 0.5, 1.0, …, 10.
FULL_KC = tuple(0.5 * k for k in range(1, 21))
QUICK_KC = (1.0, 4.0, 10.0)
ALPHAS = (0.2, 0.01)
SENSITIVITY_EPS = (1e-4, 1e-3, 1e-2, 1e-1)
SENSITIVITY_KC = (1.0, 4.0, 10.0)
DC_MODELS = ("bt2", "dc2", "bt8", "dc8")
DC_KC = (1.0, 4.0, 10.0)
DC_ALPHA = 0.01
#: Impulse responses: Fig. 4 (no model, k_c = 1, 4, 10) and Fig. 9 (k_c = 10, static / bt2 / bt8), α = 0.2.
FIG4_KC = (1.0, 4.0, 10.0)
FIG9_MODELS = ("static", "bt2", "bt8")
RESPONSE_ALPHA = 0.2
RESPONSE_T = (0.0, 20.0, 1001)

#: "Comparable" performance: within this relative distance of the assumed level γ̂⁺.
COMPARABLE_RTOL = 0.10
#: "Most cases": strictly more than this fraction.
MOST_FRACTION = 0.5
#: "Generally": at least this fraction of the cases.
GENERALLY_FRACTION = 0.8
#: Values of :attr:`SweepConfig.identification`.
IDENTIFICATION_MODES = ("full", "quick", None)


@dataclass(frozen=True)
class SweepConfig:
    """What :func:`run_experiments` computes.

    Attributes
    ----------
    kcs : tuple of float
        Coupling constants k_c of the performance and modeling-error sweeps.
    alphas : tuple of float
        Control weights α of eq. (Jalp).
    models : tuple of str
        Environment models of the performance sweep.
    error_models : tuple of str
        Models of the modeling-error table.
    eps : float
        Regularization ε_n = ε_x of the main designs.
    sensitivity_eps, sensitivity_kc : tuple of float
        The regularization sensitivity table.
    dc_models, dc_kc : tuple
        The steady-state (ω = 0) analysis, at α = 0.01.
    responses : bool
        Compute the impulse responses of Figs. 4 and 9.
    identification : {"full", "quick", None}
        The identification study (issue 6): its full grid, its quick grid, or none.
    """

    kcs: tuple = FULL_KC
    alphas: tuple = ALPHAS
    models: tuple = PAPER_MODELS + EXTRA_MODELS
    error_models: tuple = ERROR_MODELS
    eps: float = DEFAULT_EPS_N
    sensitivity_eps: tuple = SENSITIVITY_EPS
    sensitivity_kc: tuple = SENSITIVITY_KC
    dc_models: tuple = DC_MODELS
    dc_kc: tuple = DC_KC
    responses: bool = True
    identification: str | None = "full"

    def __post_init__(self) -> None:
        if self.identification not in IDENTIFICATION_MODES:
            raise ValueError(f"identification must be one of {IDENTIFICATION_MODES}, got {self.identification!r}")

    @classmethod
    def quick(cls) -> SweepConfig:
        """``--quick``: k_c ∈ {1, 4, 10}, both α, the four paper models, the quick identification study
        (every table and figure kept)."""
        return cls(kcs=QUICK_KC, models=PAPER_MODELS, identification="quick")


# ----------------------------------------------------------------------------- models
_MODEL_RE = re.compile(r"^(none|static|bt(\d+)|dc(\d+))$")


def model_order(name: str) -> int:
    """State dimension n̄_apx of a model name (``none`` and ``static``: 0)."""
    m = _MODEL_RE.match(name)
    if not m:
        raise ValueError(f"unknown model name {name!r}; use none, static, bt<n> or dc<n>")
    return int(m.group(2) or m.group(3) or 0)


def build_model(environment, name: str) -> tuple[ReducedModel | None, list[str]]:
    """Ḡ_apx named ``name`` from Ḡ (Section 4), with the warnings it raised (never raised here).

    Returns ``(None, [])`` for ``"none"`` (Ḡ_apx = 0, the existing retrofit control of Prop. 2.2).
    """
    order = model_order(name)
    if name == "none":
        return None, []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if name == "static":
            rm = static_model(environment)
        elif name.startswith("bt"):
            rm = balanced_truncation(environment, order)
        else:
            rm = dc_matched_reduction(environment, order)
    msgs = list(rm.warnings)
    for w in caught:
        if str(w.message) not in msgs:
            msgs.append(str(w.message))
    return rm, msgs


def _f(x) -> float | None:
    """A finite float or ``None`` (JSON has no NaN/Infinity)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _reg(eps: float) -> Regularization:
    return Regularization(eps_n=float(eps), eps_x=float(eps))


# ----------------------------------------------------------------------------- points
def _design(subsystem, model, alpha: float, eps: float) -> ModuleController:
    return design_hinf(subsystem, model, alpha=alpha, regularization=_reg(eps))


def _point_setup(task: dict):
    """The network at ``task["kc"]``, the model ``task["model"]`` (``None`` for "none"), the H∞ design
    (``task["design"]`` when the caller computed it once for several points) and the model's warnings."""
    net = paper_network(task["kc"])
    rm, warn = build_model(net.environment, task["model"])
    M = rm.model if rm is not None else None
    K = task.get("design") or _design(net.subsystem, M, task["alpha"], task["eps"])
    return net, M, K, warn


def _performance(task: dict) -> dict:
    try:
        return _performance_point(task)
    except RetrofitError as exc:  # a failed design is a result to report, not a crash
        return {
            "kc": float(task["kc"]),
            "alpha": float(task["alpha"]),
            "model": task["model"],
            "model_order": model_order(task["model"]),
            "error": str(exc),
            "design_gamma": None,
            "j_alpha": None,
            "no_control_hinf": None,
            "retrofit": {"stable": None, "hinf": None, "gamma_hat": None, "gamma_check": None, "bounds_hold": None},
            "simple": {"stable": None, "hinf": None},
            "warnings": [],
            "seconds": {"design": None, "evaluation": None},
        }


def _performance_point(task: dict) -> dict:
    kc, alpha, name = task["kc"], task["alpha"], task["model"]
    t0 = time.perf_counter()
    net, M, K, warn = _point_setup(task)
    G, E = net.subsystem, net.environment
    t1 = time.perf_counter()
    R = retrofit_controller(G, K, M)
    perf = evaluate_retrofit(G, E, R)
    s_stable, s_hinf, s_mr = evaluate_controller(G, E, simple_controller(G, K))
    t2 = time.perf_counter()
    return {
        "kc": float(kc),
        "alpha": float(alpha),
        "model": name,
        "model_order": model_order(name),
        "design_gamma": _f(K.gamma),
        "j_alpha": _f(K.j_alpha),
        "design_iterations": int(K.iterations),
        "regularization": {"eps_n": K.regularization.eps_n, "eps_x": K.regularization.eps_x},
        "no_control_hinf": None if task.get("skip_no_control") else _f(no_control_hinf(G, E)),
        "retrofit": {
            "stable": bool(perf.stable),
            "hinf": _f(perf.hinf),
            "gamma_hat": _f(perf.gamma_hat),
            "gamma_check": _f(perf.gamma_check),
            "bounds_hold": bool(perf.bounds_hold),
            "max_real": _f(perf.max_real),
        },
        "simple": {"stable": bool(s_stable), "hinf": _f(s_hinf) if s_stable else None, "max_real": _f(s_mr)},
        "warnings": warn,
        "seconds": {"design": None if "design" in task else t1 - t0, "evaluation": t2 - t1},
    }


def _robust_hinf(lti) -> tuple[float | None, str | None]:
    """‖·‖∞ and a note when SLICOT AB13DD needed the fallback of :mod:`.norms` (``None``: it did not)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NormFallbackWarning)
        try:
            value = hinf_norm(lti)
        except RetrofitError as exc:
            return None, str(exc).replace("\n", " ")
    notes = [str(c.message) for c in caught if issubclass(c.category, NormFallbackWarning)]
    return value, ("; ".join(notes) or None)


def _modeling_error(task: dict) -> list[dict]:
    kc = task["kc"]
    net = paper_network(kc)
    G, E = net.subsystem, net.environment
    norm_e = hinf_norm(E.as_lti())
    hsv = hankel_singular_values(E)
    no_control = _f(no_control_hinf(G, E))
    rows = []
    for name in task["models"]:
        rm, warn = build_model(E, name)
        err, note = _robust_hinf(modeling_error(E, rm.model).as_lti())
        if note:
            warn = [*warn, f"‖Ḡ − Ḡ_apx‖∞ at k_c = {kc:g}: {note}"]
        rows.append(
            {
                "kc": float(kc),
                "model": name,
                "order": model_order(name),
                "hinf": _f(err),
                "relative": _f(err / norm_e) if err is not None else None,
                "environment_hinf": _f(norm_e),
                "no_control_hinf": no_control,
                "warnings": warn,
                "hsv": [float(h) for h in hsv[:12]],
            }
        )
    return rows


def _sensitivity(task: dict) -> list[dict]:
    eps, alpha = task["eps"], task["alpha"]
    nets = [paper_network(kc) for kc in task["kcs"]]
    G0 = nets[0].subsystem  # G does not depend on k_c
    try:
        K = _design(G0, None, alpha, eps)
    except RetrofitError as exc:  # reported in the table, not fatal
        diag = _diagnose_rejection(G0, alpha, eps)
        return [
            {
                "eps": float(eps),
                "alpha": float(alpha),
                "kc": float(kc),
                "model": "none",
                "error": str(exc),
                "diagnosis": diag,
                "design_gamma": None,
                "j_alpha": None,
                "retrofit_stable": None,
                "retrofit_hinf": None,
                "simple_stable": None,
                "simple_hinf": None,
                "simple_max_real": None,
            }
            for kc in task["kcs"]
        ]
    rows = []
    for kc, net in zip(task["kcs"], nets):
        G, E = net.subsystem, net.environment
        perf = evaluate_retrofit(G, E, retrofit_controller(G, K, None))
        s_stable, s_hinf, s_mr = evaluate_controller(G, E, simple_controller(G, K))
        rows.append(
            {
                "eps": float(eps),
                "alpha": float(alpha),
                "kc": float(kc),
                "model": "none",
                "design_gamma": _f(K.gamma),
                "j_alpha": _f(K.j_alpha),
                "retrofit_stable": bool(perf.stable),
                "retrofit_hinf": _f(perf.hinf),
                "simple_stable": bool(s_stable),
                "simple_hinf": _f(s_hinf) if s_stable else None,
                "simple_max_real": _f(s_mr),
            }
        )
    return rows


def _diagnose_rejection(subsystem, alpha: float, eps: float, gamma: float = 2.0) -> dict:
    """Why the verified γ iteration rejected a design: SB10FD's controller at a generous γ (the synthesis
    that :func:`~retrofit_control.module_controller.design_hinf` iterates; the key stays ``"sb10ad"``).

    Returns the spectral abscissa of the regularized closed loop and the stability margin
    (``norms.STABILITY_TOL`` × scale of A) that :func:`~retrofit_control.norms.is_stable` applies.
    """
    import slycot

    from retrofit_control.linalg.lti import LTI
    from retrofit_control.linalg.norms import STABILITY_TOL, _scale, spectral_abscissa
    from retrofit_control.model.interconnect import plus_subsystem
    from retrofit_control.model.systems import Environment
    from retrofit_control.synthesis.module_controller import generalized_plant, lft_closed_loop

    d = subsystem.dims
    plus = plus_subsystem(subsystem, Environment.zero(d.v, d.w))
    plant, sz = generalized_plant(plus, alpha, _reg(eps))
    try:
        out = slycot.sb10fd(
            plant.n_states, plant.n_inputs, plant.n_outputs, sz["nu"], sz["ny"], gamma, plant.A, plant.B, plant.C, plant.D
        )
    except Exception as exc:  # noqa: BLE001 - slycot signals infeasibility by exceptions
        return {"gamma": gamma, "sb10ad": f"failed: {exc}"}
    K = LTI(out[0], out[1], out[2], out[3])
    cl = lft_closed_loop(plant, sz, K)
    return {
        "gamma": gamma,
        "sb10ad": "returned a controller",
        "closed_loop_spectral_abscissa": float(spectral_abscissa(cl.A)),
        "stability_margin": float(STABILITY_TOL * _scale(cl.A)),
    }


def _dc_gain(lti) -> np.ndarray:
    """Transfer matrix at s = 0 after removing marginal modes hidden from the output or input."""
    A, B, C, rep = remove_hidden_marginal_modes(lti.A, lti.B, lti.C)
    if not rep.stable:
        return np.full((lti.n_outputs, lti.n_inputs), np.nan)
    return lti.D - C @ np.linalg.solve(A, B)


def _dc(task: dict) -> dict:
    kc, alpha, name = task["kc"], task["alpha"], task["model"]
    net, M, K, warn = _point_setup(task)
    G, E = net.subsystem, net.environment
    R = retrofit_controller(G, K, M)
    cas = cascade(G, E, R)
    d = G.dims
    pz, pw, pv = d.z, d.w, d.v
    zcheck0 = _dc_gain(cas.zcheck).real  # (dim z, dim d)
    zhat0 = _dc_gain(cas.zhat).real
    u0 = _dc_gain(cas.upstream).real[pz + pw + pv :]  # d → u at DC (upstream output u)
    sum_D = float(sum(net.graph.nodes[v].get("D", 0.2) for v in net.graph.nodes))
    lhs = np.linalg.norm(zcheck0, axis=0)  # ‖ž(0)‖ for a unit constant d_k
    rhs = math.sqrt(pz) / sum_D * np.abs(1.0 + u0.sum(axis=0))
    # 1ᵀ Ḡ_apx(0): momentum conservation of the model (0 for the true environment)
    g0_model = _dc_gain(M.as_lti()) if M.n_states else M.D
    g0_true = _dc_gain(E.as_lti())
    omega = np.logspace(-5, 1.5, 150)
    fr = cas.zcheck.freqresp(omega)
    zcheck_sigma = [float(np.linalg.svd(f, compute_uv=False)[0]) for f in fr]
    perf = evaluate_retrofit(G, E, R, cas)
    return {
        "kc": float(kc),
        "alpha": float(alpha),
        "model": name,
        "zcheck0_norm": [float(x) for x in lhs],
        "zcheck0_sigma_max": float(np.linalg.svd(zcheck0, compute_uv=False)[0]),
        "zhat0_sigma_max": float(np.linalg.svd(zhat0, compute_uv=False)[0]),
        "formula": [float(x) for x in rhs],
        "formula_max_abs_error": float(np.max(np.abs(lhs - rhs))),
        "sum_u0": [float(x) for x in u0.sum(axis=0)],
        "sum_D": sum_D,
        "model_momentum": float(np.max(np.abs(np.ones(g0_model.shape[0]) @ g0_model))),
        "true_momentum": float(np.max(np.abs(np.ones(g0_true.shape[0]) @ g0_true))),
        "gamma_check": _f(perf.gamma_check),
        "hinf": _f(perf.hinf),
        "omega": [float(w) for w in omega],
        "zcheck_sigma": zcheck_sigma,
        "warnings": warn,
    }


def _response(task: dict) -> dict:
    kc, alpha, name = task["kc"], task["alpha"], task["model"]
    net, M, K, warn = _point_setup(task)
    G, E = net.subsystem, net.environment
    t = np.linspace(*RESPONSE_T[:2], int(RESPONSE_T[2]))
    S = simple_controller(G, K)
    ret = simulate(G, E, retrofit_controller(G, K, M), t, impulse=0)
    none = simulate(G, E, None, t, impulse=0)
    simple = simulate(G, E, S, t, impulse=0)
    s_stable = evaluate_controller(G, E, S)[0]
    # ẑ and ž of the network without control: no controller, Ḡ_apx = 0, so ẑ is G's own response and
    # ž the environment's contribution (Fig. 4, red lines of the middle and bottom panels).
    from retrofit_control.synthesis.module_controller import module_controller_from_matrices

    nu, ny = G.dims.u, G.dims.y + G.dims.w
    zero_K = module_controller_from_matrices(
        G, np.zeros((0, 0)), np.zeros((0, ny)), np.zeros((nu, 0)), np.zeros((nu, ny)), require_stabilizing=False
    )
    open_ = simulate(G, E, retrofit_controller(G, zero_K, None), t, impulse=0)
    return {
        "kc": float(kc),
        "alpha": float(alpha),
        "model": name,
        "t": t,
        "retrofit": {"z": ret.z, "zhat": ret.zhat, "zcheck": ret.zcheck},
        "none": {"z": none.z, "zhat": open_.zhat, "zcheck": open_.zcheck},
        "simple": {"z": simple.z, "stable": bool(s_stable)},
        "warnings": warn,
    }


def _identification(task: dict) -> dict:
    from retrofit_control.workflows.identification_study import run_identification_study

    with warnings.catch_warnings():  # truncation ties of the reference models; the study records its own
        warnings.simplefilter("ignore")
        return run_identification_study(quick=task["mode"] == "quick")


_KINDS: dict[str, Callable[[dict], object]] = {
    "design": lambda task: _design(paper_network(1.0).subsystem, None, task["alpha"], task["eps"]),
    "performance": _performance,
    "modeling_error": _modeling_error,
    "sensitivity": _sensitivity,
    "dc": _dc,
    "response": _response,
    "identification": _identification,
}


def compute_point(task: dict):
    """Compute one independent point of the sweep; module-level so that it pickles.

    Parameters
    ----------
    task : dict
        ``{"kind": ..., ...}`` with kind ``"design"`` (the no-model design, eq. Jalp with Ḡ_apx = 0),
        ``"performance"`` (one (k_c, α, model) point of Fig. 8), ``"modeling_error"`` (one k_c of
        Fig. 7), ``"sensitivity"`` (one (ε, α)), ``"dc"`` (one (k_c, model) of the ω = 0 analysis) or
        ``"response"`` (one impulse response of Figs. 4 / 9) or ``"identification"`` (the whole
        identification study, ``{"mode": "full" | "quick"}``).

    Returns
    -------
    dict or list of dict or ModuleController
    """
    return _KINDS[task["kind"]](task)


# ----------------------------------------------------------------------------- the run
def run_experiments(
    config: SweepConfig | None = None,
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
    total: Callable[[int], None] | None = None,
) -> dict:
    """Run every experiment of Sections 2.3 and 4 (Figs. 4, 7, 8, 9 and the extra tables).

    Parameters
    ----------
    config : SweepConfig, optional
        Defaults to the full sweep.
    jobs, scheduler : optional
        Passed to :func:`retrofit_control.parallel.run_tasks`.
    progress : callable, optional
        Called with the number of finished points.
    total : callable, optional
        Called once with the total number of points, before the first one runs.

    Returns
    -------
    dict
        ``config``, ``performance``, ``modeling_error``, ``sensitivity``, ``dc``, ``dc_check``,
        ``claims``, ``warnings``, ``timing``, ``identification`` (the study's dict plus its ``claims``;
        ``None`` when ``config.identification`` is ``None``) and ``responses`` (numpy arrays; not JSON).
    """
    cfg = config or SweepConfig()
    t_start = time.perf_counter()
    eps = cfg.eps
    designs_tasks = [{"kind": "design", "alpha": a, "eps": eps} for a in cfg.alphas]
    if cfg.responses and RESPONSE_ALPHA not in cfg.alphas:
        designs_tasks.append({"kind": "design", "alpha": RESPONSE_ALPHA, "eps": eps})
    # ‖T_zd‖∞ without control depends on k_c only: computed once per k_c with the modeling errors.
    perf_tasks = [
        {"kind": "performance", "kc": kc, "alpha": a, "model": m, "eps": eps, "skip_no_control": True}
        for a in cfg.alphas
        for m in cfg.models
        for kc in cfg.kcs
    ]
    err_tasks = [{"kind": "modeling_error", "kc": kc, "models": list(cfg.error_models)} for kc in cfg.kcs]
    sens_tasks = [
        {"kind": "sensitivity", "eps": e, "alpha": a, "kcs": list(cfg.sensitivity_kc)}
        for a in cfg.alphas
        for e in cfg.sensitivity_eps
    ]
    dc_tasks = [
        {"kind": "dc", "kc": kc, "alpha": DC_ALPHA, "model": m, "eps": eps} for kc in cfg.dc_kc for m in cfg.dc_models
    ]
    resp_tasks = []
    if cfg.responses:
        resp_tasks = [
            {"kind": "response", "kc": kc, "alpha": RESPONSE_ALPHA, "model": "none", "eps": eps} for kc in FIG4_KC
        ] + [{"kind": "response", "kc": 10.0, "alpha": RESPONSE_ALPHA, "model": m, "eps": eps} for m in FIG9_MODELS]
    # the identification study is one long point: first in the queue, so that it overlaps the sweep
    ident_tasks = [{"kind": "identification", "mode": cfg.identification}] if cfg.identification else []
    groups = (ident_tasks, perf_tasks, err_tasks, sens_tasks, dc_tasks, resp_tasks)
    n_points = sum(len(g) for g in groups[1:])
    if total:
        total(len(designs_tasks) + len(ident_tasks) + n_points)
    kw = {"jobs": jobs, "progress": progress}
    if scheduler is not None:
        kw["scheduler"] = scheduler
    designs = run_tasks(compute_point, designs_tasks, **kw)
    none_design = {t["alpha"]: k for t, k in zip(designs_tasks, designs)}
    for task in perf_tasks + resp_tasks:
        if task["model"] == "none":
            task["design"] = none_design[task["alpha"]]
    t_designs = time.perf_counter()
    results = iter(run_tasks(compute_point, [task for g in groups for task in g], **kw))
    t_end = time.perf_counter()
    ident, performance, err_rows, sens_rows, dc, responses = ([next(results) for _ in g] for g in groups)
    identification = ident[0] if ident else None
    if identification:
        identification["claims"] = identification_claims(identification)
    modeling = [row for rows in err_rows for row in rows]
    sensitivity = [row for rows in sens_rows for row in rows]
    nc = {row["kc"]: row["no_control_hinf"] for row in modeling}
    for row in performance:
        if row["no_control_hinf"] is None and not row.get("error"):
            if row["kc"] not in nc:  # no modeling-error rows (empty error_models): once per k_c here
                net = paper_network(row["kc"])
                nc[row["kc"]] = _f(no_control_hinf(net.subsystem, net.environment))
            row["no_control_hinf"] = nc[row["kc"]]
    run_warnings = _collect_warnings(performance, modeling, dc)
    out = {
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()},
        "regularization": {"eps_n": eps, "eps_x": eps, "defaults": {"eps_n": DEFAULT_EPS_N, "eps_x": DEFAULT_EPS_X}},
        "performance": performance,
        "modeling_error": modeling,
        "sensitivity": sensitivity,
        "dc": dc,
        "dc_check": dc_check(dc),
        "warnings": run_warnings,
        "timing": {
            "points": n_points,
            "designs_seconds": t_designs - t_start,
            "sweep_seconds": t_end - t_designs,
            "total_seconds": t_end - t_start,
            "identification_seconds": identification["seconds"] if identification else None,
            "jobs": jobs,
        },
        "identification": identification,
        "responses": responses,
    }
    out["claims"] = judge_claims(out)
    return out


def _collect_warnings(performance, modeling, dc) -> list[dict]:
    seen: dict[tuple, dict] = {}
    for rows in (performance, modeling, dc):
        for r in rows:
            for w in r.get("warnings", []):
                key = (r["model"], w)
                if key not in seen:
                    seen[key] = {"model": r["model"], "message": w, "kc": []}
                if r["kc"] not in seen[key]["kc"]:
                    seen[key]["kc"].append(r["kc"])
    return list(seen.values())


def dc_check(dc_rows: list[dict], rtol: float = 1e-6) -> dict:
    """Check ‖ž(0)‖ = √6/ΣD_i · |Σd + Σu(0)| (issue 3) on every (k_c, model, d channel).

    The formula says: at ω = 0 the upstream part (G⁺ with K̂) is at rest (ẑ(0) = 0), so z(0) = ž(0)
    and the whole network, which conserves momentum, drifts at the common speed
    (Σd + Σu)/ΣD_i over all nodes, seen by the √6-norm of the six speeds in z.

    Returns
    -------
    dict
        ``holds`` (every case within ``rtol`` relative to max(1, ‖ž(0)‖)), ``max_abs_error``, ``cases``.
    """
    if not dc_rows:
        return {"holds": None, "max_abs_error": None, "cases": 0, "rtol": rtol}
    errs = []
    for r in dc_rows:
        for lhs, rhs in zip(r["zcheck0_norm"], r["formula"]):
            errs.append(abs(lhs - rhs) / max(1.0, abs(lhs)))
    return {"holds": bool(max(errs) <= rtol), "max_abs_error": float(max(errs)), "cases": len(errs), "rtol": rtol}


# ----------------------------------------------------------------------------- claims
def _fmt(x) -> str:
    return "unstable" if x is None else f"{x:.3g}"


def _comparable(value, reference, rtol: float = COMPARABLE_RTOL) -> bool:
    return value is not None and reference is not None and abs(value - reference) <= rtol * reference


def _not_comparable(rows: list[dict]) -> list[dict]:
    """Rows where the retrofit or the simple ‖T_zd‖∞ is not comparable to γ̂⁺ (claims 5 and 6)."""
    return [
        r
        for r in rows
        if not (
            _comparable(r["retrofit"]["hinf"], r["retrofit"]["gamma_hat"])
            and _comparable(r["simple"]["hinf"], r["retrofit"]["gamma_hat"])
        )
    ]


def judge_claims(results: dict) -> list[dict]:
    """Judge each observation of Sections 2.3 and 4 from the numbers, each by a stated rule.

    Returns
    -------
    list of dict
        Rows ``{"id", "claim", "source", "rule", "holds", "evidence"}``; ``holds`` is ``None`` when the
        sweep lacks the points to judge.
    """
    failed = [r for r in results["performance"] if r.get("error")]
    perf = [r for r in results["performance"] if not r.get("error")]
    err = results["modeling_error"]
    claims: list[dict] = []

    def add(cid, claim, source, rule, holds, evidence):
        claims.append({"id": cid, "claim": claim, "source": source, "rule": rule, "holds": holds, "evidence": evidence})

    # 1. retrofit always stable
    n_stable = sum(r["retrofit"]["stable"] for r in perf)
    add(
        "retrofit_stable",
        "The retrofit controller keeps the network stable in every case.",
        "Sec. 2.3 (Fig. 4), Sec. 4 (Fig. 8)",
        "every (k_c, α, model) point of the sweep is internally stable",
        n_stable == len(perf) if perf else None,
        f"{n_stable} of {len(perf)} points stable"
        + (f"; {len(failed)} points without a design (H∞ synthesis failed)" if failed else ""),
    )
    # 2. bounds of Theorem 3.2
    n_b = sum(r["retrofit"]["bounds_hold"] for r in perf)
    add(
        "bounds",
        "The bounds of Theorem 3.2 hold: ‖T_zd‖∞ lies between the difference and the sum of γ̂⁺ and γ̌⁺.",
        "Theorem 3.2, eq. (Tul2)",
        "both inequalities hold at every point (relative tolerance 1e-6)",
        n_b == len(perf) if perf else None,
        f"{n_b} of {len(perf)} points",
    )
    # 3. Fig. 4: simple controller unstable at α = 0.2 without a model
    f4 = [r for r in perf if r["model"] == "none" and r["alpha"] == 0.2 and r["kc"] in FIG4_KC]
    add(
        "simple_unstable_fig4",
        "Without a model (α = 0.2), the simple controller u = K̂(y, w) destabilizes the network at k_c = 1, 4, 10.",
        "Sec. 2.3, Fig. 4",
        "the simple controller is unstable at each of k_c = 1, 4, 10 (α = 0.2, model none)",
        (all(not r["simple"]["stable"] for r in f4) if len(f4) == len(FIG4_KC) else None),
        "; ".join(
            f"k_c = {r['kc']:g}: simple "
            + (f"stable, ‖T_zd‖∞ = {_fmt(r['simple']['hinf'])}" if r["simple"]["stable"] else "unstable")
            for r in sorted(f4, key=lambda r: r["kc"])
        ),
    )
    # 4. simple unstable in most cases with no / static model
    ns = [r for r in perf if r["model"] in ("none", "static")]
    parts = []
    for m in ("none", "static"):
        for a in sorted({r["alpha"] for r in ns}, reverse=True):
            rows = [r for r in ns if r["model"] == m and r["alpha"] == a]
            if rows:
                parts.append(f"{m}, α = {a:g}: {sum(not r['simple']['stable'] for r in rows)}/{len(rows)} unstable")
    n_un = sum(not r["simple"]["stable"] for r in ns)
    add(
        "simple_unstable_most",
        "The simple controller is unstable in (almost) all cases without a model or with the static model.",
        "Sec. 4, Fig. 8 (a1, a2, b1, b2)",
        f"more than {MOST_FRACTION:.0%} of the (k_c, α) points with model none or static are unstable",
        (n_un > MOST_FRACTION * len(ns)) if ns else None,
        f"{n_un} of {len(ns)} unstable ({', '.join(parts)})",
    )
    # 5. bt2 comparable for k_c ≤ 4;  6. bt8 comparable for all k_c
    for cid, claim, source, scope, rows in (
        (
            "bt2_comparable_below_4",
            "With the 2-dim model, retrofit and simple controllers attain ‖T_zd‖∞ comparable to γ̂⁺ for k_c below about 4.",
            "Sec. 4, Fig. 8 (a3, b3)",
            "k_c ≤ 4",
            [r for r in perf if r["model"] == "bt2" and r["kc"] <= 4.0 + 1e-9],
        ),
        (
            "bt8_comparable_all",
            "With the 8-dim model, retrofit and simple controllers attain comparable performance for all k_c in 0 to 10.",
            "Sec. 4, Fig. 8 (a4, b4)",
            "k_c",
            [r for r in perf if r["model"] == "bt8"],
        ),
    ):
        bad = _not_comparable(rows)
        add(
            cid,
            claim,
            source,
            f"for every {scope} and both α, retrofit and simple ‖T_zd‖∞ are within {COMPARABLE_RTOL:.0%} of γ̂⁺",
            (not bad) if rows else None,
            _failures(bad, rows),
        )
    # 7. retrofit better than no control
    better = [r for r in perf if r["retrofit"]["hinf"] is not None and r["retrofit"]["hinf"] < r["no_control_hinf"]]
    per_alpha = []
    for a in sorted({r["alpha"] for r in perf}, reverse=True):
        rows = [r for r in perf if r["alpha"] == a]
        nb = sum(1 for r in rows if r in better)
        per_alpha.append(f"α = {a:g}: {nb}/{len(rows)}")
    add(
        "retrofit_better_than_none",
        "The retrofit controller generally performs better than no control.",
        "Sec. 4, Fig. 8",
        f"retrofit ‖T_zd‖∞ < no-control ‖T_zd‖∞ in at least {GENERALLY_FRACTION:.0%} of the points",
        (len(better) >= GENERALLY_FRACTION * len(perf)) if perf else None,
        f"{len(better)} of {len(perf)} points better ({', '.join(per_alpha)})",
    )
    # 8. bt8 > 30 % error at k_c = 10
    e8 = [r for r in err if r["model"] == "bt8" and r["kc"] == 10.0]
    add(
        "bt8_error_30pct",
        "Even the 8-dim model has more than 30 % worst-case error at k_c = 10.",
        "Sec. 4, Fig. 7",
        "‖Ḡ − Ḡ_apx‖∞ / ‖Ḡ‖∞ > 0.30 for bt8 at k_c = 10",
        (e8[0]["relative"] > 0.30) if e8 else None,
        f"relative error {e8[0]['relative']:.1%} (absolute {e8[0]['hinf']:.4g})" if e8 else "k_c = 10 not in sweep",
    )
    # 9. errors decrease with order
    kcs = sorted({r["kc"] for r in err})
    err_hinf = {(r["kc"], r["model"]): r["hinf"] for r in err}
    orders = [m for m in ("static", "bt2", "bt4", "bt8") if any(r["model"] == m for r in err)]
    viol = []
    for kc in kcs:
        vals = [err_hinf[kc, m] for m in orders]
        for (ma, a), (mb, b) in zip(zip(orders, vals), zip(orders[1:], vals[1:])):
            if a is not None and b is not None and b > a * (1 + 1e-9):
                viol.append(f"k_c = {kc:g} ({ma} {a:.4g} < {mb} {b:.4g})")
    add(
        "error_decreases_with_order",
        "Modeling errors decrease as the model dimension increases.",
        "Sec. 4, Fig. 7",
        f"at every k_c, ‖Ḡ − Ḡ_apx‖∞ is non-increasing along {' → '.join(orders)}",
        (not viol) if len(orders) > 1 else None,
        "non-increasing at every k_c" if not viol else f"violated at {', '.join(viol)}",
    )
    # 10. errors increase with k_c
    viol2 = []
    for m in orders:
        vals = [err_hinf[kc, m] for kc in kcs]
        if any(a is not None and b is not None and b < a * (1 - 1e-9) for a, b in zip(vals, vals[1:])):
            viol2.append(m)
    add(
        "error_increases_with_kc",
        "Modeling errors increase as the coupling constant increases.",
        "Sec. 4, Fig. 7",
        "for each model, ‖Ḡ − Ḡ_apx‖∞ is non-decreasing along the k_c grid",
        (not viol2) if len(kcs) > 1 else None,
        "non-decreasing for every model" if not viol2 else f"not monotone for {', '.join(viol2)}",
    )
    # 11. ž grows with k_c without a model; ẑ identical
    nm = sorted([r for r in perf if r["model"] == "none"], key=lambda r: (r["alpha"], r["kc"]))
    ok_hat = all(
        len({round(r["retrofit"]["gamma_hat"], 6) for r in nm if r["alpha"] == a}) <= 1 for a in {r["alpha"] for r in nm}
    )
    grow = None
    ev = []
    for a in sorted({r["alpha"] for r in nm}, reverse=True):
        g = [r["retrofit"]["gamma_check"] for r in nm if r["alpha"] == a]
        g4 = [r["retrofit"]["gamma_check"] for r in nm if r["alpha"] == a and r["kc"] in FIG4_KC]
        mono = all(b >= a_ * (1 - 1e-9) for a_, b in zip(g, g[1:]))
        mono4 = all(b >= a_ * (1 - 1e-9) for a_, b in zip(g4, g4[1:]))
        if a == RESPONSE_ALPHA and len(g4) == len(FIG4_KC):
            grow = mono4
        ev.append(
            f"α = {a:g}: γ̌⁺ at k_c = 1, 4, 10: {', '.join(f'{x:.3g}' for x in g4)}; over the whole grid "
            f"{min(g):.3g} to {max(g):.3g}, {'monotone' if mono else 'not monotone'}"
        )
    add(
        "zcheck_grows_with_kc",
        "Without a model, ẑ is the same for every k_c while ž (γ̌⁺) grows with k_c.",
        "Sec. 2.3, Fig. 4",
        "γ̂⁺ is independent of k_c, and at α = 0.2 γ̌⁺ increases along Fig. 4's k_c = 1, 4, 10 (model none)",
        (ok_hat and grow) if (nm and grow is not None) else None,
        ("γ̂⁺ constant; " if ok_hat else "γ̂⁺ varies; ") + "; ".join(ev),
    )
    return claims


def _identified_loops(study: dict) -> list[dict]:
    """Every designed retrofit loop of the study on an identified model: ``{"where", "stable", "model_stable"}``."""
    loops = []
    for r in study["record_length"]["rows"]:
        loops.append({"where": f"record length {r['length']:g} s, k_c = {r['kc']:g}", **r})
    for r in study["order"]["rows"]:
        loops.append({"where": f"order {r['order']}, k_c = {r['kc']:g}", **r["identified"]})
    for r in study["stress"]["rows"]:
        loops.append({"where": f"stress: {r['case']}, k_c = {r['kc']:g}, seed {r['seed']}", **r})
    for r in study["grounding"]["rows"]:
        if r["model"] != "balanced truncation":
            loops.append({"where": f"grounding: {r['model']}, k_c = {r['kc']:g}", **r})
    return [x for x in loops if x.get("design_ok")]


def identification_claims(study: dict) -> list[dict]:
    """Judge the identification study (issue 6, "What to show") by stated rules, like :func:`judge_claims`.

    Parameters
    ----------
    study : dict
        From :func:`retrofit_control.identification_study.run_identification_study`.

    Returns
    -------
    list of dict
        Rows ``{"id", "claim", "source", "rule", "holds", "evidence"}``; ``holds`` is ``None`` when the
        study lacks the rows to judge.  These are claims of issue 6, not of the paper.
    """
    claims: list[dict] = []
    src = "issue 6 (identification study)"

    def add(cid, claim, rule, holds, evidence):
        claims.append({"id": cid, "claim": claim, "source": src, "rule": rule, "holds": holds, "evidence": evidence})

    loops = _identified_loops(study)
    unstable = [x for x in loops if not x["model_stable"]]
    bad = [x["where"] for x in loops if not x["retrofit_stable"]]
    add(
        "identified_retrofit_stable",
        "The retrofit controller keeps the network stable with every identified model, including unstable ones.",
        "every designed retrofit loop on an identified model (record length, order, stress, grounding) is stable",
        (not bad) if loops else None,
        f"{len(loops) - len(bad)} of {len(loops)} loops stable, {sum(x['retrofit_stable'] for x in unstable)} of "
        f"{len(unstable)} on unstable identified models" + (f"; unstable: {'; '.join(bad)}" if bad else ""),
    )
    rl = study["record_length"]
    longest = max(rl["lengths"]) if rl["lengths"] else None
    parts, ok = [], []
    for kc in rl["kcs"]:
        ref = rl["balanced_truncation"][str(kc)]["tzd"]
        row = next((r for r in rl["rows"] if r["kc"] == kc and r["length"] == longest), None)
        if row is None or ref is None:
            continue
        ok.append(row["tzd"] is not None and row["tzd"] <= ref * (1 + COMPARABLE_RTOL))
        parts.append(f"k_c = {kc:g}: {_fmt(row['tzd'])} vs {_fmt(ref)}")
    add(
        "identified_approaches_bt",
        f"With enough data (here {longest:g} s), identified models reach the performance of balanced truncation of "
        "the same order."
        if longest
        else "With enough data, identified models reach balanced-truncation performance.",
        f"retrofit ‖T_zd‖∞ with the longest record is within {COMPARABLE_RTOL:.0%} of (or below) that with balanced "
        f"truncation of order {rl['order']}, at every k_c",
        all(ok) if ok else None,
        "; ".join(parts) or "no rows",
    )
    st = [r for r in study["stress"]["rows"] if r["design_ok"]]
    n_su = sum(not r["simple_stable"] for r in st)
    add(
        "identified_simple_unstable_stress",
        "In the stress cases (bad data), the simple controller u = K̂(y, w) of the same K̂ destabilizes the network.",
        f"the simple controller is unstable in more than {MOST_FRACTION:.0%} of the designed stress cases",
        (n_su > MOST_FRACTION * len(st)) if st else None,
        f"{n_su} of {len(st)} simple loops unstable; retrofit stable in "
        f"{sum(bool(r['retrofit_stable']) for r in st)} of {len(st)}",
    )
    gr = study["grounding"]["rows"]
    plain = [r for r in gr if r["model"] == "identified"]
    fixed = [r for r in gr if r["model"] == "identified + momentum constraint"]
    add(
        "identified_grounding_fixed",
        "Identified models ground the momentum-conserving environment too, and the momentum constraint removes it.",
        "every unconstrained identified model has momentum residual > 1e-3 and loses the zero mode of G⁺; every "
        "constrained one has residual < 1e-8 and keeps it",
        (
            all(r["momentum_residual"] > 1e-3 and not r["zero_mode_kept"] for r in plain)
            and all(r["momentum_residual"] < 1e-8 and r["zero_mode_kept"] for r in fixed)
        )
        if plain and fixed
        else None,
        "; ".join(
            f"k_c = {a['kc']:g}: residual {a['momentum_residual']:.2g} → {b['momentum_residual']:.2g}, zero mode "
            f"{'kept' if a['zero_mode_kept'] else 'lost'} → {'kept' if b['zero_mode_kept'] else 'lost'}, ‖T_zd‖∞ "
            f"{_fmt(a['tzd'])} → {_fmt(b['tzd'])}"
            for a, b in zip(plain, fixed)
        )
        or "no rows",
    )
    return claims


def _failures(bad: list[dict], rows: list[dict]) -> str:
    n = len(rows)
    if n == 0:
        return "no points in the sweep"
    if not bad:
        return f"all {n} points within the tolerance"
    per = (
        " ["
        + ", ".join(
            f"α = {a:g}: {sum(1 for r in bad if r['alpha'] == a)}/{sum(1 for r in rows if r['alpha'] == a)} outside"
            for a in sorted({r["alpha"] for r in rows}, reverse=True)
        )
        + "]"
    )
    shown = "; ".join(
        f"k_c = {r['kc']:g}, α = {r['alpha']:g}: retrofit {_fmt(r['retrofit']['hinf'])}, "
        f"simple {_fmt(r['simple']['hinf'])}, γ̂⁺ {_fmt(r['retrofit']['gamma_hat'])}"
        for r in bad[:6]
    )
    more = f" (and {len(bad) - 6} more)" if len(bad) > 6 else ""
    return f"{len(bad)} of {n} points outside{per}: {shown}{more}"


# ----------------------------------------------------------------------------- output helpers
def to_jsonable(obj):
    """Plain JSON-ready copy: numpy to lists/floats, NaN/Infinity to ``None``, tuples to lists."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, bool | np.bool_):
        return bool(obj)
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, float | np.floating):
        return _f(obj)
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


CSV_COLUMNS = (
    "kc",
    "alpha",
    "model",
    "model_order",
    "design_gamma",
    "j_alpha",
    "no_control_hinf",
    "retrofit_stable",
    "retrofit_hinf",
    "retrofit_gamma_hat",
    "retrofit_gamma_check",
    "retrofit_bounds_hold",
    "simple_stable",
    "simple_hinf",
)


def performance_table(performance: list[dict]) -> list[dict]:
    """Flat rows (``CSV_COLUMNS``) of the performance sweep; ``None`` for an unstable norm.

    A column ``retrofit_<key>`` / ``simple_<key>`` is ``row["retrofit"][key]`` / ``row["simple"][key]``.
    """

    def cell(r: dict, col: str):
        head, _, key = col.partition("_")
        return r[head][key] if head in ("retrofit", "simple") else r[col]

    return [{col: cell(r, col) for col in CSV_COLUMNS} for r in performance]


__all__ = [
    "ALPHAS",
    "CSV_COLUMNS",
    "ERROR_MODELS",
    "FULL_KC",
    "PAPER_MODELS",
    "QUICK_KC",
    "SweepConfig",
    "build_model",
    "compute_point",
    "dc_check",
    "identification_claims",
    "judge_claims",
    "model_order",
    "performance_table",
    "run_experiments",
    "to_jsonable",
]
