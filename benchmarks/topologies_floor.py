"""The topology study's first pass against its floor, measured in one run: ``python benchmarks/topologies_floor.py
[--graphs N] [--rate-graphs N] [--json FILE]``.

:func:`retrofit_control.bench.topologies.bench_topologies`: per seeded subsystem graph (seed 11), in turn and in
one process (BLAS on one thread, CPU time):

* **ours**: ``workflows.topologies.first_pass`` (grid and geometric-0, k_c = 1, 4, 10);
* **before**: the same verdict computed as before (J_α, the design's stabilization proof and diagnostics, the
  simple loop's ‖T_zd‖∞, the pre-existing network's own eigendecomposition and verdict) —
  ``bench.topologies.first_pass_reference``;
* **floor**: the unit costs the verdict cannot avoid, replayed on the same inputs: every SLICOT SB10FD call of
  the design's γ iteration and the eigendecomposition (``numpy.linalg.eig`` and the inverse of the eigenvectors, as
  a modal form holds them) of every state matrix the verdict path decomposes (each closed loop of the iteration,
  the six simple loops).

Prints CPU ms per graph, the ratios to the floor, the floor's unit costs, whether ours and before agree on every
graph (``design_gamma``, ``stable``, ``max_real``, claim 3), the full-claims run, the pass rate of claim 3 on
another seeded sample, and the whole enumeration projected on 2 cores (perfect parallelism).  A few minutes on
2 shared cores: run it with ``nice``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv=None) -> int:
    """Run the measurement and print it.

    Parameters
    ----------
    argv : list of str, optional
        The command line (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0.
    """
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--graphs", type=int, default=40, help="graphs timed against the floor (default 40)")
    p.add_argument("--rate-graphs", type=int, default=200, help="graphs of the pass-rate sample (default 200)")
    p.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    args = p.parse_args(argv)
    from retrofit_control.bench.topologies import bench_topologies

    t0 = time.perf_counter()
    r = bench_topologies(args.graphs, rate_graphs=args.rate_graphs)
    wall = time.perf_counter() - t0
    print(f"load (1 min) {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {r['graphs']} graphs, "
          f"families {', '.join(r['environments'])}; CPU per graph:")  # fmt: skip
    print(f"  first pass (ours)         {r['ours_ms']:8.1f} ms   {r['ratio']:.2f} x floor")
    print(f"  first pass (before)       {r['before_ms']:8.1f} ms   {r['before_ratio']:.2f} x floor")
    print(f"  floor                     {r['floor_ms']:8.1f} ms   = SB10FD {r['sb10fd_ms']:.1f} ms "
          f"({r['sb10fd_calls']:.1f} calls x {r['sb10fd_unit_ms']:.2f} ms) + eig {r['eig_ms']:.1f} ms "
          f"({r['eig_calls']:.1f} matrices x {r['eig_unit_ms']:.2f} ms, eig + inv)")  # fmt: skip
    print(f"  same verdicts, design_gamma and max_real as before on every graph: {r['verified']}")
    print(f"  full claims, one graph and family: {r['full_claims_s']:.2f} s; pass rate of claim 3 "
          f"{r['pass_rate']:.1%} ({r['rate_graphs']} graphs)")  # fmt: skip
    print(f"  projected whole enumeration on 2 cores: {r['projected_study_s'] / 60:.1f} min "
          f"(target {r['target_s'] / 60:.0f} min: {'met' if r['within_target'] else 'NOT met'}; {r['projection']})")
    print(f"  ({wall:.0f} s wall)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(r, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
