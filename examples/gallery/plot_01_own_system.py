"""
From ``control.ss`` to a checked, simulated controller
======================================================

A python-control user's own system: a chain of ten masses (a platoon, or the floors of a building), of
which we own the first three (the subsystem G) and know nothing of the other seven (the environment Ḡ).
We write G as a ``control.StateSpace``, split its signals into the groups of the paper's eq. (locsys), design
a retrofit controller from G and a two-state model Ḡ_apx, check it against random admissible environments
(Definition 2.1) and simulate the impulse response, whose two parts ẑ and ž are the cascade of Theorem 3.1
(eq. sstzd).  The numbers are those of the README and of the guide page *Your own model*.
"""

# %%
# The system, in python-control
# -----------------------------
# x = (θ, θ̇) of each mass; springs ``k`` in a row, ``k0`` to the ground, dampers ``c``.  The spring between
# masses 2 and 3 couples us to the environment: v is its force on mass 2, w = θ₂ what the environment sees.
import control as ct
import matplotlib.pyplot as plt
import numpy as np

import retrofit_control as rc


def chain(n, k=1.0, k0=0.5, c=0.2):
    L = k * (np.diag([1.0] + [2.0] * (n - 2) + [1.0]) - np.eye(n, k=1) - np.eye(n, k=-1)) + k0 * np.eye(n)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-L, -c * np.eye(n)]])


I = np.eye(6)
G_ss = ct.ss(chain(3), I[:, [5, 3, 4, 5]], I[[2, 1, 2, 3, 4, 5]], 0, inputs=["v", "d", "u1", "u2"],
             outputs=["w", "th1", "th2", "om0", "om1", "om2"])
Ae = chain(7)
Ae[7, 0] -= 1.0  # the coupling spring also pulls mass 3
E_ss = ct.ss(Ae, np.eye(14)[:, [7]], np.eye(14)[[0]], -1.0, inputs="w", outputs="v")  # v = θ3 − θ2

G = rc.Subsystem.from_statespace(G_ss, inputs={"v": ["v"], "d": ["d"], "u": ["u1", "u2"]},
                                 outputs={"w": ["w"], "y": ["th1", "th2"], "z": ["om0", "om1", "om2"]})
print(G.dims)
print(rc.check_admissible(G, E_ss).message)

# %%
# Design: a model of the environment, K̂ for G⁺, K = K̂ ∘ XR
# -----------------------------------------------------------
# Any model will do for stability (Theorem 3.3); a better one gives a smaller ž (Theorem 3.2).
model = rc.balanced_truncation(E_ss, 2).model
K = rc.retrofit_controller(G, rc.design_hinf(G, model), model)
perf = rc.evaluate_retrofit(G, E_ss, K)
print(f"stable: {perf.stable}, bounds hold: {perf.bounds_hold}, ‖T_zd‖∞ = {perf.hinf:.3f} "
      f"(γ̂⁺ = {perf.gamma_hat:.3f}, γ̌⁺ = {perf.gamma_check:.3f}); no control {rc.evaluate_loop(G, E_ss).hinf:.3f}")
print(K)

# %%
# Checked: environments we did not design for
# -------------------------------------------
# Random admissible environments (every one keeps the network without control stable) — the controller was
# designed without any of them, and each retrofit loop is proven stable (a three-valued verdict, see the
# guide page *Stability verdicts*).
draws = rc.random_environments(G, 12, seed=0)
verdicts = [(r.family, rc.evaluate_loop(G, r.environment, K)) for r in draws]
for family, loop in verdicts[:4]:
    print(f"{family:14s} {loop.status:8s} max Re λ = {loop.max_real:+.4f}")
print(sum(loop.status == "stable" for _, loop in verdicts), "of", len(verdicts), "proven stable")

# %%
# Simulated: the impulse response and its cascade
# ------------------------------------------------
# ``rc.simulate`` returns z from the loop itself, and ẑ (upstream: G⁺ with K̂) and ž (downstream: the
# modeling error Δ driving the network) from the cascade; z = ẑ + ž holds to rounding.
t = np.linspace(0.0, 40.0, 801)
r = rc.simulate(G, E_ss, K, t, impulse=0)
r0 = rc.simulate(G, E_ss, None, t, impulse=0)
print(f"max abs(z − ẑ − ž) = {np.abs(r.z - r.zhat - r.zcheck).max():.1e}")

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
ax1.plot(t, r0.z[:, 0], color="0.6", label="no control")
ax1.plot(t, r.z[:, 0], label="retrofit control")
ax1.set_ylabel(r"$z_0 = \dot\theta_0$")
ax1.legend(loc="upper right")
ax2.plot(t, r.zhat[:, 0], label=r"$\hat z$ (upstream: $G^+$ with $\hat K$)")
ax2.plot(t, r.zcheck[:, 0], label="ž (downstream: Δ through the network)")
ax2.set_xlabel("time (s)")
ax2.set_ylabel("cascade")
ax2.legend(loc="upper right")
fig.suptitle("Impulse at d: the 10-mass chain, masses 0–2 retrofitted")
fig.tight_layout()
