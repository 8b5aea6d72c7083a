"""The BT goal's rows: the chosen model against every model the record gives, with and without the DC constraint
(not a speed benchmark): ``python benchmarks/choice_unconstrained_candidates.py [--rows 9,200,40 9,1800,20 ...]``.

Per 68-bus row (generator, record length s, SNR dB; the identification table's record: seed 0, the SNR of a fixed
sensor), the prediction-based choice with its defaults at order 8, once more with every candidate also offered
*without* the DC constraint the choice imposes (``"<label> raw"``: the same methods on the same record,
``dc_constraint=None``).  Printed per candidate: the true retrofit ‖T_zd‖∞ over no control and over balanced
truncation of order 8, and the rule's predicted upper ratio.  Whether the goal "within 10 % of BT 8" was within
reach of the candidates, and whether the constraint cost it: what docs/guide/identification.md says of generator 9
at 200 s.  About 1 minute per row on 2 cores.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

ROWS = ("9,200,40", "9,200,20", "9,1800,40", "9,1800,20")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", nargs="+", default=list(ROWS), help="generator,length,snr (default the four of generator 9)")
    a = ap.parse_args(argv)
    try:
        rows = [tuple(float(x) for x in r.split(",")) for r in a.rows]
        if any(len(r) != 3 for r in rows):
            raise ValueError
    except ValueError:
        ap.error(f"--rows takes generator,length,snr triples such as 9,200,40; got {' '.join(a.rows)}")
    import retrofit_control.workflows.identification_choice as ic
    from retrofit_control.analysis.evaluation import evaluate_loop
    from retrofit_control.errors import IdentificationError
    from retrofit_control.workflows.identification_table import TableSystem, table_system

    constrained = ic._candidates

    def with_raw(w, v, dt, D0, instruments, orders, est, dcc):
        cands, notes = constrained(w, v, dt, D0, instruments, orders, est, dcc)
        if dcc is not None:
            raw, _ = constrained(w, v, dt, D0, instruments, orders, est, None)
            cands += [(f"{label} raw", E) for label, E in raw]
        return cands, notes

    ic._candidates = with_raw
    print("| row | DC constraint | chosen | candidate: true / no control, true / BT 8, predicted upper ratio |")
    print("|---|---|---|---|")
    for gen, length, snr in rows:
        system = table_system(TableSystem("ieee68", gen, "open"))
        G, E = system.subsystem, system.environment
        ex = system.record(length, snr, 0, "windowed")
        nc = evaluate_loop(G, E, None).hinf
        bt = system.reference["balanced_truncation"]["tzd"]["value"]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                out = ic.identification_choice(ex.w, ex.v, ex.dt, G, feedthrough=E.D, instruments=ex.excitation,
                                               orders=(8,), alpha=system.alpha, seed=0)  # fmt: skip
            except IdentificationError as exc:
                print(f"| generator {gen:g}, {length:g} s, {snr:g} dB | — | none | no basis ({exc}) |")
                continue
        choice, parts = out["_choice"], []
        for r in choice.rows:
            if r["label"] not in choice.predictions or r["candidate"] == "none":
                continue
            K = choice.controllers.get(r["label"])
            t = evaluate_loop(G, E, K).hinf
            parts.append(f"{r['label']}: {t / nc:.3f}, {t / bt:.3f}, {r['ratio']['high']:.3f}")
        dcc = out["posterior"]["dc_constraint"] or "none"
        print(f"| generator {gen:g}, {length:g} s, {snr:g} dB (none: {nc / bt:.3f} × BT) | {dcc} | {choice.chosen} | "
              + "; ".join(parts) + " |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
