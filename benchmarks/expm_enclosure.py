"""Cost of the proven exponential enclosure against scipy's expm: ``python benchmarks/expm_enclosure.py [--repeat R]``.

For n = 50, 112, 142 plant states: ``linalg.expm_enclosure.zoh_exponential(A, Ts, B_u)`` (``e^{A Ts} − I``,
``Ψ B_u`` and their proven entrywise bounds) against, in the same process and in turn, the two baselines
``scipy.linalg.expm`` of the 2n × 2n augmented matrix ``[[A, I], [0, 0]] Ts`` (what the sampled-data loop used
before) and of the n × n matrix ``A Ts`` alone; BLAS pinned to one thread; medians of ``R`` repetitions.  The
matrices: the 112-state 68-bus plant G ∘ Ḡ at generator 13 (``grid_split("ieee68", 13)``) with its B_u, and
random stable matrices of 50 and 142 states with that plant's 1-norm (NumPy seed 0) and one input; sample
times 0.01 s and 1 s.  Also printed: the largest bound, the squarings and the Taylor degree.

``--accuracy`` adds the bound against the true error (Arb's ``arb_mat.exp`` at 128 bits,
``linalg.flint.exponential_bounds``): the looseness ``max E / max(true error, u max|exact|)`` over 300 random
matrices of the tests (``tests/linalg/test_expm_enclosure.py::random_matrix``, n ≤ 12, ‖At‖₁ in 1e-3…1e2, five
kinds; NumPy seed 1), and on the 68-bus plant at generator 13 for Ts = 1 ms … 3 s.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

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
    from retrofit_control.workflows.grid.export import grid_split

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


def _looseness(X, E, lo, hi) -> tuple[bool, float]:
    mid = 0.5 * (lo + hi)
    ok = bool(np.all(X - lo <= E + np.spacing(np.abs(lo))) and np.all(hi - X <= E + np.spacing(np.abs(hi))))
    err = float(np.max(np.abs(X - mid)))
    return ok, float(np.max(E)) / max(err, 2.0**-53 * float(np.max(np.abs(mid))))


def _zoh_check(A, t):
    from retrofit_control.linalg.flint import exponential_bounds

    n = A.shape[0]
    z = zoh_exponential(A, t)
    lo, hi = exponential_bounds(np.block([[A, np.eye(n)], [np.zeros((n, 2 * n))]]), t, minus_identity=True)
    okP, lP = _looseness(z.increment, z.increment_error, lo[:n, :n], hi[:n, :n])
    okG, lG = _looseness(z.integral, z.integral_error, lo[:n, n:], hi[:n, n:])
    err = float(np.max(np.abs(z.increment - 0.5 * (lo[:n, :n] + hi[:n, :n]))))
    return okP and okG, max(lP, lG), err, float(np.max(z.increment_error))


def accuracy(A68) -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "linalg"))
    from test_expm_enclosure import KINDS, random_matrix

    rng = np.random.default_rng(1)
    by: dict[str, list[float]] = {k: [] for k in KINDS}
    contained = True
    for k in range(300):
        kind = KINDS[k % len(KINDS)]
        A, t = random_matrix(k, kind, int(rng.integers(1, 13)), 10.0 ** rng.uniform(-3, 2))
        ok, loose, _, _ = _zoh_check(A, t)
        contained &= ok
        by[kind].append(loose)
    print(f"300 random matrices: every Arb enclosure inside the bounds: {contained}")
    for kind, v in by.items():
        print(f"  {kind:12s} looseness median {np.median(v):7.1f}, 90 % {np.quantile(v, 0.9):8.1f}, max {max(v):9.1f}")
    print("68-bus plant, generator 13 (112 states): Ts, true error of e^{A Ts} − I, its bound, ratio")
    for Ts in (0.001, 0.01, 0.1, 0.3, 1.0, 3.0):
        ok, loose, err, bound = _zoh_check(A68, Ts)
        print(f"  Ts = {Ts:5g} s: true {err:.1e}, bound {bound:.1e}, looseness {loose:.1e} (contained: {ok})", flush=True)


@blas_pinned
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--accuracy", action="store_true", help="also the bound against Arb's exponential")
    args = ap.parse_args(argv)
    cases = plants()
    print(f"{'matrix':28s} {'n':>4s} {'Ts':>5s} {'enclosure':>10s} {'expm 2n':>9s} {'expm n':>8s} "
          f"{'ratio 2n':>8s} {'ratio n':>8s}  max bound  s  m")
    for name, A, B in cases:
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
    if args.accuracy:
        accuracy(cases[1][1])
    return 0


if __name__ == "__main__":
    sys.exit(main())
