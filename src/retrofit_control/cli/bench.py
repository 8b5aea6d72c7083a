"""``retrofit bench [--quick] [--json FILE] [--cases NAME ...] [--jobs N]``: the benchmark suite.

Runs each case of :mod:`retrofit_control.bench` against its python-control baseline, prints a table of
medians and ratios, and with ``--json`` writes ``{"cases": [{"name", "ours_s", "baseline", "baseline_s",
"speedup", "verified", ...}], "quick", "machine"}`` atomically.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def register(subparsers) -> None:
    """Add the ``bench`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    from retrofit_control.bench import CASES, OPTIONAL_CASES

    p = subparsers.add_parser(
        "bench",
        help="benchmark synthesis, norms, the sweep and large networks against python-control",
        description="Time our H∞ synthesis, closed-loop H∞ norm, reproduction sweep and sparse large-network "
        "simulation against what a python-control user would write, in the same process, in turn, several "
        "repetitions; print the medians and ratios.",
    )
    p.add_argument("--quick", action="store_true", help="fewer repetitions, a k_c subset for the sweep, two sizes")
    p.add_argument("--json", metavar="FILE", help="also write the results as JSON (atomically)")
    p.add_argument("--cases", nargs="+", choices=CASES + OPTIONAL_CASES, default=list(CASES), metavar="NAME",
                   help=f"of {list(CASES)} (default all), or {list(OPTIONAL_CASES)} (only when named)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of the sweep case (default 2)")
    p.set_defaults(func=run)


def _s(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x * 1e3:.1f} ms" if x < 1 else f"{x:.2f} s"


def format_table(results: dict) -> str:
    """The printed table: one line per case, medians, ratio and the verified flag.

    Parameters
    ----------
    results : dict
        From :func:`retrofit_control.bench.suite.run_benchmarks`.
    """
    head = f"{'case':<23} {'ours':>10} {'baseline':>10} {'speedup':>8}  verified  baseline"
    lines = [head, "-" * len(head)]
    for c in results["cases"]:
        sp = "—" if c.get("speedup") is None else f"{c['speedup']:.1f}×"
        lines.append(
            f"{c['name']:<23} {_s(c['ours_s']):>10} {_s(c['baseline_s']):>10} {sp:>8}  {str(c['verified']):<8}  "
            f"{c['baseline']}"
        )
        if c["name"] == "scale":
            for r in c["sizes"]:
                lines.append(
                    f"    {r['nodes']:>6} oscillators, {r['states']:>6} states: design+assemble "
                    f"{_s(r['design_assemble_s'])}, sparse loop {_s(r['sparse_loop_s'])}, impulse {_s(r['impulse_s'])}"
                    + (f" (dense python-control {_s(r['baseline_impulse_s'])})" if "baseline_impulse_s" in r else "")
                )
        if c["name"] == "grid":
            for key, limit in c["targets"].items():
                if key in c:
                    ok = "ok" if c["within_targets"][key] else "OVER"
                    lines.append(f"    {key:<20} {_s(c[key]):>10}  target < {limit:g} s  {ok}")
        if c["name"] == "topologies":
            ok = "ok" if c["within_target"] else "OVER"
            lines.append(
                f"    first pass per graph ({len(c['environments'])} environments) {_s(c['ours_s'])}; full claims per "
                f"graph {_s(c['full_claims_s'])}; pass rate {c['pass_rate']:.1%}"
            )
            lines.append(
                f"    projected whole study: {_s(c['projected_study_s'])}  target < {c['target_s']:g} s  {ok} "
                f"({c['projection']})"
            )
        if c["name"] == "identification_table":
            lines += ["", c["markdown"]]
        if c["name"] == "andes_grids":
            lines += ["", c.get("skipped") or c["markdown"]]
        if c["name"] == "sweep":
            lines.append(f"    grid of {c['points']} points (+ per-k_c tasks) on {c['jobs']} jobs: {_s(c['ours_s'])}")
    return "\n".join(lines)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if hasattr(obj, "item"):
        return _jsonable(obj.item())
    return obj


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit bench``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.
    """
    from retrofit_control.bench.suite import run_benchmarks
    from retrofit_control.files.atomic import atomic_write_text, output_file_target
    from retrofit_control.workflows.parallel import check_jobs

    check_jobs(args.jobs, name="--jobs")
    if args.json:
        output_file_target(args.json, f"--json {args.json}")  # refused before the benchmarks run
    results = run_benchmarks(
        args.cases, quick=args.quick, jobs=args.jobs, progress=lambda n: print(f"running {n} …", file=sys.stderr)
    )
    command = "retrofit bench" + (" --quick" if args.quick else "")
    results["command"] = command
    print(format_table(results))
    m = results["machine"]
    print(f"machine: {m['cpus']} CPUs, Python {m['python']}, {', '.join(m['blas'])}; command: {command}")
    if args.json:
        atomic_write_text(args.json, json.dumps(_jsonable(results), indent=2, allow_nan=False) + "\n",
                          label=f"--json {args.json}")
    return 0
