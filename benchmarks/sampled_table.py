"""The table "Measured: the largest stable sample time" of docs/guide/sampled.md, and the unstable windows under it:
``python benchmarks/sampled_table.py [--quick] [--environments N] [--cases paper,9,13,15] [--json FILE]``.

``retrofit_control.workflows.sampled_study.sample_time_table``: the paper network (k_c = 4) and the 68-bus grid
at generators 9, 13, 15; K = K̂ ∘ XR with K̂ = ``design_hinf(G, balanced_truncation(E, 8).model, alpha=0.05)``;
Tustin, ZOH, FOH (and prewarped Tustin, true environment only: 1 rad/s on the paper network, 1 Hz on the grid);
the true environment scanned at 8 points per octave (10 bisections), N random admissible environments
(``random_environments(G, N, seed=0, reference=E)``) at 1 point per octave with 6 bisections.  Then, for the
grid cases, the verdict on a 4-points-per-octave grid from 0.1 ms to 2 s under the true environment (Tustin and
ZOH), merged into intervals, and K's fastest pole.  Prints the Markdown table and the wall time.  Slow (tens of
minutes on 2 shared cores): run it with ``nice`` in the background.  ``--quick``: the paper network and
generator 9, 1 point per octave with 3 bisections, 2 environments, no windows.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from retrofit_control.workflows.sampled_study import (
    STUDY_CASES,
    STUDY_METHODS,
    format_sample_time_table,
    format_windows,
    sample_time_table,
    stability_windows,
    study_case,
    study_controller,
)


def _cases(text: str | None, quick: bool) -> list:
    if text is None:
        return ["paper", 9] if quick else list(STUDY_CASES)
    return [c if c == "paper" else int(c) for c in text.split(",") if c]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarse scans, 2 environments, no windows")
    ap.add_argument("--environments", type=int, default=100, help="random admissible environments per case")
    ap.add_argument("--cases", default=None, help="comma-separated: paper and/or generator buses (default all)")
    ap.add_argument("--random-cases", default=None, help="cases scanned over the random environments (default all)")
    ap.add_argument("--no-windows", action="store_true", help="skip the windows scan of the grid cases")
    ap.add_argument("--json", default=None, help="also write the rows here")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    cases = _cases(args.cases, args.quick)
    random_cases = None if args.random_cases is None else _cases(args.random_cases, args.quick)
    methods = list(STUDY_METHODS) + ([] if args.quick else ["prewarp"])
    rows = sample_time_table(cases, methods=methods, environments=args.environments, random_cases=random_cases,
                             quick=args.quick, progress=lambda s: print(s, file=sys.stderr, flush=True))
    windows = []
    if not (args.quick or args.no_windows):
        for c in cases:
            if c == "paper":
                continue
            case = study_case(c)
            K = study_controller(case.subsystem, case.environment)
            for method in ("tustin", "zoh"):
                w = stability_windows(case.subsystem, case.environment, K, method)
                windows.append({"case": case.label, "method": method, "windows": w})
                print(f"windows {case.label} {method}: {format_windows(w)}", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    print(format_sample_time_table(rows))
    print()
    seen = set()
    for r in rows:
        if r["case"] not in seen:
            seen.add(r["case"])
            print(f"{r['case']}: K has {r['controller_states']} states, fastest pole {r['fastest_pole']:.4g} rad/s")
    for w in windows:
        print(f"{w['case']}, {w['method']}, true environment, 0.1 ms to 2 s at 4 points per octave: "
              f"{format_windows(w['windows'])}")
    scans = f"true environment {rows[0]['scan'][0]} points per octave, {rows[0]['scan'][1]} bisections" if rows else ""
    rs = f"; random: {rows[0]['random_scan'][0]} per octave, {rows[0]['random_scan'][1]} bisections" if rows else ""
    print(f"\n{scans}{rs}; "
          f"wall time {wall:.0f} s ({wall / 60:.1f} min)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": rows, "windows": windows, "wall_s": wall, "argv": sys.argv[1:]}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
