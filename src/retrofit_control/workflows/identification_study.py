"""The identification study for the reproduction report: pure computation returning dicts.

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


def evaluate_model(net, model, alpha: float = ALPHA, *, simple: bool = False) -> dict:
    """Design K̂ on G⁺ with ``model``, evaluate the retrofit loop (and optionally the simple controller).

    Parameters
    ----------
    net : OscillatorNetwork
        The network (G and the true Ḡ).
    model : Environment
        Ḡ_apx to design with.
    alpha : float
        Control weight α.
    simple : bool
        Also evaluate the simple controller of the same K̂.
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
    out.update(design_ok=True, retrofit_stable=bool(perf.stable), tzd=finite_or_none(perf.hinf),
               gamma_hat=finite_or_none(perf.gamma_hat), gamma_check=finite_or_none(perf.gamma_check),
               bounds_hold=bool(perf.bounds_hold))
    if simple:
        st, h, mr = evaluate_controller(net.subsystem, net.environment, simple_controller(net.subsystem, K))
        out.update(simple_stable=bool(st), simple_tzd=finite_or_none(h), simple_max_real=float(mr))
    return out


_CACHE: dict = {}
#: Keywords of ``paper_network`` for the study's network (set by :func:`run_identification_study`).
_NETWORK: dict = {}


def _cached_for(obj, key: tuple, compute):
    """``compute()`` cached per object ``obj`` (by id; the stored object guards against a reused id)."""
    key = (id(obj), *key)
    if key not in _CACHE or _CACHE[key][0] is not obj:
        _CACHE[key] = (obj, compute())
    return _CACHE[key][1]


def _kc(net) -> float:
    return float(getattr(net, "kc", None) or -net.environment.D.sum())


def _identify(net, duration, *, order, seed, snr_db=SNR_DB, method="era", feedthrough=True, dc_constraint=None,
              dt=DT, **kw):
    key = ("id", _kc(net), duration, order, seed, snr_db, method, feedthrough, dc_constraint, dt, tuple(sorted(kw.items())))
    if key not in _CACHE:
        _CACHE[key] = _identify_uncached(net, duration, order=order, seed=seed, snr_db=snr_db, method=method,
                                         feedthrough=feedthrough, dc_constraint=dc_constraint, dt=dt, **kw)
    return _CACHE[key]


def _identify_uncached(net, duration, *, order, seed, snr_db, method, feedthrough, dc_constraint, dt, **kw):
    ex = generate_data(net, duration, dt, seed=seed, snr_db=snr_db)
    with warnings.catch_warnings(record=True):  # the messages are in ident.warnings
        warnings.simplefilter("ignore", IdentificationWarning)
        ident = identify_environment(ex.w, ex.v, ex.dt, order=order, method=method, dc_constraint=dc_constraint,
                                     feedthrough=net.environment.D if feedthrough else None, **kw)
    return ident, list(ident.warnings)


def _cached_balanced_truncation(environment, order):
    """Cached :func:`~retrofit_control.envmodels.reduction.balanced_truncation` (same object per call)."""
    return _cached_for(environment, ("bt", order), lambda: _balanced_truncation(environment, order))


def _network(kc: float):
    key = ("net", float(kc))
    if key not in _CACHE:
        _CACHE[key] = paper_network(kc, **_NETWORK)
    return _CACHE[key]


def _validation_fit(net, model, seed, dt=DT) -> float:
    """Fit on a noise-free 100 s record of ``net`` (seed 10 000 + ``seed``, generated once per network)."""
    va = _cached_for(net, ("va", seed, dt), lambda: generate_data(net, 100.0, dt, seed=10_000 + seed, snr_db=None))
    return float(validate_model(model, va.w, va.v, dt)["fit_mean"])


def record_length_study(kcs=(1.0, 4.0, 10.0), lengths=(10, 30, 100, 300, 1000), order=8, *, seed=1,
                        feedthrough=True, method="era") -> dict:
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
    rows = []
    reference = {}
    for kc in kcs:
        net = _network(kc)
        bt = _cached_balanced_truncation(net.environment, order).model
        reference[str(kc)] = evaluate_model(net, bt)
        for T in lengths:
            ident, warn = _identify(net, T, order=order, seed=seed, feedthrough=feedthrough, method=method)
            r = evaluate_model(net, ident.model)
            r.update(kc=kc, length=float(T), order=ident.order, fit=_validation_fit(net, ident.model, seed),
                     warnings=warn)
            rows.append(r)
    return {"order": order, "kcs": list(kcs), "lengths": [float(x) for x in lengths], "rows": rows,
            "balanced_truncation": reference, "method": method, "feedthrough_known": bool(feedthrough)}


def order_study(kcs=(1.0, 4.0, 10.0), orders=(2, 4, 8, 12), length=1000.0, *, seed=1, feedthrough=True,
                method="era") -> dict:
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
    rows = []
    for kc in kcs:
        net = _network(kc)
        for n in orders:
            ident, warn = _identify(net, length, order=n, seed=seed, feedthrough=feedthrough, method=method)
            r = {"kc": kc, "order": n, "identified": evaluate_model(net, ident.model),
                 "balanced_truncation": evaluate_model(net, _cached_balanced_truncation(net.environment, n).model),
                 "identified_order": ident.order, "warnings": warn}
            rows.append(r)
    return {"length": float(length), "rows": rows, "orders": list(orders), "kcs": list(kcs)}


#: The stress cases: (label, record length s, SNR dB, order, feedthrough known, identification options).
STRESS_CASES = (
    ("short record (10 s)", 10.0, SNR_DB, 8, True, {}),
    ("low SNR (0 dB)", 100.0, 0.0, 8, True, {}),
    ("unregularized ARX (rcond 1e-10)", 100.0, SNR_DB, 8, True, {"rcond": 1e-10}),
    ("wrong order (20, 30 s)", 30.0, 20.0, 20, True, {}),
    ("short, noisy, D estimated", 15.0, 10.0, 12, False, {}),
    ("order 1, 10 dB", 100.0, 10.0, 1, True, {}),
)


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
    rows = []
    for kc in kcs:
        net = _network(kc)
        for label, T, snr, n, fd, opts in cases:
            for seed in seeds:
                ident, warn = _identify(net, T, order=n, seed=seed, snr_db=snr, feedthrough=fd, **opts)
                r = evaluate_model(net, ident.model, alpha, simple=True)
                r.update(kc=kc, case=label, length=T, snr_db=snr, order=ident.order, seed=seed, warnings=warn,
                         fit=_validation_fit(net, ident.model, seed))
                rows.append(r)
    designed = [r for r in rows if r["design_ok"]]
    return {
        "rows": rows,
        "all_retrofit_stable": all(r["retrofit_stable"] for r in designed),
        "n_designed": len(designed),
        "n_unstable_models": sum(not r["model_stable"] for r in rows),
        "n_simple_unstable": sum(not r.get("simple_stable", True) for r in designed),
    }


def _keeps_zero_mode(net, model) -> bool:
    plus = plus_subsystem(net.subsystem, model)
    eig = np.linalg.eigvals(plus.A)
    return bool(np.min(np.abs(eig)) < 1e3 * MARGINAL_TOL * max(1.0, np.abs(plus.A).max()))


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
    rows = []
    for kc in kcs:
        net = _network(kc)
        variants = [("balanced truncation", _cached_balanced_truncation(net.environment, order).model)]
        for label, dcc in (("identified", None), ("identified + momentum constraint", "momentum")):
            ident, _ = _identify(net, length, order=order, seed=seed, dc_constraint=dcc)
            variants.append((label, ident.model))
        for label, model in variants:
            r = evaluate_model(net, model)
            r.update(kc=kc, model=label, momentum_residual=momentum_residual(model),
                     zero_mode_kept=_keeps_zero_mode(net, model), fit=_validation_fit(net, model, seed))
            rows.append(r)
    return {"order": order, "length": float(length), "rows": rows}


@blas_pinned
def run_identification_study(quick: bool = False, *, feedthrough: bool = True, network: dict | None = None) -> dict:
    """Everything the report section needs.  ``quick`` keeps it to a few seconds (k_c = 1, 4, 10 as in the
    full study, but two record lengths, two orders and fewer stress cases).

    BLAS is pinned to one thread for the duration (small dense problems; see :mod:`retrofit_control.linalg.blas`).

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
    t0 = time.perf_counter()
    _CACHE.clear()
    _NETWORK.clear()
    _NETWORK.update(network or {})
    if quick:
        kcs, lengths, orders = (1.0, 4.0, 10.0), (30, 300), (2, 8)
        out = {
            "record_length": record_length_study(kcs, lengths, feedthrough=feedthrough),
            "order": order_study(kcs, orders, length=300.0, feedthrough=feedthrough),
            "stress": stress_study((10.0,), STRESS_CASES[1:3], seeds=(1,)),  # low SNR; unregularized (unstable model)
            "grounding": grounding_study(kcs, length=300.0),
        }
    else:
        out = {
            "record_length": record_length_study(feedthrough=feedthrough),
            "order": order_study(feedthrough=feedthrough),
            "stress": stress_study((1.0, 10.0)),
            "grounding": grounding_study(),
        }
    out["settings"] = {"quick": quick, "dt": DT, "snr_db": SNR_DB, "alpha": ALPHA, "method": "era",
                       "feedthrough_known": feedthrough, "excitation": "white noise on u and d, unit variance"}
    out["seconds"] = time.perf_counter() - t0
    _CACHE.clear()
    _NETWORK.clear()
    return out
