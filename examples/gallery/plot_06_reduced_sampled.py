"""
A reduced, sampled controller
=============================

What an engineer installs is a low-order controller running on a clock.  Theorem 3.3 asks one thing of the
module controller: that K̂ stabilize G⁺ (eq. localstab).  So we reduce **K̂** — never K, whose rectifier must
stay a copy of G — re-prove that one thing, assemble K = K̂ ∘ XR again, and discretize it.  The sampled-data
loop (continuous G and Ḡ, sampled y, w, v, held u) is then judged exactly at the sample time, and the
largest stable sample time is located.  The paper's network at k_c = 4 with its 8-state model, α = 0.2:
the guide pages *Controllers an engineer can install* and *Digital implementation* measure the same
network.
"""

# %%
# Reduce K̂, keep the proof
# ------------------------
import warnings

import matplotlib.pyplot as plt
import numpy as np

import retrofit_control as rc

warnings.simplefilter("ignore", rc.errors.TruncationWarning)  # bt8 cuts between close Hankel values, as the paper does

net = rc.paper_network(kc=4.0)
G, E = net.subsystem, net.environment
model = rc.balanced_truncation(E, 8).model
khat = rc.design_hinf(G, model, alpha=0.2)
K = rc.retrofit_controller(G, khat, model)
orders, gammas, hinfs = [], [], []
for r in (khat.n_states, 12, 8, 5, 3):
    kr = khat if r == khat.n_states else rc.reduce_module_controller(G, khat, model, order=r)
    Kr = rc.retrofit_controller(G, kr, model)
    p = rc.evaluate_retrofit(G, E, Kr)
    orders.append(r)
    gammas.append(p.gamma_hat)
    hinfs.append(p.hinf)
    print(f"K̂ order {r:2d}: {Kr.stabilization.status}, K has {Kr.n_states} states, "
          f"γ̂⁺ = {p.gamma_hat:.4f}, ‖T_zd‖∞ = {p.hinf:.4f}")
khat5 = rc.reduce_module_controller(G, khat, model, order=5)
K5 = rc.retrofit_controller(G, khat5, model)

# %%
# Discretize and judge the sampled-data loop
# ------------------------------------------
Kd = rc.discretize_controller(K5, 0.02, "tustin")
v = rc.sampled_verdict(G, E, Kd)
print(f"Ts = {Kd.dt} s ({Kd.method}): {v.status}, spectral radius {v.spectral_radius:.6f}")
edges = {m: rc.stable_sample_time(G, E, K5, m) for m in ("tustin", "zoh")}
for m, e in edges.items():
    print(f"{m}: stable up to Ts = {e.sample_time:.4g} s ({e.limit_status} beyond)")

# %%
# The spectral radius of the sampled loop against Ts
# --------------------------------------------------
# Stable exactly when every eigenvalue of the loop's transition matrix is inside the unit circle.
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
ax1.plot(orders, gammas, "o-", label=r"$\hat\gamma^+$ (design model)")
ax1.plot(orders, hinfs, "s--", label=r"$\|T_{zd}\|_\infty$ (true network)")
ax1.invert_xaxis()
ax1.set_xlabel(r"order of $\hat K$")
ax1.set_title(r"reduced $\hat K$, each proven to stabilize $G^+$")
ax1.legend(fontsize=8)
for m, marker in [("tustin", "o"), ("zoh", "s")]:
    edge = edges[m].sample_time
    ts = np.linspace(0.1, 1.3, 13) * edge
    rho = [rc.sampled_verdict(G, E, rc.discretize_controller(K5, t, m)).spectral_radius for t in ts]
    ax2.plot(ts, rho, marker + "-", ms=4, label=m)
ax2.axhline(1.0, color="k", lw=0.8)
ax2.set_xlabel("sample time $T_s$ (s)")
ax2.set_ylabel(r"spectral radius $\rho$")
ax2.set_title(r"sampled-data loop, $\hat K$ of order 5")
ax2.legend(fontsize=8)
fig.tight_layout()
