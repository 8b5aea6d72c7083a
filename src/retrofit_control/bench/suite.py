"""The benchmark suite of ``retrofit bench``: our pipeline against what a python-control user writes.

Each case is a function returning a dict with at least ``name``, ``ours_s`` (median seconds), ``baseline``
(what was run instead), ``baseline_s`` (median seconds), ``speedup`` (``baseline_s / ours_s``) and
``verified`` (our result was checked: a γ against its closed-loop norm, a norm against the baseline's, a
sparse response against the dense one).  Ours and the baseline run in the same process, in turn, for
several repetitions; both with BLAS on one thread (the baseline is also timed once with the default thread
count, reported as ``baseline_default_threads_s``).

Cases
-----
``hinf_synthesis``
    :func:`~retrofit_control.synthesis.hinf.design_hinf` for G⁺ of the paper's network (k_c = 10, the
    8-dim balanced truncation, α = 0.2: 20 states) against ``control.hinfsyn`` on the same regularized
    plant.  ``hinfsyn``'s γ is SLICOT's estimate, not verified (its closed-loop norm is reported).
``hinf_norm_closed_loop``
    ‖T_zd‖∞ of the retrofit loop at k_c = 10 with that design (112 states; the common-angle mode is hidden
    from z): :meth:`~retrofit_control.analysis.cascade.Cascade.hinf_norm` (the cascade's modal form from the
    upstream block's and the pre-existing block's, the latter cached per environment, then the certified
    branch-and-bound of :mod:`~retrofit_control.linalg.modal`) against ``control.norm(sys, "inf")`` on the already
    projected 111-state system.  Also timed: the same with the cache cleared, ``hinf_norm`` on the whole
    loop (modal, no structure) and with ``method="ab13dd"``.
``hinf_norm_ill_conditioned``
    ``hinf_norm`` on random stiff systems in a badly conditioned state basis (cond T from 1e2 to 1e5, poles
    from 0.1 to 1e4; NumPy seed 0) against ``control.norm``: how often the modal norm's verification against
    the realization runs (eigenvalue condition above :data:`~retrofit_control.linalg.modal.VERIFY_CONDITION`),
    how often it falls back to AB13DD, the time of that fallback path, and that every value is at least
    the dense frequency sweep (linear solves) of both realizations, to max(1e-8, 10 ε × the resolvent
    condition number: the accuracy of the ill-conditioned realization's own response).
``sweep``
    The reproduction grid (20 k_c × 2 α × 4 models; per point the design, the retrofit evaluation and the
    simple controller; per k_c the modeling errors and the no-control norm) against the same grid done with
    python-control calls (``hinfsyn``, ``norm``, ``poles``), both through
    :func:`~retrofit_control.workflows.parallel.run_tasks` with the same jobs.  The baseline runs a k_c subset and its
    full-grid time is extrapolated (``baseline_extrapolated``).
``grid``
    The IEEE 68-bus pipeline (:mod:`retrofit_control.bench.grid`): linearization against finite
    differences, export + design, the N−1 sweep of one generator, the 20 s fault simulation and the quick
    study, each against its target.
``topologies``
    The topology study's first pass per subsystem graph against a reproduce-style run per graph and
    environment, and the whole enumeration projected on 2 cores (:mod:`retrofit_control.bench.topologies`).
``verdicts``
    The three-valued stability verdicts (:mod:`retrofit_control.bench.verdicts`): the fast path on a new
    design's cascade against the rule it replaces, the certified path's time on the paper's matrices and
    how often it runs over the sweep's designs under random admissible environments.
``antiwindup``
    The certificate of a retrofit controller behind an actuator limit (model-recovery anti-windup, and the
    regional one without) against the design it certifies, and the saturated simulation against RK45
    (:mod:`retrofit_control.bench.antiwindup`).
``identification_table`` (only when named with ``--cases``)
    The identification table across the 68-bus, the paper's network and several operators, timed on
    ``--jobs`` workers, printed as Markdown with its goals (:mod:`retrofit_control.bench.identification_table`).
``andes_grids`` (only when named with ``--cases``; needs the ``andes`` extra, else skipped with the reason)
    Kundur, IEEE 14, IEEE 39, NPCC and WECC as ANDES ships them (``quick``: the first two): the seconds of the
    load, split, checks, verdict, export, design and a one-branch contingency, each over ``numpy.linalg.eig`` at
    the same size measured in the same run (:mod:`retrofit_control.bench.andes_grids`).
``scale``
    Environments of 30, 300, 3 000 and 10 000 oscillators (the paper's grid enlarged, same subsystem): the
    time to design and assemble the retrofit controller with the model given (it sees G and Ḡ_apx only, so
    it is flat), the time to assemble the sparse closed loop, and the time of its impulse response
    (:mod:`retrofit_control.analysis.sparse`, ``expm_multiply``).  The baseline is
    ``control.impulse_response`` on the dense loop, run only where the dense loop is small.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Sequence

import numpy as np

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.simulation import simulate
from retrofit_control.analysis.sparse import sparse_closed_loop, sparse_impulse_response
from retrofit_control.bench import CASES
from retrofit_control.bench.common import _interleaved, _median, _model, _network, _projected, _ratio, _regularized_plant
from retrofit_control.bench.sweep import SWEEP_ALPHAS as SWEEP_ALPHAS
from retrofit_control.bench.sweep import SWEEP_KC as SWEEP_KC
from retrofit_control.bench.sweep import SWEEP_MODELS as SWEEP_MODELS
from retrofit_control.bench.sweep import bench_sweep
from retrofit_control.linalg import modal
from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm, is_stable
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.sparse import sparse_paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import lft_closed_loop
from retrofit_control.synthesis.retrofit import retrofit_controller

#: Environment grids (rows, cols) of the scale case: 30, 300, 3 000 and 10 000 oscillators.
SCALE_GRIDS = ((5, 6), (15, 20), (50, 60), (100, 100))


# ----------------------------------------------------------------------------- cases
def bench_hinf_synthesis(
    *, reps: int = 7, kc: float = 10.0, order: int = 8, alpha: float = 0.2, default_threads: bool = True
) -> dict:
    """``design_hinf`` against ``control.hinfsyn`` on the same regularized plant (G⁺: 12 + ``order`` states).

    ``default_threads`` also times one baseline call with the default BLAS thread count.

    Parameters
    ----------
    reps : int
        Repetitions (the median is reported).
    kc : float
        Coupling k_c of the paper network.
    order : int
        Order of the balanced-truncation model.
    alpha : float
        Control weight α.
    default_threads : bool
        Also time ``hinfsyn`` with BLAS on its default threads.

    Returns
    -------
    dict
        The common fields, plus ``gamma`` (ours, verified), ``gamma_check`` (our γ recomputed from the
        closed loop), ``iterations``, ``hinfsyn_gamma`` and ``hinfsyn_closed_loop_norm``.
    """
    import control

    G, model = _network(kc).subsystem, _model(kc, f"bt{order}")
    plant, sizes, P = _regularized_plant(G, model, alpha)
    with single_blas_thread():
        t_o, t_b, K, hs = _interleaved(
            lambda: design_hinf(G, model, alpha=alpha), lambda: control.hinfsyn(P, sizes["ny"], sizes["nu"]), reps
        )
        cl = lft_closed_loop(plant, sizes, K.lti)
        check = hinf_norm(cl) if is_stable(cl.A) else np.inf
        Kb = LTI.from_statespace(hs[0])
        clb = lft_closed_loop(plant, sizes, Kb)
        hs_norm = hinf_norm(clb) if is_stable(clb.A) else np.inf
    t_default = None
    if default_threads:
        t0 = time.perf_counter()
        control.hinfsyn(P, sizes["ny"], sizes["nu"])
        t_default = time.perf_counter() - t0
    ours, base = _median(t_o), _median(t_b)
    verified = bool(np.isfinite(check) and abs(check - K.gamma) <= 1e-8 * K.gamma and K.gamma_lower < K.gamma)
    return {
        "name": "hinf_synthesis",
        "ours_s": ours,
        "baseline": "control.hinfsyn on the same regularized plant",
        "baseline_s": base,
        "speedup": _ratio(base, ours),
        "verified": verified,
        "reps": reps,
        "states": plant.n_states,
        "kc": kc,
        "alpha": alpha,
        "model_order": order,
        "gamma": float(K.gamma),
        "gamma_lower": float(K.gamma_lower),
        "gamma_check": float(check),
        "iterations": int(K.iterations),
        "hinfsyn_gamma": float(hs[2]),
        "hinfsyn_closed_loop_norm": float(hs_norm),
        "baseline_default_threads_s": t_default,
        "note": "hinfsyn's γ is SLICOT's own estimate and is not verified; its closed-loop norm is reported",
    }


def bench_hinf_norm_closed_loop(
    *, reps: int = 15, kc: float = 10.0, order: int = 8, alpha: float = 0.2, default_threads: bool = True
) -> dict:
    """‖T_zd‖∞ of the retrofit loop: ``hinf_norm`` on the cascade against ``control.norm`` on the projected loop.

    ``default_threads`` also times one baseline call with the default BLAS thread count.

    Parameters
    ----------
    reps : int
        Repetitions (the median is reported).
    kc : float
        Coupling k_c of the paper network.
    order : int
        Order of the balanced-truncation model.
    alpha : float
        Control weight α.
    default_threads : bool
        Also time python-control with BLAS on its default threads.
    """
    import control

    net, model = _network(kc), _model(kc, f"bt{order}")
    G, E = net.subsystem, net.environment
    K = retrofit_controller(G, design_hinf(G, model, alpha=alpha), model)
    T = cascade(G, E, K).t_zd()
    Tp, _ = _projected(T)
    sysp = control.ss(Tp.A, Tp.B, Tp.C, Tp.D)

    def cold() -> float:
        modal.clear_cache()
        return cascade(G, E, K).hinf_norm()

    with single_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # ours: a new design's cascade under the same environment (pre-existing block's modal form cached)
        t_o, t_b, ours_val, base_val = _interleaved(
            lambda: cascade(G, E, K).hinf_norm(), lambda: control.norm(sysp, "inf"), reps
        )
        t_cold, _, cold_val, _ = _interleaved(cold, None, reps)
        t_gen, t_ab, gen_val, ab_val = _interleaved(
            lambda: hinf_norm(T), lambda: hinf_norm(T, method="ab13dd"), max(3, reps // 3)
        )
        unprojected = control.norm(control.ss(T.A, T.B, T.C, T.D), "inf")
        # independent check: a dense frequency sweep never exceeds the norm and comes close to it
        peak = float(np.max(np.linalg.norm(Tp.freqresp(np.linspace(0.0, 20.0, 2001)), 2, axis=(1, 2))))
    t_default = None
    if default_threads:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            control.norm(sysp, "inf")
        t_default = time.perf_counter() - t0
    ours, base = _median(t_o), _median(t_b)
    values = (ours_val, cold_val, gen_val, ab_val)
    verified = bool(
        all(abs(v - base_val) <= 1e-6 * base_val for v in values) and ours_val * (1 - 1e-2) <= peak <= ours_val * (1 + 1e-9)
    )
    return {
        "name": "hinf_norm_closed_loop",
        "ours_s": ours,
        "baseline": "control.norm(sys, 'inf') on the projected loop",
        "baseline_s": base,
        "speedup": _ratio(base, ours),
        "verified": verified,
        "reps": reps,
        "states": T.n_states,
        "projected_states": Tp.n_states,
        "value": float(ours_val),
        "baseline_value": float(base_val),
        "ours_cold_s": _median(t_cold),
        "speedup_cold": _ratio(base, _median(t_cold)),
        "generic_modal_s": _median(t_gen),
        "ab13dd_path_s": _median(t_ab),
        "sweep_peak": float(peak),
        "control_norm_unprojected": float(unprojected),
        "baseline_default_threads_s": t_default,
        "note": "ours: Cascade.hinf_norm() of a new design's cascade (assembly, upstream eigendecomposition, "
        "hidden common-angle mode removal, certified modal branch-and-bound) with the pre-existing block's modal "
        "form cached per environment; ours_cold_s includes computing it; generic_modal_s: hinf_norm on the whole "
        "112-state loop; ab13dd_path_s: hinf_norm(method='ab13dd'); control.norm on the unprojected loop returns inf",
    }


# ------------------------------------------------------------- ill-conditioned norms
def _ill_conditioned_systems(count: int, seed: int = 0) -> list[tuple[LTI, LTI]]:
    """``count`` pairs (ill-conditioned realization, well-conditioned realization) of one random stable system."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        n = int(rng.integers(4, 13))
        re = -np.geomspace(0.1, 10.0 ** rng.uniform(1.0, 4.0), n) * rng.uniform(0.5, 1.5, n)
        A0 = np.diag(re)
        for i in range(0, n - 1, 3):  # lightly damped pairs
            w = rng.uniform(0.5, 5.0) * abs(re[i]) * 10
            A0[i, i + 1], A0[i + 1, i] = w, -w
        B0, C0 = rng.standard_normal((n, 2)), rng.standard_normal((2, n))
        D = rng.standard_normal((2, 2)) * rng.choice([0.0, 0.1])
        U = np.linalg.qr(rng.standard_normal((n, n)))[0]
        V = np.linalg.qr(rng.standard_normal((n, n)))[0]
        T = U @ np.diag(np.geomspace(1.0, 10.0 ** rng.uniform(2.0, 5.0), n)) @ V
        Ti = np.linalg.inv(T)
        out.append((LTI(T @ A0 @ Ti, T @ B0, C0 @ Ti, D), LTI(A0, B0, C0, D)))
    return out


def bench_hinf_norm_ill_conditioned(*, count: int = 40, reps: int = 3) -> dict:
    """``hinf_norm`` on ill-conditioned realizations against ``control.norm``; the verification path's use.

    Parameters
    ----------
    count : int
        Number of random systems.
    reps : int
        Repetitions of the whole set (the median is reported).
    """
    import control

    from retrofit_control.linalg.norms import hinf_peak

    systems = _ill_conditioned_systems(count)
    ill = [s for s, _ in systems]
    verify = fallback = 0
    for s in ill:
        mf = modal.modal_form(s.balanced().A)
        verify += bool(mf is not None and mf.condition > modal.VERIFY_CONDITION)
        fallback += hinf_peak(s).method == "ab13dd"
    sss = [control.ss(s.A, s.B, s.C, s.D) for s in ill]
    with single_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t_o, t_b, ours, base = _interleaved(
            lambda: [hinf_norm(s) for s in ill], lambda: [control.norm(s, "inf", tol=1e-10) for s in sss], reps
        )
        t_ab, _, _, _ = _interleaved(lambda: [hinf_norm(s, method="ab13dd") for s in ill], None, reps)
    # independent check: a dense sweep of each realization's response by linear solves; the ill-conditioned
    # realization's own response is only accurate to about ε × its resolvent condition number
    grid_ok = True
    eps = np.finfo(float).eps
    for v, (bad, good) in zip(ours, systems):
        lam = np.linalg.eigvals(good.A)
        w = np.concatenate([[0.0], np.abs(lam.imag), np.geomspace(1e-3 * np.abs(lam).min(), 1e3 * np.abs(lam).max(), 400)])
        n = bad.n_states
        M = 1j * w[:, None, None] * np.eye(n)[None] - bad.A[None]
        rc = float(np.linalg.norm(bad.A, 2) / np.min(np.linalg.svd(M, compute_uv=False)[:, -1]))
        tol = max(1e-8, 10 * eps * rc)
        for sys_ in (good, bad):
            peak = max(float(np.linalg.norm(sys_.evaluate(1j * x), 2)) for x in w)
            grid_ok &= bool(v >= peak * (1 - tol))
    worst = max(abs(a - b) / b for a, b in zip(ours, base))
    oo, bb = _median(t_o), _median(t_b)
    return {
        "name": "hinf_norm_ill_conditioned",
        "ours_s": oo,
        "baseline": f"control.norm(sys, 'inf') on the same {count} systems",
        "baseline_s": bb,
        "speedup": _ratio(bb, oo),
        "verified": bool(grid_ok),
        "reps": reps,
        "systems": count,
        "verification_triggered": verify,
        "ab13dd_fallbacks": fallback,
        "ab13dd_path_s": _median(t_ab),
        "max_relative_difference_to_baseline": float(worst),
        "note": "ill-conditioned state bases (cond 1e2 to 1e5), stiff poles (0.1 to 1e4); verification_triggered: "
        "modal forms checked against linear solves (eigenvalue condition > VERIFY_CONDITION); ab13dd_fallbacks: "
        "systems whose norm came from AB13DD + the polished sweep; verified: every norm ≥ the dense sweeps (linear "
        "solves) of both realizations, to max(1e-8, 10 ε × the resolvent condition number)",
    }


# ------------------------------------------------------------------------- scale
def bench_scale(
    *,
    grids: Sequence[tuple[int, int]] = SCALE_GRIDS,
    reps: int = 3,
    kc: float = 10.0,
    order: int = 8,
    t_final: float = 20.0,
    samples: int = 201,
    dense_max_states: int = 700,
) -> dict:
    """Design + assembly time (flat in the environment size) and the sparse impulse response time per size.

    The model Ḡ_apx is given: the ``order``-state balanced truncation of the paper's 30-node environment at
    ``kc`` (any model keeps the loop stable, Theorem 3.3).  The impulse (d₁, t ∈ [0, ``t_final``],
    ``samples`` points) uses ``expm_multiply``; at the smallest size it is checked against the dense
    :func:`~retrofit_control.analysis.simulation.simulate` (exact ZOH).  ``control.impulse_response`` on the dense
    loop is the baseline wherever the loop has at most ``dense_max_states`` states.

    Parameters
    ----------
    grids : sequence of (int, int)
        Environment grids (rows, columns) to time.
    reps : int
        Repetitions per size.
    kc : float
        Coupling k_c.
    order : int
        Order of the model used in the design.
    t_final : float
        End of the impulse response (s).
    samples : int
        Samples of the impulse response.
    dense_max_states : int
        Largest network also simulated densely with python-control.
    """
    import control

    G, model = _network(kc).subsystem, _model(kc, f"bt{order}")
    t = np.linspace(0.0, t_final, samples)
    rows_out = []
    verified = True
    K = None
    with single_blas_thread():
        for rows, cols in grids:
            times = []
            for _ in range(reps):
                t0 = time.perf_counter()
                Khat = design_hinf(G, model)
                K = retrofit_controller(G, Khat, model)
                times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            env = sparse_paper_network(kc, rows=rows, cols=cols)
            A, B, C = sparse_closed_loop(G, env, K)
            t_asm = time.perf_counter() - t0
            t0 = time.perf_counter()
            Y = sparse_impulse_response(A, B, C, t)
            t_imp = time.perf_counter() - t0
            row = {
                "nodes": rows * cols,
                "states": A.shape[0],
                "design_assemble_s": _median(times),
                "sparse_loop_s": t_asm,
                "impulse_s": t_imp,
                "finite": bool(np.all(np.isfinite(Y))),
            }
            verified &= row["finite"]
            if A.shape[0] <= dense_max_states:
                dense = paper_network(kc, rows=rows, cols=cols)
                loop = closed_loop(G, dense.environment, K)
                sysd = control.ss(loop.A, loop.B, loop.C, loop.D)
                t0 = time.perf_counter()
                resp = control.impulse_response(sysd, T=t, input=0)
                row["baseline_impulse_s"] = time.perf_counter() - t0
                yb = np.asarray(resp.outputs).reshape(loop.n_outputs, -1).T
                row["baseline_max_diff"] = float(np.max(np.abs(yb - Y)))
                if rows * cols == min(r * c for r, c in grids):
                    ref = simulate(G, dense.environment, K, t, impulse=0)
                    diff = float(np.max(np.abs(np.hstack([ref.z, ref.u]) - Y)))
                    row["dense_simulate_max_diff"] = diff
                    verified &= diff <= 1e-6
            rows_out.append(row)
    big = rows_out[-1]
    dsg = [r["design_assemble_s"] for r in rows_out]
    with_base = [r for r in rows_out if "baseline_impulse_s" in r]
    ref = with_base[-1] if with_base else None
    return {
        "name": "scale",
        "ours_s": big["impulse_s"],
        "baseline": "control.impulse_response on the dense loop"
        + (f" ({ref['states']} states; larger loops are not run dense)" if ref else " (not run)"),
        "baseline_s": ref["baseline_impulse_s"] if ref else None,
        "speedup": _ratio(ref["baseline_impulse_s"], ref["impulse_s"]) if ref else None,
        "verified": bool(verified),
        "sizes": rows_out,
        "design_flat_ratio": float(max(dsg) / min(dsg)),
        "largest_within_30s": bool(big["impulse_s"] <= 30.0),
        "note": "ours_s: sparse impulse response (expm_multiply) at the largest size; speedup at the largest size "
        "with a dense baseline; design+assembly uses G and the given 8-state model only; no dense H∞ norm at scale",
    }


# ----------------------------------------------------------------------------- suite
def run_benchmarks(
    cases: Sequence[str] = CASES, *, quick: bool = False, jobs: int = 2, progress: Callable[[str], None] | None = None
) -> dict:
    """Run the benchmark cases; ``quick`` uses fewer repetitions, a k_c subset for the sweep and two sizes.

    Parameters
    ----------
    cases : sequence of str
        Case names (:data:`CASES`).
    quick : bool
        Fewer repetitions, a k_c subset for the sweep, two sizes.
    jobs : int
        Worker processes of the sweep case.
    progress : callable, optional
        Called with each case's name when it starts.

    Returns
    -------
    dict
        ``{"cases": [...], "quick": bool, "machine": {...}}``.
    """
    import os
    import platform

    from retrofit_control.bench import OPTIONAL_CASES

    unknown = set(cases) - set(CASES) - set(OPTIONAL_CASES)
    if unknown:
        from retrofit_control.errors import ConfigError

        raise ConfigError(f"unknown benchmark case(s) {sorted(unknown)}; choose from {list(CASES + OPTIONAL_CASES)}")
    out = []
    for name in cases:
        if progress:
            progress(name)
        if name == "hinf_synthesis":
            out.append(bench_hinf_synthesis(reps=3 if quick else 9))
        elif name == "hinf_norm_closed_loop":
            out.append(bench_hinf_norm_closed_loop(reps=5 if quick else 21))
        elif name == "hinf_norm_ill_conditioned":
            out.append(bench_hinf_norm_ill_conditioned(count=20 if quick else 40, reps=2 if quick else 5))
        elif name == "sweep":
            if quick:
                out.append(bench_sweep(jobs=jobs, kcs=(1.0, 10.0), baseline_kcs=(10.0,)))
            else:
                out.append(bench_sweep(jobs=jobs))
        elif name == "scale":
            out.append(bench_scale(grids=SCALE_GRIDS[:2] if quick else SCALE_GRIDS, reps=2 if quick else 3))
        elif name == "grid":  # the IEEE 68-bus pipeline against its speed targets
            from retrofit_control.bench.grid import bench_grid

            out.append(bench_grid(reps=3 if quick else 5, jobs=jobs, quick=quick))
        elif name == "topologies":  # the topology study's first pass and its projected enumeration
            from retrofit_control.bench.topologies import bench_topologies

            out.append(bench_topologies(n_graphs=8 if quick else 24, rate_graphs=60 if quick else 300))
        elif name == "verdicts":  # the three-valued stability verdicts: fast path, certified path, how often
            from retrofit_control.bench.verdicts import bench_verdicts

            out.append(bench_verdicts(reps=5 if quick else 15, quick=quick))
        elif name == "antiwindup":  # the limit's certificate against the design, the saturated simulation
            from retrofit_control.bench.antiwindup import bench_antiwindup

            out.append(bench_antiwindup(reps=3 if quick else 9, grid=not quick))
        elif name == "identification_table":  # the identification table across grids and networks (a study)
            from retrofit_control.bench.identification_table import bench_identification_table

            out.append(bench_identification_table(quick=quick, jobs=jobs))
        elif name == "andes_grids":  # each step on the grids shipped with ANDES, per size, against numpy eig
            from retrofit_control.bench.andes_grids import bench_andes_grids

            out.append(bench_andes_grids(quick=quick))
    try:
        from threadpoolctl import threadpool_info

        blas = [f"{i.get('internal_api')} {i.get('version')} ({i.get('num_threads')} threads)" for i in threadpool_info()]
    except Exception:  # pragma: no cover
        blas = []
    machine = {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform(), "blas": blas}
    return {"cases": out, "quick": bool(quick), "machine": machine}


__all__ = [
    "CASES",
    "bench_hinf_norm_closed_loop",
    "bench_hinf_norm_ill_conditioned",
    "bench_hinf_synthesis",
    "bench_scale",
    "run_benchmarks",
]
