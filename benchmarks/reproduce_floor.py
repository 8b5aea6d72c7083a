"""``retrofit reproduce`` against its floor, measured in one run: ``python benchmarks/reproduce_floor.py [--quick]
[--jobs 2] [--json FILE]``.

1. **Wall time**: ``retrofit reproduce [--quick] --jobs N`` in a fresh process (the real command: start-up, worker
   start-up, the two stages, the figures drawn in N processes, the files), its CPU time (the command and its
   workers) and the compute part (``timing.total_seconds`` of its ``results.json``).
2. **CPU per point**: the same study's tasks (:data:`retrofit_control.workflows.reproduce.STUDY`), computed
   here in turn by its judge (BLAS on one thread, CPU time of each task), summed per kind (the identification
   rows per part); the results are compared with the command's ``results.json`` (to 1e-9: the workers do not
   change a number).
3. **The writer**: the figures (PNG, drawn here in turn), ``results.json``, ``results.csv`` and ``report.md`` of
   those results (:func:`retrofit_control.reporting.report.write_reproduction`, ``jobs=1``), CPU time.
4. **Floor**: what one point of Fig. 8 cannot avoid, on the same machine in the same run: one H∞ synthesis
   (SLICOT SB10FD at the accepted γ of G⁺ for k_c = 10, the 8-state model, α = 0.2) plus the
   eigendecomposition its certified verdict needs (``numpy.linalg.eig`` of the 112-state retrofit loop and the
   inverse of its eigenvectors); medians of ``--reps`` repetitions.

Prints the load average, the floor, CPU per point and its ratio to the floor per kind, the study's CPU total
and that total over the cores (the wall time perfect parallelism would give), the measured wall time and the
longest single task (the critical path's lower bound).  ``--against DIR`` also runs the command of another
version (its ``DIR/src``, e.g. ``git archive REV src | tar -x -C DIR``) ``--reps-against`` times, alternated
with this one: wall and CPU of both, side by side.  Run it with ``nice`` on a shared machine.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _floor(reps: int) -> dict:
    """CPU seconds of one SB10FD synthesis and one eigendecomposition (eig + inverse) of the retrofit loop."""
    import numpy as np

    from retrofit_control.analysis.closed_loop import closed_loop
    from retrofit_control.defaults import ALPHA, EPS_N
    from retrofit_control.linalg import slicot
    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.model.interconnect import plus_subsystem
    from retrofit_control.model.oscillators import paper_network
    from retrofit_control.synthesis.hinf import design_hinf
    from retrofit_control.synthesis.module_controller import Regularization, generalized_plant
    from retrofit_control.synthesis.retrofit import retrofit_controller
    from retrofit_control.workflows.reproduce import build_model

    net = paper_network(10.0)
    G, E = net.subsystem, net.environment
    M = build_model(E, "bt8")[0].model
    reg = Regularization(eps_n=EPS_N, eps_x=EPS_N)
    with single_blas_thread():
        K = design_hinf(G, M, alpha=ALPHA, regularization=reg)
        plant, sz = generalized_plant(plus_subsystem(G, M), ALPHA, reg)
        A = closed_loop(G, E, retrofit_controller(G, K, M)).A
        synth, eig = [], []
        for _ in range(reps):
            t0 = time.process_time()
            slicot.sb10fd_hinf_controller(plant.A, plant.B, plant.C, plant.D, n_u=sz["nu"], n_y=sz["ny"],
                                          gamma=float(K.gamma))  # fmt: skip
            t1 = time.process_time()
            np.linalg.inv(np.linalg.eig(A)[1])
            t2 = time.process_time()
            synth.append(t1 - t0)
            eig.append(t2 - t1)
    s, e = statistics.median(synth), statistics.median(eig)
    return {"synthesis_s": s, "eig_s": e, "floor_s": s + e, "loop_states": int(A.shape[0]), "reps": reps}


def _label(task: dict) -> str:
    return f"identification/{task['part']}" if task["kind"] == "identification" else task["kind"]


def _cpu_per_task(quick: bool) -> tuple[dict, dict, float]:
    """The study's tasks computed in turn here: CPU per kind, the results, the longest task's CPU."""
    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.workflows.reproduce import STUDY, SweepConfig

    cfg = SweepConfig.quick() if quick else SweepConfig()
    per: dict = {}
    longest = 0.0

    class Timed:
        def map(self, func, tasks):
            nonlocal longest
            out = []
            for t in tasks:
                c0 = time.process_time()
                out.append(func(t))
                c = time.process_time() - c0
                longest = max(longest, c)
                n, total = per.get(_label(t), (0, 0.0))
                per[_label(t)] = (n + 1, total + c)
            return out

    from retrofit_control.workflows.study import run_stages

    with single_blas_thread():
        value = run_stages(STUDY, cfg, Timed())
    res = STUDY.results(cfg, value)
    res["timing"].update(jobs=1, scheduler=None, cached_tasks=0, computed_tasks=sum(n for n, _ in per.values()))
    return per, res, longest


def _differences(a, b, path="", out=None, tol=1e-9) -> list[str]:
    out = [] if out is None else out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if "seconds" in k or "timing" in k:
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: missing on one side")
            else:
                _differences(a[k], b[k], f"{path}/{k}", out, tol)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            _differences(x, y, f"{path}[{i}]", out, tol)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        if not (a == b or abs(a - b) <= 1e-12 + tol * max(abs(a), abs(b)) or (math.isnan(a) and math.isnan(b))):
            out.append(f"{path}: {a!r} != {b!r}")
    elif a != b:
        out.append(f"{path}: differs")
    return out


def _command_run(quick: bool, jobs: int, folder: Path, src: str | None = None) -> dict:
    cmd = [sys.executable, "-m", "retrofit_control.cli", "reproduce", "--out", str(folder / "out"), "--jobs", str(jobs)]
    cmd += ["--quick"] if quick else []
    env = dict(os.environ, PYTHONPATH=src) if src else None
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    data = json.loads((folder / "out" / "results.json").read_text(encoding="utf-8"))
    return {"command": " ".join(["retrofit", *cmd[3:]]), "wall_s": wall,
            "cpu_s": (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
            "compute_s": data["timing"]["total_seconds"], "files": len(list((folder / "out").iterdir())),
            "summary": proc.stdout.strip().splitlines()[-1][:80], "results": data}  # fmt: skip


def main(argv=None) -> int:
    """Run the measurement and print it.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0, or 1 when the in-process results differ from the command's.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the --quick grid (default: the full reproduction)")
    p.add_argument("--jobs", type=int, default=2, help="worker processes of the command (default 2)")
    p.add_argument("--reps", type=int, default=20, help="repetitions of the floor's two calls (default 20)")
    p.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    p.add_argument("--against", metavar="DIR", help="also time the command of the source tree DIR/src, alternated")
    p.add_argument("--reps-against", type=int, default=2, help="runs of each version with --against (default 2)")
    args = p.parse_args(argv)
    from retrofit_control.workflows.results import to_jsonable

    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        run = _command_run(args.quick, args.jobs, Path(tmp))
    pairs = []
    for _ in range(args.reps_against if args.against else 0):
        with tempfile.TemporaryDirectory() as tmp:
            other = _command_run(args.quick, args.jobs, Path(tmp), str(Path(args.against) / "src"))
        with tempfile.TemporaryDirectory() as tmp:
            this = _command_run(args.quick, args.jobs, Path(tmp))
        pairs.append({"against": {k: v for k, v in other.items() if k != "results"},
                      "this": {k: v for k, v in this.items() if k != "results"},
                      "same_results": not _differences(this["results"], other["results"]),
                      "load": os.getloadavg()[0]})  # fmt: skip
    floor = _floor(args.reps)
    per, res, longest = _cpu_per_task(args.quick)
    from retrofit_control.reporting.report import write_reproduction

    with tempfile.TemporaryDirectory() as tmp:
        c0 = time.process_time()
        write_reproduction(res, tmp, jobs=1)
        writer = time.process_time() - c0
    ours = json.loads(json.dumps(to_jsonable({k: v for k, v in res.items() if k != "responses"})))
    diffs = _differences(ours, run.pop("results"))
    total = sum(c for _, c in per.values())
    f = floor["floor_s"]
    print(f"load (1 min) {load0:.2f} before, {os.getloadavg()[0]:.2f} after, on {os.cpu_count()} cores")
    print(f"floor: {1e3 * f:.1f} ms = one SB10FD synthesis {1e3 * floor['synthesis_s']:.1f} ms + eig/inverse of the "
          f"{floor['loop_states']}-state retrofit loop {1e3 * floor['eig_s']:.1f} ms (medians of {floor['reps']})")
    print(f"{'kind':34s} {'tasks':>5s} {'CPU/task':>10s} {'x floor':>8s} {'CPU total':>10s}")
    for label, (n, c) in sorted(per.items(), key=lambda kv: -kv[1][1]):
        print(f"{label:34s} {n:5d} {1e3 * c / n:8.1f} ms {c / n / f:8.1f} {c:8.2f} s")
    n_tasks = sum(n for n, _ in per.values())
    print(f"{'all':34s} {n_tasks:5d} {1e3 * total / n_tasks:8.1f} ms {total / n_tasks / f:8.1f} {total:8.2f} s")
    print(f"study CPU in one process {total:.2f} s: / {args.jobs} cores = {total / args.jobs:.2f} s; longest task "
          f"{longest:.2f} s")
    print(f"writer (13 figures as PNG in turn, results.json, results.csv, report.md): CPU {writer:.2f} s; command CPU "
          f"- study CPU - writer = {run['cpu_s'] - total - writer:.2f} s (start-up of 3 processes, the workers' "
          f"first calls and caches)")  # fmt: skip
    print(f"`{run['command']}`: {run['wall_s']:.2f} s wall ({run['compute_s']:.2f} s computing), CPU {run['cpu_s']:.2f} s "
          f"(command and workers), {run['files']} files; wall / (study CPU / {args.jobs}) = "
          f"{run['wall_s'] / (total / args.jobs):.2f}")  # fmt: skip
    print(f"in-process results = the command's results.json to 1e-9: {not diffs}" + (f" ({diffs[:3]})" if diffs else ""))
    for pair in pairs:
        a, b = pair["against"], pair["this"]
        print(f"against {args.against}: {a['wall_s']:.2f} s wall, CPU {a['cpu_s']:.2f} s, {a['files']} files; this: "
              f"{b['wall_s']:.2f} s wall, CPU {b['cpu_s']:.2f} s, {b['files']} files; wall ratio "
              f"{a['wall_s'] / b['wall_s']:.2f}, CPU ratio {a['cpu_s'] / b['cpu_s']:.2f}; same results.json: "
              f"{pair['same_results']} (load {pair['load']:.2f})")  # fmt: skip
    if args.json:
        out = {"load": load0, "floor": floor, "per_kind": {k: {"tasks": n, "cpu_s": c} for k, (n, c) in per.items()},
               "study_cpu_s": total, "writer_cpu_s": writer, "longest_task_s": longest, "run": run,
               "same_results": not diffs, "against": pairs}  # fmt: skip
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
