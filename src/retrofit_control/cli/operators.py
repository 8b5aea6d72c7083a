"""``retrofit operators --out DIR [--quick] [--jobs N]``: the multi-operator study.

Several operators retrofit their own subsystems of an enlarged oscillator network, each from its own
model only; every subset of their controllers is evaluated (retrofit against simple controllers), the
claims A, B, C of docs/operators.md are judged, and the identification before/after check of claim B is
run.  Writes ``results.json``, ``report.md`` and the figures atomically
(:func:`retrofit_control.files.atomic.staged_directory`), through the one path of every study verb
(:func:`~retrofit_control.cli.study_options.run_study_verb`: ``--jobs``, ``--scheduler``, ``--cache``).  Python
API: :func:`retrofit_control.workflows.operators.run_operators_study` (the study
:data:`retrofit_control.workflows.operators.STUDY`).
"""

from __future__ import annotations

import argparse

from retrofit_control.cli.study_options import add_study_options, run_study_verb


def register(subparsers) -> None:
    """Add the ``operators`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "operators",
        help="several operators' retrofit controllers on one network",
        description="Design each operator's retrofit controller from its own subsystem and model only, on a grid of "
        "oscillators with 2-4 subsystems, and evaluate every subset of the controllers: stability (retrofit vs "
        "simple controllers), T_{z_i d_j} for all i, j, each operator's cascade, the environment each operator sees "
        "(and identifies from data) before and after the others' controllers. Writes results.json, report.md and "
        "figures into DIR.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (created; files replaced)")
    p.add_argument("--quick", action="store_true", help="four points and a short identification check (about a minute)")
    add_study_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit operators``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``quick``, ``jobs``).

    Returns
    -------
    int
        The exit status (0).
    """
    from retrofit_control.reporting.operators_report import OPERATORS_FILES, write_operators_report
    from retrofit_control.reporting.plotting import companion_files
    from retrofit_control.workflows.operators import OperatorsConfig, run_operators_study

    cfg = OperatorsConfig.quick_config() if args.quick else OperatorsConfig.full()
    command = "retrofit operators" + (" --quick" if args.quick else "") + f" --out {args.out}"
    if args.jobs != 1:
        command += f" --jobs {args.jobs}"

    def summary(results: dict, names) -> str:
        verdicts = ", ".join(f"{c['id']}={c['holds']}" for c in results["claims"])
        unexpected = [c["id"] for c in results["claims"] if c["matches"] is False]
        n_files = len(companion_files(names)) + 2
        line = f"wrote {n_files} files to {args.out} in {results['timing']['total_seconds']:.1f} s; claims: {verdicts}"
        if unexpected:
            line += f"\nverdicts that differ from the cascade prediction: {', '.join(unexpected)}"
        return line

    run_study_verb(
        args, desc="operators", owned=OPERATORS_FILES, summary=summary,
        write=lambda results, stage: write_operators_report(results, stage, command),
        compute=lambda runner, total: run_operators_study(cfg, runner=runner, total=total),
    )  # fmt: skip
    return 0
