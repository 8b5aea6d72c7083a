"""N−1 for a set of owners, standard variant: where each owner measures v_i = (Re V, Im V) matters.

The standard N−1 of ``retrofit grid operators`` (power flow re-solved, every G_i re-linearized) lets each owner measure
v_i in its own bus's frame (its bus voltage keeps its nominal angle).  This script judges the same loops with every
owner measuring in one common frame (the frame where the owners' angles keep their nominal values on average): a
frame turned by the change of an owner's angle is a different G_i to the rectifier of its retrofit controller.

Run: ``python examples/grid_operators_frames.py`` (about a minute on one core); prints the verdict counts per frame.
"""

from collections import Counter

from retrofit_control.analysis.modal_cache import modal_cache
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.workflows.grid.export import GRID_ALPHA, generator_index, nominal_system
from retrofit_control.workflows.grid.operators.n1 import judge_standard, n1_tasks
from retrofit_control.workflows.operators import design_operators

ps = nominal_system("ieee68")
gens = [generator_index(ps.grid, b) for b in (13, 14, 15, 16)]
designs = design_operators(split_at_generators(ps, gens).network, "bt8", alpha=GRID_ALPHA)
counts = {"own": Counter(), "common": Counter()}
for task in n1_tasks(ps, gens, [d.retrofit for d in designs]):
    for frame, count in counts.items():
        with modal_cache():
            v = judge_standard(task, frame=frame)
        if v.preexisting == "stable":
            count[v.verdict] += 1
for frame, count in counts.items():
    print(f"{frame} frame: {dict(sorted(count.items()))}")
