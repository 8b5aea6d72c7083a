"""``retrofit reproduce``: every experiment of Sections 2.3 and 4 into one folder.

Writes the figures (fig4*, fig7*, fig8*, fig9*, fig_dc, identification_*; PNG, and PDF with ``--pdf``;
drawn in ``--jobs`` processes at once), ``results.json``, ``results.csv`` and ``report.md`` atomically
(:func:`retrofit_control.files.atomic.staged_directory`: the output folder is replaced whole, and an existing
one may hold only files of
:data:`~retrofit_control.reporting.report.REPRODUCE_FILES`), then one line with the claims' verdicts
(marked as a quick grid with ``--quick``).  ``--subsystem-edges 1-2,2-3,…`` and ``--environment`` run the same
reproduction on another network (the paper's Fig. 3 is missing; :mod:`retrofit_control.model.topologies`).
"""

from __future__ import annotations

import argparse

from retrofit_control.cli.study_options import add_study_options, run_study_verb


def register(subparsers) -> None:
    """Add the ``reproduce`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper's experiments (figures, results.json, results.csv, report.md)",
        description="Reproduce Sections 2.3 and 4 of the paper: impulse responses (Figs. 4, 9), modeling errors "
        "(Fig. 7), performance vs coupling (Fig. 8), the claims with verdicts, the regularization sensitivity and "
        "the steady-state analysis, and the identification study (environment models identified from data).",
    )
    p.add_argument("--out", default="results", help="output folder, replaced whole (default: results)")
    p.add_argument(
        "--quick", action="store_true", help="k_c ∈ {1, 4, 10}, both α, the four paper models, quick identification study"
    )
    p.add_argument("--pdf", action="store_true", help="also write every figure as PDF (default: PNG only)")
    add_study_options(p)
    p.add_argument(
        "--subsystem-edges",
        metavar="EDGES",
        help="the subsystem's internal edges on nodes 1..6, e.g. 1-2,2-3,3-4,4-5,5-6,1-6,2-5 (default: topology A, "
        "the reconstruction's guess of the missing Fig. 3); ports stay on the paper's node labels",
    )
    p.add_argument(
        "--environment",
        default="grid",
        metavar="FAMILY",
        help="environment family: grid (default, the 5x6 grid) or geometric-SEED (a 30-node random geometric graph)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit reproduce``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status (0).
    """
    from retrofit_control.model.topologies import edges_string, parse_environment, parse_subsystem_edges
    from retrofit_control.reporting.report import REPRODUCE_FILES, summary_line, write_reproduction
    from retrofit_control.workflows.parallel import check_jobs
    from retrofit_control.workflows.reproduce import SweepConfig, run_experiments

    network = {"environment": getattr(args, "environment", None) or "grid"}
    if getattr(args, "subsystem_edges", None):
        network["subsystem_edges"] = parse_subsystem_edges(args.subsystem_edges)
    parse_environment(network["environment"])
    cfg = SweepConfig.quick(**network) if args.quick else SweepConfig(**network)
    command = "retrofit reproduce" + (" --quick" if args.quick else "") + (" --pdf" if args.pdf else "")
    command += f" --out {args.out}"
    if args.jobs != 1:
        command += f" --jobs {args.jobs}"
    if "subsystem_edges" in network:
        command += f" --subsystem-edges {edges_string(cfg.subsystem_edges)}"
    if network["environment"] != "grid":
        command += f" --environment {network['environment']}"

    def write(results: dict, stage) -> list:
        jobs = check_jobs(args.jobs, name="--jobs") if getattr(args, "scheduler", None) is None else 1
        return write_reproduction(results, stage, command=command, pdf=args.pdf, jobs=jobs)

    def summary(results: dict, names) -> str:
        seconds = results["timing"]["total_seconds"]
        return f"wrote {len(names)} files to {args.out} in {seconds:.1f} s; {summary_line(results)}"

    run_study_verb(
        args, desc="reproduce", unit="point", owned=REPRODUCE_FILES, write=write, summary=summary,
        compute=lambda runner, total: run_experiments(cfg, runner=runner, total=total),
    )  # fmt: skip
    return 0
