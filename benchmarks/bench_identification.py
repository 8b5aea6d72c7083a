"""Benchmark the two identification paths: ARX-Markov + ERA against our own PO-MOESP.

``python benchmarks/bench_identification.py [--quick] [--json FILE]``

Cases (each method, same data, BLAS pinned to one thread, median of the repetitions):

* ``random6``: a random stable 6-state, 3 × 3 system with feedthrough, white ZOH-held input, 40 dB
  measurement noise on w and v, 2 000 samples; accuracy = max relative transfer-function error over
  60 frequencies.
* ``network``: the paper's network at k_c = 4, 300 s of closed-loop data (white noise on u and d, 40 dB),
  order 8, known feedthrough; accuracy = ‖Ḡ − Ḡ_apx‖∞ (inf if the model is unstable) and the held-out
  fit on 100 s of fresh data.

MOESP is written with NumPy (no package dependency).  The numbers justify keeping both: MOESP is
exact and fast on open-loop data; on the closed-loop, smooth angle records of the network the
regularized ARX path is the usable one (see the printed table).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np


def _random_env(seed=0, n=6, m=3, q=3):
    from retrofit_control.model.systems import Environment

    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.3) * np.eye(n)
    return Environment(A, rng.standard_normal((n, m)), rng.standard_normal((q, n)), rng.standard_normal((q, m)))


def _time(func, reps):
    out, times = None, []
    for _ in range(reps):
        t = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t)
    return out, float(np.median(times))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one repetition")
    p.add_argument("--json", default=None, help="write the results to this file")
    args = p.parse_args(argv)
    reps = 1 if args.quick else 3

    import control  # noqa: F401  (imported before timing: the ERA path uses control.eigensys_realization)

    from retrofit_control.envmodels.identification import (
        continuous_to_discrete,
        generate_data,
        identify_environment,
        validate_model,
    )
    from retrofit_control.envmodels.reduction import modeling_error_hinf
    from retrofit_control.errors import IdentificationWarning
    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.model.oscillators import paper_network

    warnings.simplefilter("ignore", IdentificationWarning)
    results = []
    with single_blas_thread():
        env = _random_env()
        rng = np.random.default_rng(1)
        w0 = rng.standard_normal((2000, 3))
        Ad, Bd, C, Dd = continuous_to_discrete(env, 0.1, "zoh")
        x, v0 = np.zeros(env.n_states), np.empty((2000, 3))
        for k in range(2000):
            v0[k] = C @ x + Dd @ w0[k]
            x = Ad @ x + Bd @ w0[k]
        w = w0 + rng.standard_normal(w0.shape) * w0.std(0) * 1e-2
        v = v0 + rng.standard_normal(v0.shape) * v0.std(0) * 1e-2
        om = np.logspace(-2, 1.5, 60)
        G = env.as_lti().freqresp(om)
        for method in ("era", "n4sid"):
            ident, secs = _time(lambda m=method: identify_environment(w, v, 0.1, order=6, method=m, hold="zoh"), reps)
            err = float(np.max(np.abs(G - ident.model.as_lti().freqresp(om))) / np.max(np.abs(G)))
            results.append({"case": "random6", "method": method, "seconds": secs, "tf_rel_error": err,
                            "stable": ident.stable})

        net = paper_network(4.0)
        ex = generate_data(net, 300.0, 0.1, seed=1, snr_db=40.0)
        va = generate_data(net, 100.0, 0.1, seed=2)
        for method in ("era", "n4sid"):
            ident, secs = _time(lambda m=method: identify_environment(ex.w, ex.v, 0.1, order=8, method=m,
                                                                      feedthrough=net.environment.D), reps)
            err = float(modeling_error_hinf(net.environment, ident.model)) if ident.stable else float("inf")
            fit = float(validate_model(ident.model, va.w, va.v, 0.1)["fit_mean"])
            results.append({"case": "network", "method": method, "seconds": secs, "hinf_error": err,
                            "heldout_fit": fit, "stable": ident.stable})

    print(f"{'case':10s} {'method':7s} {'time [s]':>9s} {'accuracy':>28s} {'stable':>7s}")
    for r in results:
        acc = (f"TF rel. error {r['tf_rel_error']:.2e}" if "tf_rel_error" in r
               else f"‖Δ‖∞ {r['hinf_error']:.3g}, fit {r['heldout_fit']:.2f}")
        print(f"{r['case']:10s} {r['method']:7s} {r['seconds']:9.3f} {acc:>28s} {str(r['stable']):>7s}")
    if args.json:
        from retrofit_control.files.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps({"results": results, "quick": args.quick}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
