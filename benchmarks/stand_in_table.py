"""The stand-in's table with its point, against the same computed as two response tables (the plants twice):
``python benchmarks/stand_in_table.py [--generator 9] [--length 1800] [--snr 40] [--repeat 8]``.

On the 68-bus split at ``--generator`` (the identification table's record: dt 0.05 s, seed 0, the SNR of a fixed
sensor), the prediction-based choice at order 8 gives the controllers; the stand-in is the least-squares FIR's 100
truncated draws on the 4000-point grid, with its point.  Timed, alternated ``--repeat`` times in this process (CPU,
BLAS on one thread when the environment says so): :func:`~retrofit_control.analysis.stand_in.stand_in_table`
(each controller's plant on the grid once, for the draws and the point) and the baseline, two
:func:`~retrofit_control.analysis.stand_in.response_table` calls (the plants once for the draws and again for the
point).  The results are checked equal, bit for bit, in every repetition.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generator", type=int, default=9)
    ap.add_argument("--length", type=float, default=1800.0)
    ap.add_argument("--snr", type=float, default=40.0)
    ap.add_argument("--repeat", type=int, default=8)
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error(f"--repeat must be at least 1, got {a.repeat}")
    from retrofit_control.analysis.stand_in import StandIn, response_table, stand_in_table
    from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
    from retrofit_control.workflows.identification_choice import identification_choice
    from retrofit_control.workflows.identification_table import TableSystem, table_system
    from retrofit_control.workflows.posterior_ensemble import KernelEnsemble

    system = table_system(TableSystem("ieee68", float(a.generator), "open"))
    G, E = system.subsystem, system.environment
    ex = system.record(a.length, a.snr, 0, "windowed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out = identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation, orders=(8,),
                                    alpha=system.alpha, seed=0)  # fmt: skip
        est = least_squares_impulse_response(ex.w, ex.v, ex.dt, feedthrough=E.D)
    Ks = list(out["_choice"].controllers.values())
    ens = KernelEnsemble(estimate=est, bases=(), feedthrough=E.D, dc_constraint=None, dc_test={}, tried=[])
    si = ens.stand_in(100, np.random.default_rng(1), tail=False)

    def baseline():
        nc, vals = response_table(G, Ks, si)
        pnc, pvals = response_table(G, Ks, StandIn(si.omegas, si.point))
        k = si.point_index
        return nc, vals, pnc[k], pvals[k]

    base, ours = [], []
    for _ in range(a.repeat):
        t = time.process_time()
        b = baseline()
        base.append(time.process_time() - t)
        t = time.process_time()
        o = stand_in_table(G, Ks, si)
        ours.append(time.process_time() - t)
        if not all(np.array_equal(x, y) for x, y in zip(b, o, strict=True)):
            print("stand_in_table differs from the baseline", file=sys.stderr)
            return 1
    mb, mo = float(np.median(base)), float(np.median(ours))
    print(f"generator {a.generator}, {a.length:g} s, {a.snr:g} dB: {len(Ks)} controllers, {si.n_draws} draws x "
          f"{si.omegas.size} frequencies, median of {a.repeat}")
    print(f"  two response tables (baseline): {1e3 * mb:.0f} ms CPU")
    print(f"  stand_in_table:                 {1e3 * mo:.0f} ms CPU  ({mo / mb:.3f} x baseline; equal results)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
