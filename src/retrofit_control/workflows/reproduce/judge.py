"""The judge of the reproduction: one independent point, the environment models and the per-point computations.

Pure computation: no plotting, no command line.  Every point is a plain ``dict`` task handled by the
module-level :func:`compute_point` (the study's ``judge``, :mod:`retrofit_control.workflows.study`), so the
runner can ship it to worker processes.  The kinds of point (see :func:`compute_point`):

* ``design`` — the H∞ design (eq. Jalp) for G⁺ (eq. defGpls) without a model (Ḡ_apx = 0); it does not
  depend on k_c, so the run computes it once per α and passes it to the points that use it;
* ``performance`` — one (k_c, α, model) point of Fig. 8: the retrofit controller of Theorem 3.3
  (eq. ssK), ‖T_zd‖∞, γ̂⁺, γ̌⁺ and the bounds of Theorem 3.2 (eq. Tul2), the simple controller
  u = K̂(y, w) of eq. (worec);
* ``modeling_error`` — ‖Ḡ − Ḡ_apx‖∞ of every model at one k_c (eq. modeler, Fig. 7);
* ``sensitivity`` — the no-model design and both controllers for one (ε_n = ε_x = ε, α) (Fig. 4);
* ``dc`` — ž and ẑ at ω = 0 for one (k_c, model), with the terms of ``‖ž(0)‖ = √6/ΣD_i · |Σd + Σu(0)|``;
* ``response`` — one impulse response of Figs. 4 / 9;
* ``identification`` — one row of the identification study
  (:func:`~retrofit_control.workflows.reproduce.identification.identification_point`).

Model names (:func:`model_order`, :func:`build_model`): ``"none"``, ``"static"``, ``"bt<n>"`` (balanced
truncation of order n), ``"dc<n>"`` (DC-matched singular-perturbation reduction of order n).
"""

from __future__ import annotations

import math
import re
import time
import warnings
from collections.abc import Callable

import numpy as np

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.evaluation import evaluate_controller, evaluate_retrofit, no_control_hinf
from retrofit_control.envmodels.reduction import (
    ReducedModel,
    balanced_truncation,
    dc_matched_reduction,
    hankel_singular_values,
    static_model,
)
from retrofit_control.errors import NormFallbackWarning, RetrofitError
from retrofit_control.linalg import slicot
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import matrix_scale
from retrofit_control.linalg.norms import hinf_norm, remove_hidden_marginal_modes
from retrofit_control.linalg.stability import STABILITY_TOL, spectral_abscissa
from retrofit_control.model.interconnect import modeling_error, plus_subsystem
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    ModuleController,
    Regularization,
    generalized_plant,
    lft_closed_loop,
    module_controller_from_matrices,
)
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.reproduce.config import RESPONSE_T
from retrofit_control.workflows.reproduce.identification import identification_point

# ----------------------------------------------------------------------------- models
_MODEL_RE = re.compile(r"^(none|static|bt(\d+)|dc(\d+))$")


def model_order(name: str) -> int:
    """State dimension n̄_apx of a model name.

    Parameters
    ----------
    name : str
        ``"none"``, ``"static"``, ``"bt<n>"`` or ``"dc<n>"``.

    Returns
    -------
    int
        ``n`` for ``bt<n>`` / ``dc<n>``; 0 for ``none`` and ``static``.

    Raises
    ------
    ValueError
        For any other name.
    """
    m = _MODEL_RE.match(name)
    if not m:
        raise ValueError(f"unknown model name {name!r}; use none, static, bt<n> or dc<n>")
    return int(m.group(2) or m.group(3) or 0)


def build_model(environment, name: str) -> tuple[ReducedModel | None, list[str]]:
    """Ḡ_apx named ``name`` from Ḡ (Section 4), with the warnings it raised (never raised here).

    Parameters
    ----------
    environment : Environment
        The true environment Ḡ.
    name : str
        ``"none"``, ``"static"`` (Ḡ(0)), ``"bt<n>"`` (balanced truncation of order n) or ``"dc<n>"``
        (DC-matched singular-perturbation reduction of order n).

    Returns
    -------
    tuple of (ReducedModel or None, list of str)
        The model and the warning messages; ``(None, [])`` for ``"none"`` (Ḡ_apx = 0, the existing retrofit
        control of Prop. 2.2).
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


def _reg(eps: float) -> Regularization:
    return Regularization(eps_n=float(eps), eps_x=float(eps))


# ----------------------------------------------------------------------------- points
def _design(subsystem, model, alpha: float, eps: float) -> ModuleController:
    return design_hinf(subsystem, model, alpha=alpha, regularization=_reg(eps))


def network_for(task: dict, kc: float):
    """The network of a task at coupling ``kc``: :func:`~retrofit_control.model.oscillators.paper_network` with
    the task's ``"network"`` keywords (``subsystem_edges``, ``environment``; default the paper's topology A).

    Parameters
    ----------
    task : dict
        A sweep task; its optional ``"network"`` dict is passed to ``paper_network``.
    kc : float
        Coupling constant k_c.
    """
    return paper_network(kc, **(task.get("network") or {}))


#: Environment models per (k_c, environment family, model name): Ḡ does not depend on the subsystem's
#: internal edges (Section 2.3), so a topology study reuses them across subsystem graphs.
_MODEL_CACHE: dict = {}


def _cached_model(task: dict, environment, name: str):
    key = (float(task["kc"]), str((task.get("network") or {}).get("environment", "grid")), name)
    if key not in _MODEL_CACHE:
        if len(_MODEL_CACHE) > 256:
            _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = build_model(environment, name)
    rm, warn = _MODEL_CACHE[key]
    return rm, list(warn)


def _point_setup(task: dict):
    """The network at ``task["kc"]``, the model ``task["model"]`` (``None`` for "none"), the H∞ design
    (``task["design"]`` when the caller computed it once for several points) and the model's warnings."""
    net = network_for(task, task["kc"])
    rm, warn = _cached_model(task, net.environment, task["model"])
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
        "design_gamma": finite_or_none(K.gamma),
        "j_alpha": finite_or_none(K.j_alpha),
        "design_iterations": int(K.iterations),
        "regularization": {"eps_n": K.regularization.eps_n, "eps_x": K.regularization.eps_x},
        "no_control_hinf": None if task.get("skip_no_control") else finite_or_none(no_control_hinf(G, E)),
        "retrofit": {
            "stable": bool(perf.stable),
            "hinf": finite_or_none(perf.hinf),
            "gamma_hat": finite_or_none(perf.gamma_hat),
            "gamma_check": finite_or_none(perf.gamma_check),
            "bounds_hold": bool(perf.bounds_hold),
            "max_real": finite_or_none(perf.max_real),
        },
        "simple": {
            "stable": bool(s_stable),
            "hinf": finite_or_none(s_hinf) if s_stable else None,
            "max_real": finite_or_none(s_mr),
        },
        "warnings": warn,
        "seconds": {"design": None if "design" in task else t1 - t0, "evaluation": t2 - t1},
    }


def _robust_hinf(lti) -> tuple[float | None, str | None]:
    """‖·‖∞ and a note when AB13DD needed the fallback of :mod:`retrofit_control.linalg.norms` (``None``: it did not)."""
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
    net = network_for(task, kc)
    G, E = net.subsystem, net.environment
    norm_e = hinf_norm(E.as_lti())
    hsv = hankel_singular_values(E)
    no_control = finite_or_none(no_control_hinf(G, E))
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
                "hinf": finite_or_none(err),
                "relative": finite_or_none(err / norm_e) if err is not None else None,
                "environment_hinf": finite_or_none(norm_e),
                "no_control_hinf": no_control,
                "warnings": warn,
                "hsv": [float(h) for h in hsv[:12]],
            }
        )
    return rows


def _sensitivity(task: dict) -> list[dict]:
    eps, alpha = task["eps"], task["alpha"]
    nets = [network_for(task, kc) for kc in task["kcs"]]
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
                "design_gamma": finite_or_none(K.gamma),
                "j_alpha": finite_or_none(K.j_alpha),
                "retrofit_stable": bool(perf.stable),
                "retrofit_hinf": finite_or_none(perf.hinf),
                "simple_stable": bool(s_stable),
                "simple_hinf": finite_or_none(s_hinf) if s_stable else None,
                "simple_max_real": finite_or_none(s_mr),
            }
        )
    return rows


def _diagnose_rejection(subsystem, alpha: float, eps: float, gamma: float = 2.0) -> dict:
    """Why the verified γ iteration rejected a design: SB10FD's controller at a generous γ (the synthesis
    that :func:`~retrofit_control.synthesis.hinf.design_hinf` iterates; the key stays ``"sb10ad"``).

    Returns the spectral abscissa of the regularized closed loop and the stability margin
    (``STABILITY_TOL`` × scale of A) that :func:`~retrofit_control.linalg.stability.is_stable` applies.
    """
    d = subsystem.dims
    plus = plus_subsystem(subsystem, Environment.zero(d.v, d.w))
    plant, sz = generalized_plant(plus, alpha, _reg(eps))
    try:
        out = slicot.sb10fd_hinf_controller(plant.A, plant.B, plant.C, plant.D, n_u=sz["nu"], n_y=sz["ny"], gamma=gamma)
    except Exception as exc:  # noqa: BLE001 - slycot signals infeasibility by exceptions
        return {"gamma": gamma, "sb10ad": f"failed: {exc}"}
    K = LTI(out[0], out[1], out[2], out[3])
    cl = lft_closed_loop(plant, sz, K)
    return {
        "gamma": gamma,
        "sb10ad": "returned a controller",
        "closed_loop_spectral_abscissa": float(spectral_abscissa(cl.A)),
        "stability_margin": float(STABILITY_TOL * matrix_scale(cl.A)),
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
        "gamma_check": finite_or_none(perf.gamma_check),
        "hinf": finite_or_none(perf.hinf),
        "omega": [float(w) for w in omega],
        "zcheck_sigma": zcheck_sigma,
        "warnings": warn,
    }


def _response(task: dict) -> dict:
    from retrofit_control.analysis.simulation import simulate  # scipy.integrate: only the responses need it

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
    nu, ny = G.dims.u, G.dims.y + G.dims.w
    zero_K = module_controller_from_matrices(
        G, np.zeros((0, 0)), np.zeros((0, ny)), np.zeros((nu, 0)), np.zeros((nu, ny)), require_stabilizing=False
    )
    open_ = simulate(G, E, retrofit_controller(G, zero_K, None, require_stabilizing=False), t, impulse=0)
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


_KINDS: dict[str, Callable[[dict], object]] = {
    "design": lambda task: _design(network_for(task, 1.0).subsystem, None, task["alpha"], task["eps"]),
    "performance": _performance,
    "modeling_error": _modeling_error,
    "sensitivity": _sensitivity,
    "dc": _dc,
    "response": _response,
    "identification": identification_point,
}


def compute_point(task: dict):
    """Compute one independent point of the sweep; module-level so that it pickles.

    Parameters
    ----------
    task : dict
        ``{"kind": ..., ...}`` with kind ``"design"`` (the no-model design, eq. Jalp with Ḡ_apx = 0),
        ``"performance"`` (one (k_c, α, model) point of Fig. 8), ``"modeling_error"`` (one k_c of
        Fig. 7), ``"sensitivity"`` (one (ε, α)), ``"dc"`` (one (k_c, model) of the ω = 0 analysis) or
        ``"response"`` (one impulse response of Figs. 4 / 9) or ``"identification"`` (one row of the
        identification study, :func:`~retrofit_control.workflows.reproduce.identification.identification_point`).

    Returns
    -------
    dict or list of dict or ModuleController
    """
    return _KINDS[task["kind"]](task)


__all__ = ["build_model", "compute_point", "model_order", "network_for"]
