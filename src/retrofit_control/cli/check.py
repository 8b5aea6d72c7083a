"""``retrofit check CASE.toml --controller FILE [--environments N] [--seed S]``.

Closes the controller with the case's environment and N random admissible environments (Definition
2.1) and exits with status 1 when any of them is destabilized.  Python API:
:func:`retrofit_control.workflows.check.check_controller`.

For a case with ``[[operator]]`` tables (several operators, :mod:`retrofit_control.files.multi_case`),
several controllers are closed at once: ``--controller A.npz --controller B.npz`` (one per operator, in
order), ``--controllers A.npz B.npz``, or ``--controller NAME=FILE`` for some operators; the environments
are the case's ``[rest]`` and N random admissible rests of the network; ``--subsets`` checks every
non-empty subset of the controllers.  Python API:
:func:`retrofit_control.workflows.operators.case.check_controllers`.

Both are studies of the one shape (:data:`retrofit_control.workflows.check.CHECK_STUDY`,
:data:`retrofit_control.workflows.operators.case.MULTI_CHECK_STUDY`: the environments are the tasks, one loop
verdict each) run on the runner of ``--jobs``, ``--scheduler`` and ``--cache``
(:func:`~retrofit_control.cli.study_options.study_runner`); ``check`` writes no folder, so only the runner part
of :func:`~retrofit_control.cli.study_options.run_study_verb` applies.
"""

from __future__ import annotations

import argparse
import json
import math
import time

from retrofit_control.cli.study_options import add_study_options, check_study_options, study_runner
from retrofit_control.defaults import RANGES
from retrofit_control.errors import ConfigError

#: Exit status of ``retrofit check`` when no loop is proven unstable but some could not be decided.
UNDECIDED = 4


def register(subparsers) -> None:
    """Add the ``check`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "check",
        help="check a controller against random admissible environments",
        description=(
            "Close u = +K(y, w, v) (a .npz or .mat file with arrays A, B, C, D, inputs ordered (y, w, v)) with the "
            "case's subsystem and with the given and N random admissible environments. Exit status 0 (PASS) when "
            "every loop is proven stable, 1 (FAIL) when some loop is proven unstable, 4 (UNDECIDED) when none is "
            "proven unstable but some could not be decided even in ball arithmetic, 2 on bad input, 3 on an "
            "internal error."
        ),
    )
    p.add_argument("case", metavar="CASE.toml")
    p.add_argument(
        "--controller", action="append", default=[], metavar="FILE",
        help="controller.npz or controller.mat; repeat it for a case with [[operator]] tables (one per operator, "
        "in order, or NAME=FILE)",
    )
    p.add_argument("--controllers", nargs="+", default=[], metavar="FILE", help="several controller files at once")
    p.add_argument(
        "--subsets", action="store_true", help="with several controllers: check every non-empty subset of them too"
    )
    p.add_argument("--environments", type=int, default=20, metavar="N", help="random environments (default 20)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the random environments (default 0)")
    p.add_argument("--json", metavar="FILE", help="also write the summary and every environment as JSON")
    add_study_options(p)
    p.set_defaults(func=run)


def _n(x: float) -> str:
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else ("inf" if x == math.inf else f"{x:.4g}")


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit check``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status: 0 (PASS), 1 (FAIL) or 4 (UNDECIDED).
    """
    from retrofit_control.files.atomic import output_file_target
    from retrofit_control.files.case import load_case
    from retrofit_control.files.multi_case import is_multi_case
    from retrofit_control.files.run_inputs import case_inputs, checks_something
    from retrofit_control.linalg.checks import number_in_range
    from retrofit_control.workflows.check import check_controller

    number_in_range(args.environments, "--environments", RANGES["environments"], integer=True, error=ConfigError)
    number_in_range(args.seed, "--seed", RANGES["seed"], integer=True, error=ConfigError)
    specs = [str(c) for c in [*args.controller, *args.controllers]]
    if not specs:
        raise ConfigError("give the controller to check: --controller FILE (several for a case with [[operator]] tables)")
    if args.environments == 0 and not checks_something(args.case):
        raise ConfigError(
            f"--environments 0: {args.case} gives no environment ([environment] or [rest]), so nothing would be "
            "checked; give N ≥ 1 random admissible environments"
        )
    inputs = [*case_inputs(args.case), *specs, *(s.split("=", 1)[1] for s in specs if "=" in s)]
    if args.json:  # refused before the check runs, also when it is one of the check's own inputs
        output_file_target(args.json, f"--json {args.json}", inputs=inputs)
    check_study_options(args, outputs=[args.json], inputs=inputs)
    t0 = time.perf_counter()
    if is_multi_case(args.case):
        return _run_multi(args, specs, t0)
    if len(specs) > 1 or args.subsets:
        raise ConfigError(
            f"{args.case} describes one subsystem: give one --controller (got {len(specs)}); several controllers need "
            "a case file with [[operator]] tables (see docs/operators.md)"
        )
    case = load_case(args.case)
    with study_runner(args) as runner:
        res = check_controller(case, specs[0], args.environments, args.seed, runner=runner)
    _cache_line(args, runner)
    return _report(args, res, t0)


def _cache_line(args: argparse.Namespace, runner) -> None:
    if args.cache:
        print(f"--cache {args.cache}: {runner.cached_tasks} chunks of environments read back, "
              f"{runner.computed_tasks} computed")  # fmt: skip


def _run_multi(args: argparse.Namespace, specs: list[str], t0: float) -> int:
    from retrofit_control.files.multi_case import load_multi_case
    from retrofit_control.workflows.operators.case import assign_controllers, check_controllers

    case = load_multi_case(args.case)
    assigned = assign_controllers(case, specs)
    with study_runner(args) as runner:
        res = check_controllers(case, assigned, args.environments, args.seed, all_subsets=args.subsets, runner=runner)
    _cache_line(args, runner)
    print("controllers: " + ", ".join(f"{k} = {v}" for k, v in res.summary()["controllers"].items()))
    if args.subsets:
        for sub in res.summary()["subsets"]:
            print(f"  {'+'.join(sub['controllers']):<30}{sub['stable']:>4}/{sub['environments']} stable")
    n_sets = len(res.summary()["subsets"])
    what = "admissible rests of the network" if n_sets == 1 else f"loops ({n_sets} controller sets × rests of the network)"
    return _report(args, res, t0, what)


def _report(args: argparse.Namespace, res, t0: float, what: str = "admissible environments") -> int:
    """Print the table and the verdict of a check, write ``--json``; the exit status."""
    from retrofit_control.files.atomic import atomic_write_text

    s = res.summary()
    if s.get("sampled"):  # a discrete-time controller: its sampled-data loops (max Re λ is ln ρ / Ts)
        print(f"sampled-data loop at Ts = {s['sampled']['dt']:g} s ({s['sampled']['method']}): "
              "continuous G and environment, sampled y, w, v, zero-order-hold u")
    print(f"{'environments':<16}{'count':>6}{'stable':>8}{'max Re λ':>12}{'worst ‖T_zd‖∞':>15}")
    for fam, f in s["families"].items():
        print(f"{fam:<16}{f['environments']:>6}{f['stable']:>8}{_n(f['worst_max_real']):>12}{_n(f['worst_hinf']):>15}")
    print(f"{'all':<16}{s['environments']:>6}{s['stable']:>8}{_n(s['worst_max_real']):>12}{_n(s['worst_hinf']):>15}")
    lam = s["worst_eigenvalue"]
    if lam is not None and lam[0] is not None:
        print(f"worst closed-loop eigenvalue {lam[0]:.4g}{lam[1]:+.4g}j under {s['worst_environment']}")
    if args.json:
        rows = [r.as_json() for r in res.rows]
        text = json.dumps({**s, "rows": rows}, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
        atomic_write_text(args.json, text, label=f"--json {args.json}")
    dt = time.perf_counter() - t0
    if res.passed:
        print(f"PASS: all {s['environments']} {what} stay stable (seed {args.seed}, {dt:.1f} s)")
        return 0
    if getattr(res, "outcome", "fail") == "undecided":
        why = next((f["reason"] for f in s["families"].values() if f.get("verdict") == "undecided"), "")
        print(
            f"UNDECIDED: {s['undecided']} of {s['environments']} {what} could not be proven stable or unstable "
            f"(seed {args.seed}, {dt:.1f} s); {why}"
        )
        return UNDECIDED
    why = next((f["reason"] for f in s["families"].values() if f.get("verdict") == "unstable"), "")
    if why:
        print(f"unstable: {why}")
    print(
        f"FAIL: {s['destabilized']} of {s['environments']} {what} are destabilized "
        f"(seed {args.seed}, {dt:.1f} s)"
    )
    return 1
