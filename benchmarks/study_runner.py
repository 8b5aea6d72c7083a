"""The study runner on a Dask cluster against local processes, the task cache's resume, and a projection.

    .venv/bin/python benchmarks/study_runner.py [--reps 2] [--json FILE]
    .venv/bin/python benchmarks/study_runner.py --compare A/results.json B/results.json

1. **Dispatch overhead per task**: 200 empty tasks on 2 local processes (joblib, warm) and on a running
   Dask ``LocalCluster`` of 2 single-threaded worker processes (warm); time per task.
2. **The sweep** (``retrofit reproduce --quick``'s tasks, ``run_experiments(SweepConfig.quick())``), in turn
   on ``jobs=2`` and on the cluster, ``--reps`` times each: median wall times, their ratio, the Dask
   overhead per task ``(T_dask - T_local) / tasks``, and the results compared to 1e-9
   (:func:`json_differences`, the wall times left out).
3. **Resume**: the sweep with a task cache, interrupted after half of its tasks (the progress callback raises
   ``KeyboardInterrupt``, as Ctrl-C would), then run again: how many tasks were computed the second time, and
   the results compared to 1e-9 with the run without a cache.
4. **Projection of the whole topology enumeration** on N workers, from the per-task cost of its stages
   (a first-pass chunk of 40 graphs and a full-claims run, measured here serially) and the Dask overhead:
   ``T(N) = T_s + sum_k ceil(n_k / N) * (c_k + o)`` (Amdahl with whole rounds of tasks per stage), with
   ``n_k`` the tasks of the measured enumeration (docs/guide/topologies.md: 26,704 graphs in 668 chunks,
   614 full runs, 53 robustness runs) and ``T_s`` its serial remainder (54 s there).

The machine is shared: the ratios are measured in the same run, alternating the backends.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

#: The measured whole enumeration (docs/guide/topologies.md, `retrofit topologies --out topo --jobs 2`).
ENUMERATION = {"graphs": 26704, "chunk": 40, "environment_tasks": 2, "full_runs": 614, "robust_runs": 53,
               "serial_s": 3499.0 - (2410.0 + 1008.0 + 27.0), "wall_s": 3499.0}  # fmt: skip


SKIP = ("timing", "seconds")  # wall times: they differ from run to run (and every key ending in _seconds)


def json_differences(a, b, *, tol: float = 1e-9, skip: tuple[str, ...] = SKIP, path: str = "") -> list[str]:
    """Where two JSON trees differ: numbers by more than ``tol`` × max(1, abs), anything else exactly.

    Parameters
    ----------
    a, b : object
        Parsed JSON (dicts, lists, numbers, strings, booleans, None).
    tol : float
        Relative tolerance on numbers (absolute below 1).
    skip : tuple of str
        Keys left out at every level (wall times: ``timing``, ``seconds``; keys ending in ``_seconds`` too).
    path : str
        Where ``a`` and ``b`` sit (for the messages).

    Returns
    -------
    list of str
        One line per difference (empty: the trees agree).
    """
    num = (int, float)
    if isinstance(a, bool) or isinstance(b, bool) or not (isinstance(a, num) and isinstance(b, num)):
        if type(a) is not type(b) and not (isinstance(a, num) and isinstance(b, num)):
            return [f"{path or '/'}: {type(a).__name__} vs {type(b).__name__}"]
    if isinstance(a, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k in skip or str(k).endswith("_seconds"):
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'the second' if k not in a else 'the first'}")
            else:
                out += json_differences(a[k], b[k], tol=tol, skip=skip, path=f"{path}/{k}")
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            return [f"{path}: {len(a)} vs {len(b)} items"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in json_differences(x, y, tol=tol, skip=skip,
                                                                                    path=f"{path}/{i}")]  # fmt: skip
    if isinstance(a, num) and not isinstance(a, bool):
        if math.isnan(a) and math.isnan(b):
            return []
        if a == b or abs(a - b) <= tol * max(1.0, abs(a), abs(b)):
            return []
        return [f"{path}: {a!r} vs {b!r}"]
    return [] if a == b else [f"{path}: {a!r} vs {b!r}"]


def _noop(task):
    return task


def _per_task(run, n: int = 200) -> float:
    run(list(range(8)))  # warm: workers started, modules imported
    t0 = time.perf_counter()
    run(list(range(n)))
    return (time.perf_counter() - t0) / n


def _sweep(**kw):
    from retrofit_control.reporting.report import results_json
    from retrofit_control.workflows.reproduce import run_experiments
    from retrofit_control.workflows.reproduce.config import SweepConfig

    t0 = time.perf_counter()
    res = run_experiments(SweepConfig.quick(), **kw)
    return time.perf_counter() - t0, json.loads(results_json(res)), res["timing"]


def measure(reps: int) -> dict:
    import warnings

    from distributed import LocalCluster

    from retrofit_control.workflows.parallel import StudyRunner, run_tasks
    from retrofit_control.workflows.topologies import compute_topology_task

    warnings.simplefilter("ignore")
    out: dict = {"machine": {"cpus": os.cpu_count(), "load_1min": os.getloadavg()[0]}}
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    out["cluster_start_s"] = time.perf_counter() - t0
    address = cluster.scheduler_address
    try:
        # 1. dispatch overhead per task, both warm
        with StudyRunner(jobs=2) as r:
            local = _per_task(lambda t: r.map(_noop, t))
        with StudyRunner(scheduler=address) as r:
            dask = _per_task(lambda t: r.map(_noop, t))
        out["dispatch_per_task_s"] = {"local_jobs2": local, "dask_2_workers": dask}
        # 2. the sweep, alternating the backends (the Dask workers warmed by step 1, joblib's reused executor too)
        times: dict[str, list[float]] = {"local": [], "dask": []}
        ref = timing = None
        diffs = []
        for _ in range(reps):
            for name in ("local", "dask"):
                with StudyRunner(jobs=2, scheduler=address if name == "dask" else None) as r:
                    dt, js, tm = _sweep(runner=r)
                times[name].append(dt)
                if ref is None:
                    ref, timing = js, tm
                else:
                    diffs += json_differences(ref, js)
                if name == "dask":
                    out["dask_timing_jobs"] = tm["jobs"]
        n_tasks = timing["computed_tasks"]
        t_local, t_dask = statistics.median(times["local"]), statistics.median(times["dask"])
        out["sweep"] = {"tasks": n_tasks, "local_jobs2_s": times["local"], "dask_2_workers_s": times["dask"],
                        "ratio_dask_over_local": t_dask / t_local,
                        "overhead_per_task_s": (t_dask - t_local) / n_tasks,
                        "results_differences_1e-9": diffs[:10], "identical_to_1e-9": not diffs}  # fmt: skip
        # 3. resume: interrupted after half of the tasks, then run again with the same cache
        with tempfile.TemporaryDirectory() as tmp:
            cache = Path(tmp) / "cache"
            done = [0]

            def stop_half(k: int) -> None:
                done[0] += k
                if done[0] >= n_tasks // 2:
                    raise KeyboardInterrupt

            try:
                with StudyRunner(jobs=2, cache=cache, progress=stop_half) as r:
                    _sweep(runner=r)
            except KeyboardInterrupt:
                pass
            stored = len(list(cache.glob("??/*.pkl")))
            with StudyRunner(jobs=2, cache=cache) as r:
                _, js, tm = _sweep(runner=r)
            d = json_differences(ref, js)
            out["resume"] = {"tasks": n_tasks, "stored_before_interruption": stored, "cached_tasks": tm["cached_tasks"],
                             "computed_tasks": tm["computed_tasks"], "identical_to_1e-9": not d,
                             "differences": d[:10]}  # fmt: skip
    finally:
        cluster.close()
    # 4. the topology enumeration's per-task costs, measured serially here, and the projection
    from retrofit_control.model.topologies import random_subsystem_sample
    from retrofit_control.workflows.topologies import ENVIRONMENTS, TopologiesConfig

    cfg = TopologiesConfig()
    graphs = random_subsystem_sample(cfg.chunk, 7)
    t0 = time.perf_counter()
    run_tasks(compute_topology_task, [{"kind": "first_pass", "graphs": graphs, "environments": list(ENVIRONMENTS),
                                       "eps": cfg.eps}])  # fmt: skip
    c1 = time.perf_counter() - t0
    env = run_tasks(compute_topology_task, [{"kind": "environment", "environment": ENVIRONMENTS[0]}])[0]
    t0 = time.perf_counter()
    run_tasks(compute_topology_task, [{"kind": "full", "edges": graphs[0], "environment": ENVIRONMENTS[0],
                                       "eps": cfg.eps, "modeling_error": env["modeling_error"]}])  # fmt: skip
    c2 = time.perf_counter() - t0
    d = out["dispatch_per_task_s"]
    o = max(0.0, d["dask_2_workers"] - d["local_jobs2"])  # Dask's extra cost per task, from the empty tasks
    out["projection_measured_here"] = project(c1, c2, o)
    e = ENUMERATION  # the per-task costs of the measured enumeration itself (2 workers)
    out["projection_from_enumeration"] = project(2 * 2410.0 / math.ceil(e["graphs"] / e["chunk"]),
                                                 2 * 1008.0 / e["full_runs"], o, c_robust=2 * 27.0 / e["robust_runs"])
    return out


def project(c_first: float, c_full: float, overhead: float, *, c_robust: float | None = None) -> dict:
    """``T(N) = T_s + sum_k ceil(n_k / N) (c_k + o)`` for N = 2, 16, 64, 256 (module docstring, step 4).

    Parameters
    ----------
    c_first, c_full : float
        Seconds of one first-pass chunk (40 graphs, 2 families) and of one full-claims run, on one worker.
    overhead : float
        The Dask overhead per task (s).
    c_robust : float, optional
        Seconds of one robustness run (default ``c_full``).

    Returns
    -------
    dict
        The inputs, the stages and ``T(N)`` in seconds per N.
    """
    e = ENUMERATION
    n_first = math.ceil(e["graphs"] / e["chunk"]) + e["environment_tasks"]
    stages = [(n_first, c_first), (e["full_runs"], c_full), (e["robust_runs"], c_full if c_robust is None else c_robust)]
    rows = {}
    for n in (2, 16, 64, 256):
        rows[n] = e["serial_s"] + sum(math.ceil(k / n) * (c + overhead) for k, c in stages)
    return {"c_first_pass_chunk_s": c_first, "c_full_run_s": c_full, "c_robust_run_s": stages[2][1], "overhead_s": overhead,
            "serial_s": e["serial_s"], "tasks": [k for k, _ in stages], "T_s": rows,
            "measured_enumeration_2_workers_s": e["wall_s"]}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    """Run the measurements (or ``--compare`` two results.json files) and print them as JSON.

    Parameters
    ----------
    argv : list of str, optional
        The command line.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--reps", type=int, default=2)
    p.add_argument("--json", metavar="FILE")
    p.add_argument("--compare", nargs=2, metavar=("A", "B"), help="compare two results.json to 1e-9 and exit")
    args = p.parse_args(argv)
    if args.compare:
        a, b = (json.loads(Path(f).read_text()) for f in args.compare)
        d = json_differences(a, b)
        print("\n".join(d) if d else f"identical to 1e-9 (wall times left out): {args.compare[0]} and {args.compare[1]}")
        return 1 if d else 0
    out = measure(args.reps)
    text = json.dumps(out, indent=1)
    print(text)
    if args.json:
        Path(args.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
