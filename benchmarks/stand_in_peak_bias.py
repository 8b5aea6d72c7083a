"""Why the intervals miss just above the truth: the peak of a noisy frequency response is biased upward (not a
speed benchmark). ``python benchmarks/stand_in_peak_bias.py [--generator 9] [--length 1800] [--snr 20]
[--clean-snr 80]``.

On the 68-bus split at ``--generator`` (the identification table's record: dt 0.05 s, u and d excited, seed 0,
the SNR of a fixed sensor), the prediction-based choice with its defaults; then, with the chosen controller
fixed, the grid ‖T_zd‖∞ (:func:`~retrofit_control.analysis.ensemble_table.response_table`) of

* the true environment's frequency response on the same grid (checks the grid against the true norm);
* the least-squares FIR's point estimate and its 100 draws (the choice's stand-in, truncated), from the record at
  ``--snr`` and from the same record at ``--clean-snr`` (the same excitation and seed, less noise).

When the FIR's point estimate is close to the truth at ``--clean-snr`` and far above it at ``--snr``, the
excess is the noise raising the response's peak (the FIR coefficients themselves are calibrated:
``benchmarks/fir_calibration.py``), not a bias of the sampled-data FIR.  What docs/guide/identification.md says
of the intervals whose lower end lies above the truth, and the stand-in's basic bootstrap interval that corrects
for it (printed beside the percentile interval).
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generator", type=int, default=9)
    ap.add_argument("--length", type=float, default=1800.0)
    ap.add_argument("--snr", type=float, default=20.0)
    ap.add_argument("--clean-snr", type=float, default=80.0)
    a = ap.parse_args(argv)
    from retrofit_control.analysis.evaluation import evaluate_loop
    from retrofit_control.analysis.stand_in import StandIn, frequency_grid, response_table, stand_in_table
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
    choice = out["_choice"]
    K = choice.controllers.get(choice.chosen)
    p = choice.predictions[choice.chosen]
    true = evaluate_loop(G, E, K).hinf
    print(f"generator {a.generator}, {a.length:g} s, {a.snr:g} dB: chosen {choice.chosen}, true ‖T_zd‖∞ {true:.5g}")
    pct, basic = p.stand_in_percentile_interval, p.stand_in_basic_interval
    print(f"  predicted {p.interval[0]:.5g} … {p.interval[1]:.5g} (ensemble {p.ensemble_interval[0]:.5g} … "
          f"{p.ensemble_interval[1]:.5g}; stand-in percentile {pct[0]:.5g} … {pct[1]:.5g}, basic "
          f"{basic[0]:.5g} … {basic[1]:.5g}): {'covered' if p.low <= true <= p.high else 'not covered'}")
    om = frequency_grid(ex.dt)
    truth = np.array([E.D + E.C @ np.linalg.solve(1j * w * np.eye(E.n_states) - E.A, E.B) for w in om])
    _, vals = response_table(G, [K], StandIn(omegas=om, responses=truth[None], description="truth"))
    print(f"  the true environment on the grid: {vals[0, 0]:.5g}")
    for snr in (a.snr, a.clean_snr):
        rec = system.record(a.length, snr, 0, "windowed")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est = least_squares_impulse_response(rec.w, rec.v, rec.dt, feedthrough=E.D)
        ens = KernelEnsemble(estimate=est, bases=(), feedthrough=E.D, dc_constraint=None, dc_test={}, tried=[])
        _, dv, _, pv = stand_in_table(G, [K], ens.stand_in(100, np.random.default_rng(1), tail=False))  # pv per draw
        q = np.quantile(dv[:, 0], [0.05, 0.5, 0.95])
        print(f"  least-squares FIR at {snr:g} dB: point estimate {pv[0, 0]:.5g} ({pv[0, 0] / true - 1:+.1%}); draws "
              f"5/50/95 % {q[0]:.5g} / {q[1]:.5g} / {q[2]:.5g} ({q[0] / true - 1:+.1%} … {q[2] / true - 1:+.1%})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
