"""The ``verdicts`` case of ``retrofit bench``: the cost of the three-valued stability verdicts.

* ``ours_s``: :func:`~retrofit_control.analysis.cascade.cascade_verdict` of a new design's cascade at the
  paper's network (k_c = 10, the 8-dim balanced truncation, α = 0.2; pre-existing block's verdict cached per
  environment, upstream block's eigendecomposition and verified radii); baseline: the rule it replaces
  (:func:`~retrofit_control.linalg.norms.stability_from_modal_form` on the cascade's modal form, the
  ordered Schur form where unavailable), on the same cascade, in turn.
* the certified path's time on the paper's matrices (the pre-existing network with its null mode
  deflated, the upstream block, the whole 100-odd-state retrofit loop as a controller file), each forced;
* how often it runs: every retrofit and simple-controller loop of the sweep's designs (4 models × 2 α)
  under the true and random admissible environments, with the certified path's share of the verdicts
  and its total time (:func:`~retrofit_control.linalg.verdicts.certified_statistics`).

``verified``: every retrofit verdict is "stable" (Theorem 3.3) and the forced certified path agrees with
the fast path on the three matrices.
"""

from __future__ import annotations

import statistics
import time
import warnings

from retrofit_control.analysis.cascade import cascade, cascade_verdict
from retrofit_control.analysis.closed_loop import closed_loop, loop_verdict
from retrofit_control.linalg import verdicts
from retrofit_control.linalg.blas import single_blas_thread
from retrofit_control.linalg.norms import stability_from_modal_form, stability_up_to_hidden_modes
from retrofit_control.model.interconnect import preexisting_verdict
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller
from retrofit_control.workflows.reproduce.judge import build_model


def _old_rule(cas) -> bool:
    T = cas.t_zd()
    out = stability_from_modal_form(cas.modal_forms[1], T.C)
    return out[0] if out is not None else stability_up_to_hidden_modes(T.A, T.C)[0]


def _timed(f, reps: int) -> tuple[float, object]:
    ts, out = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def bench_verdicts(*, reps: int = 15, kc: float = 10.0, n_environments: int = 20, quick: bool = False) -> dict:
    """Time of the verdicts' fast path against the rule it replaces, the certified path's time and frequency.

    Parameters
    ----------
    reps : int
        Repetitions of the timed calls (the median is reported).
    kc : float
        Coupling k_c of the paper network.
    n_environments : int
        Random admissible environments per design in the frequency count.
    quick : bool
        Two designs instead of eight in the frequency count.

    Returns
    -------
    dict
        The case's row (``name``, ``ours_s``, ``baseline``, ``baseline_s``, ``speedup``, ``verified``, ...).
    """
    net = paper_network(kc)
    G, E = net.subsystem, net.environment
    models = ("bt8", "static") if quick else ("none", "static", "bt2", "bt8")
    alphas = (0.2,) if quick else (0.2, 0.01)
    with single_blas_thread(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        designs = []
        for name in models:
            rm, _ = build_model(E, name)
            M = None if rm is None else rm.model
            for a in alphas:
                designs.append((name, a, M, design_hinf(G, M, alpha=a)))
        _, _, M0, K0 = designs[[d[0] for d in designs].index("bt8")]
        R0 = retrofit_controller(G, K0, M0)
        cascade_verdict(cascade(G, E, R0))  # warm the per-environment cache

        def ours():
            verdicts.clear_cache(keep_networks=True)
            return cascade_verdict(cascade(G, E, R0))

        t_o, t_b = [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            v = ours()
            t_o.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            old = _old_rule(cascade(G, E, R0))
            t_b.append(time.perf_counter() - t0)
        ok = v.stable and old
        # the certified path, forced, on the paper's matrices
        cas = cascade(G, E, R0)
        _, modes = preexisting_verdict(G, E)
        loop = closed_loop(G, E, R0.lti)
        lmodes = verdicts.extended_null_modes(loop.A, loop.C[: G.dims.z], modes)
        cert = {}
        for label, A, m in (("preexisting", cas.downstream.A, modes), ("upstream", cas.upstream.A, ()),
                            ("whole_loop", loop.A, lmodes)):
            t, c = _timed(lambda A=A, m=m: verdicts.certified_verdict(A, null_mode=m), max(1, reps // 5))
            cert[label] = {"states": int(A.shape[0]) - len(m), "seconds": t, "status": c.status}
            ok = ok and c.status == "stable"
        # how often the certified path runs
        verdicts.reset_statistics()
        verdicts.clear_cache()
        envs = [E] + [r.environment for r in random_environments(G, n_environments, seed=0, reference=E)]
        n_retro = n_simple = n_retro_stable = 0
        t0 = time.perf_counter()
        for _, _, M, K in designs:
            R, S = retrofit_controller(G, K, M), simple_controller(G, K)
            for Ek in envs:
                n_retro += 1
                n_retro_stable += cascade_verdict(cascade(G, Ek, R)).stable
                n_simple += 1
                loop_verdict(G, Ek, S)
        t_all = time.perf_counter() - t0
        stats = verdicts.certified_statistics()
    ok = ok and n_retro_stable == n_retro
    ours_s, base_s = statistics.median(t_o), statistics.median(t_b)
    steps = stats["fast"] + stats["certified"]
    return {
        "name": "verdicts",
        "ours_s": ours_s,
        "baseline": "the replaced rule (stability_from_modal_form on the cascade's modal form)",
        "baseline_s": base_s,
        "speedup": base_s / ours_s if ours_s > 0 else None,
        "verified": bool(ok),
        "reps": reps,
        "certified_path": cert,
        "loops": {"retrofit": n_retro, "simple": n_simple, "seconds": t_all},
        "certified_runs": stats["certified"],
        "verdict_steps": steps,
        "certified_fraction": stats["certified"] / steps if steps else 0.0,
        "certified_seconds": stats["certified_seconds"],
        "undecided": stats["undecided"],
        "note": "ours: cascade_verdict of a new design's cascade (upstream eigendecomposition + verified radii, "
        "pre-existing verdict cached per environment); certified_path: the exact/ball-arithmetic path forced on "
        "each block; certified_runs: how often the verdicts of all loops of the designs needed it",
    }


__all__ = ["bench_verdicts"]
