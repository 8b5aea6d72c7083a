"""The topology study's first pass against its floor, measured in one run: ``python benchmarks/topologies_floor.py
[--graphs N] [--rate-graphs N] [--json FILE] [--baseline REV [--after REV] [--repeat N]] [--profile N]``.

:func:`retrofit_control.bench.topologies.bench_topologies`: per seeded subsystem graph (seed 11), in turn and in
one process (BLAS on one thread, CPU time):

* **ours**: ``workflows.topologies.first_pass`` (grid and geometric-0, k_c = 1, 4, 10);
* **before**: the same verdict computed as before (J_α, the design's stabilization proof and diagnostics, the
  simple loop's ‖T_zd‖∞, the pre-existing network's own eigendecomposition and verdict) —
  ``bench.topologies.first_pass_reference``;
* **floor**: the unit costs the verdict cannot avoid, replayed on the same inputs: every SLICOT SB10FD call of
  the design's γ iteration and the eigendecomposition (``numpy.linalg.eig`` and the inverse of the eigenvectors, as
  a modal form holds them) of every state matrix the verdict path decomposes (each closed loop of the iteration,
  the six simple loops).

``--baseline REV`` (with ``--after REV``, default this working tree) instead times the first pass against its floor
(:func:`retrofit_control.bench.topologies.bench_first_pass_floor`, ``--graphs`` graphs) with the package of each tree
(extracted with ``git archive``), in fresh ``nice`` processes alternated ``--repeat`` times, and prints each run's
ours / floor and the means: before and after a change, in one run.  ``--profile N`` splits the first pass's CPU
on N graphs by the functions it spends it in (:data:`PROFILED`, timed by wrapping them): what is above the floor.

Prints CPU ms per graph, the ratios to the floor, the floor's unit costs, whether ours and before agree on every
graph (``design_gamma``, ``stable``, ``max_real``, claim 3), the full-claims run, the pass rate of claim 3 on
another seeded sample, and the whole enumeration projected on 2 cores (perfect parallelism).  A few minutes on
2 shared cores: run it with ``nice``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _tree(rev: str, into: Path) -> Path:
    """``src`` of the package at ``rev``, extracted into ``into``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/retrofit_control"], check=True,
                             capture_output=True).stdout
    into.mkdir(parents=True)
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into / "src"


def _one(src: Path, graphs: int) -> dict:
    """bench_first_pass_floor(graphs) with the package in ``src``, in a fresh process (BLAS on one thread)."""
    code = ("import json, sys; from retrofit_control.bench.topologies import bench_first_pass_floor; "
            f"print(json.dumps(bench_first_pass_floor({int(graphs)})))")
    env = {**os.environ, "PYTHONPATH": str(src), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    out = subprocess.run(["nice", sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env,
                         cwd=str(src.parent))
    return json.loads(out.stdout.strip().splitlines()[-1])


#: What ``--profile`` times inside the first pass: (module, attribute, label); nested entries are part of the one above.
PROFILED = (
    ("retrofit_control.linalg.slicot", "sb10fd_hinf_controller", "SB10FD (floor)"),
    ("numpy.linalg", "eig", "numpy.linalg.eig (floor)"),
    ("numpy.linalg", "inv", "numpy.linalg.inv (floor, with eig)"),
    ("retrofit_control.linalg.modal_norm", "modal_peak_estimate", "gamma iteration: peak estimates"),
    ("retrofit_control.synthesis.hinf", "stable_peak_gain", "certified norm of the returned controller"),
    ("retrofit_control.linalg.modal_norm", "_branch_and_bound", "  of it: modal branch-and-bound"),
    ("retrofit_control.linalg.slicot", "ab13dd_peak_gain", "  of it: AB13DD"),
    ("retrofit_control.linalg.norms", "_sweep_polish", "  of it: sweep and polish after AB13DD"),
    ("retrofit_control.linalg.verdicts", "_radii", "verdicts: verified radii"),
    ("retrofit_control.linalg.modal", "matrix_scale", "modal forms: balancing for the scale"),
    ("retrofit_control.linalg.modal", "_condition", "modal forms: condition numbers"),
    ("retrofit_control.linalg.null_modes", "verify_null_mode", "null-mode proofs"),
    ("retrofit_control.workflows.topologies.judge", "closed_loop", "simple loops: assembly"),
    ("retrofit_control.synthesis.hinf", "lft_closed_loop", "gamma iteration: loops"),
    ("retrofit_control.synthesis.hinf", "controller_from_matrices", "gamma iteration: controllers"),
    ("retrofit_control.synthesis.hinf", "generalized_plant", "generalized plant"),
    ("retrofit_control.synthesis.hinf", "check_stabilizable", "stabilizability test"),
)


def profile(graphs: int) -> dict:
    """CPU per graph of the first pass and of the functions of :data:`PROFILED` inside it (timed by wrapping them).

    Parameters
    ----------
    graphs : int
        Seeded graphs (seed 11, as the benchmark's), after one warm-up graph.

    Returns
    -------
    dict
        ``total_ms`` and per label ``(ms per graph, calls per graph, share of the total)``.
    """
    import collections
    import importlib
    import warnings

    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.model.topologies import random_subsystem_sample
    from retrofit_control.workflows.topologies import ENVIRONMENTS, first_pass

    spent: collections.Counter = collections.Counter()
    calls: collections.Counter = collections.Counter()

    def wrapped(f, label):
        def g(*args, **kwargs):
            t = time.process_time()
            try:
                return f(*args, **kwargs)
            finally:
                spent[label] += time.process_time() - t
                calls[label] += 1
        return g

    for module, name, label in PROFILED:
        mod = importlib.import_module(module)
        setattr(mod, name, wrapped(getattr(mod, name), label))
    sample = random_subsystem_sample(graphs + 1, 11)
    with warnings.catch_warnings(), single_blas_thread():
        warnings.simplefilter("ignore")
        first_pass(sample[0], list(ENVIRONMENTS))
        spent.clear()
        calls.clear()
        t0 = time.process_time()
        for g in sample[1:]:
            first_pass(g, list(ENVIRONMENTS))
        total = time.process_time() - t0
    out = {"total_ms": 1e3 * total / graphs, "load": os.getloadavg()[0], "parts": {}}
    print(f"first pass {out['total_ms']:.1f} ms per graph ({graphs} graphs, load {out['load']:.1f}); of it:")
    for _, _, label in PROFILED:
        ms, n = 1e3 * spent[label] / graphs, calls[label] / graphs
        out["parts"][label] = (ms, n, spent[label] / total if total else None)
        print(f"  {label:<44} {ms:7.2f} ms {n:6.1f} calls {100 * spent[label] / total:5.1f} %")
    return out


def compare(baseline: str, after: str | None, graphs: int, repeat: int) -> dict:
    """The first pass against its floor with the package at ``baseline`` and at ``after`` (``None``: this tree),
    alternated ``repeat`` times; prints each run.

    Parameters
    ----------
    baseline : str
        Git revision of the "before" tree.
    after : str or None
        Git revision of the "after" tree (``None``: this working tree).
    graphs : int
        Graphs of each run (:func:`retrofit_control.bench.topologies.bench_first_pass_floor`).
    repeat : int
        Alternations (the order of the two trees flips each time).

    Returns
    -------
    dict
        ``{"before": [...], "after": [...]}``: each run's result.
    """
    runs: dict[str, list] = {"before": [], "after": []}
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"before": _tree(baseline, Path(tmp) / "before"),
                 "after": ROOT / "src" if after is None else _tree(after, Path(tmp) / "after")}
        for k in range(repeat):
            for label in (("before", "after") if k % 2 == 0 else ("after", "before")):
                r = _one(trees[label], graphs)
                runs[label].append(r)
                print(f"  {label:<7} ours {r['ours_ms']:6.1f} ms  floor {r['floor_ms']:5.1f} ms  {r['ratio']:.2f} x floor"
                      f"  same verdicts as the reference path: {r['verified']}  (load {os.getloadavg()[0]:.1f})")
    for label, rs in runs.items():
        rev = baseline if label == "before" else after or "working tree"
        print(f"{label} ({rev}): mean {statistics.mean(r['ratio'] for r in rs):.2f} x floor, "
              f"ours {statistics.mean(r['ours_ms'] for r in rs):.1f} ms per graph over {len(rs)} runs")
    return runs


def main(argv=None) -> int:
    """Run the measurement and print it.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--graphs", type=int, default=40, help="graphs timed against the floor (default 40)")
    p.add_argument("--rate-graphs", type=int, default=200, help="graphs of the pass-rate sample (default 200)")
    p.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    p.add_argument("--baseline", metavar="REV",
                   help="time the first pass with the package at REV and at --after, alternated")
    p.add_argument("--after", metavar="REV", help="with --baseline: the 'after' tree (default: this working tree)")
    p.add_argument("--repeat", type=int, default=3, help="with --baseline: alternations (default 3)")
    p.add_argument("--profile", type=int, metavar="N",
                   help="instead: CPU of the first pass on N graphs split by the functions it spends it in")
    args = p.parse_args(argv)
    if args.profile:
        out = profile(args.profile)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(out, f, indent=1)
        return 0
    if args.baseline:
        runs = compare(args.baseline, args.after, args.graphs, args.repeat)
        if args.json:
            with open(args.json, "w") as f:
                json.dump(runs, f, indent=1)
        return 0
    from retrofit_control.bench.topologies import bench_topologies

    t0 = time.perf_counter()
    r = bench_topologies(args.graphs, rate_graphs=args.rate_graphs)
    wall = time.perf_counter() - t0
    print(f"load (1 min) {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {r['graphs']} graphs, "
          f"families {', '.join(r['environments'])}; CPU per graph:")  # fmt: skip
    print(f"  first pass (ours)         {r['ours_ms']:8.1f} ms   {r['ratio']:.2f} x floor")
    print(f"  first pass (before)       {r['before_ms']:8.1f} ms   {r['before_ratio']:.2f} x floor")
    print(f"  floor                     {r['floor_ms']:8.1f} ms   = SB10FD {r['sb10fd_ms']:.1f} ms "
          f"({r['sb10fd_calls']:.1f} calls x {r['sb10fd_unit_ms']:.2f} ms) + eig {r['eig_ms']:.1f} ms "
          f"({r['eig_calls']:.1f} matrices x {r['eig_unit_ms']:.2f} ms, eig + inv)")  # fmt: skip
    print(f"  same verdicts, design_gamma and max_real as before on every graph: {r['verified']}")
    print(f"  full claims, one graph and family: {r['full_claims_s']:.2f} s; pass rate of claim 3 "
          f"{r['pass_rate']:.1%} ({r['rate_graphs']} graphs)")  # fmt: skip
    print(f"  projected whole enumeration on 2 cores: {r['projected_study_s'] / 60:.1f} min "
          f"(target {r['target_s'] / 60:.0f} min: {'met' if r['within_target'] else 'NOT met'}; {r['projection']})")
    print(f"  ({wall:.0f} s wall)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
