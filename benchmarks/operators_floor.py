"""The several-operators study (``retrofit operators``) per task against its floor, before and after, in one run.

    .venv/bin/python benchmarks/operators_floor.py [--baseline REV] [--after REV] [--tasks 0,2,...] [--json FILE]
    .venv/bin/python benchmarks/operators_floor.py --modal-responses

``--modal-responses``: why the identities stay on dense solves.  On the quick study's α = 0.01 point
(N = 3, k_c = 4, bt8) the claim-C residuals (max over every subset S of retrofit controllers and every block
(j, i) of the relative change of T_{z_j d_i} against {i} ∩ S) from dense solves and from the loops' modal forms
(``C V diag(1/(jω − λ)) V⁻¹ B + D``, the forms the verdicts computed), with the largest eigenvalue condition
number of those forms.

For every task of the quick study (the exact-model case, the identification check and the four points of
``OperatorsConfig.quick_config()``), in turn with the current tree and with the package at ``--baseline``
(default ``d6f5985``, the last commit before the study was put on the study shape; extracted with
``git archive`` into a temporary folder; ``--after REV`` takes the "after" tree from a commit too, so that
work in progress in the working tree does not enter the comparison), one subprocess runs the task serially and
reports:

* ``cpu_s`` — CPU seconds of the task (``time.process_time``, imports excluded, BLAS pinned to one thread);
* ``eig_total`` / ``eig_distinct`` — eigendecompositions (``numpy.linalg.eig``/``eigvals``,
  ``scipy.linalg.eig``/``eigvals`` of matrices larger than 1 × 1) made, and how many distinct matrices
  (by content) they were of; ``eig_synthesis_*`` the part made inside the operators' designs
  (``design_operators`` / ``design_operator``: reductions, H∞ syntheses);
* ``synthesis_cpu_s`` — CPU seconds inside the designs;
* ``maxrss_mb`` — the subprocess's peak resident memory (MB; the modal cache of the task included);
* the task's result, compared between the two trees to 1e-9 (``json_differences`` of
  ``benchmarks/study_runner.py``; the claim residuals at the rounding level included).

The floor of a task is ``synthesis_cpu_s + Σ c(n)`` over the distinct matrices decomposed outside the
designs, with ``c(n)`` the unit cost of one eigendecomposition of an n × n matrix, measured in the same
run (median of 5 ``numpy.linalg.eig`` of a random n × n matrix per size seen, plus its ``V⁻¹``, as
:func:`retrofit_control.linalg.modal.modal_form` does).  ``ratio = cpu_s / floor``.  The two trees alternate
task by task (the machine is shared); the subprocesses are started with ``nice``.
"""

from __future__ import annotations

import argparse
import collections
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASELINE = "d6f5985"


# ------------------------------------------------------------------------------------ worker
def _worker(index: int, out: str) -> None:
    """Run task ``index`` of the quick study in this process (the tree on ``sys.path``) and write the report."""
    import numpy as np
    import scipy.linalg as sla

    state = {"synthesis": 0}
    keys: collections.Counter = collections.Counter()
    synth_keys: collections.Counter = collections.Counter()

    def wrap(mod, name):
        orig = getattr(mod, name)

        def counted(a, *args, **kw):
            A = np.ascontiguousarray(np.asarray(a))
            if A.ndim == 2 and A.shape[0] > 1:
                k = (A.shape[0], hashlib.blake2b(A.tobytes(), digest_size=16).hexdigest())
                (synth_keys if state["synthesis"] else keys)[k] += 1
            return orig(a, *args, **kw)

        setattr(mod, name, counted)

    for m, n in ((np.linalg, "eig"), (np.linalg, "eigvals"), (sla, "eig"), (sla, "eigvals")):
        wrap(m, n)
    synth = {"cpu": 0.0}

    def timed(f):
        def g(*a, **kw):
            state["synthesis"] += 1
            t = time.process_time()
            try:
                return f(*a, **kw)
            finally:
                state["synthesis"] -= 1
                if not state["synthesis"]:
                    synth["cpu"] += time.process_time() - t

        return g

    try:  # the package (this tree)
        from retrofit_control.workflows import operators as pkg
        from retrofit_control.workflows.operators import design, experiments, point
        from retrofit_control.workflows.operators.tasks import study_tasks

        tasks = study_tasks(pkg.OperatorsConfig.quick_config())
        run = pkg.run_task
        for mod in (point, experiments, design):
            for name in ("design_operators", "design_operator"):
                if hasattr(mod, name):
                    setattr(mod, name, timed(getattr(mod, name)))
    except ImportError:  # the modules before the package
        from retrofit_control.workflows import operators as old
        from retrofit_control.workflows import operators_study as study

        cfg = study.OperatorsConfig.quick_config()
        n, kc, a = cfg.exact
        tasks = [("exact", {"n_operators": n, "kc": kc, "alpha": a, "rows": cfg.rows, "cols": cfg.cols}),
                 ("identification", {**cfg.identification, "rows": cfg.rows, "cols": cfg.cols})]
        tasks += [("point", t) for t in cfg.tasks()]
        run = study._dispatch
        for mod in (old, study):
            for name in ("design_operators", "design_operator"):
                if hasattr(mod, name):
                    setattr(mod, name, timed(getattr(mod, name)))
    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.workflows.results import to_jsonable

    with single_blas_thread():
        t0 = time.process_time()
        result = run(tasks[index])
        cpu = time.process_time() - t0
    sizes = collections.Counter(k[0] for k in keys)
    import resource

    report = {"task": list(tasks[index]), "cpu_s": cpu, "synthesis_cpu_s": synth["cpu"],
              "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
              "eig_total": sum(keys.values()) + sum(synth_keys.values()), "eig_distinct": len(set(keys) | set(synth_keys)),
              "eig_outside_total": sum(keys.values()), "eig_outside_distinct": len(keys),
              "eig_synthesis_total": sum(synth_keys.values()), "eig_synthesis_distinct": len(synth_keys),
              "distinct_sizes": {str(n): c for n, c in sorted(sizes.items())},
              "result": to_jsonable(result)}
    Path(out).write_text(json.dumps(report, allow_nan=True), encoding="utf-8")


def _modal_responses() -> None:
    """Claim C's residuals of the α = 0.01 quick point from dense solves and from modal forms."""
    import numpy as np

    from retrofit_control.analysis.modal_cache import modal_cache, run_modal_form
    from retrofit_control.analysis.multi_loops import evaluate_subsets
    from retrofit_control.analysis.responses import frequency_response, response_change
    from retrofit_control.model.multi_oscillators import operators_network
    from retrofit_control.workflows.operators import OMEGA, design_operators

    net = operators_network(4.0, 3, rows=6, cols=7)
    designs = design_operators(net, "bt8", alpha=0.01)
    zs, ds = net.slices("z"), net.slices("d")
    with modal_cache():
        combos = evaluate_subsets(net, {k: d.retrofit for k, d in enumerate(designs)}, blocks=False, norm=False)
        forms = {c.members: run_modal_form(c.loop.A) for c in combos}
    dense = {c.members: frequency_response(c.loop, OMEGA) for c in combos}
    modal = {}
    for c in combos:
        mf, L = forms[c.members], c.loop
        r = 1.0 / (1j * OMEGA[:, None] - mf.lam[None, :])
        modal[c.members] = np.einsum("pn,fn,nm->fpm", L.C @ mf.V, r, mf.W @ L.B) + L.D[None]

    def residual(resp):
        worst = 0.0
        for c in combos:
            for i in range(net.n_operators):
                ref = (i,) if i in c.members else ()
                for j in range(net.n_operators):
                    worst = max(worst, response_change(resp[c.members][:, zs[j], ds[i]], resp[ref][:, zs[j], ds[i]]))
        return worst

    print(f"claim C residual, dense solves: {residual(dense):.2g}; from the modal forms: {residual(modal):.2g}; "
          f"largest eigenvalue condition number {max(f.condition for f in forms.values()):.3g}")


# ------------------------------------------------------------------------------------ parent
def _unit_costs(sizes: set[int], reps: int = 5) -> dict[int, float]:
    """CPU seconds of one eigendecomposition and inverse of a random n × n matrix, median of ``reps``."""
    import numpy as np

    from retrofit_control.linalg.blas import single_blas_thread

    rng = np.random.default_rng(0)
    out = {}
    with single_blas_thread():
        for n in sorted(sizes):
            A = rng.standard_normal((n, n))
            ts = []
            for _ in range(reps):
                t = time.process_time()
                _, V = np.linalg.eig(A)
                np.linalg.inv(V)
                ts.append(time.process_time() - t)
            out[n] = statistics.median(ts)
    return out


def _run(tree: Path, index: int) -> dict:
    with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as f:
        out = f.name
    env = {**os.environ, "PYTHONPATH": str(tree), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    subprocess.run(["nice", sys.executable, __file__, "--worker", str(index), out], check=True, env=env, cwd=tree.parent)
    try:
        return json.loads(Path(out).read_text(encoding="utf-8"))
    finally:
        os.unlink(out)


def main(argv: list[str] | None = None) -> int:
    """Run the comparison (or, with ``--worker``, one task).

    Parameters
    ----------
    argv : list of str, optional
        The command line.

    Returns
    -------
    int
        0.
    """
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--baseline", default=BASELINE, help=f"git revision of the 'before' tree (default {BASELINE})")
    p.add_argument("--after", help="git revision of the 'after' tree (default: this working tree)")
    p.add_argument("--tasks", default="", help="task indices, e.g. 0,2 (default: all six)")
    p.add_argument("--json", help="also write the measurements here")
    p.add_argument("--modal-responses", action="store_true",
                   help="claim C's residuals from dense solves and from modal forms (the alpha = 0.01 quick point)")
    p.add_argument("--worker", nargs=2, metavar=("INDEX", "OUT"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.modal_responses:
        from retrofit_control.linalg.blas import single_blas_thread

        with single_blas_thread():  # as the study's tasks run
            _modal_responses()
        return 0
    if args.worker:
        _worker(int(args.worker[0]), args.worker[1])
        return 0
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from study_runner import json_differences

    indices = [int(x) for x in args.tasks.split(",") if x] or list(range(6))
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"after": ROOT / "src"}
        for label, rev in (("before", args.baseline), ("after", args.after)):
            if rev is None:
                continue
            (Path(tmp) / label).mkdir()
            archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src/retrofit_control"],
                                     check=True, capture_output=True).stdout
            subprocess.run(["tar", "-x", "-C", str(Path(tmp) / label)], input=archive, check=True)
            trees[label] = Path(tmp) / label / "src"
        rows = []
        for k in indices:
            pair = {}
            for label in (("before", "after") if k % 2 == 0 else ("after", "before")):
                pair[label] = _run(trees[label], k)
            rows.append(pair)
    sizes = {int(n) for r in rows for v in r.values() for n in v["distinct_sizes"]}
    unit = _unit_costs(sizes)
    table = []
    for r in rows:
        line = {"task": r["after"]["task"][0] + " " + json.dumps(r["after"]["task"][1], sort_keys=True)[:70]}
        for label in ("before", "after"):
            v = r[label]
            eig_floor = sum(unit[int(n)] * c for n, c in v["distinct_sizes"].items())
            floor = v["synthesis_cpu_s"] + eig_floor
            line[label] = {key: v.get(key) for key in ("cpu_s", "synthesis_cpu_s", "eig_total", "eig_distinct",
                                                       "eig_outside_total", "eig_outside_distinct",
                                                       "eig_synthesis_total", "eig_synthesis_distinct", "maxrss_mb")}
            line[label].update(eig_floor_s=eig_floor, floor_s=floor, ratio=v["cpu_s"] / floor if floor else None)
        line["differences"] = json_differences(r["before"]["result"], r["after"]["result"])[:5]
        table.append(line)
    print("unit cost of one eigendecomposition (+ V⁻¹), CPU ms: "
          + ", ".join(f"n = {n}: {1e3 * c:.1f}" for n, c in sorted(unit.items())))
    print(f"{'task':<44}{'':>8}{'CPU s':>8}{'synth s':>9}{'eig':>6}{'dist':>6}{'floor s':>9}{'ratio':>7}{'RSS MB':>8}")
    for line in table:
        for label in ("before", "after"):
            v = line[label]
            print(f"{line['task'][:43]:<44}{label:>8}{v['cpu_s']:>8.2f}{v['synthesis_cpu_s']:>9.2f}{v['eig_total']:>6}"
                  f"{v['eig_distinct']:>6}{v['floor_s']:>9.2f}{v['ratio']:>7.2f}{v['maxrss_mb']:>8.0f}")
        print(f"{'':<44}{'same':>8} {'yes (1e-9)' if not line['differences'] else line['differences']}")
    tot = {label: {k: sum(line[label][k] for line in table) for k in ("cpu_s", "floor_s", "eig_total", "eig_distinct")}
           for label in ("before", "after")}
    for label, t in tot.items():
        print(f"{'all':<44}{label:>8}{t['cpu_s']:>8.2f}{'':>9}{t['eig_total']:>6}{t['eig_distinct']:>6}"
              f"{t['floor_s']:>9.2f}{t['cpu_s'] / t['floor_s']:>7.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps({"baseline": args.baseline, "after": args.after or "working tree",
                                               "unit_cost_s": unit, "tasks": table,
                                               "totals": tot}, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
