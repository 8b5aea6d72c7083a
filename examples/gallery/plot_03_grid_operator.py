"""
A grid operator's workflow, part 1: export, identify, design behind a limit, check, N−1
=======================================================================================

The owner of generator 13 of the IEEE 68-bus grid has a model of their own machine (with its AVR and PSS)
and no model of the grid.  With the ``retrofit`` command (called here through
``retrofit_control.cli.main``, exactly as on a shell):

1. ``retrofit grid export`` writes the case: the machine G, the true environment (for evaluation only) and
   200 s of measured (w, v) on the running grid;
2. ``retrofit identify`` identifies Ḡ_apx from that record, with its validation report;
3. ``retrofit design`` designs the retrofit controller behind the exciter limit abs(u) ≤ 0.1 p.u.;
4. ``retrofit check`` judges it against random admissible environments;
5. ``retrofit grid contingencies`` judges it on every single-branch outage (N−1) and a load step.

The faults and the machine's own disturbance on the nonlinear grid are part 2.  Everything is written into a
temporary folder.
"""

# %%
# 1. Export the case
# ------------------
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from retrofit_control import cli

work = Path(tempfile.mkdtemp(prefix="retrofit-grid-"))
case = work / "case13"
assert cli.main(["grid", "export", "ieee68", "--generator", "13", "--model", "identified", "--limit", "0.1",
                 "--out", str(case)]) == 0
print(sorted(p.name for p in case.iterdir()))

# %%
# 2. Identify Ḡ_apx from the record
# ---------------------------------
# ``--truth`` adds the true modeling error to the validation report (an operator would not have it).  The
# advice says the record is short and noisy for this order: a poor model, which costs performance, never
# stability.
assert cli.main(["identify", str(case / "data.npz"), "--out", str(case / "model.npz"),
                 "--truth", str(case / "environment.npz")]) == 0
validation = json.loads((case / "model_validation.json").read_text())
fr = validation["frequency_response"]
print(f"order {validation['order']}, held-out fit {validation['holdout']['fit_mean']:.2f}, "
      f"‖Ḡ − Ḡ_apx‖∞ = {validation['error']['hinf']:.3f} (‖Ḡ‖∞ = {validation['error']['truth_hinf']:.3f})")

fig, ax = plt.subplots(figsize=(7, 3.4))
for key, label in [("sigma_max_truth", "Ḡ (truth)"), ("sigma_max_model", "Ḡ_apx (identified)"),
                   ("sigma_max_error", "Ḡ − Ḡ_apx")]:
    ax.loglog(fr["frequencies"], fr[key], label=label)
ax.axvline(fr["record_frequency"], color="0.6", ls=":", lw=1)
ax.set_xlabel("frequency (rad/s)")
ax.set_ylabel(r"$\sigma_{\max}$")
ax.set_title("The identified environment model of generator 13 (dotted: 2π / record length)")
ax.legend(fontsize=8)
fig.tight_layout()

# %%
# 3. Design behind the limit
# --------------------------
# The case file now names the identified model (``[model] kind = "file"``); its ``[actuator]`` section
# holds the limit.
text = (case / "case.toml").read_text()
text = text.replace('kind = "identified"', 'kind = "file"').replace('file = "data.npz"', 'file = "model.npz"')
text = "\n".join(line for line in text.splitlines() if not line.startswith("order ="))
(case / "case.toml").write_text(text + "\n")
design = work / "design13"
assert cli.main(["design", str(case / "case.toml"), "--out", str(design), "--no-figures"]) == 0
report = json.loads((design / "report.json").read_text())
print("certificate:", report["actuator"]["certificate"]["kind"] if report.get("actuator") else None)

# %%
# 4. Check against random admissible environments
# -----------------------------------------------
# Exit status 0: every loop proven stable (1: one proven unstable, 4: undecided).
status = cli.main(["check", str(case / "case.toml"), "--controller", str(design / "controller.npz"),
                   "--environments", "4", "--json", str(work / "check.json")])
check = json.loads((work / "check.json").read_text())
print("exit", status, check["verdict"])

# %%
# 5. N−1: every single-branch outage, and a load step
# ---------------------------------------------------
# Each outage changes the environment and leaves G as it is (the held variant: generator 13's bus keeps
# its voltage phasor), so Theorem 3.3 applies to every admissible case.
status = cli.main(["grid", "contingencies", "ieee68", "--generator", "13", "--controller",
                   str(design / "controller.npz"), "--json", str(work / "n1.json")])
n1 = json.loads((work / "n1.json").read_text())
summary = n1["summary"]
print(f"exit {status}: {summary['admissible']} admissible of {summary['cases']}, retrofit proven stable in "
      f"{summary['retrofit_stable']}, worst ‖T_zd‖∞ {summary['worst_retrofit_hinf']:.3g} "
      f"(no control {summary['worst_none_hinf']:.3g})")

# %%
# The N−1 table, drawn
# --------------------
rows = [r for r in n1["rows"] if r.get("admissible")]
names = [r["name"] for r in rows]
fig, ax = plt.subplots(figsize=(9, 3.8))
for label, key in [("no control", "none"), ("retrofit", "retrofit"), ("simple", "simple")]:
    ax.plot(np.arange(len(rows)), [(r[key] or {}).get("hinf", np.nan) for r in rows], ".", label=label)
ax.set_yscale("log")
ax.set_xlabel(f"admissible case (of {len(n1['rows'])}: outages, the load step, the nominal grid)")
ax.set_ylabel(r"$\|T_{zd}\|_\infty$")
ax.set_title("Generator 13 with an identified model, behind abs(u) ≤ 0.1: every N−1 case")
ax.legend()
fig.tight_layout()
