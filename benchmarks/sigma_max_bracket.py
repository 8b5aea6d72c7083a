"""σ̄ of a stack of frequency responses: the Kato–Temple bracket of ``linalg.modal_norm._sigma_max`` against
``eigvalsh`` of the Gram matrices and numpy's SVD, measured in the same run (not a unit test).

    .venv/bin/python benchmarks/sigma_max_bracket.py [--stack 2000] [--shape 21x12] [--runs 7] [--json FILE]

A stack of ``--stack`` complex p × m matrices (the modal H∞ norm evaluates its loops' responses so: the γ
iteration's retrofit loops are 21 × 12), with singular values spread as in those loops (σ₂/σ₁ about 0.4); the
median of ``--runs`` interleaved repetitions of each method, BLAS on one thread.  Prints the times, the bracket's
speed-up over ``eigvalsh``, and the bracket's largest relative excess over the SVD's σ̄ (an upper bound within
``POWER_RTOL`` = 2⁻⁴⁵; tests/linalg/test_modal_norm_power.py checks both on random stacks).
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def _stack(n: int, p: int, m: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    k = min(p, m)
    U, _ = np.linalg.qr(rng.standard_normal((n, p, k)) + 1j * rng.standard_normal((n, p, k)))
    V, _ = np.linalg.qr(rng.standard_normal((n, m, k)) + 1j * rng.standard_normal((n, m, k)))
    s = rng.uniform(0.1, 10.0, (n, 1)) * 0.4 ** np.arange(k)
    return (U * s[:, None, :]) @ np.conj(np.swapaxes(V, 1, 2))


def main(argv=None) -> int:
    from retrofit_control.linalg import modal_norm

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stack", type=int, default=2000)
    ap.add_argument("--shape", default="21x12")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    p, m = (int(x) for x in a.shape.split("x"))
    G = _stack(a.stack, p, m)
    exact = np.linalg.svd(G, compute_uv=False)[:, 0]
    saved = modal_norm.POWER_MIN
    times = {"eigvalsh": [], "bracket": []}
    try:
        for _ in range(a.runs):
            for name, pmin in (("eigvalsh", a.stack + 1), ("bracket", saved)):
                modal_norm.POWER_MIN = pmin
                t0 = time.perf_counter()
                got = modal_norm._sigma_max(G)
                times[name].append(time.perf_counter() - t0)
                if name == "bracket":
                    excess = float(np.max(got / exact - 1.0))
    finally:
        modal_norm.POWER_MIN = saved
    med = {k: float(np.median(v)) for k, v in times.items()}
    out = {"stack": a.stack, "shape": [p, m], "seconds": med, "speedup": med["eigvalsh"] / med["bracket"],
           "largest_relative_excess_over_svd": excess, "power_rtol": modal_norm.POWER_RTOL,
           "load_average": os.getloadavg()}  # fmt: skip
    print(f"{a.stack} matrices {p}×{m}: eigvalsh {1e3 * med['eigvalsh']:.1f} ms, bracket {1e3 * med['bracket']:.1f} ms "
          f"({out['speedup']:.2f}× faster); bracket over the SVD's σ̄ by at most {excess:.1e} (bound "
          f"{modal_norm.POWER_RTOL:.1e}); load {os.getloadavg()[0]:.1f}")  # fmt: skip
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
