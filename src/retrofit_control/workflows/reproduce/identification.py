"""The identification study for the reproduction report: independent tasks returning dicts.

On the paper's network, Ḡ_apx is identified from simulated experiments (:func:`generate_data`: the
pre-existing network excited through u and d by white noise, w and v recorded every 0.1 s with
measurement noise) and used like the balanced-truncation models of Fig. 8:

* :func:`record_length_study` — ‖Ḡ − Ḡ_apx‖∞ and the retrofit ‖T_zd‖∞ vs record length (10 s … 1000 s);
* :func:`order_study` — the same vs model order, next to balanced truncation of the same order;
* :func:`stress_study` — deliberately bad data (short record, low SNR, wrong order): the retrofit loop
  is stable in every case (Theorem 3.3); the simple controller u = K̂(y, w) of the same K̂ is checked too;
* :func:`grounding_study` — the steady-state ("grounding") effect on identified models: the momentum
  residual of Ḡ_apx(0), whether G⁺ keeps the network's zero eigenvalue, and the ``dc_constraint``
  that removes it.

The study's natural unit is one row of these tables (one identified model, or one balanced-truncation
reference, designed with and evaluated): :func:`identification_tasks` lists them as independent tasks,
:func:`identification_point` computes one (on any worker; a worker keeps the networks, records and
models it has built for the next rows, which changes no number) and :func:`assemble_identification`
puts the rows back into the study's dict.  :func:`run_identification_study` does the three in one
process; ``retrofit reproduce`` runs the rows as tasks of its sweep, beside the other points.

The identification uses the known feedthrough D₀ of the environment (the stiffness of the operator's
own links, i.e. the paper's static model n̄_apx = 0) unless said otherwise; ``feedthrough=False`` in
:func:`run_identification_study` estimates it from the data instead.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_controller, evaluate_retrofit
from retrofit_control.defaults import ALPHA
from retrofit_control.envmodels.identification import (
    generate_data,
    identify_environment,
    is_stable_model,
    momentum_residual,
    validate_model,
)
from retrofit_control.envmodels.reduction import balanced_truncation as _balanced_truncation
from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import IdentificationWarning, RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.norms import MARGINAL_TOL
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller

DT = 0.1
SNR_DB = 40.0

#: The stress cases: (label, record length s, SNR dB, order, feedthrough known, identification options).
STRESS_CASES = (
    ("short record (10 s)", 10.0, SNR_DB, 8, True, {}),
    ("low SNR (0 dB)", 100.0, 0.0, 8, True, {}),
    ("unregularized ARX (rcond 1e-10)", 100.0, SNR_DB, 8, True, {"rcond": 1e-10}),
    ("wrong order (20, 30 s)", 30.0, 20.0, 20, True, {}),
    ("short, noisy, D estimated", 15.0, 10.0, 12, False, {}),
    ("order 1, 10 dB", 100.0, 10.0, 1, True, {}),
)
#: The grids of the full and the quick study: the keywords of each part's task list.
GRIDS = {
    "full": {
        "record_length": {"kcs": (1.0, 4.0, 10.0), "lengths": (10, 30, 100, 300, 1000), "order": 8},
        "order": {"kcs": (1.0, 4.0, 10.0), "orders": (2, 4, 8, 12), "length": 1000.0},
        "stress": {"kcs": (1.0, 10.0), "cases": STRESS_CASES, "seeds": (1, 2)},
        "grounding": {"kcs": (1.0, 4.0, 10.0), "order": 8, "length": 1000.0},
    },
    "quick": {
        "record_length": {"kcs": (1.0, 4.0, 10.0), "lengths": (30, 300), "order": 8},
        "order": {"kcs": (1.0, 4.0, 10.0), "orders": (2, 8), "length": 300.0},
        "stress": {"kcs": (10.0,), "cases": STRESS_CASES[1:3], "seeds": (1,)},  # low SNR; unregularized (unstable)
        "grounding": {"kcs": (1.0, 4.0, 10.0), "order": 8, "length": 300.0},
    },
}
#: The variants of one k_c of the grounding study: (label, ``dc_constraint``; ``None`` label: balanced truncation).
GROUNDING_VARIANTS = (("balanced truncation", None), ("identified", None), ("identified + momentum constraint", "momentum"))


# ------------------------------------------------------------------------------ caches of one process
_CACHE: dict = {}
#: Entries kept before the cache of a worker is emptied (networks, records, models, evaluations).
_CACHE_SIZE = 1024


def _cached(key: tuple, compute):
    if key not in _CACHE:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.clear()
        _CACHE[key] = compute()
    return _CACHE[key]


def _cached_for(obj, key: tuple, compute):
    """``compute()`` cached per object ``obj`` (by id; the stored object guards against a reused id)."""
    key = (id(obj), *key)
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not obj:
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.clear()
        hit = _CACHE[key] = (obj, compute())
    return hit[1]


def _network(kc: float, network: dict | None = None):
    """The network at ``kc`` with the keywords ``network`` of ``paper_network`` (one object per process)."""
    network = dict(network or {})
    key = ("net", float(kc), repr(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in network.items())))
    return _cached(key, lambda: paper_network(kc, **network))


def evaluate_model(net, model, alpha: float = ALPHA, *, simple: bool = False) -> dict:
    """Design K̂ on G⁺ with ``model``, evaluate the retrofit loop (and optionally the simple controller).

    Parameters
    ----------
    net : OscillatorNetwork
        The network (G and the true Ḡ).
    model : Environment
        Ḡ_apx to design with.
    alpha : float
        Control weight α of eq. (Jalp).
    simple : bool
        Also evaluate the simple controller u = K̂(y, w) of the same K̂ (eq. worec).

    Returns
    -------
    dict
        ``model_stable``, ``modeling_error``, ``design_ok``, ``retrofit_stable``, ``tzd``, ``gamma_hat``,
        ``gamma_check``, ``bounds_hold`` (Theorem 3.2) and with ``simple`` the simple controller's.
    """
    return dict(_cached_for(model, ("ev", alpha, simple), lambda: _evaluate_model(net, model, alpha, simple)))


def _evaluate_model(net, model, alpha, simple) -> dict:
    out: dict = {"model_stable": is_stable_model(model)}
    out["modeling_error"] = finite_or_none(modeling_error_hinf(net.environment, model)) if out["model_stable"] else None
    try:
        K = design_hinf(net.subsystem, model, alpha=alpha)
    except RetrofitError as exc:
        out.update(design_ok=False, design_error=str(exc), retrofit_stable=None, tzd=None)
        return out
    perf = evaluate_retrofit(net.subsystem, net.environment, retrofit_controller(net.subsystem, K, model))
    out.update(
        design_ok=True,
        retrofit_stable=bool(perf.stable),
        tzd=finite_or_none(perf.hinf),
        gamma_hat=finite_or_none(perf.gamma_hat),
        gamma_check=finite_or_none(perf.gamma_check),
        bounds_hold=bool(perf.bounds_hold),
    )
    if simple:
        st, h, mr = evaluate_controller(net.subsystem, net.environment, simple_controller(net.subsystem, K))
        out.update(simple_stable=bool(st), simple_tzd=finite_or_none(h), simple_max_real=float(mr))
    return out


def _identify(net, duration, *, order, seed, snr_db=SNR_DB, method="era", feedthrough=True, dc_constraint=None, dt=DT, **kw):
    key = ("id", float(duration), order, seed, snr_db, method, feedthrough, dc_constraint, dt, tuple(sorted(kw.items())))
    return _cached_for(net, key, lambda: _identify_uncached(
        net, duration, order=order, seed=seed, snr_db=snr_db, method=method, feedthrough=feedthrough,
        dc_constraint=dc_constraint, dt=dt, **kw))  # fmt: skip


def _identify_uncached(net, duration, *, order, seed, snr_db, method, feedthrough, dc_constraint, dt, **kw):
    ex = generate_data(net, duration, dt, seed=seed, snr_db=snr_db)
    with warnings.catch_warnings(record=True):  # the messages are in ident.warnings
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_environment(
            ex.w,
            ex.v,
            ex.dt,
            order=order,
            method=method,
            dc_constraint=dc_constraint,
            feedthrough=net.environment.D if feedthrough else None,
            **kw,
        )
    return ident, list(ident.warnings)


def _bt(environment, order):
    """Cached :func:`~retrofit_control.envmodels.reduction.balanced_truncation` (same object per call)."""
    return _cached_for(environment, ("bt", order), lambda: _balanced_truncation(environment, order)).model


def _validation_fit(net, model, seed, dt=DT) -> float:
    """Fit on a noise-free 100 s record of ``net`` (seed 10 000 + ``seed``, generated once per network)."""
    va = _cached_for(net, ("va", seed, dt), lambda: generate_data(net, 100.0, dt, seed=10_000 + seed, snr_db=None))
    return float(validate_model(model, va.w, va.v, dt)["fit_mean"])


def _keeps_zero_mode(net, model) -> bool:
    plus = plus_subsystem(net.subsystem, model)
    eig = np.linalg.eigvals(plus.A)
    return bool(np.min(np.abs(eig)) < 1e3 * MARGINAL_TOL * max(1.0, np.abs(plus.A).max()))


# ------------------------------------------------------------------------------ one row of a table
def _record_length_reference(net, t: dict) -> dict:
    return evaluate_model(net, _bt(net.environment, t["order"]))


def _record_length_row(net, t: dict) -> dict:
    ident, warn = _identify(net, t["length"], order=t["order"], seed=t["seed"], feedthrough=t["feedthrough"],
                            method=t["method"])  # fmt: skip
    r = evaluate_model(net, ident.model)
    r.update(kc=t["kc"], length=float(t["length"]), order=ident.order, fit=_validation_fit(net, ident.model, t["seed"]),
             warnings=warn)  # fmt: skip
    return r


def _order_row(net, t: dict) -> dict:
    n = t["order"]
    ident, warn = _identify(net, t["length"], order=n, seed=t["seed"], feedthrough=t["feedthrough"], method=t["method"])
    return {"kc": t["kc"], "order": n, "identified": evaluate_model(net, ident.model),
            "balanced_truncation": evaluate_model(net, _bt(net.environment, n)),
            "identified_order": ident.order, "warnings": warn}  # fmt: skip


def _stress_row(net, t: dict) -> dict:
    label, T, snr, n, fd, opts = t["case"]
    ident, warn = _identify(net, T, order=n, seed=t["seed"], snr_db=snr, feedthrough=fd, **opts)
    r = evaluate_model(net, ident.model, t["alpha"], simple=True)
    r.update(
        kc=t["kc"],
        case=label,
        length=T,
        snr_db=snr,
        order=ident.order,
        seed=t["seed"],
        warnings=warn,
        fit=_validation_fit(net, ident.model, t["seed"]),
    )
    return r


def _grounding_row(net, t: dict) -> dict:
    label, dcc = t["variant"]
    if label == GROUNDING_VARIANTS[0][0]:
        model = _bt(net.environment, t["order"])
    else:
        model = _identify(net, t["length"], order=t["order"], seed=t["seed"], dc_constraint=dcc)[0].model
    r = evaluate_model(net, model)
    r.update(
        kc=t["kc"],
        model=label,
        momentum_residual=momentum_residual(model),
        zero_mode_kept=_keeps_zero_mode(net, model),
        fit=_validation_fit(net, model, t["seed"]),
    )
    return r


_PARTS = {
    "record_length_reference": _record_length_reference,
    "record_length": _record_length_row,
    "order": _order_row,
    "stress": _stress_row,
    "grounding": _grounding_row,
}


@blas_pinned
def identification_point(task: dict) -> dict:
    """One row of the identification study (a task of :func:`identification_tasks`); module-level, so it pickles.

    BLAS is pinned to one thread (small dense problems; :mod:`retrofit_control.linalg.blas`).

    Parameters
    ----------
    task : dict
        ``{"part": ..., "kc": ..., "network": ..., ...}``: ``part`` one of ``record_length_reference``
        (balanced truncation of one k_c), ``record_length`` (one record length), ``order`` (one order,
        identified and balanced truncation), ``stress`` (one case and seed), ``grounding`` (one variant).

    Returns
    -------
    dict
        ``{"row": ..., "seconds": ...}``: the table row and the time it took here.
    """
    t0 = time.perf_counter()
    with warnings.catch_warnings():  # truncation ties of the reference models; the rows record their own
        warnings.simplefilter("ignore")
        row = _PARTS[task["part"]](_network(task["kc"], task.get("network")), task)
    return {"row": row, "seconds": time.perf_counter() - t0}


# ------------------------------------------------------------------------------ the task lists
def _record_length_tasks(kcs, lengths, order, *, seed, feedthrough, method) -> list[dict]:
    out = []
    for kc in kcs:
        out.append({"part": "record_length_reference", "kc": kc, "order": order})
        out += [{"part": "record_length", "kc": kc, "length": T, "order": order, "seed": seed, "feedthrough": feedthrough,
                 "method": method} for T in lengths]  # fmt: skip
    return out


def _order_tasks(kcs, orders, length, *, seed, feedthrough, method) -> list[dict]:
    return [{"part": "order", "kc": kc, "order": n, "length": length, "seed": seed, "feedthrough": feedthrough,
             "method": method} for kc in kcs for n in orders]  # fmt: skip


def _stress_tasks(kcs, cases, *, seeds, alpha) -> list[dict]:
    return [{"part": "stress", "kc": kc, "case": case, "seed": seed, "alpha": alpha}
            for kc in kcs for case in cases for seed in seeds]  # fmt: skip


def _grounding_tasks(kcs, order, length, *, seed) -> list[dict]:
    return [{"part": "grounding", "kc": kc, "variant": v, "order": order, "length": length, "seed": seed}
            for kc in kcs for v in GROUNDING_VARIANTS]  # fmt: skip


def identification_tasks(mode: str = "full", network: dict | None = None, *, feedthrough: bool = True) -> list[dict]:
    """The rows of the study as independent tasks, in the order of the study's tables.

    Parameters
    ----------
    mode : {"full", "quick"}
        The grid (:data:`GRIDS`).
    network : dict, optional
        Keywords of :func:`~retrofit_control.model.oscillators.paper_network` (``subsystem_edges``,
        ``environment``); default the paper's topology A.
    feedthrough : bool
        Fix the known feedthrough D₀ in the record-length and order studies.

    Returns
    -------
    list of dict
        Tasks of :func:`identification_point` (each with ``"study"``: the table it belongs to).
    """
    g = GRIDS[mode]
    parts = {
        "record_length": _record_length_tasks(**g["record_length"], seed=1, feedthrough=feedthrough, method="era"),
        "order": _order_tasks(**g["order"], seed=1, feedthrough=feedthrough, method="era"),
        "stress": _stress_tasks(**g["stress"], alpha=ALPHA),
        "grounding": _grounding_tasks(**g["grounding"], seed=1),
    }
    tasks = []
    for study, rows in parts.items():
        for t in rows:
            tasks.append({"study": study, **t, "network": dict(network or {})})
    return tasks


# ------------------------------------------------------------------------------ the rows back into tables
def _rows(tasks, outputs, study, part=None) -> list:
    return [o["row"] for t, o in zip(tasks, outputs) if t["study"] == study and (part is None or t["part"] == part)]


def _record_length_table(tasks, outputs, grid, *, feedthrough, method="era") -> dict:
    refs = _rows(tasks, outputs, "record_length", "record_length_reference")
    return {"order": grid["order"], "kcs": list(grid["kcs"]), "lengths": [float(x) for x in grid["lengths"]],
            "rows": _rows(tasks, outputs, "record_length", "record_length"),
            "balanced_truncation": {str(kc): r for kc, r in zip(grid["kcs"], refs)},
            "method": method, "feedthrough_known": bool(feedthrough)}  # fmt: skip


def _order_table(tasks, outputs, grid) -> dict:
    return {"length": float(grid["length"]), "rows": _rows(tasks, outputs, "order"), "orders": list(grid["orders"]),
            "kcs": list(grid["kcs"])}  # fmt: skip


def _stress_table(rows) -> dict:
    designed = [r for r in rows if r["design_ok"]]
    return {
        "rows": rows,
        "all_retrofit_stable": all(r["retrofit_stable"] for r in designed),
        "n_designed": len(designed),
        "n_unstable_models": sum(not r["model_stable"] for r in rows),
        "n_simple_unstable": sum(not r.get("simple_stable", True) for r in designed),
    }


def _grounding_table(tasks, outputs, grid) -> dict:
    return {"order": grid["order"], "length": float(grid["length"]), "rows": _rows(tasks, outputs, "grounding")}


def assemble_identification(mode: str, tasks: list[dict], outputs: list[dict], *, feedthrough: bool = True) -> dict:
    """The study's dict from its tasks and their outputs (in task order).

    Parameters
    ----------
    mode : {"full", "quick"}
        The grid the tasks were listed for.
    tasks : list of dict
        From :func:`identification_tasks`.
    outputs : list of dict
        :func:`identification_point` of each task.
    feedthrough : bool
        As given to :func:`identification_tasks`.

    Returns
    -------
    dict
        ``record_length``, ``order``, ``stress``, ``grounding``, ``settings`` and ``seconds`` (the time of
        the rows, summed over the workers).
    """
    g = GRIDS[mode]
    out = {
        "record_length": _record_length_table(tasks, outputs, g["record_length"], feedthrough=feedthrough),
        "order": _order_table(tasks, outputs, g["order"]),
        "stress": _stress_table(_rows(tasks, outputs, "stress")),
        "grounding": _grounding_table(tasks, outputs, g["grounding"]),
    }
    out["settings"] = {
        "quick": mode == "quick",
        "dt": DT,
        "snr_db": SNR_DB,
        "alpha": ALPHA,
        "method": "era",
        "feedthrough_known": feedthrough,
        "excitation": "white noise on u and d, unit variance",
    }
    out["seconds"] = float(sum(o["seconds"] for o in outputs))
    return out


# ------------------------------------------------------------------------------ the tables in one process
def _run(tasks: list[dict]) -> list[dict]:
    return [identification_point({"network": {}, **t}) for t in tasks]


def record_length_study(
    kcs=(1.0, 4.0, 10.0), lengths=(10, 30, 100, 300, 1000), order=8, *, seed=1, feedthrough=True, method="era"
) -> dict:
    """Modeling error and retrofit ‖T_zd‖∞ vs record length, with balanced truncation of the same order.

    Parameters
    ----------
    kcs : tuple of float
        Coupling constants.
    lengths : tuple of float
        Record lengths (s).
    order : int
        Model order.
    seed : int
        Seed of the simulated data.
    feedthrough : bool
        Fix the known feedthrough D₀.
    method : str
        Identification method (``era`` or ``n4sid``).
    """
    tasks = [{"study": "record_length", **t} for t in _record_length_tasks(
        kcs, lengths, order, seed=seed, feedthrough=feedthrough, method=method)]  # fmt: skip
    grid = {"kcs": kcs, "lengths": lengths, "order": order}
    return _record_length_table(tasks, _run(tasks), grid, feedthrough=feedthrough, method=method)


def order_study(
    kcs=(1.0, 4.0, 10.0), orders=(2, 4, 8, 12), length=1000.0, *, seed=1, feedthrough=True, method="era"
) -> dict:
    """Modeling error and ‖T_zd‖∞ vs order, identified (``length`` s of data) and balanced truncation.

    Parameters
    ----------
    kcs : tuple of float
        Coupling constants.
    orders : tuple of int
        Model orders.
    length : float
        Record length (s).
    seed : int
        Seed of the simulated data.
    feedthrough : bool
        Fix the known feedthrough D₀.
    method : str
        Identification method (``era`` or ``n4sid``).
    """
    tasks = [{"study": "order", **t} for t in _order_tasks(kcs, orders, length, seed=seed, feedthrough=feedthrough,
                                                             method=method)]  # fmt: skip
    return _order_table(tasks, _run(tasks), {"kcs": kcs, "orders": orders, "length": length})


def stress_study(kcs=(10.0,), cases=STRESS_CASES, *, seeds=(1, 2), alpha=ALPHA) -> dict:
    """Deliberately bad data: is every retrofit loop stable, and the simple controller of the same K̂?

    Parameters
    ----------
    kcs : tuple of float
        Coupling constants.
    cases : tuple
        ``(name, length, snr_db, order, feedthrough known, options)`` per case.
    seeds : tuple of int
        Seeds of the simulated data.
    alpha : float
        Control weight α.
    """
    return _stress_table([o["row"] for o in _run(_stress_tasks(kcs, cases, seeds=seeds, alpha=alpha))])


def grounding_study(kcs=(1.0, 4.0, 10.0), order=8, length=1000.0, *, seed=1) -> dict:
    """The steady-state effect on identified models, and the momentum constraint that removes it.

    Parameters
    ----------
    kcs : tuple of float
        Coupling constants.
    order : int
        Model order.
    length : float
        Record length (s).
    seed : int
        Seed of the simulated data.
    """
    tasks = [{"study": "grounding", **t} for t in _grounding_tasks(kcs, order, length, seed=seed)]
    return _grounding_table(tasks, _run(tasks), {"kcs": kcs, "order": order, "length": length})


def run_identification_study(quick: bool = False, *, feedthrough: bool = True, network: dict | None = None) -> dict:
    """Everything the report section needs, in this process: :func:`identification_tasks`, each by
    :func:`identification_point`, then :func:`assemble_identification`.  ``quick`` keeps it to a few
    seconds (k_c = 1, 4, 10 as in the full study, but two record lengths, two orders and fewer stress cases).

    Parameters
    ----------
    quick : bool
        The quick grid (a few seconds).
    feedthrough : bool
        Fix the known feedthrough D₀ in every identification.
    network : dict, optional
        Keywords of :func:`~retrofit_control.model.oscillators.paper_network` (``subsystem_edges``,
        ``environment``); default the paper's topology A.
    """
    mode = "quick" if quick else "full"
    tasks = identification_tasks(mode, network, feedthrough=feedthrough)
    return assemble_identification(mode, tasks, [identification_point(t) for t in tasks], feedthrough=feedthrough)


__all__ = [
    "GRIDS",
    "STRESS_CASES",
    "assemble_identification",
    "evaluate_model",
    "grounding_study",
    "identification_point",
    "identification_tasks",
    "order_study",
    "record_length_study",
    "run_identification_study",
    "stress_study",
]
