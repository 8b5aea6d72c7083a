"""Coprime-factor reduction of K̂ against the other methods: ``python benchmarks/coprime_reduction.py [--quick]``.

For the paper's network (k_c = 4, its bt8 model, α = 0.2), the 10-mass chain of ``examples/chain/case.toml``
(``chain_network(10, 2)``, bt4, α = 0.2) and the IEEE 68-bus grid at generators 9, 13, 15 (BT 8, α = 0.05; the
networks of ``docs/guide/installable.md``), designs K̂ with ``design_hinf`` and reduces it by every
method of :data:`retrofit_control.synthesis.reduction.METHODS` (and the truncated variant of
``"coprime_weighted"``, for the record) to every order 0 … n − 1 with ``reduce_module_controller``, and prints
as Markdown:

* γ̂⁺(r)/γ̂⁺(full) = ‖T̂⁺_zd‖∞ of the design loop at the orders of the guide's tables ("U": proven not to
  stabilize G⁺, "F": the reduction failed);
* per method: the smallest order proven to stabilize G⁺, the order of ``order="auto"`` (tol 0.05) with its
  γ̂⁺ ratio and its true ‖T_zd‖∞ (the retrofit loop with the true environment, ``evaluate_retrofit``) against
  the full order's, and, for the coprime methods, how many of ``N_ENV`` random admissible environments
  (``random_environments(G, N_ENV, seed=0, reference=E)``) leave the retrofit loop proven stable at every
  accepted order (Theorem 3.3).

``--quick``: the paper's network only.  ``--weights``: instead, the state-space weight measurement of
``docs/guide/installable.md`` ("Weights"): on the paper's network at α = 0.05, the peak of σ_max(T̂_zd) (d → z of
G⁺ closed with K̂, 400 frequencies 0.01–100 rad/s) without weights, with ``z_filter = FrequencyWeight(2, hf_gain=10)``
and with the second-order band-pass z weight 1 + 9·ω₀s/(s² + ω₀s + ω₀²) at the plain design's peak ω₀ (a
:class:`~retrofit_control.synthesis.weights.StateSpaceWeight`), and σ_max at ω₀ in each.  The numbers in
``docs/guide/installable.md`` ("Coprime-factor reduction", "Weights") are this script's output.
"""

from __future__ import annotations

import sys
import warnings

import numpy as np

from retrofit_control.analysis.evaluation import evaluate_loop, evaluate_retrofit
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import IllConditionedDesignWarning, RetrofitError, UnstabilizableError
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.oscillators import chain_network, paper_network
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis import reduction as red
from retrofit_control.synthesis import reduction_methods
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    balanced_design_model,
    controller_from_matrices,
    design_loop,
    design_model,
)
from retrofit_control.synthesis.retrofit import retrofit_controller

#: Random admissible environments per accepted order of a coprime method.
N_ENV = 10
TRUNCATED = "coprime_weighted, truncated"


def networks(quick: bool):
    net = paper_network(4.0)
    yield ("paper network, k_c = 4, bt8, α = 0.2", net.subsystem, balanced_truncation(net.environment, 8).model,
           net.environment, 0.2, (16, 12, 10, 8, 7, 5, 3, 2, 1))
    if quick:
        return
    chain = chain_network(10, 2)  # examples/chain/case.toml
    yield ("10-mass chain, 2 in G, bt4, α = 0.2", chain.subsystem, balanced_truncation(chain.environment, 4).model,
           chain.environment, 0.2, (7, 6, 5, 4, 3, 2, 1))
    from retrofit_control.workflows.grid.export import grid_split, nominal_system

    nominal = nominal_system()
    for gen in (9, 13, 15):
        sp = grid_split(nominal, gen)
        yield (f"68-bus gen {gen}, BT 8, α = 0.05", sp.subsystem, balanced_truncation(sp.environment, 8).model,
               sp.environment, 0.05, (14, 12, 10, 8, 6, 4, 3, 2, 1))


def _truncated(G, M, khat, r):
    """The ``coprime_weighted`` reduction truncated instead of residualized: (verdict, γ̂⁺ ratio)."""
    plus = balanced_design_model(design_model(G.balanced(), M.balanced()))
    K = khat.lti
    try:
        A, B, C, D = reduction_methods._coprime_reduction(K, r, plus, weighted=True, truncate=True)
    except (np.linalg.LinAlgError, ValueError, ArithmeticError):
        return "F", None
    Kr = controller_from_matrices(A, B, C, D, K.n_inputs, G)
    if judge(design_loop(plus, Kr).A).status != "stable":
        return "U", None
    return "stable", red._gamma_hat(plus, Kr) / red._gamma_hat(plus, K)


def run(quick: bool = False) -> None:
    for title, G, M, E, alpha, shown in networks(quick):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedDesignWarning)
            khat = design_hinf(G, M, alpha=alpha)
        n = khat.n_states
        full_true = evaluate_retrofit(G, E, retrofit_controller(G, khat, M)).hinf
        envs = random_environments(G, N_ENV, seed=0, reference=E)
        print(f"\n### {title} (K̂: {n} states, γ̂⁺ = {red.gamma_hat(G, khat, M):.4g}, "
              f"true ‖T_zd‖∞ = {full_true:.4g})\n")
        print("| method | " + " | ".join(str(r) for r in shown) + " |")
        print("|---" * (len(shown) + 1) + "|")
        summary = []
        for method in (*red.METHODS, TRUNCATED):
            cells, smallest, env_ok, env_all = {}, None, 0, 0
            for r in range(n - 1, -1, -1):
                if method == TRUNCATED:
                    status, ratio = _truncated(G, M, khat, r)
                    cells[r] = status if ratio is None else f"{ratio:.3f}"
                    if ratio is not None:
                        smallest = r
                    continue
                try:
                    kr = red.reduce_module_controller(G, khat, M, order=r, method=method)
                except UnstabilizableError as exc:
                    cells[r] = "F" if "failed" in str(exc) else "U"
                    continue
                rd = kr.info["reduction"]
                if rd.order != r:
                    cells[r] = "—"  # fewer states reached (a minimal part, or a conjugate pair kept together)
                    continue
                cells[r] = f"{rd.gamma_hat / rd.gamma_hat_full:.3f}"
                smallest = r
                if method.startswith("coprime"):
                    K = retrofit_controller(G, kr, M)
                    env_all += len(envs)
                    env_ok += sum(evaluate_loop(G, e.environment, K).stable for e in envs)
            print(f"| {method} | " + " | ".join(cells.get(r, "—") for r in shown) + " |")
            if method == TRUNCATED:
                summary.append((method, smallest, None, None, None, None))
                continue
            try:
                ka = red.reduce_module_controller(G, khat, M, order="auto", method=method, tol=0.05)
            except RetrofitError:
                summary.append((method, smallest, None, None, None, None))
                continue
            ra = ka.info["reduction"]
            true = evaluate_retrofit(G, E, retrofit_controller(G, ka, M)).hinf
            summary.append((method, smallest, ra.order, ra.gamma_hat / ra.gamma_hat_full, true / full_true,
                            (env_ok, env_all) if method.startswith("coprime") else None))
        print("\n| method | smallest stabilizing order | auto order (tol 0.05) | γ̂⁺ ratio | true ‖T_zd‖∞ ratio "
              f"| retrofit loops stable ({N_ENV} random environments × accepted orders) |")
        print("|---|---|---|---|---|---|")
        for method, smallest, order, g, tr, env in summary:
            def f(x, fmt):
                return "—" if x is None else format(x, fmt)
            print(f"| {method} | {f(smallest, 'd')} | {f(order, 'd')} | {f(g, '.3f')} | {f(tr, '.3f')} | "
                  f"{'—' if env is None else f'{env[0]}/{env[1]}'} |")
        sys.stdout.flush()


def weights_peak() -> None:
    from retrofit_control.synthesis.weights import FrequencyWeight, StateSpaceWeight, Weights

    net = paper_network(4.0)
    G, M = net.subsystem, balanced_truncation(net.environment, 8).model
    w = np.logspace(-2, 2, 400)

    def sigma(khat):
        loop = design_loop(design_model(G, M), khat.lti).select(outputs=list(range(G.dims.z)))
        return np.array([np.linalg.svd(loop.freqresp(x), compute_uv=False)[0] for x in w])

    plain = sigma(design_hinf(G, M, alpha=0.05))
    w0 = float(w[np.argmax(plain)])
    i0 = int(np.argmax(plain))
    band = StateSpaceWeight([[0.0, 1.0], [-w0**2, -w0]], [[0.0], [1.0]], [[0.0, 9.0 * w0]], [[1.0]])
    print("\n| α = 0.05, paper network | peak of σ_max(T̂_zd) | at rad/s | σ_max at ω₀ |\n|---|---|---|---|")
    for name, weights in (("no weight", None), ("z_filter = {corner = 2, hf_gain = 10}",
                                                 Weights(z_filter=FrequencyWeight(corner=2.0, hf_gain=10.0))),
                          (f"band-pass z weight at ω₀ = {w0:.3g} rad/s (StateSpaceWeight)", Weights(z_filter=band))):
        s = plain if weights is None else sigma(design_hinf(G, M, alpha=0.05, weights=weights))
        print(f"| {name} | {s.max():.4f} | {w[np.argmax(s)]:.3g} | {s[i0]:.4f} |")


if __name__ == "__main__":
    if "--weights" in sys.argv[1:]:
        weights_peak()
    else:
        run(quick="--quick" in sys.argv[1:])
