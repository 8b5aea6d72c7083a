"""A 10-mass chain written in python-control, as a new user would (the README's example).

Masses 0–2 are the subsystem G (u at masses 1, 2; d at mass 0; y = θ1, θ2; z = θ̇0..θ̇2; w = θ2), masses
3–9 the environment Ḡ, coupled by the spring 2–3: v = θ3 − θ2.  Every mass has a spring to the ground
(k0) and a damper (c).
"""

from __future__ import annotations

import control as ct
import numpy as np

from retrofit_control.model.systems import Subsystem

G_INPUTS = {"v": ["v"], "d": ["d"], "u": ["u1", "u2"]}
G_OUTPUTS = {"w": ["w"], "y": ["th1", "th2"], "z": ["om0", "om1", "om2"]}


def chain(n: int, k: float = 1.0, k0: float = 0.5, c: float = 0.2) -> np.ndarray:
    """State matrix of n masses in a row: springs k between neighbours, k0 to the ground, dampers c."""
    lap = k * (np.diag([1.0] + [2.0] * (n - 2) + [1.0]) - np.eye(n, k=1) - np.eye(n, k=-1)) + k0 * np.eye(n)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-lap, -c * np.eye(n)]])


def subsystem_ss() -> ct.StateSpace:
    """G as a labelled control.StateSpace (inputs v, d, u1, u2; outputs w, th1, th2, om0..om2)."""
    eye = np.eye(6)
    return ct.ss(chain(3), eye[:, [5, 3, 4, 5]], eye[[2, 1, 2, 3, 4, 5]], 0, inputs=["v", "d", "u1", "u2"],
                 outputs=["w", "th1", "th2", "om0", "om1", "om2"])


def environment_ss() -> ct.StateSpace:
    """Ḡ : w → v as a control.StateSpace (masses 3–9; mass 3 also hangs on the coupling spring)."""
    A = chain(7)
    A[7, 0] -= 1.0
    return ct.ss(A, np.eye(14)[:, [7]], np.eye(14)[[0]], -1.0, inputs="w", outputs="v")


def subsystem() -> Subsystem:
    """G split into its signal groups."""
    return Subsystem.from_statespace(subsystem_ss(), inputs=G_INPUTS, outputs=G_OUTPUTS, name="chain G")


def network_ss() -> ct.StateSpace:
    """The whole chain as the user's plant: inputs d, u1, u2; outputs om0..om2, th1, th2, w, v."""
    G, E = subsystem_ss(), environment_ss()
    return ct.interconnect([G, E], inplist=["d", "u1", "u2"], outlist=["om0", "om1", "om2", "th1", "th2", "w", "v"],
                           inputs=["d", "u1", "u2"], outputs=["om0", "om1", "om2", "th1", "th2", "w", "v"])
