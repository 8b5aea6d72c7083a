"""Grids read by ANDES: the seconds of each step per grid size, against numpy eig at the same size.

    .venv/bin/python benchmarks/andes_grids.py [--quick] [--cases kundur ieee14 ...] [--json FILE] [--no-design]
        [--no-contingency] [--no-outage]

The same as ``retrofit bench --cases andes_grids`` (:mod:`retrofit_control.bench.andes_grids`: Kundur, IEEE 14,
IEEE 39, NPCC 140 and WECC 179 as ANDES ships them; load, split, checks, verdict, export, design, a one-branch
contingency and one task of the N−1 sweep (``outage``), each over ``numpy.linalg.eig`` of the grid's state matrix,
and of the design's retrofit loop, measured in the same run), with a choice of cases; prints the Markdown table of
docs/power-systems.md ("Your own grid") and the load average.  Needs the ``andes`` extra.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from retrofit_control.bench.andes_grids import ANDES_CASES, bench_andes_grids


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", nargs="+", default=None, choices=list(ANDES_CASES))
    p.add_argument("--quick", action="store_true", help="Kundur and IEEE 14 only")
    p.add_argument("--json", default=None)
    p.add_argument("--no-design", action="store_true")
    p.add_argument("--no-contingency", action="store_true")
    p.add_argument("--no-outage", action="store_true", help="do not time a task of the N−1 sweep")
    a = p.parse_args(argv)
    load = os.getloadavg()
    out = bench_andes_grids(quick=a.quick, cases=a.cases, design=not a.no_design, contingency=not a.no_contingency,
                            outage=not a.no_outage)  # fmt: skip
    out["load_average"] = [load, os.getloadavg()]
    if out.get("skipped"):
        print(out["skipped"])
        return 0
    print(out["markdown"])
    print(f"\nload average before {load[0]:.1f}, after {out['load_average'][1][0]:.1f}")
    if a.json:
        Path(a.json).write_text(json.dumps({**out, "command": " ".join(sys.argv)}, indent=1, default=str) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
