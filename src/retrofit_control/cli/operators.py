"""``retrofit operators --out DIR [--quick] [--jobs N]``: the multi-operator study.

Several operators retrofit their own subsystems of an enlarged oscillator network, each from its own
model only; every subset of their controllers is evaluated (retrofit against simple controllers), the
claims A, B, C of docs/operators.md are judged, and the identification before/after check of claim B is
run.  Writes ``results.json``, ``report.md`` and the figures atomically
(:func:`retrofit_control.files.atomic.staged_directory`).  Python API:
:func:`retrofit_control.workflows.operators_study.run_operators_study`.
"""

from __future__ import annotations

import argparse
import sys

from retrofit_control.cli.study_options import add_study_options, check_study_options, study_runner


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
    import json

    from tqdm import tqdm

    from retrofit_control.errors import InputFileError
    from retrofit_control.files.atomic import atomic_write_text, check_output_dir, staged_directory
    from retrofit_control.reporting.operators_figures import operators_figures
    from retrofit_control.reporting.operators_report import OPERATORS_FILES, render_operators_report
    from retrofit_control.reporting.plotting import companion_files
    from retrofit_control.workflows.operators_study import OperatorsConfig, run_operators_study

    check_study_options(args, outputs=[args.out])
    label = f"--out {args.out}"
    check_output_dir(args.out, OPERATORS_FILES, label=label)  # before the study: a bad --out is refused at once
    cfg = OperatorsConfig.quick_config() if args.quick else OperatorsConfig.full()
    bar = tqdm(total=0, desc="operators", unit="task", file=sys.stderr, dynamic_ncols=True)

    def total(n: int) -> None:
        bar.total = n
        bar.refresh()

    try:
        with study_runner(args, bar.update) as runner:
            results = run_operators_study(cfg, runner=runner, total=total)
    finally:
        bar.close()
    command = "retrofit operators" + (" --quick" if args.quick else "") + f" --out {args.out}"
    if args.jobs != 1:
        command += f" --jobs {args.jobs}"
    try:
        with staged_directory(args.out, owned=OPERATORS_FILES, label=label) as stage:
            names = operators_figures(results, stage)
            text = json.dumps(results, indent=1, allow_nan=False, ensure_ascii=False) + "\n"
            atomic_write_text(stage / "results.json", text)
            atomic_write_text(stage / "report.md", render_operators_report(results, names, command))
    except OSError as exc:
        raise InputFileError(f"--out {args.out}: cannot write the results ({exc.strerror or exc})") from exc
    verdicts = ", ".join(f"{c['id']}={c['holds']}" for c in results["claims"])
    unexpected = [c["id"] for c in results["claims"] if c["matches"] is False]
    n_files = len(companion_files(names)) + 2
    print(f"wrote {n_files} files to {args.out} in {results['timing']['total_seconds']:.1f} s; claims: {verdicts}")
    if unexpected:
        print(f"verdicts that differ from the cascade prediction: {', '.join(unexpected)}")
    return 0
