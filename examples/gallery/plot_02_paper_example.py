"""
The paper's example: the models of Section 4 and Theorem 3.2
============================================================

The 36-node oscillator network of the paper's Section 2.3: the subsystem G is nodes 1–6, the environment
Ḡ the 5 × 6 grid behind three links of weight k_c.  For k_c = 1, 4 and 10 we design with the four models of
the paper's Section 4 (none, i.e. the existing retrofit control; static; balanced truncation of order 2 and
8) and read Theorem 3.2: ``abs(γ̌⁺ − γ̂⁺) ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺``.  Without a model (the existing retrofit
control) the module controller is the same at every k_c, and ‖T_zd‖∞ grows with the coupling as ž grows
(the bottleneck of Proposition 2.3); with the 8-state model it stays near 1 at k_c = 10.  Every loop is
stable whatever the model (Theorem 3.3).  This is the quick grid of ``retrofit reproduce --quick`` at
α = 0.2, computed here with the Python API.
"""

# %%
# Design and evaluate every (k_c, model)
# ---------------------------------------
import warnings

import matplotlib.pyplot as plt
import numpy as np

import retrofit_control as rc

# balanced truncation warns that orders 2 and 8 cut between nearly equal Hankel singular values of this
# network (a gap of 0.2 %): the paper's orders, kept on purpose
warnings.simplefilter("ignore", rc.errors.TruncationWarning)

KC = (1.0, 4.0, 10.0)
MODELS = {"none": None, "static": "static", "BT 2": 2, "BT 8": 8}
rows = []
for kc in KC:
    net = rc.paper_network(kc=kc)
    G, E = net.subsystem, net.environment
    for name, spec in MODELS.items():
        model = None if spec is None else net.static_model() if spec == "static" else rc.balanced_truncation(E, spec).model
        K = rc.retrofit_controller(G, rc.design_hinf(G, model, alpha=0.2), model)
        p = rc.evaluate_retrofit(G, E, K)
        rows.append((kc, name, p.hinf, p.gamma_hat, p.gamma_check, p.bounds_hold, rc.evaluate_loop(G, E).hinf))
print(f"{'k_c':>4} {'model':7} {'‖T_zd‖∞':>8} {'γ̂⁺':>7} {'γ̌⁺':>7} bounds  no control")
for kc, name, h, gh, gc, ok, h0 in rows:
    print(f"{kc:4.0f} {name:7} {h:8.3f} {gh:7.3f} {gc:7.3f} {str(ok):6} {h0:8.3f}")

# %%
# Theorem 3.2, drawn
# ------------------
# Each bar is ‖T_zd‖∞; the whisker spans the bounds [abs(γ̌⁺ − γ̂⁺), γ̂⁺ + γ̌⁺]; the dot is γ̂⁺, the level
# the module controller was designed for.
fig, axes = plt.subplots(1, len(KC), figsize=(10, 3.6), sharey=True)
for ax, kc in zip(axes, KC):
    sel = [r for r in rows if r[0] == kc]
    x = np.arange(len(sel))
    h = np.array([r[2] for r in sel])
    gh = np.array([r[3] for r in sel])
    gc = np.array([r[4] for r in sel])
    lo, hi = np.abs(gc - gh), gh + gc
    ax.bar(x, h, color="tab:blue", alpha=0.75, label=r"$\|T_{zd}\|_\infty$")
    ax.errorbar(x, h, yerr=[h - lo, hi - h], fmt="none", ecolor="k", capsize=4, label="Theorem 3.2 bounds")
    ax.plot(x, gh, "o", color="tab:orange", label=r"$\hat\gamma^+$")
    ax.axhline(sel[0][6], color="0.5", ls="--", lw=1, label="no control")
    ax.set_xticks(x, [r[1] for r in sel])
    ax.set_title(f"$k_c = {kc:g}$")
axes[0].set_ylabel(r"$H_\infty$ norm")
axes[0].legend(fontsize=8, loc="upper left")
fig.suptitle("The paper's network: performance and the bounds of Theorem 3.2 (α = 0.2)")
fig.tight_layout()
