"""Accuracy of ``method="iv"`` against ``method="era"``: ‖Ḡ − Ḡ_apx‖∞ at order 8 and its trend with the record.

``python benchmarks/bench_instrumental.py [--quick] [--json FILE]``

Cases (identification at order 8 with the known feedthrough D₀; ``inf`` = unstable model; ``refused`` =
the IV's first-stage test refused the instruments as too weak):

* ``grid9``: the IEEE 68-bus system split at the generator of bus 9 (``grid_split("ieee68", 9)``), the
  experiment of ``retrofit grid export --model identified`` (white u and d, Δt = 0.05 s), 200 s and 1800 s,
  40 and 20 dB;
* ``paper``: the paper network at k_c = 4 and 10, Δt = 0.1 s, 40 dB, 100, 300 and 1000 s
  (``generate_data``, open loop);
* ``closed``: the paper network at k_c = 4 with a retrofit controller running (H∞ module controller on the
  balanced truncation of order 8), the operator's excitation added to u and d, measurement noise fed
  back through the controller and a disturbance at the environment's input
  (:func:`~retrofit_control.envmodels.identification.instrumental.generate_closed_loop_data`), 40 dB,
  300, 1000 and 3000 s.

Reference: the balanced truncation of order 8 (``modeling_error_hinf(Ḡ, balanced_truncation(Ḡ, 8).model)``).
For every (case, method) the table says whether the error is non-increasing with the record length.
``--quick``: the shortest and longest record of each case only.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings


def _error(truth, fit) -> float:
    from retrofit_control.envmodels.reduction import modeling_error_hinf

    return float(modeling_error_hinf(truth, fit.model)) if fit.stable else float("inf")


def _identify(ex, env, method):
    from retrofit_control.envmodels.identification import identify_environment
    from retrofit_control.errors import DataError

    kw = {"instruments": ex.excitation} if method == "iv" else {}
    try:
        return identify_environment(ex.w, ex.v, ex.dt, order=8, method=method, feedthrough=env.D, **kw)
    except DataError:
        return None


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="shortest and longest record of each case only")
    p.add_argument("--json", default=None, help="write the results to this file")
    args = p.parse_args(argv)

    import retrofit_control as rc
    from retrofit_control.envmodels.identification import generate_data
    from retrofit_control.envmodels.identification.instrumental import generate_closed_loop_data
    from retrofit_control.envmodels.reduction import balanced_truncation, modeling_error_hinf
    from retrofit_control.errors import IdentificationWarning, UnstableModelWarning
    from retrofit_control.workflows.grid.export import IDENT_DT, grid_split

    warnings.simplefilter("ignore", IdentificationWarning)
    warnings.simplefilter("ignore", UnstableModelWarning)

    def lengths(seq):
        return (seq[0], seq[-1]) if args.quick else seq

    split = grid_split("ieee68", 9)
    cases = []  # (name, network, [(label, length, make_data)])
    for snr in (40.0, 20.0):
        cases.append((f"grid9 {snr:g} dB", split, [
            (T, lambda T=T, snr=snr: generate_data(split, T, IDENT_DT, excite=("u", "d"), snr_db=snr, seed=0))
            for T in lengths((200.0, 1800.0))]))
    for kc in (4.0, 10.0):
        net = rc.paper_network(kc=kc)
        cases.append((f"paper kc={kc:g} 40 dB", net, [
            (T, lambda T=T, net=net: generate_data(net, T, 0.1, snr_db=40.0, seed=1))
            for T in lengths((100.0, 300.0, 1000.0))]))
    net = rc.paper_network(kc=4.0)
    model = balanced_truncation(net.environment, 8).model
    K = rc.retrofit_controller(net.subsystem, rc.design_hinf(net.subsystem, model), model)
    cases.append(("closed kc=4 40 dB", net, [
        (T, lambda T=T: generate_closed_loop_data(net, K, T, 0.1, snr_db=40.0, disturbance=0.3, seed=3))
        for T in lengths((300.0, 1000.0, 3000.0))]))

    rows, trends = [], []
    t0 = time.perf_counter()
    for name, network, runs in cases:
        env = network.environment
        bt = float(modeling_error_hinf(env, balanced_truncation(env, 8).model))
        errs = {"era": [], "iv": []}
        for T, make in runs:
            ex = make()
            for method in ("era", "iv"):
                fit = _identify(ex, env, method)
                err = None if fit is None else _error(env, fit)
                errs[method].append(err)
                rows.append({"case": name, "record_s": T, "method": method, "hinf_error": err,
                             "balanced_truncation_8": bt})
                shown = "refused" if err is None else f"{err:.3g}"
                print(f"{name:20s} {T:7.0f} s  {method:4s} ‖Ḡ − Ḡ_apx‖∞ {shown:>8s}   (bal. trunc. 8: {bt:.3g})",
                      flush=True)
        for method, e in errs.items():
            vals = [float("inf") if x is None else x for x in e]
            monotone = all(b <= a for a, b in zip(vals, vals[1:]))
            trends.append({"case": name, "method": method, "non_increasing": monotone})
            print(f"{name:20s} {method:4s} non-increasing with the record: {monotone}")
    print(f"total {time.perf_counter() - t0:.0f} s")
    if args.json:
        from retrofit_control.files.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps({"rows": rows, "trends": trends, "quick": args.quick}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
