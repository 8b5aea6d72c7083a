"""Is the truth inside the FIR posterior?  ``python benchmarks/fir_calibration.py [--generators 3,6,13,14]
[--records 200:40,1800:40] [--draws 100] [--json FILE]``.

For IEEE 68-bus splits (the identification table's records: dt 0.05 s, u and d excited, seed 0, the sensor SNR),
the FIR of v − D₀w on w with the default lags (30 s), estimated two ways from the same record:

* the kernel (TC) estimate and its posterior (``kernel_ensemble(..., dc_constraint="auto-null")``, the choice's
  estimate; its stand-in's truncated draws, ``KernelEnsemble.stand_in``);
* the least-squares FIR and its sampling distribution
  (:func:`retrofit_control.envmodels.identification.fir.least_squares_impulse_response`), the same stand-in.

Per frequency band, the largest and the median z-score |Ḡ(jω) − mean| / sd of the true Ḡ's entries (real and
complex parts together) over the draws, on the stand-in's frequency grid.  A calibrated distribution gives z of
at most about 3 over the few hundred entries of a band.  A few minutes on one core.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

#: Frequency bands (rad/s) of the report.
BANDS = ((0.0, 0.02), (0.02, 0.3), (0.3, 3.0), (3.0, 100.0))


def _z(responses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    mu = responses.mean(axis=0)
    sd = np.sqrt(np.mean(np.abs(responses - mu) ** 2, axis=0))
    return np.abs(truth - mu) / np.maximum(sd, np.finfo(float).tiny)


def calibration(generator: int, length: float, snr_db: float, draws: int) -> dict:
    """The z-scores of the true Ḡ under both FIR distributions for one record (module docstring)."""
    from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
    from retrofit_control.workflows import identification_table as it
    from retrofit_control.workflows.posterior_ensemble import kernel_ensemble

    s = it.table_system(it.TableSystem("ieee68", float(generator)))
    G, E = s.subsystem, s.environment
    ex = s.record(float(length), float(snr_db), it.GRID_SEED, it.SNR_REFERENCE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ens = kernel_ensemble(ex.w, ex.v, ex.dt, feedthrough=E.D, subsystem=G, dc_constraint="auto-null", seed=0)
        ls = least_squares_impulse_response(ex.w, ex.v, ex.dt, n_lags=ens.estimate.n_lags, feedthrough=E.D)
    out = {"generator": generator, "length": length, "snr_db": snr_db, "lags": int(ens.estimate.n_lags)}
    for name, src in (("kernel", ens), ("least-squares", replace(ens, estimate=ls))):
        si = src.stand_in(draws, np.random.default_rng(1), tail=False)
        z = _z(si.responses, E.as_lti().freqresp(si.omegas))
        out[name] = {f"{lo:g}-{hi:g} rad/s": {"max": float(z[(si.omegas >= lo) & (si.omegas < hi)].max()),
                                               "median": float(np.median(z[(si.omegas >= lo) & (si.omegas < hi)]))}
                     for lo, hi in BANDS}  # fmt: skip
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--generators", default="3,6,13,14")
    ap.add_argument("--records", default="200:40,1800:40", help="length:SNR pairs, comma-separated")
    ap.add_argument("--draws", type=int, default=100)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    try:
        gens = [int(g) for g in a.generators.split(",")]
        recs = [tuple(float(x) for x in r.split(":")) for r in a.records.split(",")]
    except ValueError:
        ap.error("--generators is a comma-separated list of integers, --records of length:SNR pairs")
    if a.json and Path(a.json).exists() and not Path(a.json).is_file():
        ap.error(f"--json {a.json} exists and is not a regular file")
    rows = []
    for g in gens:
        for length, snr in recs:
            r = calibration(g, length, snr, a.draws)
            rows.append(r)
            for name in ("kernel", "least-squares"):
                cells = ", ".join(f"{b}: {c['max']:.1f} ({c['median']:.1f})" for b, c in r[name].items())
                print(f"generator {g}, {length:g} s, {snr:g} dB, {name:13s} z max (median): {cells}", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
