"""Benchmark the ensemble prediction of :mod:`retrofit_control.analysis.prediction` against the direct path.

``python benchmarks/bench_prediction.py [--draws N] [--json FILE]``

The IEEE 68-bus split at generator 9 (7 states in G, 105 in Ḡ, retrofit loops of about 140 states), three
candidate models (static D₀, balanced truncation of order 4 and 8, H∞ at α = 0.05) and an ensemble of
``N`` environments (Ḡ with its input matrix perturbed by 0.3 %, so the draws differ; the non-admissible
ones are counted and skipped by both paths).  Both paths give the same numbers (checked):

* **direct**: per candidate, per draw, :func:`~retrofit_control.analysis.evaluation.evaluate_retrofit` and
  :func:`~retrofit_control.analysis.evaluation.no_control_hinf` (candidates in the outer loop, as a user
  would write it);
* **prediction**: :func:`~retrofit_control.analysis.prediction.choose_model`'s table — draws in the outer
  loop (the pre-existing network's modal form and verdict computed once per draw and shared by the
  no-control loop and every candidate's cascade), G and each controller balanced once, no γ̂⁺/γ̌⁺.

BLAS pinned to one thread; the ratio direct / prediction is measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=40)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    from retrofit_control.analysis.ensemble_table import draw_table as _draw_table
    from retrofit_control.analysis.evaluation import evaluate_loop, evaluate_retrofit
    from retrofit_control.envmodels.reduction import balanced_truncation
    from retrofit_control.linalg.blas import blas_pinned
    from retrofit_control.linalg.modal import clear_cache as clear_modal_cache
    from retrofit_control.linalg.verdicts import clear_cache
    from retrofit_control.model.systems import Environment
    from retrofit_control.synthesis.hinf import design_hinf
    from retrofit_control.synthesis.retrofit import retrofit_controller
    from retrofit_control.workflows.grid.export import GRID_ALPHA, grid_split

    split = grid_split("ieee68", 9)
    G, E = split.subsystem, split.environment
    models = [Environment.static(E.D), balanced_truncation(E, 4).model, balanced_truncation(E, 8).model]
    Ks = [retrofit_controller(G, design_hinf(G, M, alpha=GRID_ALPHA), M) for M in models]
    rng = np.random.default_rng(0)
    ens = [Environment(E.A, E.B * (1 + 3e-3 * rng.standard_normal(E.B.shape)), E.C, E.D) for _ in range(args.draws)]

    @blas_pinned
    def direct():
        out = np.full((len(ens), len(Ks)), np.nan)
        nc = np.full(len(ens), np.nan)
        for j, K in enumerate(Ks):
            for i, Ei in enumerate(ens):
                pre = evaluate_loop(G, Ei, None)
                if not pre.stable:
                    continue
                nc[i] = pre.hinf
                out[i, j] = evaluate_retrofit(G, Ei, K).hinf
        return nc, out

    def fresh():
        clear_cache()
        clear_modal_cache()

    fresh()
    t = time.perf_counter()
    nc_d, v_d = direct()
    t_direct = time.perf_counter() - t
    fresh()
    t = time.perf_counter()
    _, _, nc_p, v_p, _ = _draw_table(G, Ks, ens)
    t_pred = time.perf_counter() - t
    ok = np.isfinite(nc_d)
    same = bool(np.array_equal(ok, np.isfinite(nc_p)) and np.allclose(v_d[ok], v_p[ok], rtol=1e-8)
                and np.allclose(nc_d[ok], nc_p[ok], rtol=1e-8))  # fmt: skip
    res = {"draws": args.draws, "admissible": int(ok.sum()), "candidates": len(Ks), "direct_s": t_direct,
           "prediction_s": t_pred, "speedup": t_direct / t_pred, "same_numbers": same,
           "per_draw_and_candidate_ms": 1e3 * t_pred / (args.draws * len(Ks))}  # fmt: skip
    print(json.dumps(res, indent=1))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=1)
    return res


if __name__ == "__main__":
    main()
