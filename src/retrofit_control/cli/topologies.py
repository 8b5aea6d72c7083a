"""``retrofit topologies --out DIR [--quick] [--jobs N]``: which subsystem graphs make the paper's claims true.

Over every connected labelled graph on the subsystem's six nodes (the paper's Fig. 3 is missing), with the
paper's ports, in several environment families, the claims that depend on the graph (3–7 and 11) are
judged with the rules of ``retrofit reproduce``
(:func:`retrofit_control.workflows.topologies.run_topology_study`); the candidate that satisfies the most
is reproduced in full next to topology A.  Writes ``topologies.json``, ``topologies.csv``, ``report.md``,
the figures and the folders ``candidate/`` and ``topology_a/`` (each like ``retrofit reproduce``'s output)
atomically (:func:`retrofit_control.files.atomic.staged_directory`).
"""

from __future__ import annotations

import argparse
import sys

from retrofit_control.cli.study_options import add_study_options, check_study_options, study_runner


def register(subparsers) -> None:
    """Add the ``topologies`` verb.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The verbs of the ``retrofit`` parser.
    """
    p = subparsers.add_parser(
        "topologies",
        help="which subsystem graphs make the paper's claims true (the missing Fig. 3)",
        description="Judge the paper's topology-dependent claims (3-7 and 11) over every connected graph on the "
        "subsystem's nodes 1..6 (ports on the paper's labels) and several environment families, staged: a first "
        "pass (the no-model design and the simple loop at k_c = 1, 4, 10) over all graphs, the full claims on the "
        "graphs that pass, and the robustness to the regularization. Writes topologies.json, topologies.csv, "
        "report.md, figures, and the reproductions of the best candidate and of topology A.",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (replaced whole)")
    p.add_argument("--quick", action="store_true", help="a seeded sample of 150 graphs, three environments (minutes)")
    add_study_options(p)
    p.add_argument("--sample", type=int, metavar="N", help="a seeded sample of N graphs instead of all (or --quick's)")
    p.add_argument("--seed", type=int, default=0, help="seed of the samples (default 0)")
    p.add_argument(
        "--environments",
        metavar="LIST",
        help="comma-separated environment families, the first primary (default: grid,geometric-0; "
        "--quick: grid,geometric-0,geometric-1)",
    )
    p.set_defaults(func=run)


def _config(args: argparse.Namespace):
    from dataclasses import replace

    from retrofit_control.defaults import RANGES
    from retrofit_control.errors import ConfigError
    from retrofit_control.linalg.checks import number_in_range
    from retrofit_control.model.topologies import parse_environment
    from retrofit_control.workflows.topologies import TopologiesConfig

    cfg = TopologiesConfig.quick() if args.quick else TopologiesConfig()
    changes = {"seed": number_in_range(args.seed, "--seed", RANGES["seed"], integer=True, error=ConfigError)}
    if args.sample is not None:
        if args.sample < 1:
            raise ConfigError(f"--sample {args.sample}: give a positive number of graphs")
        changes["sample"] = int(args.sample)
    if args.environments:
        envs = tuple(e.strip() for e in args.environments.split(",") if e.strip())
        if not envs:
            raise ConfigError(f"--environments {args.environments!r}: give at least one family, e.g. grid")
        for e in envs:
            parse_environment(e)
        changes["environments"] = envs
    return replace(cfg, **changes)


def run(args: argparse.Namespace) -> int:
    """Handler of ``retrofit topologies``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line (``out``, ``quick``, ``jobs``, ``sample``, ``seed``, ``environments``).

    Returns
    -------
    int
        The exit status (0).
    """
    import warnings

    from tqdm import tqdm

    from retrofit_control.files.atomic import atomic_write_text, check_output_dir, staged_directory
    from retrofit_control.reporting import figures
    from retrofit_control.reporting.plotting import companion_files
    from retrofit_control.reporting.report import render_report, results_csv, results_json
    from retrofit_control.reporting.topologies_figures import topologies_figures
    from retrofit_control.reporting.topologies_report import (
        TOPOLOGIES_DIRS,
        TOPOLOGIES_OWNED,
        render_topologies_report,
        topologies_csv,
        topologies_json,
    )
    from retrofit_control.workflows.sweep import run_experiments
    from retrofit_control.workflows.sweep_config import SweepConfig
    from retrofit_control.workflows.topologies import run_topology_study

    check_study_options(args, outputs=[args.out])
    cfg = _config(args)
    label = f"--out {args.out}"
    check_output_dir(args.out, TOPOLOGIES_OWNED, label=label, owned_dirs=TOPOLOGIES_DIRS)  # before the study
    bar = tqdm(total=0, desc="topologies", unit="task", file=sys.stderr, dynamic_ncols=True)

    def total(n: int) -> None:
        bar.total = n
        bar.refresh()

    def grow(n: int) -> None:  # the reproductions' points join the bar
        total(bar.total + n)

    runner = study_runner(args, bar.update)  # one runner (and one Dask connection) for the whole run
    try:
        with runner:
            study = run_topology_study(cfg, runner=runner, total=total)
            # the candidate's and topology A's reproductions, on the primary environment
            base = SweepConfig.quick if args.quick else SweepConfig
            repro = {}
            for name, edges in (("candidate", study["candidate"]), ("topology_a", study["topology_a"])):
                rcfg = base(subsystem_edges=edges, environment=cfg.environments[0], identification=None)
                bar.set_description(f"reproduce {name}")
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    repro[name] = run_experiments(rcfg, runner=runner, total=grow)
    finally:
        bar.close()
    command = "retrofit topologies" + (" --quick" if args.quick else "") + f" --out {args.out}"
    if args.jobs != 1:
        command += f" --jobs {args.jobs}"
    if args.sample is not None:
        command += f" --sample {args.sample}"
    if args.seed:
        command += f" --seed {args.seed}"
    if args.environments:
        command += f" --environments {','.join(cfg.environments)}"
    with staged_directory(args.out, owned=TOPOLOGIES_OWNED, label=label, owned_dirs=TOPOLOGIES_DIRS) as stage:
        names = topologies_figures(study, stage)
        rfigs = {}
        for name, res in repro.items():
            sub = stage / name
            sub.mkdir()
            rfigs[name] = figures.write_all(res, sub)
            sub_cmd = f"retrofit reproduce{' --quick' if args.quick else ''} --subsystem-edges {study[name]}"
            if cfg.environments[0] != "grid":
                sub_cmd += f" --environment {cfg.environments[0]}"
            atomic_write_text(sub / "results.json", results_json(res))
            atomic_write_text(sub / "results.csv", results_csv(res))
            sub_cmd += " (identification study skipped)"
            atomic_write_text(sub / "report.md", render_report(res, rfigs[name], sub_cmd))
        atomic_write_text(stage / "topologies.json", topologies_json(study))
        atomic_write_text(stage / "topologies.csv", topologies_csv(study))
        atomic_write_text(
            stage / "report.md",
            render_topologies_report(study, companion_files(names), command, repro["candidate"], repro["topology_a"], rfigs),
        )
    envs = cfg.environments
    joint = ", ".join(f"{e}: {study['joint'][e]['count']}" for e in envs)
    surv = ", ".join(f"{e}: {study['survivors'][e]}" for e in envs)
    print(
        f"wrote {args.out} in {study['timing']['total_seconds']:.1f} s; {study['n_graphs']} graphs; "
        f"claim 3 holds for {surv}; all six study claims for {joint}; candidate {study['candidate']}"
    )
    return 0
