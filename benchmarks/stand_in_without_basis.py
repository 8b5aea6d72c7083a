"""The least-squares stand-in alone as a prediction of no control, where the choice has no basis (not a speed
benchmark): ``python benchmarks/stand_in_without_basis.py --table t.json [--rows all] [--json FILE]``.

``--table`` is the JSON of ``benchmarks/identification_table_null_mode.py``.  For each of its rows without a basis
(no basis order accepted, no candidate predicted; ``--rows all``: every 68-bus row), the record is
made again (the table's seeded generator), and its least-squares FIR of the default lags (30 s)
(:func:`~retrofit_control.envmodels.identification.fir.least_squares_impulse_response`) gives 100 draws
(seed + 1, as the choice draws its stand-in), truncated at the last lag (there is no basis to continue them).
Printed per row: the true no-control ‖T_zd‖∞ and the 90 % interval of the draws' grid ‖T_zd‖∞ of the
pre-existing network (:func:`~retrofit_control.analysis.ensemble_table.response_table`), as drawn and with the
grid's null mode imposed on each draw's DC gain (the least change of its feedthrough,
:func:`~retrofit_control.envmodels.identification.steady_state.null_mode_constraint` from the estimate's DC gain),
and whether each covers the truth.  Both are percentile intervals of the draws: the first is the table's own
interval of such a row (:func:`~retrofit_control.workflows.posterior_ensemble.no_control_prediction`) before the
basic bootstrap interval was added to it; what docs/guide/identification.md says of the stand-in without a basis.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

DRAWS, LEVEL = 100, 0.9


def _interval(values: np.ndarray) -> tuple[float, float]:
    a = (1.0 - LEVEL) / 2.0
    lo, hi = np.quantile(values, [a, 1.0 - a])
    return float(lo), float(hi)


def row_intervals(row: dict) -> dict:
    """The truth and both intervals of one table row (see the module docstring)."""
    from retrofit_control.analysis.stand_in import StandIn, frequency_grid, response_table
    from retrofit_control.envmodels.identification.fir import least_squares_impulse_response
    from retrofit_control.envmodels.identification.steady_state import null_mode_constraint
    from retrofit_control.errors import IdentificationError, ResourceLimitError
    from retrofit_control.workflows.identification_table import TableSystem, table_system
    from retrofit_control.workflows.posterior_ensemble import KernelEnsemble, no_control_prediction

    system = table_system(TableSystem(row["network"], row["where"], row["loop"]))
    ex = system.record(row["length"], row["snr_db"], row["seed"], row["snr_reference"])
    G, E = system.subsystem, system.environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:  # one FIR for both columns (default lags, 30 s)
            est = least_squares_impulse_response(ex.w, ex.v, ex.dt, feedthrough=E.D)
        except (IdentificationError, ResourceLimitError) as exc:
            return {"error": f"no least-squares FIR ({exc})"}
    p = no_control_prediction(ex.w, ex.v, ex.dt, G, feedthrough=E.D, n_draws=DRAWS, level=LEVEL, seed=row["seed"],
                              estimate=est)  # fmt: skip
    out = {"true": row["no_control"]["value"], "drawn": p.stand_in_percentile_interval}  # as the null-mode column
    con = null_mode_constraint(G, est.markov.sum(axis=0))
    if con is not None:  # the same draws (seed + 1), each DC gain moved onto the null mode
        ens = KernelEnsemble(estimate=est, bases=(), feedthrough=E.D, dc_constraint=None, dc_test={}, tried=[])
        H = est.sample_markov(DRAWS, np.random.default_rng(row["seed"] + 1))
        om = frequency_grid(ex.dt)
        resp = ens.fir_responses(H, om)
        g, w0 = np.asarray(con.gwv, dtype=float), np.asarray(con.w0, dtype=float).ravel()
        for i in range(DRAWS):
            r = w0 - g @ (H[i].sum(axis=0) @ w0)
            resp[i] += np.outer(np.linalg.pinv(g) @ r, w0) / float(w0 @ w0)
        cnc, _ = response_table(G, [None], StandIn(omegas=om, responses=resp, description="null mode"))
        out["null_mode"] = _interval(cnc)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--table", required=True, help="JSON of benchmarks/identification_table_null_mode.py")
    ap.add_argument("--rows", choices=("unpredicted", "all"), default="unpredicted")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    table = json.loads(Path(a.table).read_text())
    if a.json is not None and Path(a.json).exists() and not Path(a.json).is_file():
        ap.error(f"--json {a.json} exists and is not a regular file")
    def selected(r: dict) -> bool:
        if "chosen" not in r:
            return False
        # the table's rows without a basis: "no controller: <the choice's NoBasisError>"
        return r["network"] == "ieee68" if a.rows == "all" else str(r["chosen"].get("reason")).startswith("no controller:")

    rows = [r for r in table["rows"] if selected(r)]
    print("| row | true ‖T_zd‖∞ | drawn | covered | null mode on each draw | covered |\n|---|---|---|---|---|---|")
    done = []
    for r in rows:
        res = row_intervals(r)
        res["row"] = f"{r['network']} {r['where']:g} {r['loop']}, {r['length']:g} s, {r['snr_db']:g} dB"
        done.append(res)
        if "error" in res:
            print(f"| {res['row']} | — | {res['error'][:80]} | — | — | — |", flush=True)
            continue
        t, (lo, hi) = res["true"], res["drawn"]
        nm = res.get("null_mode")
        nm_cell = "—" if nm is None else f"[{nm[0]:.3g}, {nm[1]:.3g}] | {'yes' if nm[0] <= t <= nm[1] else 'no'}"
        print(f"| {res['row']} | {t:.4g} | [{lo:.3g}, {hi:.3g}] | {'yes' if lo <= t <= hi else 'no'} | {nm_cell} |",
              flush=True)
    ok = [d for d in done if "error" not in d]
    print(f"\ncovered as drawn: {sum(d['drawn'][0] <= d['true'] <= d['drawn'][1] for d in ok)} of {len(ok)}; "
          f"with the null mode: {sum(d['null_mode'][0] <= d['true'] <= d['null_mode'][1] for d in ok if 'null_mode' in d)}"
          f" of {sum('null_mode' in d for d in ok)}; {len(done) - len(ok)} rows without a least-squares FIR")
    if a.json is not None:
        Path(a.json).write_text(json.dumps(done, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
