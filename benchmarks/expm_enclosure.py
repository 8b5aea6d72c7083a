"""Cost of the proven exponential enclosure against scipy's expm: ``python benchmarks/expm_enclosure.py [--repeat R]``.

For n = 50, 112, 142 plant states: ``linalg.expm_enclosure.zoh_exponential(A, Ts, B_u)`` (``e^{A Ts} − I``,
``Ψ B_u`` and their proven entrywise bounds) against, in the same process and in turn, the two baselines
``scipy.linalg.expm`` of the 2n × 2n augmented matrix ``[[A, I], [0, 0]] Ts`` (what the sampled-data loop used
before) and of the n × n matrix ``A Ts`` alone; BLAS pinned to one thread; medians of ``R`` repetitions.  The
matrices: the 112-state 68-bus plant G ∘ Ḡ at generator 13 (``grid_split("ieee68", 13)``) with its B_u, and
random stable matrices of 50 and 142 states with that plant's 1-norm (NumPy seed 0) and one input; sample
times 0.01 s and 1 s.  Also printed: the largest bound, the squarings and the Taylor degree.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

import numpy as np
import scipy.linalg

from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.expm_enclosure import zoh_exponential


def _median_time(f, repeat: int) -> float:
    f()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def plants():
    from retrofit_control.analysis.sampled import _plant_parts
    from retrofit_control.workflows.grid_export import grid_split

    sp = grid_split("ieee68", 13)
    A68, B68, _, _ = _plant_parts(sp.subsystem.balanced(), sp.environment.balanced())
    norm = float(np.abs(A68).sum(axis=0).max())
    rng = np.random.default_rng(0)
    out = []
    for n in (50, 112, 142):
        if n == 112:
            out.append(("68-bus plant, generator 13", A68, B68))
            continue
        A = rng.standard_normal((n, n))
        A -= (np.max(np.linalg.eigvals(A).real) + 0.5) * np.eye(n)
        out.append((f"random stable, n = {n}", A * norm / float(np.abs(A).sum(axis=0).max()),
                    rng.standard_normal((n, 1))))
    return out


@blas_pinned
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args(argv)
    print(f"{'matrix':28s} {'n':>4s} {'Ts':>5s} {'enclosure':>10s} {'expm 2n':>9s} {'expm n':>8s} "
          f"{'ratio 2n':>8s} {'ratio n':>8s}  max bound  s  m")
    for name, A, B in plants():
        n = A.shape[0]
        aug = np.zeros((2 * n, 2 * n))
        for Ts in (0.01, 1.0):
            aug[:n, :n], aug[:n, n:] = A * Ts, np.eye(n) * Ts
            t_enc = _median_time(lambda: zoh_exponential(A, Ts, B), args.repeat)  # noqa: B023
            t_aug = _median_time(lambda: scipy.linalg.expm(aug), args.repeat)  # noqa: B023
            t_n = _median_time(lambda: scipy.linalg.expm(A * Ts), args.repeat)  # noqa: B023
            z = zoh_exponential(A, Ts, B)
            print(f"{name:28s} {n:4d} {Ts:5g} {t_enc * 1e3:8.2f}ms {t_aug * 1e3:7.2f}ms {t_n * 1e3:6.2f}ms "
                  f"{t_enc / t_aug:8.2f} {t_enc / t_n:8.2f}  {float(np.max(z.increment_error)):.1e} "
                  f"{z.squarings:2d} {z.degree:2d}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
