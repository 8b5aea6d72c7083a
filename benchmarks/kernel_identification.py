"""The kernel-regularized FIR path (``method="kernel"``) against ERA on the IEEE 68-bus split at generator 9.

``python benchmarks/kernel_identification.py [--quick] [--measure | --horizons] [--json FILE]``

* default (the speed case): an order-8 model from 1 800 s at 20 Hz (dt 0.05 s, 40 dB, seed 0) of the
  68-bus split at the generator of bus 9 (``grid_split("ieee68", 9)``, the data of ``retrofit grid export
  --model identified`` but longer), known feedthrough D₀; ``identify_environment(method="kernel")`` (TC,
  30 s of lags) and ``method="era"`` timed in the same run with BLAS on one thread, median of the
  repetitions; also timed: 50 posterior environments of order 20 (:meth:`KernelEstimate.posterior_environments`),
  and counted: how many of them keep the pre-existing loop G ∘ Ḡᵢ proven stable (admissible draws), with the
  median largest real part of those loops' eigenvalues, and the same for the order-8 kernel model.
* ``--measure`` (the accuracy table): 200 s and 1 800 s, 40 and 20 dB, seeds 0 and 1; ‖Ḡ − Ḡ_apx‖∞
  (``modeling_error_hinf``) of ERA and kernel (TC) at order 8 against balanced truncation of order 8 of the
  true environment; the retrofit ‖T_zd‖∞ with the true Ḡ (``workflows.identification_table.evaluate_design``,
  α = ``GRID_ALPHA``) and without control for the seed-0, 40 dB runs.
* ``--horizons``: the ERA horizon of the realization (100, 200 and 300 block rows of the 600 kernel Markov
  parameters; 300 is the default ``n_lags // 2``) on 200 s, 40 dB, seeds 0 and 1: ‖Ḡ − Ḡ_apx‖∞ and the retrofit
  ‖T_zd‖∞ of the order-8 model.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings

import numpy as np

DT, ORDER, GENERATOR = 0.05, 8, 9


def _data(split, duration, snr_db, seed):
    from retrofit_control.envmodels.identification import generate_data

    return generate_data(split, duration, DT, excite=("u", "d"), snr_db=snr_db, seed=seed)


def _identify(ex, D0, method):
    from retrofit_control.envmodels.identification import identify_environment

    return identify_environment(ex.w, ex.v, DT, order=ORDER, method=method, feedthrough=D0)


def _timed(func, reps):
    out, times = None, []
    for _ in range(reps):
        t = time.perf_counter()
        out = func()
        times.append(time.perf_counter() - t)
    return out, float(np.median(times))


def speed(split, reps: int) -> dict:
    """Seconds of the kernel and the ERA identification on the same 1 800 s record, and of 50 draws."""
    from retrofit_control.analysis.evaluation import evaluate_loop
    from retrofit_control.envmodels.reduction import modeling_error_hinf
    from retrofit_control.model.interconnect import loop_matrices

    E = split.environment
    ex = _data(split, 1800.0, 40.0, 0)
    era, era_s = _timed(lambda: _identify(ex, E.D, "era"), reps)
    ker, ker_s = _timed(lambda: _identify(ex, E.D, "kernel"), reps)
    draws, draw_s = _timed(lambda: ker.posterior.posterior_environments(50, 20, 0), 1)

    G = split.subsystem
    admissible = sum(bool(evaluate_loop(G, env, None).stable) for env in draws)
    draw_max_real = [float(np.max(np.linalg.eigvals(loop_matrices(G, env)).real)) for env in draws]
    return {"case": "ieee68_gen9_1800s", "samples": int(ex.w.shape[0]), "n_lags": ker.posterior.n_lags,
            "kernel_s": ker_s, "era_s": era_s, "ratio_kernel_over_era": ker_s / era_s,
            "posterior_environments_50_order20_s": draw_s, "admissible_draws_of_50": admissible,
            "draws_preexisting_loop_max_real_median": float(np.median(draw_max_real)),
            "kernel_model_preexisting_loop_stable": bool(evaluate_loop(G, ker.model, None).stable),
            "kernel_model_preexisting_loop_max_real": float(np.max(np.linalg.eigvals(loop_matrices(G, ker.model)).real)),
            "kernel_hinf_error": float(modeling_error_hinf(E, ker.model)) if ker.stable else float("inf"),
            "era_hinf_error": float(modeling_error_hinf(E, era.model)) if era.stable else float("inf"),
            "kernel_flags": list(ker.posterior.flags)}


def measure(split, quick: bool) -> dict:
    """The accuracy table (and T_zd of the seed-0, 40 dB runs)."""
    from retrofit_control.analysis.evaluation import evaluate_loop
    from retrofit_control.envmodels.reduction import balanced_truncation, modeling_error_hinf
    from retrofit_control.workflows.grid.export import GRID_ALPHA
    from retrofit_control.workflows.identification_table import evaluate_design

    G, E = split.subsystem, split.environment
    bt = balanced_truncation(E, ORDER).model
    out = {"balanced_truncation_error": float(modeling_error_hinf(E, bt)), "runs": []}
    tzd = {"no_control": float(evaluate_loop(G, E, None).hinf),
           "balanced_truncation": evaluate_design(G, E, bt, GRID_ALPHA)["tzd"]["value"]}
    out["tzd_reference"] = tzd
    durations, snrs, seeds = ((200.0,), (40.0,), (0,)) if quick else ((200.0, 1800.0), (40.0, 20.0), (0, 1))
    for duration in durations:
        for snr in snrs:
            for seed in seeds:
                ex = _data(split, duration, snr, seed)
                row = {"duration_s": duration, "snr_db": snr, "seed": seed}
                for method in ("era", "kernel"):
                    t = time.perf_counter()
                    ident = _identify(ex, E.D, method)
                    row[f"{method}_s"] = time.perf_counter() - t
                    row[f"{method}_error"] = float(modeling_error_hinf(E, ident.model)) if ident.stable else None
                    if snr == 40.0 and seed == 0:
                        row[f"{method}_tzd"] = evaluate_design(G, E, ident.model, GRID_ALPHA)["tzd"]["value"]
                    if method == "kernel":
                        row["kernel_flags"] = list(ident.posterior.flags)
                        row["kernel_lambda"] = ident.hyperparameters["lambda"].tolist()
                out["runs"].append(row)
                print(json.dumps(row), flush=True)
    return out


def horizons(split) -> dict:
    """‖Ḡ − Ḡ_apx‖∞ and retrofit ‖T_zd‖∞ of the order-8 kernel model for three ERA horizons."""
    from retrofit_control.envmodels.identification.continuous import discrete_to_continuous
    from retrofit_control.envmodels.identification.kernel import kernel_markov, kernel_realization
    from retrofit_control.model.systems import Environment
    from retrofit_control.workflows.grid.export import GRID_ALPHA
    from retrofit_control.workflows.identification_table import evaluate_design

    G, E = split.subsystem, split.environment
    rows = []
    for seed in (0, 1):
        ex = _data(split, 200.0, 40.0, seed)
        est = kernel_markov([(ex.w, ex.v - ex.w @ E.D.T)], DT)
        for h in (100, 200, 300):
            (Ad, Bd, Cd, Dd), _, _ = kernel_realization(est, ORDER, ORDER, 1e-2, h)
            A, B, C, _, _ = discrete_to_continuous(Ad, Bd, Cd, Dd, DT)
            model = Environment(A, B, C, E.D)
            cell = evaluate_design(G, E, model, GRID_ALPHA)
            rows.append({"seed": seed, "horizon": h, "error": cell["error"]["value"], "tzd": cell["tzd"]["value"]})
            print(json.dumps(rows[-1]), flush=True)
    return {"rows": rows}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one repetition (speed) or one run (measure)")
    p.add_argument("--measure", action="store_true", help="the accuracy table instead of the speed case")
    p.add_argument("--horizons", action="store_true", help="the ERA horizon of the realization (200 s, 40 dB)")
    p.add_argument("--json", default=None, help="write the results to this file")
    args = p.parse_args(argv)

    import control  # noqa: F401  (imported before timing: the ERA step uses control.eigensys_realization)

    from retrofit_control.errors import IdentificationWarning
    from retrofit_control.linalg.blas import single_blas_thread
    from retrofit_control.workflows.grid.export import grid_split

    warnings.simplefilter("ignore", IdentificationWarning)
    split = grid_split("ieee68", GENERATOR)
    with single_blas_thread():
        if args.horizons:
            result = horizons(split)
        else:
            result = measure(split, args.quick) if args.measure else speed(split, 1 if args.quick else 3)
    print(json.dumps(result, indent=2))
    if args.json:
        from retrofit_control.files.atomic import atomic_write_text

        atomic_write_text(args.json, json.dumps({"result": result, "quick": args.quick, "measure": args.measure},
                                                indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
