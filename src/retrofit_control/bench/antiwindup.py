"""The ``antiwindup`` case of ``retrofit bench``: what the limit, the anti-windup and its certificate cost.

* ``ours_s``: :func:`~retrofit_control.synthesis.antiwindup.saturated_controller` (the saturated form, the
  proven verdicts on A⁺ and on the linear loop, the certificate) for the paper's network (k_c = 4, static
  model, α = 0.2), model recovery; also timed without anti-windup (the regional certificate: a Lyapunov
  equation and its proof) and on a grid generator (IEEE 68-bus generator 9, grounded model of order 8).
  Baseline: the design it certifies, :func:`~retrofit_control.synthesis.hinf.design_hinf` + the retrofit
  controller, in the same run, so ``speedup`` < 1 reads "the certificate costs 1/speedup of a design".
* the saturated simulation (:func:`~retrofit_control.analysis.saturation.simulate_saturated`, exact
  discretization of the loop with the dead-zone held per 5 ms step) against SciPy's RK45 on the same
  nonlinear loop (60 s, an impulse 20× the unit one, limit 0.02), with the largest difference of z.

``verified``: the certificates are "global" (model recovery) and "regional" (none), and the two
simulations agree to 1 % of the peak of z.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from retrofit_control.analysis.saturation import simulate_saturated
from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.antiwindup import saturated_controller
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller


def _median_time(fn, reps: int) -> float:
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def bench_antiwindup(*, reps: int = 9, grid: bool = True) -> dict:
    """Time the certificate against the design, and the saturated simulation against RK45 (module docstring).

    Parameters
    ----------
    reps : int
        Repetitions (median).
    grid : bool
        Also time the certificate at generator 9 of the IEEE 68-bus grid.

    Returns
    -------
    dict
        The benchmark record (``name``, ``ours_s``, ``baseline``, ``baseline_s``, ``speedup``, ``verified``, …).
    """
    with single_blas_thread():
        net = paper_network(kc=4.0)
        G, E = net.subsystem, net.environment
        M = net.static_model()

        def design():
            return retrofit_controller(G, design_hinf(G, M, alpha=0.2), M)

        K = design()
        S = saturated_controller(G, K, limit=0.02)
        cert_mr = S.certificate
        cert_none = saturated_controller(G, K, limit=0.02, anti_windup="none").certificate
        ours = _median_time(lambda: saturated_controller(G, K, limit=0.02), reps)
        ours_none = _median_time(lambda: saturated_controller(G, K, limit=0.02, anti_windup="none"), reps)
        base = _median_time(design, reps)
        t = np.linspace(0.0, 60.0, 601)
        t0 = time.perf_counter()
        a = simulate_saturated(G, E, S, t, x0=20.0 * G.W[:, 0])
        sim_zoh = time.perf_counter() - t0
        t0 = time.perf_counter()
        b = simulate_saturated(G, E, S, t, x0=20.0 * G.W[:, 0], method="RK45", rtol=1e-8, atol=1e-11)
        sim_rk = time.perf_counter() - t0
        diff = float(np.max(np.abs(a.z - b.z)) / np.max(np.abs(b.z)))
        out = {
            "name": "antiwindup",
            "ours_s": ours,
            "baseline": "design_hinf + retrofit_controller of the same design (what the certificate certifies)",
            "baseline_s": base,
            "speedup": base / ours if ours > 0 else None,
            "no_anti_windup_s": ours_none,
            "certificates": {"model_recovery": cert_mr.kind, "none": cert_none.kind},
            "simulation": {"zoh_s": sim_zoh, "rk45_s": sim_rk, "speedup": sim_rk / sim_zoh if sim_zoh > 0 else None,
                           "max_relative_difference_z": diff, "time_saturated_s": a.time_saturated},  # fmt: skip
        }
        verified = cert_mr.kind == "global" and cert_none.kind == "regional" and diff < 1e-2
        if grid:
            from retrofit_control.envmodels.reduction import grounded_reduction
            from retrofit_control.model.power.linearize import split_at_generator
            from retrofit_control.workflows.grid.export import nominal_system

            split = split_at_generator(nominal_system("ieee68"), 8)
            Gg, Eg = split.subsystem, split.environment
            Mg = grounded_reduction(Eg, 8, Gg).model
            Kg = retrofit_controller(Gg, design_hinf(Gg, Mg, alpha=0.05), Mg)
            cg = saturated_controller(Gg, Kg, limit=0.1).certificate
            out["grid_generator_9_s"] = _median_time(lambda: saturated_controller(Gg, Kg, limit=0.1), max(3, reps // 3))
            out["certificates"]["grid_generator_9"] = cg.kind
            verified = verified and cg.kind == "global"
        out["verified"] = bool(verified)
    return out


__all__ = ["bench_antiwindup"]
