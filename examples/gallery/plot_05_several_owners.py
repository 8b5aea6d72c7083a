"""
Several owners on one grid
==========================

Two owners of the 68-bus grid — generators 13 and 15 — each design a retrofit controller alone,
from their own machine and their own model of their own environment (which holds the other owners' machines,
with or without their controllers).  Nobody coordinates, and yet every subset of the controllers is
proven stable together, each owner's environment does not change when the others switch theirs on, and each
keeps what it gained alone: the retrofit controller leaves the interconnection as it found it (the paper's
NOTE after Theorem 3.2).  The simple controllers u = K̂(y, w), designed from the same models, are the contrast.

``retrofit grid operators ieee68 --generators 13,15`` runs it (here through ``retrofit_control.cli.main``);
the guide's measurement with four owners is in *Power systems*.
"""

# %%
# Run the owners
# --------------
import json
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from retrofit_control import cli

out = Path(tempfile.mkdtemp(prefix="retrofit-owners-")) / "owners"
status = cli.main(["grid", "operators", "ieee68", "--generators", "13,15", "--out", str(out)])
res = json.loads((out / "results.json").read_text())
print("exit", status, "| subsets:", {"+".join(s["members"]): s["verdict"] for s in res["retrofit"]})
print(f"closure (owners' network against the grid's A): {res['closure']:.1e}; "
      f"grid eigenvalues kept by the retrofit set to {res['preexisting_kept']['retrofit']:.1e}, "
      f"by the simple set to {res['preexisting_kept']['simple']:.1e}")

# %%
# What each owner gains, alone and with the others
# ------------------------------------------------
for g in res["gain"]:
    print(f"{g['owner']:>14}: ‖T_zd‖∞ no control {g['no_control']:.3g}, alone {g['alone']:.3g}, "
          f"with all {g['together']:.3g} (gain {g['gain']:.1f}×)")

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
x = np.arange(len(res["gain"]))
for dx, key, label in [(-0.25, "no_control", "no control"), (0.0, "alone", "own controller alone"),
                       (0.25, "together", "both controllers")]:
    ax1.bar(x + dx, [g[key] for g in res["gain"]], width=0.25, label=label)
ax1.set_xticks(x, [g["owner"] for g in res["gain"]])
ax1.set_yscale("log")
ax1.set_ylabel(r"own $\|T_{z_i d_i}\|_\infty$")
ax1.legend(fontsize=8)
ax1.set_title("each owner's own performance")
for name, marker in [("no control", "o"), ("retrofit", "x"), ("simple", "+")]:
    rows = res["modes"][name]
    ax2.plot([r["frequency_hz"] for r in rows], [100 * r["damping"] for r in rows], marker, label=name, ms=7)
ax2.axhline(5, color="0.6", ls=":", lw=1)
ax2.set_xlabel("frequency (Hz)")
ax2.set_ylabel("damping ratio (%)")
ax2.set_title("least damped modes of the grid")
ax2.legend(fontsize=8)
fig.tight_layout()
