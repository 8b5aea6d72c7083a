"""Conditioning of H∞ module controllers at the optimum and backed off: ``python benchmarks/hinf_conditioning.py [N]``.

For the paper's network (k_c = 4; models none, static, bt2, bt8, a random unstable 2-state model and 10 more
random unstable models of order 1–4 and gains 0.03–30) and ``N`` (default 40) random problems of the
property tests (``tests/strategies.py``, NumPy seed 1), designs ``design_hinf`` at α = 0.01 and 0.2 at the
optimum (``gamma_margin=0``), with the default (back off by ``GAMMA_MARGIN`` when the optimum is stiff,
``BACKOFF_STIFFNESS``) and always backed off (``backoff_stiffness=0``), and prints ‖A_K‖₁ (max and median),
the largest eigenvalue condition number of A_K, the closed-loop norm γ, γ̂⁺ = ‖d → z‖∞ of G⁺ closed with K̂
and the true ‖T_zd‖∞ of the retrofit loop under the environment, against the design at the optimum.  This
is the measurement behind :data:`retrofit_control.defaults.GAMMA_MARGIN` and ``BACKOFF_STIFFNESS``.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from retrofit_control.analysis.evaluation import evaluate_retrofit  # noqa: E402
from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.errors import RetrofitError  # noqa: E402
from retrofit_control.linalg.lti import LTI  # noqa: E402
from retrofit_control.linalg.norms import hinf_norm  # noqa: E402
from retrofit_control.model.oscillators import paper_network  # noqa: E402
from retrofit_control.model.systems import Environment  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.module_controller import design_loop, design_model  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller  # noqa: E402
from strategies import make_case, random_case_kwargs  # noqa: E402


def problems(n_random: int) -> list[tuple[str, object, object, object]]:
    net = paper_network(4.0)
    rng = np.random.default_rng(0)
    Aa = rng.standard_normal((2, 2))
    Aa -= (np.max(np.linalg.eigvals(Aa).real) - 0.5) * np.eye(2)
    D0 = net.static_model().D
    unstable = Environment(Aa, rng.standard_normal((2, D0.shape[1])), rng.standard_normal((D0.shape[0], 2)), D0)
    E = net.environment
    out = [("paper/none", net.subsystem, None, E), ("paper/static", net.subsystem, net.static_model(), E),
           ("paper/bt2", net.subsystem, balanced_truncation(E, 2).model, E),
           ("paper/bt8", net.subsystem, balanced_truncation(E, 8).model, E),
           ("paper/unstable", net.subsystem, unstable, E)]
    # unstable random models of the paper's network: order 1–4, spectral abscissa in (0.1, 1), gain g
    # log-uniform in [0.03, 30] on C and on D − D_static (NumPy seed 5)
    rng = np.random.default_rng(5)
    nv, nw = D0.shape
    for k in range(10):
        na = int(rng.integers(1, 5))
        Aa = rng.standard_normal((na, na)) / np.sqrt(na)
        Aa -= (np.max(np.linalg.eigvals(Aa).real) - rng.uniform(0.1, 1.0)) * np.eye(na)
        g = float(np.exp(rng.uniform(np.log(0.03), np.log(30.0))))
        M = Environment(Aa, rng.standard_normal((na, nw)), g * rng.standard_normal((nv, na)),
                        D0 + g * rng.standard_normal((nv, nw)), name=f"random unstable {k}")
        out.append((f"paper/unstable{k}", net.subsystem, M, E))
    base = len(out)
    rng = np.random.default_rng(1)
    while len(out) < base + n_random:
        kw = random_case_kwargs(rng)
        c = make_case(rng, **kw)
        if c is not None:
            out.append((f"random/{kw['model_kind']}", c.G, c.model, c.env))
    return out


def gamma_hat(G, model, K: LTI) -> float:
    """γ̂⁺: ‖d → z‖∞ of G⁺ closed with K̂ (eq. localstab), from the loop built by design_loop."""
    plus = design_model(G, model)
    loop = design_loop(plus, K).select(outputs=list(range(plus.dims.z)))
    return hinf_norm(loop)


#: The settings compared: at the optimum, the default (back off a stiff optimum), always back off.
SETTINGS = {
    "optimum": {"gamma_margin": 0.0},
    "default": {},
    "always": {"backoff_stiffness": 0.0},
}


def main(n_random: int = 40) -> None:
    rows = []
    for alpha in (0.01, 0.2):
        for name, G, M, E in problems(n_random):
            rec = {}
            for label, kw in SETTINGS.items():
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    try:
                        mc = design_hinf(G, M, alpha=alpha, **kw)
                    except RetrofitError as exc:  # an unstabilizable G⁺ (a random model can hide a mode)
                        print(f"  {name}: {type(exc).__name__}")
                        break
                c = mc.conditioning
                tzd = evaluate_retrofit(G, E, retrofit_controller(G, mc, M)).hinf
                rec[label] = (c["a_k_norm1"], c["a_k_eigenvalue_condition"], c["loop_eigenvalue_condition"], mc.gamma,
                              gamma_hat(G, M, mc.lti), tzd, float(mc.info["gamma_margin_applied"]))
            if len(rec) == len(SETTINGS):
                rows.append((alpha, name, rec))
    print(f"{len(rows)} designs (α = 0.01 and 0.2; {n_random} random problems and 15 models of the paper's network, "
          "less the unstabilizable); ratios against the design at the optimum")
    print("| α | problems | setting | backed off | max ‖A_K‖₁ | median ‖A_K‖₁ | max κ(A_K) | max γ/γ_opt | "
          "max γ̂⁺ ratio | max (γ̂⁺ − γ̂⁺_opt)/γ_opt | max ‖T_zd‖∞ ratio | median ‖T_zd‖∞ ratio |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for alpha in (0.01, 0.2):
        for group in ("paper", "random"):
            sel = [r for a, name, r in rows if a == alpha and name.startswith(group)]
            g0 = np.array([r["optimum"] for r in sel])
            for label in SETTINGS:
                v = np.array([r[label] for r in sel])
                print(f"| {alpha:g} | {group} ({len(sel)}) | {label} | {int(v[:, 6].sum())} | {v[:, 0].max():.3g} | "
                      f"{np.median(v[:, 0]):.3g} | {v[:, 1].max():.3g} | {np.max(v[:, 3] / g0[:, 3]):.4f} | "
                      f"{np.max(v[:, 4] / g0[:, 4]):.4f} | {np.max((v[:, 4] - g0[:, 4]) / g0[:, 3]):.4f} | "
                      f"{np.max(v[:, 5] / g0[:, 5]):.4f} | {np.median(v[:, 5] / g0[:, 5]):.4f} |")
    print("\nper design at α = 0.01 (‖A_K‖₁ optimum → default → always; ‖T_zd‖∞ ratio default, always):")
    for alpha, name, r in rows:
        if alpha == 0.01:
            o, d, w = r["optimum"], r["default"], r["always"]
            print(f"  {name:18} {o[0]:9.3g} → {d[0]:9.3g} → {w[0]:9.3g}   ‖T_zd‖∞ × {d[5] / o[5]:.4f}, × {w[5] / o[5]:.4f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 40)
