"""``retrofit topologies --out DIR [--quick] [--jobs N]``: which subsystem graphs make the paper's claims true.

Over every connected labelled graph on the subsystem's six nodes (the paper's Fig. 3 is missing), with the
paper's ports, in several environment families, the claims that depend on the graph (3–7 and 11) are
judged with the rules of ``retrofit reproduce``
(:data:`retrofit_control.workflows.topologies.STUDY`); the candidate that satisfies the most is reproduced in
full next to topology A.  The verb goes the one path of every study verb
(:func:`~retrofit_control.cli.study_options.run_study_verb`): options and ``--out`` checked before any work,
one runner, and ``topologies.json``, ``topologies.csv``, ``report.md``, the figures and the folders
``candidate/`` and ``topology_a/`` (each like ``retrofit reproduce``'s output) written whole
(:func:`retrofit_control.reporting.topologies_report.write_topologies`).
"""

from __future__ import annotations

import argparse

from retrofit_control.cli.study_options import add_study_options, run_study_verb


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
    """Handler of ``retrofit topologies`` (:func:`~retrofit_control.cli.study_options.run_study_verb`).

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

    from retrofit_control.reporting.topologies_report import TOPOLOGIES_DIRS, TOPOLOGIES_OWNED, write_topologies
    from retrofit_control.workflows import topologies
    from retrofit_control.workflows.reproduce import run_experiments
    from retrofit_control.workflows.reproduce.config import SweepConfig

    cfg = _config(args)
    command = "retrofit topologies" + (" --quick" if args.quick else "") + f" --out {args.out}"
    if args.jobs != 1:
        command += f" --jobs {args.jobs}"
    if args.sample is not None:
        command += f" --sample {args.sample}"
    if args.seed:
        command += f" --seed {args.seed}"
    if args.environments:
        command += f" --environments {','.join(cfg.environments)}"

    def compute(runner, total) -> dict:
        known = [0]

        def count(n: int) -> None:
            known[0] = n
            total(n)

        study = topologies.run_topology_study(cfg, runner=runner, total=count)
        # the candidate's and topology A's reproductions, on the primary environment
        base = SweepConfig.quick if args.quick else SweepConfig
        repro = {}
        for name, edges in (("candidate", study["candidate"]), ("topology_a", study["topology_a"])):
            rcfg = base(subsystem_edges=edges, environment=cfg.environments[0], identification=None)
            before = known[0]  # run_experiments reports its own running total: add it to the tasks before it
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                repro[name] = run_experiments(rcfg, runner=runner, total=lambda n, b=before: count(b + n))
        return {"study": study, "repro": repro}

    def write(results: dict, stage) -> list:
        return write_topologies(results["study"], results["repro"], stage, command=command, quick=args.quick)

    def summary(results: dict, _names) -> str:
        study, envs = results["study"], cfg.environments
        joint = ", ".join(f"{e}: {study['joint'][e]['count']}" for e in envs)
        surv = ", ".join(f"{e}: {study['survivors'][e]}" for e in envs)
        return (f"wrote {args.out} in {study['timing']['total_seconds']:.1f} s; {study['n_graphs']} graphs; "
                f"claim 3 holds for {surv}; all six study claims for {joint}; candidate {study['candidate']}")  # fmt: skip

    run_study_verb(args, desc="topologies", owned=TOPOLOGIES_OWNED, owned_dirs=TOPOLOGIES_DIRS, compute=compute,
                   write=write, summary=summary)  # fmt: skip
    return 0
