"""The largest stable sample time of a retrofit controller, per discretization method: the table of
docs/guide/sampled.md ("Measured: the largest stable sample time"), reproduced by one call.

For each case (the paper network at k_c = 4 and the 68-bus grid split at a generator) the module controller is
``design_hinf(G, balanced_truncation(E, 8).model, alpha=0.05)`` and K = K̂ ∘ XR (eq. ssK); for each method
K is discretized (:func:`~retrofit_control.synthesis.sampled.discretize_controller`) and
:func:`~retrofit_control.analysis.sampled.stable_sample_time` finds the end of the first interval of sample times
whose sampled-data loop is proven Schur stable (:func:`~retrofit_control.analysis.sampled.sampled_verdict`):
under the true environment at 8 scan points per octave, and under random admissible environments
(Definition 2.1; :func:`~retrofit_control.model.random_environments.random_environments` with ``seed=0`` and
the true environment as reference) at 1 point per octave with 6 bisections.  Sampling breaks Theorem 3.3's exact
rectification, so this is a check, not a consequence of the theorem.

The verdicts are three-valued; :func:`format_edge` and :func:`format_sample_time_table` never print an edge that
an undecided verdict bounds as if it were one ("≥ 2.83 s (undecided at 2.85 s)"), and round stable edges
down.  :func:`stability_windows` lists the stable and not-stable intervals of a coarse scan (stability is not
monotone in Ts).

References
----------
T. Chen and B. A. Francis, *Optimal Sampled-Data Control Systems*, Springer, 1995 (Chapter 8).
G. F. Franklin, J. D. Powell and M. L. Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998 (Chapter 6).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.sampled import sampled_verdict, stable_sample_time
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ParameterError
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.random_environments import random_environments
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.synthesis.sampled import check_method, discretize_controller

#: The cases of the guide's table: the paper network (k_c = 4) and the 68-bus grid at generators 9, 13, 15.
STUDY_CASES = ("paper", 9, 13, 15)
#: The methods of the guide's table.
STUDY_METHODS = ("tustin", "zoh", "foh")
#: The model of the environment the module controller is designed on (balanced truncation to this order).
MODEL_ORDER = 8
#: The design's α (``design_hinf(..., alpha=ALPHA)``).
ALPHA = 0.05
#: Scan density (points per octave) and bisections for the true environment, and for the random ones.
TRUE_SCAN = (8, 10)
RANDOM_SCAN = (1, 6)
#: The coarser scan of ``quick=True`` (both environments' kinds).
QUICK_SCAN = (1, 3)
#: Random environments of ``quick=True`` (at most).
QUICK_ENVIRONMENTS = 2
#: The prewarp frequency (rad/s) of ``method = "prewarp"``: 1 rad/s on the paper network, 1 Hz on the grid.
PREWARP = {"paper": 1.0, "grid": 2 * math.pi}


@dataclass(frozen=True)
class SampleTimeCase:
    """One case of the study: a subsystem G and its true environment Ḡ.

    Attributes
    ----------
    label : str
        The row label (``"paper network, k_c = 4"``, ``"68-bus, generator 9"``, or any).
    subsystem : Subsystem
        G.
    environment : Environment
        The true Ḡ (the reference of the random environments).
    prewarp : float
        The frequency (rad/s) matched by ``method = "prewarp"``.
    """

    label: str
    subsystem: Subsystem
    environment: Environment
    prewarp: float = 1.0


def study_case(case) -> SampleTimeCase:
    """The case named ``case``: ``"paper"`` (``paper_network(kc=4.0)``), a generator bus of the IEEE 68-bus
    grid (``grid_split("ieee68", bus)``), or a :class:`SampleTimeCase` as it is.

    Parameters
    ----------
    case : str, int or SampleTimeCase
        ``"paper"``, a generator bus number (1–16) or a ready case.

    Returns
    -------
    SampleTimeCase

    Raises
    ------
    ParameterError
        Any other value (the message lists what is accepted).
    """
    if isinstance(case, SampleTimeCase):
        return case
    if case == "paper":
        net = paper_network(kc=4.0)
        return SampleTimeCase("paper network, k_c = 4", net.subsystem, net.environment, PREWARP["paper"])
    if isinstance(case, int | np.integer) and not isinstance(case, bool) and 1 <= int(case) <= 16:
        from retrofit_control.workflows.grid.export import grid_split

        sp = grid_split("ieee68", int(case))
        return SampleTimeCase(f"68-bus, generator {int(case)}", sp.subsystem, sp.environment, PREWARP["grid"])
    raise ParameterError(
        f"sample-time study case {case!r} is not known; give 'paper', a generator bus of the 68-bus grid (1-16) "
        "or a SampleTimeCase(label, subsystem, environment)"
    )


def study_controller(subsystem: Subsystem, environment: Environment):
    """The guide's controller: K = K̂ ∘ XR with K̂ = ``design_hinf(G, balanced_truncation(E, 8).model, alpha=0.05)``.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment
        The true Ḡ, reduced to the model Ḡ_apx (eq. ssK uses the model, Theorem 3.3).

    Returns
    -------
    RetrofitController
    """
    model = balanced_truncation(environment, MODEL_ORDER).model
    return retrofit_controller(subsystem, design_hinf(subsystem, model, alpha=ALPHA), model)


def _edge(G, E, K, method: str, prewarp: float, scan: tuple[int, int]) -> dict:
    st = stable_sample_time(G, E, K, method, prewarp=prewarp if method == "prewarp" else None,
                            steps_per_octave=scan[0], bisections=scan[1])
    return st.as_json()


def sample_time_table(
    cases: Sequence = STUDY_CASES,
    *,
    methods: Sequence[str] = STUDY_METHODS,
    environments: int = 100,
    random_methods: Sequence[str] | None = None,
    random_cases: Sequence | None = None,
    seed: int = 0,
    quick: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """The largest stable sample time per case and method, under the true and random admissible environments.

    Parameters
    ----------
    cases : sequence
        Cases (:func:`study_case`: ``"paper"``, generator buses, :class:`SampleTimeCase`); default the guide's.
    methods : sequence of str
        Discretization methods (:data:`~retrofit_control.synthesis.sampled.METHODS`).
    environments : int
        Random admissible environments per case (``random_environments(G, N, seed=seed, reference=E)``); 0: none.
    random_methods : sequence of str, optional
        The methods scanned over the random environments (default all of ``methods`` but ``"prewarp"``).
    random_cases : sequence, optional
        The cases (as given in ``cases``) scanned over the random environments (default all).
    seed : int
        Seed of the random environments.
    quick : bool
        A coarse variant (scan :data:`QUICK_SCAN`, at most :data:`QUICK_ENVIRONMENTS` environments): for tests.
    progress : callable, optional
        Called with one line of text after each case and method.

    Returns
    -------
    list of dict
        One per case and method: ``case``, ``controller_states``, ``fastest_pole`` (max abs(λ) of K, rad/s),
        ``method``, ``prewarp`` (rad/s or None), ``true`` and ``random`` (the
        :meth:`~retrofit_control.analysis.sampled.StableSampleTime.as_json` of each environment: ``largest_stable``,
        ``first_not_stable``, ``first_not_stable_verdict``, ``bounded``, ``evaluations``), ``environments`` (N),
        ``scan`` and ``random_scan`` ((points per octave, bisections)), ``seconds``.

    Raises
    ------
    ParameterError
        An unknown case or method, or a negative ``environments``.
    """
    methods = [check_method(m) for m in methods]
    if isinstance(environments, bool) or not isinstance(environments, int | np.integer) or environments < 0:
        raise ParameterError(f"environments must be a whole number ≥ 0, got {environments!r}")
    rmethods = ([m for m in methods if m != "prewarp"] if random_methods is None
                else [check_method(m) for m in random_methods])
    true_scan, random_scan = (QUICK_SCAN, QUICK_SCAN) if quick else (TRUE_SCAN, RANDOM_SCAN)
    n_env = min(int(environments), QUICK_ENVIRONMENTS) if quick else int(environments)
    rows = []
    for given in cases:
        case = study_case(given)
        G, E = case.subsystem, case.environment
        K = study_controller(G, E)
        A = K.lti.A if hasattr(K, "lti") else np.asarray(K.A)
        fastest = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
        scan_random = n_env > 0 and (random_cases is None or given in random_cases)
        envs = [r.environment for r in random_environments(G, n_env, seed=seed, reference=E)] if scan_random else []
        for method in methods:
            t0 = time.perf_counter()
            true = _edge(G, E, K, method, case.prewarp, true_scan)
            rand = [_edge(G, e, K, method, case.prewarp, random_scan) for e in envs] if method in rmethods else []
            row = {"case": case.label, "controller_states": int(A.shape[0]), "fastest_pole": fastest,
                   "method": method, "prewarp": case.prewarp if method == "prewarp" else None, "true": true,
                   "random": rand, "environments": len(rand), "scan": list(true_scan),
                   "random_scan": list(random_scan), "seconds": time.perf_counter() - t0}
            rows.append(row)
            if progress is not None:
                progress(f"{case.label} {method}: true {format_edge(true)}; random min "
                         f"{random_summary(row)['min']} ({len(rand)}), {row['seconds']:.0f} s")
    return rows


def _floor(x: float, digits: int) -> float:
    """x rounded down to ``digits`` significant digits."""
    if x <= 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x)) - (digits - 1)
    return math.floor(x / 10.0**e * (1 + 1e-12)) * 10.0**e


def format_time(seconds: float, *, down: bool = False, digits: int = 3) -> str:
    """A sample time with three significant digits, in ms below 1 s (rounded down when ``down``).

    Parameters
    ----------
    seconds : float
        The time (s).
    down : bool
        Round down (for a stable edge: the printed number is never above the Ts proven stable).
    digits : int
        Significant digits.

    Returns
    -------
    str
    """
    x = _floor(seconds, digits) if down else float(f"{seconds:.{digits}g}")
    if x < 1.0:
        return f"{float(f'{x * 1e3:.{digits}g}'):g} ms"
    return f"{x:g} s"


def _pair(lo: float, hi: float) -> tuple[str, str]:
    """The stable Ts (rounded down) and the next one, with as many digits (3 to 6) as tell them apart."""
    for digits in range(3, 7):
        a, b = format_time(lo, down=True, digits=digits), format_time(hi, digits=digits)
        if a != b:
            break
    return a, b


def format_edge(edge: dict) -> str:
    """One environment's edge: the stable Ts rounded down, or what an undecided verdict leaves of it.

    Parameters
    ----------
    edge : dict
        :meth:`~retrofit_control.analysis.sampled.StableSampleTime.as_json`.

    Returns
    -------
    str
        ``"92.8 ms"`` (the next Ts unstable), ``"≥ 2.83 s (undecided at 2.85 s)"``, ``"≥ 3 s (stable to the
        scan's end)"`` or ``"none (unstable at 1 µs)"``.
    """
    lo, hi, verdict = edge["largest_stable"], edge["first_not_stable"], edge["first_not_stable_verdict"]
    if lo is None:
        return f"none ({verdict} at {format_time(hi)})" if hi is not None else "none"
    if not edge["bounded"]:
        return f"≥ {format_time(lo, down=True)} (stable to the scan's end)"
    if verdict != "unstable":
        a, b = _pair(lo, hi)
        return f"≥ {a} ({verdict} at {b})"
    return format_time(lo, down=True)


def random_summary(row: dict) -> dict:
    """The minimum and median edge over a row's random environments, as far as the verdicts decide them.

    Each environment's edge lies in [``largest_stable``, ``first_not_stable``] when the latter is unstable, and
    in [``largest_stable``, ∞) when it is undecided (or nothing was found); the minimum and the median of the
    lower ends bound the true statistic from below, those of the upper ends from above.  A statistic is printed as
    a number only when the two agree to the scan's resolution; otherwise as ``≥`` its lower bound.

    Parameters
    ----------
    row : dict
        A row of :func:`sample_time_table`.

    Returns
    -------
    dict
        ``min`` and ``median`` (str; "—" without random environments), ``undecided`` (environments whose edge is
        bounded by an undecided verdict or not bounded), ``n``.
    """
    edges = row["random"]
    if not edges:
        return {"min": "—", "median": "—", "undecided": 0, "n": 0}
    lo = np.array([e["largest_stable"] or 0.0 for e in edges])
    hi = np.array([e["first_not_stable"] if e["bounded"] and e["first_not_stable_verdict"] == "unstable"
                   else np.inf for e in edges])
    steps, bisections = row["random_scan"]
    resolution = 2.0 ** (1.0 / (steps * 2**bisections)) * (1 + 1e-9)
    undecided = int(np.sum(~np.isfinite(hi)))
    out = {"undecided": undecided, "n": len(edges)}
    i = int(np.argmin(lo))
    if lo[i] > 0 and np.min(hi) <= resolution * lo[i]:
        out["min"] = format_time(lo[i], down=True)
    else:
        out["min"] = format_edge(edges[i])
    m_lo, m_hi = float(np.median(lo)), float(np.median(hi))
    if m_lo == 0:  # at least half the environments not stable at the scan's first Ts
        out["median"] = f"none (not stable at {format_time(m_hi)})" if math.isfinite(m_hi) else "none"
    elif m_hi <= resolution * m_lo:
        out["median"] = format_time(m_lo, down=True)
    else:
        out["median"] = f"≥ {format_time(m_lo, down=True)} ({undecided} of {len(edges)} undecided)"
    return out


def format_sample_time_table(rows: list[dict]) -> str:
    """The Markdown table of docs/guide/sampled.md from :func:`sample_time_table`'s rows.

    Parameters
    ----------
    rows : list of dict
        :func:`sample_time_table`.

    Returns
    -------
    str
        Columns: case (K states), method, true environment, random: min, random: median, N (and how many of
        them an undecided verdict leaves open).
    """
    names = {"tustin": "Tustin", "zoh": "ZOH", "foh": "FOH", "prewarp": "prewarped Tustin"}
    lines = ["| case (K states) | method | true environment | random: min | random: median | N |",
             "|---|---|---|---|---|---|"]
    last = None
    for r in rows:
        label = f"{r['case']} ({r['controller_states']})" if r["case"] != last else ""
        last = r["case"]
        s = random_summary(r)
        n = "" if not s["n"] else (f"{s['n']}" + (f" ({s['undecided']} undecided)" if s["undecided"] else ""))
        method = names.get(r["method"], r["method"])
        if r["prewarp"] is not None:
            method += f" ({r['prewarp']:.3g} rad/s)"
        lines.append(f"| {label} | {method} | {format_edge(r['true'])} | {s['min']} | {s['median']} | {n} |")
    return "\n".join(lines)


def stability_windows(
    subsystem: Subsystem,
    environment: Environment,
    controller,
    method: str,
    *,
    start: float = 1e-4,
    stop: float = 2.0,
    steps_per_octave: int = 4,
) -> list[dict]:
    """The verdict of the sampled-data loop on a log grid of sample times, merged into intervals.

    Stability need not be monotone in Ts: above the first edge there can be stable intervals again.  No bisection:
    each interval's ends are grid points (the verdict changes somewhere between neighbours).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment
        Ḡ.
    controller : RetrofitController, LTI or control.StateSpace
        The continuous-time K.
    method : str
        Discretization method (not ``"prewarp"``).
    start, stop : float
        First and last Ts (s).
    steps_per_octave : int
        Grid points per doubling of Ts.

    Returns
    -------
    list of dict
        In order of Ts: ``status`` (``"stable"``, ``"unstable"``, ``"undecided"``), ``first`` and ``last`` (the
        grid points of the interval, s), ``points``.

    Raises
    ------
    ParameterError
        ``method = "prewarp"``, an unknown method, or not 0 < start < stop.
    """
    method = check_method(method)
    if method == "prewarp":
        raise ParameterError("stability_windows: method 'prewarp' needs a frequency; use 'tustin', 'zoh' or 'foh'")
    if not (0 < start < stop and math.isfinite(stop)):
        raise ParameterError(f"stability_windows: need 0 < start < stop, got start={start!r}, stop={stop!r}")
    n = int(math.floor(math.log2(stop / start) * steps_per_octave + 1e-9))
    out: list[dict] = []
    for k in range(n + 1):
        T = start * 2.0 ** (k / steps_per_octave)
        s = sampled_verdict(subsystem, environment, discretize_controller(controller, T, method)).status
        if out and out[-1]["status"] == s:
            out[-1]["last"] = T
            out[-1]["points"] += 1
        else:
            out.append({"status": s, "first": T, "last": T, "points": 1})
    return out


def format_windows(windows: list[dict]) -> str:
    """The intervals of :func:`stability_windows` in one line (``stable 0.1–1.1 ms, unstable 1.2 ms, …``).

    Parameters
    ----------
    windows : list of dict
        :func:`stability_windows`.

    Returns
    -------
    str
    """
    parts = []
    for w in windows:
        span = format_time(w["first"]) if w["points"] == 1 else f"{format_time(w['first'])}–{format_time(w['last'])}"
        parts.append(f"{w['status']} {span}")
    return ", ".join(parts)


__all__ = ["ALPHA", "MODEL_ORDER", "PREWARP", "QUICK_ENVIRONMENTS", "QUICK_SCAN", "RANDOM_SCAN",
           "STUDY_CASES", "STUDY_METHODS", "TRUE_SCAN", "SampleTimeCase", "format_edge", "format_sample_time_table",
           "format_time", "format_windows", "random_summary", "sample_time_table", "stability_windows",
           "study_case", "study_controller"]
