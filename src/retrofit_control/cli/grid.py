"""``retrofit grid {export,contingencies,study,events,modes,operators} GRID ...``: retrofit control of a generator of
a power grid.

``GRID`` is a built-in grid (``ieee68``), a folder of grid CSV files (see
:mod:`retrofit_control.model.power.grid`), or a case read by ANDES (``CASE.raw`` with ``--dyr CASE.dyr``,
``CASE.xlsx``, ``CASE.json``; the ``[andes]`` extra), in every sub-verb
(:func:`~retrofit_control.workflows.grid.andes.grid_source`).

* ``export GRID --generator K --out DIR``: ``subsystem.npz``, ``environment.npz`` and ``case.toml`` for
  ``retrofit design`` and ``retrofit check``;
* ``contingencies GRID --generator K --controller FILE``: every single-branch outage and a load step as
  environments: stability and ‖T_zd‖∞ with the controller, the simple controller of the same K̂, none;
* ``study GRID --out DIR [--quick]``: every generator, the N−1 tables and the fault simulation, with
  ``report.md`` and ``results.json``;
* ``events GRID --out DIR``: per generator, ΔP_m steps and ramps and grid-side faults, no control against
  the retrofit variants behind a limit (ride-through, anti-windup, the polar interface);
* ``modes GRID --generator K --out DIR``: the small-signal table without and with control;
* ``operators GRID --generators 13,14,... --out DIR``: several owners, every subset certified.

The study sub-verbs (the studies of :mod:`retrofit_control.workflows.grid`) share their options, registered once
(:func:`_study_verb`: ``GRID``, ``--out``, ``--jobs``/``--scheduler``/``--cache``, ``--no-figures``), and all but
``contingencies`` (no output folder: a table, and ``--json``) run through
:func:`~retrofit_control.cli.study_options.run_study_verb`.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from retrofit_control.cli.study_options import add_study_options, check_study_options, run_study_verb, study_runner


def register(subparsers) -> None:
    """Add the ``grid`` verb and its sub-verbs.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``retrofit`` parser's sub-command group; ``grid`` (with ``export``, ``contingencies``, ``study``,
        ``events``, ``modes``, ``operators``) is added.
    """
    p = subparsers.add_parser(
        "grid",
        help="retrofit a generator of a power grid (IEEE 68-bus, CSV, PSS/E or ANDES): export a case, N−1, a study",
        description="Power-grid retrofit control: GRID is 'ieee68', a folder of grid CSV files, or a case read by "
        "ANDES (CASE.raw with --dyr CASE.dyr, CASE.xlsx, CASE.json; pip install 'retrofit-control[andes]').",
    )
    sub = p.add_subparsers(dest="grid_verb", metavar="SUBVERB", parser_class=type(p))
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])

    e = sub.add_parser("export", help="write subsystem.npz, environment.npz and case.toml of one generator")
    e.add_argument("grid", metavar="GRID", help="ieee68, a folder of grid CSV files, or a case read by ANDES: "
                   "CASE.raw (with --dyr), CASE.xlsx or CASE.json")
    e.add_argument("--generator", type=_generator_key, required=True, metavar="K",
                   help="bus number of the generator (the 68-bus: 1-16), or the ANDES idx of a machine (idx:NAME) "
                        "where a bus holds two")
    e.add_argument("--out", required=True, metavar="DIR", help="output folder (created; files replaced)")
    e.add_argument("--dyr", default=None, metavar="FILE", help="the PSS/E dynamic data of a CASE.raw")
    e.add_argument(
        "--model", default=None, help="none | static | balanced_truncation (default) | dc_matched | grounded | identified",
    )
    e.add_argument("--order", type=int, default=None, help="model order (default 8)")
    e.add_argument("--method", default="hinf", help="hinf (default) or h2")
    e.add_argument("--alpha", type=float, default=None, help="control weight α (default 0.05)")
    e.add_argument("--y", nargs="+", metavar="STATE", help="states measured by y (default all seven)")
    e.add_argument("--z", nargs="+", metavar="STATE", help="states weighted in z (default omega)")
    e.add_argument("--seed", type=int, default=0, help="seed of the identification experiment")
    e.add_argument("--choose", action="store_true",
                   help="with --model identified: predict the retrofit ‖T_zd‖∞ of the candidates identified at --order "
                        "(kernel posterior) and make the case use the chosen model (choice.json; default: no choice)")
    e.add_argument("--draws", type=int, default=None, help="posterior draws of --choose (default 100)")
    e.add_argument("--limit", type=float, default=None, metavar="U",
                   help="write [actuator] limit = U: the controller runs behind abs(u_avr) ≤ U p.u. (e.g. 0.1)")
    e.add_argument("--anti-windup", default=None, choices=("model_recovery", "none"),
                   help="[actuator] anti_windup (default model_recovery for --model grounded|static, else none)")
    e.add_argument("--ride-through", default=None, metavar="V,HOLD",
                   help="[actuator] ride-through: u = 0 while abs(V_k) < V p.u. and HOLD s after (e.g. 0.8,2)")
    e.set_defaults(func=run_export)

    c = _study_verb(sub, "contingencies", "N−1 outages and a load step as environments of one generator",
                    run_contingencies, out=False, figures=None)  # fmt: skip
    c.add_argument("--generator", type=_generator_key, required=True, metavar="K",
                   help="bus number of the generator (or the ANDES idx of a machine, idx:NAME)")
    c.add_argument("--controller", required=True, metavar="FILE", help="controller.npz/.mat of retrofit design")
    c.add_argument("--simple", metavar="FILE", help="the simple controller (default: simple_controller.npz beside FILE)")
    c.add_argument(
        "--load-step", type=float, default=None, metavar="FRACTION", help="load step at the largest load (default 0.1)"
    )
    c.add_argument("--json", metavar="FILE", help="also write the table as JSON (atomically)")

    s = _study_verb(sub, "study", "every generator, N−1 tables and a fault simulation, with report.md", run_study,
                    figures="skip the PNG figures")  # fmt: skip
    s.add_argument("--quick", action="store_true", help="fewer models and generators (under a minute)")

    v = _study_verb(sub, "events", "ΔP_m steps and ramps and grid-side faults with limits, ride-through and "
                    "anti-windup, per generator", run_events)  # fmt: skip
    v.add_argument("--generators", type=int, nargs="+", metavar="BUS", help="generator bus numbers (default all)")
    v.add_argument("--events", nargs="+", metavar="EVENT", help="pm_step, pm_ramp, fault (default all three)")
    v.add_argument("--limits", type=float, nargs="+", metavar="U", help="limits on |u| in p.u. (default 0.1 0.05)")
    v.add_argument("--figures-for", type=int, nargs="*", metavar="BUS",
                   help="buses with figures (default 13 15; a case read by ANDES: every machine run)")

    md = _study_verb(sub, "modes", "small-signal table: modes, damping, participation factors without and with control",
                     run_modes, jobs=1, figures="skip the figure")  # fmt: skip
    md.add_argument("--generator", type=_generator_key, required=True, metavar="K",
                    help="bus number of the generator (or the ANDES idx of a machine, idx:NAME)")
    md.add_argument("--controller", metavar="FILE",
                    help="controller.npz/.mat to judge (default: the default grid design's retrofit and simple controllers)")
    md.add_argument("--modes", type=int, default=10, metavar="N", help="least damped modes listed per loop (default 10)")
    md.add_argument("--band", type=float, nargs=2, metavar=("LOW", "HIGH"), help="only modes in this band (Hz)")

    op = _study_verb(sub, "operators", "several owners on one grid: each designs alone, every subset certified",
                     run_operators, jobs=2, figures=None)  # fmt: skip
    op.add_argument("--generators", required=True, metavar="BUS,BUS,...",
                    help="bus numbers of the owners' generators, e.g. 13,14,15,16 (of a case read by ANDES also a "
                         "machine's ANDES idx, idx:NAME)")
    op.add_argument("--model", default="bt8", help="each owner's model of their own environment (default bt8)")
    op.add_argument("--alpha", type=float, default=None, help="control weight α (default 0.05)")
    op.add_argument("--n1", action=argparse.BooleanOptionalAction, default=True,
                    help="N−1 for the set: every single-branch outage and the load step with all the owners' retrofit "
                         "controllers, held and standard (default on; --no-n1 skips it)")


def _study_verb(sub, name: str, help: str, handler, *, out: bool = True, jobs: int = 2,
                figures: str | None = "skip the figures"):  # fmt: skip
    """A study sub-verb with the options every grid study shares, registered here once: ``GRID`` (``--dyr``), ``--out DIR``
    (unless ``out`` is False), ``--jobs``/``--scheduler``/``--cache``
    (:func:`~retrofit_control.cli.study_options.add_study_options`) and ``--no-figures`` (unless ``figures`` is
    None); the verb adds its own options to the parser returned."""
    p = sub.add_parser(name, help=help)
    p.add_argument("grid", metavar="GRID", help="ieee68, a folder of grid CSV files, or a case read by ANDES: "
                   "CASE.raw (with --dyr), CASE.xlsx or CASE.json")
    p.add_argument("--dyr", default=None, metavar="FILE", help="the PSS/E dynamic data of a CASE.raw")
    if out:
        p.add_argument("--out", required=True, metavar="DIR", help="output folder (written atomically)")
    add_study_options(p, jobs=jobs)
    if figures is not None:
        p.add_argument("--no-figures", action="store_true", help=figures)
    p.set_defaults(func=handler)
    return p


def _generator_key(text: str):
    """``--generator``: a bus number (int), or an ANDES idx (str, e.g. ``idx:GENROU_2``) of a case read by ANDES."""
    try:
        return int(text)
    except ValueError:
        return text


def grid_argument(args: argparse.Namespace, generators=()) -> object:
    """``GRID`` and ``--dyr`` as the grid workflows take them
    (:func:`~retrofit_control.workflows.grid.andes.grid_source`: an ``AndesCase`` for a case read by ANDES).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options with ``grid`` and ``dyr``.
    generators : iterable
        The generator keys given (``--generator``/``--generators``): an ANDES idx (a str) needs a case read by
        ANDES.

    Returns
    -------
    object
        The grid argument of the workflow.

    Raises
    ------
    ConfigError
        ``--dyr`` or an ANDES idx with a GUILDA grid.
    """
    from retrofit_control.errors import ConfigError
    from retrofit_control.model.power.andes_case import is_andes_case
    from retrofit_control.workflows.grid.andes import grid_source

    source = grid_source(args.grid, args.dyr)
    named = [g for g in generators if not isinstance(g, int)]
    if named and not is_andes_case(source):
        raise ConfigError(f"--generator {named[0]} (an ANDES idx) needs a case read by ANDES (.raw, .xlsx, .json); "
                          f"{args.grid} is a GUILDA grid: give the generator's bus number")  # fmt: skip
    return source


#: The files ``retrofit grid export`` writes (an existing ``--out`` may hold only these).
EXPORT_FILES = ("subsystem.npz", "environment.npz", "case.toml", "data.npz", "model.npz", "choice.json")


def _refuse_repeated(names, option: str) -> None:
    """Refuse a state named twice in ``--y`` or ``--z`` (it would be measured or weighted twice)."""
    from retrofit_control.errors import ConfigError

    seen = set()
    for n in names or ():
        if n in seen:
            raise ConfigError(f"{option} {' '.join(names)}: state {n!r} is given twice; name each state once")
        seen.add(n)


def run_export(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid export``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``generator`` (bus number), ``out``, ``model``, ``order``, ``method``, ``alpha``,
        ``y``, ``z``, ``seed``.
    """
    from retrofit_control.defaults import RANGES
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.atomic import check_output_dir
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.linalg.checks import number_in_range
    from retrofit_control.model.power.andes_case import is_andes_case
    from retrofit_control.workflows.grid.export import GRID_ALPHA, GRID_MODEL, GRID_ORDER, MODEL_CHOICES, export_case

    t0 = time.perf_counter()
    # every option and the output folder are checked before the grid is read: with the ranges design accepts
    model = args.model or GRID_MODEL
    if model not in MODEL_CHOICES:
        raise ConfigError(f"--model {model!r} is unknown; use one of {', '.join(MODEL_CHOICES)}")
    if args.method not in ("hinf", "h2"):
        raise ConfigError(f"--method {args.method!r} is unknown; use hinf or h2")
    alpha = args.alpha if args.alpha is not None else GRID_ALPHA
    number_in_range(alpha, "--alpha", RANGES["alpha"], error=ConfigError)
    order = args.order if args.order is not None else GRID_ORDER
    number_in_range(order, "--order", RANGES["order"], integer=True, error=ConfigError)
    number_in_range(args.seed, "--seed", RANGES["seed"], integer=True, error=ConfigError)
    if (args.choose or args.draws is not None) and model != "identified":
        raise ConfigError(f"--choose and --draws choose among identified models; add --model identified (got {model})")
    if args.draws is not None:
        number_in_range(args.draws, "--draws", (1, 100_000), integer=True, error=ConfigError)
    _refuse_repeated(args.y, "--y")
    _refuse_repeated(args.z, "--z")
    ride_through = _ride_through(args.ride_through)
    if args.limit is not None and not (math.isfinite(args.limit) and args.limit > 0):
        raise ConfigError(f"--limit {args.limit!r}: give abs(u) ≤ limit as a positive number (per unit, e.g. 0.1)")
    if args.limit is None and (args.anti_windup is not None or ride_through is not None):
        raise ConfigError("--anti-windup and --ride-through need --limit (the actuator limit they act behind)")
    andes_files = [f for f in (args.grid, args.dyr) if f is not None and is_andes_case(args.grid)]
    if not andes_files and (args.dyr is not None or not isinstance(args.generator, int)):
        raise ConfigError(f"--dyr and --generator {args.generator} (an ANDES idx) need a case read by ANDES (.raw, .xlsx, "
                          f".json); {args.grid} is a GUILDA grid: give the generator's bus number")  # fmt: skip
    check_output_dir(args.out, EXPORT_FILES, label=f"--out {args.out}", inputs=[*grid_inputs(args.grid), *andes_files])
    ex = export_case(
        args.grid,
        args.generator,
        args.out,
        dyr=args.dyr,
        model=model,
        order=order,
        method=args.method,
        alpha=alpha,
        y=args.y,
        z=args.z,
        seed=args.seed,
        limit=args.limit,
        anti_windup=args.anti_windup,
        ride_through=ride_through,
        choose=args.choose,
        n_draws=args.draws,
    )
    if ex.choice is not None and ex.choice["chosen"] == "none":
        print(f"retrofit: warning: the prediction advises no controller ({ex.choice['reason']}); case.toml has the "
              "static model for reference only", file=sys.stderr)  # fmt: skip
    sp = ex.split
    print(
        f"generator at bus {sp.bus_number}: G has {sp.subsystem.n} states ({', '.join(sp.state_names)}), "
        f"the environment {sp.environment.n_states}; model {ex.model}"
        + (f", chosen {ex.choice['chosen']!r}" if ex.choice is not None else "")
    )
    nxt = f"retrofit design {Path(args.out) / 'case.toml'} --out DIR"
    if andes_files:
        print(f"checks: closure {ex.checks['closure']:.1e}, B {ex.checks['input_u']:.1e} (relative); the pre-existing "
              "grid is proven stable")  # fmt: skip
    print(f"wrote {args.out}/ ({', '.join(ex.files)}) in {time.perf_counter() - t0:.2f} s; next: {nxt}")
    return 0


def _grid_words(args: argparse.Namespace) -> str:
    """``GRID`` (and ``--dyr FILE``) as the command line gave them, for the reports' command lines."""
    return args.grid if args.dyr is None else f"{args.grid} --dyr {args.dyr}"


def _ride_through(text: str | None):
    """``--ride-through V,HOLD`` as a RideThrough (None when absent)."""
    if text is None:
        return None
    from retrofit_control.errors import ConfigError, RetrofitError
    from retrofit_control.synthesis.antiwindup import RideThrough

    parts = text.split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        return RideThrough(voltage=float(parts[0]), hold=float(parts[1]))
    except (ValueError, RetrofitError) as exc:
        raise ConfigError(f"--ride-through {text!r}: give V,HOLD, the voltage threshold in p.u. (> 0) and the hold "
                          "time in s (≥ 0), e.g. 0.8,2") from exc  # fmt: skip


def run_contingencies(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid contingencies``: exit 1 when a retrofit loop is unstable on an admissible case.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``generator`` (bus number), ``controller``, ``simple``, ``load_step``, ``json``,
        ``jobs``.
    """
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.atomic import atomic_write_text, output_file_target
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.workflows.grid.contingencies import DEFAULT_LOAD_STEP, contingency_sweep, format_table

    simple = args.simple or Path(args.controller).parent / "simple_controller.npz"
    source = grid_argument(args, [args.generator])
    check_study_options(args, outputs=[args.json], inputs=[args.controller, simple, *grid_inputs(args.grid, args.dyr)])
    if args.load_step is not None and not (math.isfinite(args.load_step) and args.load_step > -1):
        raise ConfigError(f"--load-step {args.load_step!r}: give a fraction above -1, e.g. 0.1")
    label = f"--json {args.json}" if args.json else None
    if args.json:  # refused before the sweep, also when it is one of the sweep's inputs
        simple = args.simple or Path(args.controller).parent / "simple_controller.npz"
        output_file_target(args.json, label, inputs=[args.controller, simple, *grid_inputs(args.grid, args.dyr)])
    t0 = time.perf_counter()
    with study_runner(args) as runner:
        sweep = contingency_sweep(
            source,
            args.generator,
            args.controller,
            simple=args.simple,
            load_step=DEFAULT_LOAD_STEP if args.load_step is None else args.load_step,
            runner=runner,
        )
    print(format_table(sweep))
    s = sweep.summary()
    std = s["standard"]
    print(
        f"{s['admissible']} admissible environments of {s['cases']} ({s['inadmissible']} inadmissible); retrofit stable "
        f"in {s['retrofit_stable']}, simple in {s['simple_stable']}; standard N-1 (reported, not a failure): retrofit "
        f"stable in {std['retrofit']['stable']} of {std['preexisting_stable']}; {time.perf_counter() - t0:.1f} s"
    )
    if args.cache:
        print(f"--cache {args.cache}: {runner.cached_tasks} contingencies read back, {runner.computed_tasks} computed")
    if args.json:
        atomic_write_text(args.json, json.dumps(sweep.as_json(), indent=2, allow_nan=False) + "\n", label=label)
    if s["retrofit_stable"] == s["admissible"]:
        return 0
    print(
        f"retrofit: FAIL: the retrofit loop is unstable in {s['admissible'] - s['retrofit_stable']} of "
        f"{s['admissible']} admissible environments (Theorem 3.3 says a retrofit controller keeps all stable)",
        file=sys.stderr,
    )
    return 1


def run_study(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid study``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``out``, ``quick``, ``jobs``, ``scheduler``, ``cache``, ``no_figures``.
    """
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.reporting.grid_report import GRID_STUDY_FILES, write_study_files
    from retrofit_control.workflows.grid import study

    source = grid_argument(args)
    command = f"retrofit grid study {_grid_words(args)} --out {args.out}" + (" --quick" if args.quick else "")
    run_study_verb(
        args, desc="grid study", owned=GRID_STUDY_FILES, inputs=grid_inputs(args.grid, args.dyr),
        compute=lambda runner, total: study.run_study(source, quick=args.quick, runner=runner, total=total),
        write=lambda results, stage: write_study_files(results, stage, command=command, figures=not args.no_figures),
        summary=lambda results, names: f"wrote {len(names)} files to {args.out} in "
        f"{results['timing']['total_seconds']:.1f} s",
    )  # fmt: skip
    return 0


def run_events(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid events``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``out``, ``generators``, ``events``, ``limits``, ``figures_for``, ``jobs``,
        ``scheduler``, ``cache``, ``no_figures``.
    """
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.model.power.andes_case import is_andes_case
    from retrofit_control.reporting.grid_events_report import GRID_EVENTS_FILES, write_events_files
    from retrofit_control.workflows.grid import events
    from retrofit_control.workflows.grid.events import EVENTS, LIMITS

    source = grid_argument(args)
    check_study_options(args, outputs=[args.out], inputs=grid_inputs(args.grid, args.dyr))
    limits = tuple(args.limits) if args.limits else LIMITS
    if any(not (math.isfinite(x) and x > 0) for x in limits):
        raise ConfigError(f"--limits {' '.join(map(str, limits))}: give positive numbers in p.u., e.g. 0.1 0.05")
    evs = tuple(args.events) if args.events else EVENTS
    figs = (13, 15) if args.figures_for is None else tuple(args.figures_for)
    if args.figures_for is None and is_andes_case(source):  # a case read by ANDES: every machine run
        from retrofit_control.workflows.grid.events.andes import ALL_MACHINES

        figs = (ALL_MACHINES,)
    parts = [f"retrofit grid events {_grid_words(args)} --out {args.out}"]
    if args.generators:
        parts.append("--generators " + " ".join(map(str, args.generators)))
    if args.events:
        parts.append("--events " + " ".join(evs))
    if args.limits:
        parts.append("--limits " + " ".join(map(str, limits)))

    def summary(results: dict, names: list) -> str:
        lines = [f"{name} |u| <= {lim}: no harm at {r['no_harm']} of {r['faults']} faults; ΔP_m step benefit kept "
                 f"min {r['pm_step_kept_min']}" for name, per in results["summary"].items() for lim, r in per.items()]
        return "\n".join([*lines, f"wrote {len(names)} files to {args.out} in {results['timing']['total_seconds']:.1f} s"])

    run_study_verb(
        args, desc="grid events", owned=GRID_EVENTS_FILES, inputs=grid_inputs(args.grid, args.dyr), summary=summary,
        compute=lambda runner, total: events.run_events(
            source, generators=args.generators, events=evs, limits=limits,
            arrays_for=() if args.no_figures else figs, runner=runner, total=total),
        write=lambda results, stage: write_events_files(results, stage, command=" ".join(parts),
                                                        figures=not args.no_figures),
    )  # fmt: skip
    return 0


def run_modes(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid modes``.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``generator``, ``controller``, ``modes``, ``band``, ``out``, ``jobs``,
        ``scheduler``, ``cache``, ``no_figures``.
    """
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.paths import check_input_file
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.reporting.grid_modes_report import GRID_MODES_FILES, write_modes_files
    from retrofit_control.workflows.grid import modes
    from retrofit_control.workflows.grid.modes import check_band

    if not 1 <= args.modes <= 200:
        raise ConfigError(f"--modes {args.modes}: give how many modes to list, an integer from 1 to 200")
    band = check_band(args.band)
    source = grid_argument(args, [args.generator])
    inputs = list(grid_inputs(args.grid, args.dyr))
    if args.controller is not None:
        check_input_file(args.controller, "--controller file")
        inputs.append(args.controller)
    parts = [f"retrofit grid modes {_grid_words(args)} --generator {args.generator}"]
    if args.controller:
        parts.append(f"--controller {args.controller}")
    if args.band:
        parts.append(f"--band {band[0]:g} {band[1]:g}")
    parts.append(f"--out {args.out}")

    def summary(results: dict, names: list) -> str:
        lines = [f"{name}: least damped {rows[0]['frequency_hz']:.3f} Hz, ζ = {100 * rows[0]['damping']:.2f} %"
                 for name, rows in results["loops"].items() if rows]  # fmt: skip
        return "\n".join([*lines, f"wrote {len(names)} files to {args.out} in {results['timing']['total_seconds']:.1f} s"])

    run_study_verb(
        args, desc="grid modes", owned=GRID_MODES_FILES, inputs=inputs, summary=summary,
        compute=lambda runner, total: modes.grid_modes(source, args.generator, controller=args.controller,
                                                       n_modes=args.modes, band_hz=band, runner=runner),
        write=lambda results, stage: write_modes_files(results, stage, command=" ".join(parts),
                                                       figures=not args.no_figures),
    )  # fmt: skip
    return 0


def run_operators(args: argparse.Namespace) -> int:
    """Handler of ``retrofit grid operators``: exit 1 when a subset, or the set on an admissible held N−1 case, is
    proven unstable, 4 when one is undecided.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed options: ``grid``, ``generators``, ``model``, ``alpha``, ``n1``, ``out``, ``jobs``, ``scheduler``,
        ``cache``.
    """
    from retrofit_control.defaults import RANGES
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.run_inputs import grid_inputs
    from retrofit_control.linalg.checks import number_in_range
    from retrofit_control.reporting.grid_operators_report import (
        GRID_OPERATORS_FILES,
        OWNERS_CASE_DIR,
        write_operators_files,
    )
    from retrofit_control.workflows.grid import operators
    from retrofit_control.workflows.grid.export import GRID_ALPHA
    from retrofit_control.workflows.grid.operators import parse_generators
    from retrofit_control.workflows.operators import MODEL_SPECS

    buses = parse_generators(args.generators)
    source = grid_argument(args, buses)
    m = args.model
    if not (m in MODEL_SPECS or (m[:2] in ("bt", "dc") and m[2:].isdigit() and int(m[2:]) >= 1)) or m == "identified":
        raise ConfigError(f"--model {m!r} is unknown; use bt<k>, dc<k>, static, none or exact (e.g. bt8)")
    alpha = GRID_ALPHA if args.alpha is None else number_in_range(args.alpha, "--alpha", RANGES["alpha"], error=ConfigError)
    n1 = getattr(args, "n1", True)
    command = (f"retrofit grid operators {_grid_words(args)} --generators {','.join(map(str, buses))} --model {m} "
               + ("" if n1 else "--no-n1 ") + f"--out {args.out}")

    def summary(results: dict, names: list) -> str:
        n_stable = sum(1 for c in results["retrofit"] if c["stable"])
        return (f"{n_stable} of {len(results['retrofit'])} subsets of retrofit controllers proven stable; own maps "
                f"changed by at most {results['claim_c']['own_change']:.1e}; gains "
                + ", ".join(f"{g['owner']} {g['gain']:.3g}" for g in results["gain"] if g["gain"])
                + _operators_n1_line(results)
                + f"\nwrote {len(names)} files to {args.out} in {results['timing']['total_seconds']:.1f} s")

    results = run_study_verb(
        args, desc="grid operators", owned=GRID_OPERATORS_FILES, owned_dirs=(OWNERS_CASE_DIR,),
        inputs=grid_inputs(args.grid, args.dyr),
        summary=summary,
        compute=lambda runner, total: operators.grid_operators(source, buses, model=m, alpha=alpha, n1=n1,
                                                               runner=runner),
        write=lambda results, stage: write_operators_files(results, stage, command=command),
    )  # fmt: skip
    verdicts = {c.get("verdict", "stable" if c["stable"] else "unstable") for c in results["retrofit"]}
    verdicts |= {r["held"]["verdict"] for r in results.get("n1", ()) if r["admissible"]}
    return 1 if "unstable" in verdicts else (4 if "undecided" in verdicts else 0)


def _operators_n1_line(results: dict) -> str:
    """The N−1 line of ``retrofit grid operators``'s summary ("" when the stage did not run)."""
    s = results.get("n1_summary")
    if s is None:
        return ""
    h, std = s["held"], s["standard"]
    return (f"\nN−1 for the set: {s['admissible']} of {s['cases']} cases admissible; held (Theorem 3.3): {h['stable']} "
            f"proven stable, {h['unstable']} unstable, {h['undecided']} undecided; standard (a check): {std['stable']} "
            f"of {std['preexisting_stable']} stable; compensators up to {s['compensation']['max_abs'] or 0:.3g} p.u.")
