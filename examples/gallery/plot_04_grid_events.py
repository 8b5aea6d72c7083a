"""
A grid operator's workflow, part 2: a fault and the machine's own disturbance
=============================================================================

The design that did no harm at every fault of the 68-bus study: generator 13's retrofit controller on the
grounded environment model (G⁺ Hurwitz), behind abs(u) ≤ 0.1 p.u. with model-recovery anti-windup, the polar
reading of v and a ride-through hold (u = 0 while abs(V₁₃) < 0.8 p.u. and 2 s after).  Its certificate is
*global*: stable for every admissible environment, every limit and every hold.  We run the nonlinear grid
(the DAE, not the linearization) through

* the machine's own disturbance, a step of 10 % of its P_m (d of the exported case, what the design is for),
* a three-phase fault at the strongest neighbour bus, cleared after 70 ms by tripping a branch (d = 0: a
  grid-side event, where the controller must do no harm).

This is what ``retrofit grid events ieee68 --generators 13`` does for every variant; here, with the Python
API, for the one configuration.
"""

# %%
# The design, from the split of the grid at generator 13
# -------------------------------------------------------
import matplotlib.pyplot as plt
import numpy as np

import retrofit_control as rc
from retrofit_control.analysis.grid_simulation import (
    FaultScenario,
    MechanicalPowerScenario,
    simulate_disturbance,
    simulate_fault,
)
from retrofit_control.model.power.linearize import split_at_generator
from retrofit_control.model.power.network import compensation_bus
from retrofit_control.workflows.grid.events import first_synchronous_fault
from retrofit_control.workflows.grid.export import nominal_system

ps = nominal_system("ieee68")
grid = ps.grid
k = next(i for i in range(grid.n_generators) if grid.generator_bus_number(i) == 13)
split = split_at_generator(ps, k)
G, E = split.subsystem, split.environment
model = rc.grounded_reduction(E, 8, G).model
K = rc.retrofit_controller(G, rc.design_hinf(G, model, alpha=0.05), model)
S = rc.saturated_controller(G, K, limit=0.1, anti_windup="model_recovery",
                            ride_through=rc.RideThrough(voltage=0.8, hold=2.0))
print(S.certificate.kind, S.certificate.verdict, "-", S.certificate.reason)

# %%
# The machine's own disturbance: ΔP_m = 10 % of P_m at t = 1 s
# ------------------------------------------------------------
tol = {"rtol": 1e-5, "atol": 1e-7}
step = MechanicalPowerScenario(generator=k, size=0.1 * float(ps.Pm[k]), t_start=1.0, t_end=20.0)
none_step = simulate_disturbance(ps, step, **tol)
ctrl_step = simulate_disturbance(ps, step, controller=S, generator=k, **tol)
print(f"peak abs(Δω_13): no control {np.abs(none_step.omega[:, k]).max():.2e}, "
      f"retrofit {np.abs(ctrl_step.omega[:, k]).max():.2e}; saturated {ctrl_step.time_saturated:.2f} s")

# %%
# A fault at the strongest neighbour bus, cleared by a trip
# ---------------------------------------------------------
# The first adjacent branch after whose trip the uncontrolled grid keeps synchronism.
b = int(grid.generators.bus[k])
f = compensation_bus(grid, b)
candidates = [FaultScenario(bus=f, trip=i, t_fault=1.0, t_clear=1.07, t_end=20.0) for i in range(grid.n_branches)
              if f in (int(grid.branch_from[i]), int(grid.branch_to[i]))
              and b not in (int(grid.branch_from[i]), int(grid.branch_to[i]))]
fault, none_fault, _ = first_synchronous_fault(grid, candidates, lambda sc: simulate_fault(ps, sc, **tol))
ctrl_fault = simulate_fault(ps, fault, controller=S, generator=k, **tol)
ratio = np.abs(ctrl_fault.omega).max(axis=0) / np.abs(none_fault.omega).max(axis=0)
print(f"fault at bus {int(grid.bus_numbers[fault.bus])}, trip {grid.branch_label(fault.trip)}; "
      f"held {np.sum(ctrl_fault.held) * (ctrl_fault.t[1] - ctrl_fault.t[0]):.2f} s; "
      f"largest peak abs(Δω) ratio over the 16 machines (retrofit / no control) {ratio.max():.4f}")

# %%
# The runs
# --------
fig, axes = plt.subplots(2, 2, figsize=(10, 5.5), sharex=True)
for col, (name, r0, r1) in enumerate([("ΔP_m step at generator 13", none_step, ctrl_step),
                                      (f"fault at bus {int(grid.bus_numbers[fault.bus])}", none_fault, ctrl_fault)]):
    axes[0, col].plot(r0.t, r0.omega[:, k], color="0.55", label="no control")
    axes[0, col].plot(r1.t, r1.omega[:, k], label="retrofit, abs(u) ≤ 0.1")
    axes[0, col].set_title(name)
    axes[0, col].set_ylabel(r"$\Delta\omega_{13}$ (p.u.)")
    axes[1, col].plot(r1.t, r1.u_raw, color="tab:orange", lw=1, label="command")
    axes[1, col].plot(r1.t, r1.u, color="tab:blue", label="applied")
    axes[1, col].set_ylabel(r"$u_{avr}$ (p.u.)")
    axes[1, col].set_xlabel("time (s)")
axes[0, 0].legend(fontsize=8)
axes[1, 0].legend(fontsize=8)
fig.suptitle("The nonlinear 68-bus grid, generator 13 retrofitted (grounded model, model recovery, ride-through)")
fig.tight_layout()
