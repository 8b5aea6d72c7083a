"""Frequency response at many frequencies: ``LTI.freqresp`` (SLICOT TB05AD called directly,
:func:`~retrofit_control.linalg.slicot.tb05ad_freqresp`) against python-control's TB05AD path and a dense solve per
frequency, measured in the same run.

    .venv/bin/python benchmarks/freqresp_hessenberg.py [--sizes 12,40,112,300] [--frequencies 400] [--runs 5]
        [--json FILE]

Each size: a random stable realization (4 inputs, 3 outputs; seed fixed), the response at ``--frequencies``
log-spaced frequencies, median of ``--runs`` interleaved repetitions of each method, BLAS on one thread.  Prints
per size the three times, ours over TB05AD and over the dense solves, and the largest difference to TB05AD
relative to the largest response (the unit tests require ≤ 1e-12, tests/linalg/test_lti.py).  Calling TB05AD
directly spares the python-control import (with matplotlib and scipy.signal: about 1 s of a worker's start-up);
measured here, it must not be slower than python-control's path.  (A Hessenberg reduction with a banded LAPACK
solve per ω, tried instead, was 3–13× slower than TB05AD: ``gbsv`` with n − 1 superdiagonals is a dense LU.)
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def _system(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n)) / np.sqrt(n)
    A -= (np.max(np.linalg.eigvals(A).real) + 0.05) * np.eye(n)
    return A, rng.standard_normal((n, 4)), rng.standard_normal((3, n)), rng.standard_normal((3, 4))


def _median(fn, runs: int) -> float:
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def _methods(control, LTI, A, B, C, D, omega):
    """The three ways to the response, as functions of nothing."""
    sys, lti, eye = control.ss(A, B, C, D), LTI(A, B, C, D), np.eye(A.shape[0])

    def ours():
        return lti.freqresp(omega)

    def tb05():
        return np.moveaxis(np.asarray(sys(1j * omega, squeeze=False)), -1, 0)

    def dense():
        return np.stack([C @ np.linalg.solve(1j * w * eye - A, B) + D for w in omega])

    return ours, tb05, dense


def main(argv=None) -> int:
    import control

    from retrofit_control.linalg.lti import LTI

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--sizes", default="12,40,112,300")
    p.add_argument("--frequencies", type=int, default=400)
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    omega = np.logspace(-2, 2, a.frequencies)
    rows = []
    print("| states | ours, ms | TB05AD (python-control), ms | dense solves, ms | ours / TB05AD | ours / dense | "
          "max diff / max response |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for n in (int(x) for x in a.sizes.split(",")):
        A, B, C, D = _system(n)
        ours, tb05, dense = _methods(control, LTI, A, B, C, D, omega)
        diff = float(np.max(np.abs(ours() - tb05())) / np.max(np.abs(tb05())))
        t = {"ours": [], "tb05ad": [], "dense": []}
        for _ in range(a.runs):  # interleaved: the machine's load falls on all three alike
            for name, fn in (("ours", ours), ("tb05ad", tb05), ("dense", dense)):
                t[name].append(_median(fn, 1))
        med = {k: float(np.median(v)) for k, v in t.items()}
        row = {"states": n, "frequencies": a.frequencies, "seconds": med, "ours_over_tb05ad": med["ours"] / med["tb05ad"],
               "ours_over_dense": med["ours"] / med["dense"], "max_relative_difference": diff}  # fmt: skip
        rows.append(row)
        print(f"| {n} | {1e3 * med['ours']:.2f} | {1e3 * med['tb05ad']:.2f} | {1e3 * med['dense']:.2f} | "
              f"{row['ours_over_tb05ad']:.2f} | {row['ours_over_dense']:.3f} | {diff:.1e} |")  # fmt: skip
    print(f"load average: {os.getloadavg()}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "load_average": os.getloadavg()}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
