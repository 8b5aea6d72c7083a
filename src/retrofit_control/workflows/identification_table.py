"""The identification table: identified Ḡ_apx across grids and networks, against no control and balanced truncation.

The operator identifies Ḡ_apx : w → v from a measured record (w, v) (Assumption 2.2;
:func:`~retrofit_control.envmodels.identification.identify_environment`, the known feedthrough D₀ fixed, as
``retrofit grid export --model identified`` and the identification study do), designs K̂ on G⁺ (eq. Jalp,
H∞) and installs the retrofit controller K = K̂ XR (Theorem 3.3).  Each row of the table is one record:

* the network — the IEEE 68-bus system split at a generator (:func:`~retrofit_control.workflows.grid.export.grid_split`,
  the record of ``--model identified``: u and d excited, dt 0.05 s), the paper's network at k_c (Section 2.3,
  dt 0.1 s) or operator G1 of the several-operator network
  (:func:`~retrofit_control.model.multi_oscillators.operators_network`) with the other operators' retrofit
  controllers off (``loop = "open"``) or running (``"closed"``) while the record is taken
  (:func:`~retrofit_control.analysis.multi.operator_experiment`, the others' disturbances as unmeasured white
  noise of standard deviation :data:`OPERATORS_AMBIENT`);
* the record length, the SNR (over 200 s windows, :data:`SNR_REFERENCE`) and the seed;
* per identification method of :data:`~retrofit_control.envmodels.identification.METHODS` (order
  :data:`TABLE_ORDER`): whether Ḡ_apx is stable (the three-valued verdict,
  :func:`~retrofit_control.linalg.verdicts.judge`), ‖Ḡ − Ḡ_apx‖∞ (eq. modeler) and the retrofit ‖T_zd‖∞
  with the **true** environment (:func:`~retrofit_control.analysis.evaluation.evaluate_retrofit`, Theorem 3.2);
* without control and with balanced truncation of the true Ḡ of the same order (the paper's stand-in for an
  ideally identified model, Fig. 8), computed once per network and cached;
* the prediction-based choice (``workflows.identification_choice``): the chosen candidate, its predicted
  interval of ‖T_zd‖∞ and whether it covers the true value.

A value is a number only when its verdict is "stable", else the cell holds the verdict ("unstable", "undecided",
"unbounded", "design failed", "identification failed").  :func:`check_goals` checks the table's goals (met / not
met, with the numbers; :mod:`~retrofit_control.workflows.identification_goals`).  Computation only (plain
JSON-ready dicts); the Markdown is :mod:`retrofit_control.reporting.identification_table_report`'s, the full
table ``retrofit bench --cases identification_table``.
"""

from __future__ import annotations

import importlib
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop, evaluate_retrofit
from retrofit_control.analysis.multi import operator_experiment
from retrofit_control.defaults import ALPHA
from retrofit_control.envmodels.identification import METHODS, generate_data, identify_environment
from retrofit_control.envmodels.identification.data import check_snr_reference
from retrofit_control.envmodels.reduction import balanced_truncation, modeling_error_hinf
from retrofit_control.errors import IdentificationError, ParameterError, RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import finite_or_none
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.multi_oscillators import operators_network
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.grid.export import GRID_ALPHA, IDENT_DT, IDENT_SNR_DB, grid_split, nominal_system
from retrofit_control.workflows.identification_goals import BT_RTOL, COVERAGE_GOAL, NO_HARM_RTOL, check_goals
from retrofit_control.workflows.operators import design_operators
from retrofit_control.workflows.parallel import run_tasks

#: The networks of the table.
NETWORKS = ("ieee68", "paper", "operators")
#: Order of every identified model and of the balanced truncation it is compared with.
TABLE_ORDER = 8
#: The identification methods of the table, in column order (those of ``METHODS`` that exist).
TABLE_METHODS = tuple(m for m in ("era", "n4sid", "kernel", "iv") if m in METHODS)
#: IEEE 68-bus: generators (bus numbers), record lengths (s), SNRs (dB), sample time and seed of the records.
GRID_GENERATORS = tuple(range(1, 17))
GRID_LENGTHS = (200.0, 1800.0)
GRID_SNRS = (IDENT_SNR_DB, 20.0)
GRID_DT, GRID_SEED = IDENT_DT, 0
#: The paper's network: couplings k_c, record lengths (s), SNR (dB), sample time and seed.
PAPER_KCS = (1.0, 4.0, 10.0)
PAPER_LENGTHS = (100.0, 300.0, 1000.0)
PAPER_SNR, PAPER_DT, PAPER_SEED = 40.0, 0.1, 1
#: The several-operator network: coupling, operators, the identifying operator, the others' model, record
#: lengths (s), SNR (dB), sample time, seed and the standard deviation of the others' disturbances.
OPERATORS_KC, N_OPERATORS, OPERATOR, OTHERS_MODEL = 4.0, 4, 0, "bt8"
OPERATORS_LENGTHS = (300.0, 1000.0)
OPERATORS_SNR, OPERATORS_DT, OPERATORS_SEED, OPERATORS_AMBIENT = 40.0, 0.1, 1, 0.5
LOOPS = ("open", "closed")
#: What every record's SNR refers to (:func:`~retrofit_control.envmodels.identification.data.noise_scale`): the rms
#: over 200 s windows, a sensor whose noise does not grow with the record (the whole record's detrended rms
#: grows with the null mode's random walk: 5.6 → 32 for δ at generator 13, 200 → 1800 s).
SNR_REFERENCE = "windowed"
#: Exceptions of an identification that make its row's cells "identification failed" (with the reason): the
#: package's refusals and numerical failures inside a method (e.g. NaN in a least-squares problem).
IDENTIFICATION_FAILURES = (RetrofitError, ValueError, ArithmeticError, np.linalg.LinAlgError)
#: Verdicts shown instead of a number.
NOT_A_NUMBER = ("unstable", "undecided", "unbounded", "design failed", "identification failed", "not evaluated")


@dataclass(frozen=True)
class TableSystem:
    """One network of the table and its records (a task of :func:`run_identification_table`).

    Attributes
    ----------
    network : str
        One of :data:`NETWORKS`.
    where : float
        The generator's bus number (``"ieee68"``), k_c (``"paper"``) or the operators' coupling (``"operators"``).
    loop : str
        ``"open"`` or ``"closed"`` (the other operators' retrofit controllers off or running during the record).
    records : tuple of (float, float, int)
        (record length s, SNR dB, seed) of each row.
    """

    network: str
    where: float
    loop: str = "open"
    records: tuple = field(default_factory=tuple)

    @property
    def key(self) -> tuple:
        """``(network, where, loop)``: what the per-system cache is keyed on."""
        return (self.network, float(self.where), self.loop)


def table_systems(quick: bool = False) -> list[TableSystem]:
    """The systems (and records) of the full table, or of the quick variant (a few rows).

    Full: the 68-bus at all 16 generators (200 and 1800 s, 40 and 20 dB), the paper's network at k_c = 1, 4,
    10 (100, 300, 1000 s, 40 dB) and operator G1 of four (300 and 1000 s, open and closed loop).  Quick:
    generator 9 (200 s, 40 dB), k_c = 10 (100 and 300 s) and the operators in closed loop (300 s).

    Parameters
    ----------
    quick : bool
        The quick variant.

    Returns
    -------
    list of TableSystem
    """
    if quick:
        ops = ((OPERATORS_LENGTHS[0], OPERATORS_SNR, OPERATORS_SEED),)
        return [TableSystem("ieee68", 9.0, "open", ((GRID_LENGTHS[0], GRID_SNRS[0], GRID_SEED),)),
                TableSystem("paper", 10.0, "open", tuple((T, PAPER_SNR, PAPER_SEED) for T in PAPER_LENGTHS[:2])),
                TableSystem("operators", OPERATORS_KC, "closed", ops)]  # fmt: skip
    grid = tuple((T, s, GRID_SEED) for s in GRID_SNRS for T in GRID_LENGTHS)
    out = [TableSystem("ieee68", float(g), "open", grid) for g in GRID_GENERATORS]
    out += [TableSystem("paper", kc, "open", tuple((T, PAPER_SNR, PAPER_SEED) for T in PAPER_LENGTHS)) for kc in PAPER_KCS]
    ops = tuple((T, OPERATORS_SNR, OPERATORS_SEED) for T in OPERATORS_LENGTHS)
    out += [TableSystem("operators", OPERATORS_KC, loop, ops) for loop in LOOPS]
    return out


# ------------------------------------------------------------------------------------------ the systems
@dataclass(frozen=True, eq=False)
class _System:
    """G, the true Ḡ, the known feedthrough, α, the record generator, the reference numbers."""

    subsystem: object
    environment: Environment
    alpha: float
    dt: float
    record: Callable
    reference: dict


_SYSTEMS: dict = {}


def _paper(kc: float):
    net = paper_network(float(kc))
    return net.subsystem, net.environment, ALPHA, PAPER_DT, lambda T, snr, seed, ref: generate_data(
        net, T, PAPER_DT, seed=seed, snr_db=snr, snr_reference=ref)


def _grid(bus: float):
    split = grid_split(_cached(("ps",), lambda: nominal_system("ieee68")), int(bus))
    return split.subsystem, split.environment, GRID_ALPHA, GRID_DT, lambda T, snr, seed, ref: generate_data(
        split, T, GRID_DT, excite=("u", "d"), snr_db=snr, seed=seed, snr_reference=ref)


def _operators(kc: float, loop: str):
    net = operators_network(float(kc), N_OPERATORS)
    others = {}
    if loop == "closed":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            designs = design_operators(net, OTHERS_MODEL, alpha=ALPHA)
        others = {k: designs[k].retrofit for k in range(N_OPERATORS) if k != OPERATOR}
    env = net.environment_of(OPERATOR, others)  # the same transfer function either way (retrofit control)
    return net.subsystems[OPERATOR], env, ALPHA, OPERATORS_DT, lambda T, snr, seed, ref: operator_experiment(
        net, OPERATOR, others, T, OPERATORS_DT, seed=seed, snr_db=snr, ambient=OPERATORS_AMBIENT, snr_reference=ref)


def _cached(key: tuple, compute: Callable):
    if key not in _SYSTEMS:
        _SYSTEMS[key] = compute()
    return _SYSTEMS[key]


def table_system(spec: TableSystem) -> _System:
    """G, the true environment, α and the reference numbers of ``spec`` (cached per process and system).

    The reference is computed once per system: no control (:func:`~retrofit_control.analysis.evaluation.evaluate_loop`)
    and the balanced truncation of order :data:`TABLE_ORDER` (:func:`evaluate_design`).

    Parameters
    ----------
    spec : TableSystem
        The system.

    Returns
    -------
    object
        With attributes ``subsystem``, ``environment``, ``alpha``, ``dt``, ``record(T, snr, seed)`` (an
        :class:`~retrofit_control.envmodels.identification.ExperimentData`) and ``reference`` (dict).

    Raises
    ------
    ParameterError
        An unknown network or loop.
    """
    if spec.network not in NETWORKS:
        raise ParameterError(f"unknown network {spec.network!r} of the identification table; use one of "
                             f"{', '.join(NETWORKS)}")
    if spec.loop not in LOOPS or (spec.loop == "closed" and spec.network != "operators"):
        raise ParameterError(f"loop {spec.loop!r}: use 'open', or 'closed' for the network 'operators' (other operators' "
                             "controllers running during the record)")

    def build() -> _System:
        if spec.network == "paper":
            G, E, alpha, dt, record = _paper(spec.where)
        elif spec.network == "ieee68":
            G, E, alpha, dt, record = _grid(spec.where)
        else:
            G, E, alpha, dt, record = _operators(spec.where, spec.loop)
        none = evaluate_loop(G, E, None)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            bt = balanced_truncation(E, min(TABLE_ORDER, E.n_states)).model
        reference = {"no_control": _cell(none.status, none.hinf), "balanced_truncation": evaluate_design(G, E, bt, alpha),
                     "environment_states": int(E.n_states)}
        reference["balanced_truncation"]["model"] = bt
        return _System(G, E, alpha, dt, record, reference)

    return _cached(("system", *spec.key), build)


# ----------------------------------------------------------------------------------------- evaluation
def _cell(status: str, value=None, **extra) -> dict:
    """``{"status", "value"}``: the value only when the status is "stable" (and the number finite)."""
    v = finite_or_none(value) if status == "stable" else None
    if status == "stable" and v is None:
        status = "unbounded"
    return {"status": status, "value": v, **extra}


def _model_cells(environment: Environment, model: Environment) -> dict:
    mstatus = judge(model.A).status if model.n_states else "stable"
    return {"model": {"status": mstatus, "value": None},
            "error": _cell(mstatus, modeling_error_hinf(environment, model) if mstatus == "stable" else None)}


def evaluate_design(subsystem, environment: Environment, model: Environment, alpha: float) -> dict:
    """Ḡ_apx's verdict, ‖Ḡ − Ḡ_apx‖∞ and the retrofit ‖T_zd‖∞ with the true environment, as cells.

    K̂ is the H∞ design on G⁺ = (G, Ḡ_apx) (eq. Jalp) and K = K̂ XR the retrofit controller (Theorem 3.3);
    the loop is evaluated with the true ``environment`` (Theorem 3.2).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment
        The true Ḡ.
    model : Environment
        Ḡ_apx.
    alpha : float
        Control weight α of eq. (Jalp).

    Returns
    -------
    dict
        ``model`` (verdict of Ḡ_apx), ``error`` (‖Ḡ − Ḡ_apx‖∞) and ``tzd`` (‖T_zd‖∞) cells
        ``{"status", "value"}`` (value None unless the status is "stable"), and ``reason`` of a failed design.
    """
    out = _model_cells(environment, model)
    try:
        khat = design_hinf(subsystem, model, alpha=alpha)
    except RetrofitError as exc:
        out["tzd"] = _cell("design failed", reason=str(exc))
        return out
    perf = evaluate_retrofit(subsystem, environment, retrofit_controller(subsystem, khat, model))
    out["tzd"] = _cell(perf.status, perf.hinf)
    return out


def _identify(system: _System, ex, method: str) -> Environment:
    opts = {}
    if method == "iv":  # the recorded excitation (u, d) of the operator's own inputs as instruments
        opts["instruments"] = ex.excitation
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unstable models and dropped modes are in the row's verdicts
        return identify_environment(ex.w, ex.v, ex.dt, order=TABLE_ORDER, method=method,
                                    feedthrough=system.environment.D, **opts).model


def table_row(spec: TableSystem, length: float, snr_db: float, seed: int, methods: Sequence[str] = TABLE_METHODS, *,
              choice: bool | dict = True, snr_reference: str = SNR_REFERENCE) -> dict:
    """One row: the record, each method's cells, no control and balanced truncation of the same order.

    Parameters
    ----------
    spec : TableSystem
        The system.
    length : float
        Record length (s).
    snr_db : float
        Measurement SNR (dB).
    seed : int
        Seed of the record.
    methods : sequence of str
        Identification methods (of ``METHODS``).
    choice : bool or dict
        Also run the prediction-based choice (where ``workflows.identification_choice`` exists); a dict: with
        these keyword arguments of ``identification_choice`` (e.g. ``{"dc_constraint": "auto-null"}``).
    snr_reference : {"windowed", "detrended"}
        What the record's SNR refers to (:func:`~retrofit_control.envmodels.identification.data.noise_scale`;
        default :data:`SNR_REFERENCE`).

    Returns
    -------
    dict
        ``network``, ``where``, ``loop``, ``length``, ``snr_db``, ``seed``, ``methods`` (method → cells of
        :func:`evaluate_design`), ``no_control`` and ``balanced_truncation`` cells, ``chosen`` (when the
        prediction-based choice exists), ``seconds``.
    """
    t0 = time.perf_counter()
    system = table_system(spec)
    ex = system.record(float(length), float(snr_db), int(seed), snr_reference)
    cells, models = {}, {}
    for m in methods:
        t1 = time.perf_counter()
        try:
            models[m] = _identify(system, ex, m)
        except IDENTIFICATION_FAILURES as exc:  # a refusal, or a numerical failure inside the method
            why = str(exc) if isinstance(exc, RetrofitError) else f"{type(exc).__name__} inside the method: {exc}"
            failed = _cell("identification failed", reason=why)
            cells[m] = {"model": failed, "error": dict(failed), "tzd": dict(failed)}
        else:
            cells[m] = evaluate_design(system.subsystem, system.environment, models[m], system.alpha)
        cells[m]["seconds"] = time.perf_counter() - t1
    ref = system.reference
    row = {"network": spec.network, "where": float(spec.where), "loop": spec.loop, "length": float(length),
           "snr_db": float(snr_db), "snr_reference": snr_reference, "seed": int(seed), "methods": cells,
           "no_control": ref["no_control"],
           "balanced_truncation": {k: v for k, v in ref["balanced_truncation"].items() if k != "model"}}
    run = isinstance(choice, dict) or bool(choice)
    if (chosen := _chosen(system, ex, models, choice if isinstance(choice, dict) else None) if run else None) is not None:
        row["chosen"] = chosen
    row["seconds"] = time.perf_counter() - t0
    return row


def _choice_module():
    """``workflows.identification_choice`` where it exists (the prediction-based model choice), else None."""
    try:
        return importlib.import_module("retrofit_control.workflows.identification_choice")
    except ImportError:
        return None


def _chosen(system: _System, ex, models: dict, options: dict | None = None) -> dict | None:
    """The prediction-based choice of ``workflows.identification_choice`` on this record, judged against the truth.

    The same as its ``identification_choice`` with ``orders = (TABLE_ORDER,)`` on this record, without
    identifying the candidates twice: the candidates are the row's models (every method, order
    :data:`TABLE_ORDER`, in the order of ``METHODS``) and the FIR posterior mean at that order (labels
    ``"<method> 8"``, ``"fir 8"``), plus ``"static"`` and ``"none"``; the ensemble is the FIR posterior's
    ``N_DRAWS`` draws (seed of the record) and the rule that of
    :func:`~retrofit_control.analysis.prediction.choose_model`.  Order 8 only, so that balanced truncation of
    the same order is the comparison.  The chosen controller (as designed by the choice) is evaluated with the
    true environment; ``covered``: its predicted interval of ‖T_zd‖∞ contains that true value.  None where
    the module does not exist.
    """
    mod = _choice_module()
    if mod is None:
        return None
    G, E = system.subsystem, system.environment
    t0 = time.perf_counter()
    seed = int(ex.info.get("seed", 0))
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            choice = mod.identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation,
                                               orders=(TABLE_ORDER,), alpha=system.alpha, seed=seed,
                                               **(options or {}))["_choice"]  # fmt: skip
    except IDENTIFICATION_FAILURES as exc:
        if isinstance(exc, IdentificationError):
            # no admissible basis: no candidate is predicted, so no controller is installed (the rule of
            # choose_model) and the row is the pre-existing network, predicted by the stand-in alone where it can be
            nc, p = system.reference["no_control"], getattr(exc, "no_control", None)
            return {"candidate": "none", "model": {"status": "no model", "value": None},
                    "error": {"status": "no model", "value": None}, "tzd": dict(nc),
                    **_predicted(None if p is None else (p.stand_in_interval, p.stand_in_percentile_interval), nc),
                    "reason": f"no controller: {exc}", "seconds": time.perf_counter() - t0}  # fmt: skip
        failed = _cell("identification failed", reason=f"{type(exc).__name__}: {exc}")
        return {"candidate": None, "model": failed, "error": dict(failed), "tzd": dict(failed), "interval": None,
                "covered": None, "seconds": time.perf_counter() - t0}
    label = choice.chosen
    K = choice.controllers.get(label)
    pred = choice.predictions.get(label)
    if K is None:  # "none": no controller, the pre-existing network
        true = system.reference["no_control"]
        cells = {"model": {"status": "no model", "value": None}, "error": {"status": "no model", "value": None},
                 "tzd": dict(true)}
    else:
        perf = evaluate_retrofit(G, E, K)
        cells = {**_model_cells(E, K.model), "tzd": _cell(perf.status, perf.hinf)}
    ratio = pred.ratio_interval if pred is not None else (None, None)
    return {"candidate": label, **cells,
            **_predicted(None if pred is None else (pred.interval, pred.percentile_interval), cells["tzd"]),
            "ratio_interval": [finite_or_none(x) for x in ratio], "reason": choice.reason,
            "n_admissible": int(choice.ensemble.get("n_admissible", 0)),
            "n_draws": int(choice.ensemble.get("n_draws", 0)), "seconds": time.perf_counter() - t0}


def _predicted(intervals: tuple | None, true: dict) -> dict:
    """``interval``, ``percentile_interval`` (the ``(interval, percentile interval)`` given, JSON-safe; None without a
    prediction) and ``covered`` (the interval contains the true cell's value; None without a number)."""
    lo, hi = (None, None) if intervals is None else (finite_or_none(x) for x in intervals[0])
    t = true["value"]
    return {"interval": None if intervals is None else [lo, hi],
            "percentile_interval": None if intervals is None else [finite_or_none(x) for x in intervals[1]],
            "covered": None if None in (lo, hi, t) else bool(lo <= t <= hi)}


@blas_pinned
def _system_rows(task: tuple) -> list[dict]:
    spec, methods, choice, ref = task
    return [table_row(spec, T, s, seed, methods, choice=choice, snr_reference=ref) for T, s, seed in spec.records]


# ------------------------------------------------------------------------------------------------ the run
def run_identification_table(
    quick: bool = False,
    *,
    systems: Sequence[TableSystem] | None = None,
    methods: Sequence[str] = TABLE_METHODS,
    choice: bool | dict = True,
    snr_reference: str = SNR_REFERENCE,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int], None] | None = None,
) -> dict:
    """The identification table: rows, the goals checked per column and the total time.

    One task per system (:func:`table_systems`), run by :func:`~retrofit_control.workflows.parallel.run_tasks`
    (joblib on ``jobs`` local processes, or a Dask ``scheduler``); each task builds its system once (true
    environment, no control, balanced truncation; :func:`table_system`) and evaluates its records.

    Parameters
    ----------
    quick : bool
        The quick variant of :func:`table_systems` (ignored when ``systems`` is given).
    systems : sequence of TableSystem, optional
        The systems and records to run instead.
    methods : sequence of str
        Identification methods (default :data:`TABLE_METHODS`).
    choice : bool or dict
        Add the ``"chosen"`` column (the prediction-based choice, where it exists; the slowest part of a row); a
        dict: keyword arguments of ``identification_choice`` for it (recorded in ``settings["choice"]``).
    snr_reference : {"windowed", "detrended"}
        What every record's SNR refers to (:func:`table_row`).
    jobs : int
        Worker processes (1: this process).
    scheduler : str, optional
        A Dask scheduler address (overrides ``jobs``).
    progress : callable, optional
        Called with 1 as each system finishes.

    Returns
    -------
    dict
        ``rows``, ``methods``, ``columns`` (``methods`` and ``"chosen"`` where it exists), ``goals`` (column →
        :func:`check_goals`), ``settings`` and ``seconds`` (wall time of the run).

    Raises
    ------
    ParameterError
        An unknown method.
    """
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ParameterError(f"unknown identification method(s) {unknown}; use those of METHODS: {', '.join(METHODS)}")
    specs = list(systems) if systems is not None else table_systems(quick)
    t0 = time.perf_counter()
    choice = dict(choice) if isinstance(choice, dict) else bool(choice)
    check_snr_reference(snr_reference)
    tasks = [(s, tuple(methods), choice, snr_reference) for s in specs]
    parts = run_tasks(_system_rows, tasks, jobs=jobs, scheduler=scheduler, progress=progress)
    seconds = time.perf_counter() - t0
    rows = [r for part in parts for r in part]
    columns = list(methods) + (["chosen"] if any("chosen" in r for r in rows) else [])
    return {
        "rows": rows,
        "methods": list(methods),
        "columns": columns,
        "goals": {c: check_goals(rows, c) for c in columns},
        "settings": {"quick": bool(quick and systems is None), "order": TABLE_ORDER, "grid_alpha": GRID_ALPHA,
                     "alpha": ALPHA, "grid_dt": GRID_DT, "paper_dt": PAPER_DT, "operators_dt": OPERATORS_DT,
                     "ambient": OPERATORS_AMBIENT, "others_model": OTHERS_MODEL, "feedthrough_known": True,
                     "jobs": jobs, "systems": len(specs), "choice": choice,
                     "snr_reference": snr_reference},
        "seconds": seconds,
    }


__all__ = [  # fmt: skip
    "BT_RTOL", "COVERAGE_GOAL", "GRID_GENERATORS", "LOOPS", "NETWORKS", "NOT_A_NUMBER", "NO_HARM_RTOL", "SNR_REFERENCE",
    "TABLE_METHODS", "TABLE_ORDER", "TableSystem", "check_goals", "evaluate_design", "run_identification_table",
    "table_row", "table_system", "table_systems",
]
