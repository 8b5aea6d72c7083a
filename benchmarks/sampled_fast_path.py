"""How many sampled-data verdicts the fast path decides, and how long they take:
``python benchmarks/sampled_fast_path.py [--quick] [--json FILE]``.

The loops of docs/guide/sampled.md: the paper network (``paper_network(kc=4.0)``) and the 68-bus grid split at
generators 9, 13 and 15 (``workflows.grid.export.grid_split``), each with the module controller
``design_hinf(G, balanced_truncation(E, 8).model, alpha=0.05)`` and K = K̂ ∘ XR, discretized by Tustin and ZOH at
the sample times below (the paper network's around its edges, 42.7 ms ZOH and 92.9 ms Tustin; the grid's from
1 ms to 3 s), judged by ``sampled_verdict`` under the true environment.  Per loop: the verdict, whether the fast
(double-precision) path decided it, and the seconds.  Run it on two checkouts (``PYTHONPATH=<checkout>/src``)
to compare them.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from retrofit_control.analysis.sampled import sampled_verdict
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.synthesis.sampled import discretize_controller

PAPER_TS = (0.001, 0.01, 0.02, 0.04, 0.0427, 0.05, 0.09, 0.0928, 0.1, 0.2)
GRID_TS = (0.0003, 0.001, 0.00115, 0.003, 0.01, 0.05, 0.1, 0.3, 1.0, 3.0)
GENERATORS = (9, 13, 15)


def _design(G, E):
    model = balanced_truncation(E, 8).model
    return retrofit_controller(G, design_hinf(G, model, alpha=0.05), model)


def cases(quick: bool):
    net = paper_network(kc=4.0)
    yield "paper", net.subsystem, net.environment, PAPER_TS[::3] if quick else PAPER_TS
    from retrofit_control.workflows.grid.export import grid_split

    for bus in GENERATORS[:1] if quick else GENERATORS:
        sp = grid_split("ieee68", bus)
        yield f"68-bus/{bus}", sp.subsystem, sp.environment, GRID_TS[::3] if quick else GRID_TS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    rows = []
    for name, G, E, times in cases(args.quick):
        K = _design(G, E)
        for method in ("tustin", "zoh"):
            for Ts in times:
                Kd = discretize_controller(K, Ts, method)
                t0 = time.perf_counter()
                v = sampled_verdict(G, E, Kd)
                dt = time.perf_counter() - t0
                fast = v.status != "undecided" and not v.verdict.certified
                rows.append({"loop": name, "method": method, "Ts": Ts, "verdict": v.status, "fast": fast,
                             "certified": bool(v.verdict.certified), "seconds": dt,
                             "spectral_radius": v.spectral_radius})
                print(f"{name:10s} {method:6s} Ts={Ts:<8g} {v.status:9s} {'fast' if fast else 'certified':9s} "
                      f"{dt:8.3f} s  rho={v.spectral_radius:.9g}", flush=True)
    by = {}
    for r in rows:
        b = by.setdefault(r["loop"], {"loops": 0, "fast": 0, "seconds": 0.0})
        b["loops"] += 1
        b["fast"] += int(r["fast"])
        b["seconds"] += r["seconds"]
    for k, b in by.items():
        print(f"{k}: fast path decided {b['fast']} of {b['loops']}, {b['seconds']:.2f} s in all")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "summary": by}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
