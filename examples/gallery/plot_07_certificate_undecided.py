"""
Reading the certificate, and an UNDECIDED verdict
=================================================

Every loop the package judges gets a three-valued verdict — ``stable`` (proven), ``unstable`` (proven) or
``undecided`` — with the reason, never a false "stable".  We read

1. the verdict of a retrofit loop, judged block by block on the cascade of Theorem 3.3 (eq. sstzd): the
   upstream block (G⁺ with K̂) and the pre-existing network;
2. the certificate of a controller behind an actuator limit: *global* with model-recovery anti-windup on a
   Hurwitz G⁺, *regional* (a ball of initial states) without;
3. a controller whose extra states have eigenvalues exactly on the imaginary axis (characteristic polynomial
   x⁴ + 3x² + 1): exact arithmetic proves the loop not asymptotically stable (``retrofit check`` exit 1);
   with the exact path switched off, as a test of the package does, ball arithmetic cannot place them on
   either side of the axis, and the verdict is UNDECIDED (exit 4) — not "stable".

The paper's network at k_c = 4, α = 0.2 for 1 and 2 (the numbers of the guide page *Actuator limits*), the
package's 10-mass chain (``chain_network(10, 3)``: masses 0–2 retrofitted) for 3, a small loop on which ball
arithmetic at 512 bits is quick; the guide page
*Stability verdicts* explains every step.
"""

# %%
# 1. The verdict of a retrofit loop
# ---------------------------------
import matplotlib.pyplot as plt
import numpy as np
from scipy.linalg import block_diag

import retrofit_control as rc
from retrofit_control.linalg import flint
from retrofit_control.model.oscillators import chain_network

net = rc.paper_network(kc=4.0)
G, E = net.subsystem, net.environment
model = net.static_model()
K = rc.retrofit_controller(G, rc.design_hinf(G, model, alpha=0.2), model)
p = rc.evaluate_retrofit(G, E, K)
print(p.status, "|", p.reason)
print("certified path needed:", p.verdict.certified, "| modes set aside:", p.verdict.hidden)

# %%
# 2. Certificates behind a limit
# ------------------------------
S = rc.saturated_controller(G, K, limit=0.02)
print(S.certificate.kind, S.certificate.verdict, "|", S.certificate.reason[:160], "…")
bt2 = rc.balanced_truncation(E, 2).model  # un-grounds G⁺: model recovery is refused, no anti-windup gives a ball
K2 = rc.retrofit_controller(G, rc.design_hinf(G, bt2, alpha=0.2), bt2)
S2 = rc.saturated_controller(G, K2, limit=0.02, anti_windup="none")
print(S2.certificate.kind, f"ball radius {S2.certificate.region['radius']:.1e}")

# %%
# 3. Eigenvalues exactly on the axis: proven unstable, or UNDECIDED without exact arithmetic
# ------------------------------------------------------------------------------------------
chain = chain_network(10, 3)  # masses 0-2 are G, 3-9 the environment
Gc, Ec = chain.subsystem, chain.environment
bt2c = rc.balanced_truncation(Ec, 2).model
Kc = rc.retrofit_controller(Gc, rc.design_hinf(Gc, bt2c, alpha=0.2), bt2c)
axis = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -3, 0]], dtype=float)  # x⁴ + 3x² + 1
L = Kc.lti
bad = rc.LTI(block_diag(L.A, axis), np.vstack([L.B, np.zeros((4, L.B.shape[1]))]),
             np.hstack([L.C, np.zeros((L.C.shape[0], 4))]), L.D)
print("the chain's retrofit loop:", rc.evaluate_retrofit(Gc, Ec, Kc).status)
exact = rc.evaluate_loop(Gc, Ec, bad)
print("with the axis states, exact path:", exact.status, "|", exact.reason[:150], "…")
saved = flint.EXACT_LIMIT
flint.EXACT_LIMIT = 0  # ball arithmetic only (what tests/system/test_check_verdicts.py does)
try:
    balls = rc.evaluate_loop(Gc, Ec, bad)
finally:
    flint.EXACT_LIMIT = saved
print("ball arithmetic only:", balls.status, "|", balls.reason[:150], "…")

# %%
# The spectra, drawn
# ------------------
cas = rc.cascade(Gc, Ec, Kc)
up = np.linalg.eigvals(cas.upstream.A)
pre = np.linalg.eigvals(cas.downstream.A)
extra = np.linalg.eigvals(axis)
fig, ax = plt.subplots(figsize=(8, 4.2))
ax.plot(pre.real, pre.imag, "o", mfc="none", label="pre-existing network (downstream block)")
ax.plot(up.real, up.imag, "x", label=r"upstream block: $G^+$ with $\hat K$")
ax.plot(extra.real, extra.imag, "*", ms=12, color="tab:red", label="appended controller states (on the axis)")
ax.axvline(0.0, color="k", lw=0.8)
ax.set_xlim(min(up.real.min(), pre.real.min()) * 1.1, 0.5)
ax.set_xlabel(r"Re $\lambda$")
ax.set_ylabel(r"Im $\lambda$")
ax.set_title(f"the chain: retrofit loop {rc.evaluate_retrofit(Gc, Ec, Kc).status}; "
             f"with axis states {exact.status} (exact), {balls.status} (balls)")
ax.legend(fontsize=8, loc="upper left")
fig.tight_layout()
