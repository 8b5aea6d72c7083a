"""Several owners on one grid: the linearized grid split at several generators at once.

Each owner i holds one machine (with its AVR and PSS): G_i exactly as
:func:`~retrofit_control.model.power.linearize.split_at_generator` builds it (v_i = (Re V, Im V) of its bus,
w_i = (δ_i, E_i), u_i = u_avr, d_i = ΔP_m, z_i and y_i of its states), and the rest of the grid
R : (w_1, …, w_N) ↦ (v_1, …, v_N) holds every other machine and the network (its algebraic equations eliminated:
V = −g_V⁻¹(g_x x)).  The result is a :class:`~retrofit_control.model.multi.MultiNetwork`, so everything written
for several operators (:mod:`retrofit_control.analysis.multi`, :mod:`retrofit_control.workflows.operators`) applies
unchanged; owner i's environment Ḡ_i (everything outside G_i, the other owners' machines included) is
:meth:`~retrofit_control.model.multi.MultiNetwork.environment_of`.

The closure identity holds by construction and is tested: the network of every G_i closed with R is the grid's
state matrix (in the split's permutation and scaling).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ShapeError
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.power.dynamics import PowerSystem
from retrofit_control.model.power.linearize import GridSplit, Jacobians, jacobians, linearize, split_at_generator
from retrofit_control.model.systems import Environment


@dataclass(frozen=True)
class GridOwners:
    """The grid split at several generators: the network of owners and where each state sits.

    Attributes
    ----------
    network : MultiNetwork
        G_1 … G_N (one machine each) and the rest of the grid R.
    splits : tuple of GridSplit
        The single-generator split of each owner (the same G_i; its Ḡ is the environment without the others'
        controllers).
    buses : tuple of int
        Bus number of each owner's machine.
    rest_states : numpy.ndarray of int
        Whole-state positions of R's state.
    scaling : numpy.ndarray
        Physical state = scaling × realization state, in the order (x_1, …, x_N, x_R).
    """

    network: MultiNetwork
    splits: tuple
    buses: tuple
    rest_states: np.ndarray
    scaling: np.ndarray

    def permutation(self) -> np.ndarray:
        """Whole-state positions of the state (x_1, …, x_N, x_R) of the network without control."""
        return np.concatenate([*(s.subsystem_states for s in self.splits), self.rest_states])


def split_at_generators(
    system: PowerSystem,
    generators: Sequence[int],
    *,
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    jac: Jacobians | None = None,
) -> GridOwners:
    """Split the linearized grid at the machines ``generators`` (0-based indices), one owner each.

    Parameters
    ----------
    system : PowerSystem
        The grid at its operating point.
    generators : sequence of int
        Machine indices (0-based), at least two, distinct.
    y, z : sequence of str, optional
        States measured by y and weighted in z of every owner (as for
        :func:`~retrofit_control.model.power.linearize.split_at_generator`).
    jac : Jacobians, optional
        The DAE Jacobians, when already computed.

    Returns
    -------
    GridOwners

    Raises
    ------
    ShapeError
        Fewer than two machines, a machine twice, an index out of range or a machine without AVR.
    """
    gens = [int(k) for k in generators]
    if len(gens) < 2:
        raise ShapeError(f"several owners need at least two generators, got {len(gens)}")
    if len(set(gens)) != len(gens):
        raise ShapeError(f"generators {gens}: a machine appears twice; give each owner's machine once")
    J = jacobians(system) if jac is None else jac
    first = split_at_generator(system, gens[0], y=y, z=z, jac=J)
    scale = first.state_scale  # from the balancing of the whole grid matrix: the same for every owner
    splits: list[GridSplit] = [first] + [split_at_generator(system, k, y=y, z=z, jac=J, scale=scale) for k in gens[1:]]
    L = linearize(system)
    owned = np.concatenate([s.subsystem_states for s in splits])
    so = np.setdiff1d(np.arange(L.A.shape[0]), owned)
    g = system.grid.generators
    wcols, vrows = [], []
    for s in splits:
        names = [n.split("[")[0] for n in s.state_names]
        wcols += [int(s.subsystem_states[names.index("delta")]), int(s.subsystem_states[names.index("E")])]
        bus = int(g.bus[s.generator])
        vrows += [2 * bus, 2 * bus + 1]
    H_gx = -np.linalg.solve(J.g_V, np.hstack([J.g_x[:, so], J.g_x[:, wcols]]))
    Hxo, Hw = H_gx[:, : so.size], H_gx[:, so.size :]
    fVo = J.f_V[so]
    te = scale[so]
    Ae = (J.f_x[np.ix_(so, so)] + fVo @ Hxo) * te[None, :] / te[:, None]
    Be = (fVo @ Hw) / te[:, None]
    Ce = Hxo[vrows] * te[None, :]
    De = Hw[vrows]
    buses = tuple(int(s.bus_number) for s in splits)
    rest = Environment(Ae, Be, Ce, De, name=f"{system.grid.name} without the machines at buses {list(buses)}")
    net = MultiNetwork(subsystems=tuple(s.subsystem for s in splits), rest=rest,
                       names=tuple(f"generator {b}" for b in buses),
                       info={"grid": system.grid.name, "buses": list(buses)})  # fmt: skip
    scaling = np.concatenate([*(scale[s.subsystem_states] for s in splits), te])
    return GridOwners(network=net, splits=tuple(splits), buses=buses, rest_states=so, scaling=scaling)


__all__ = ["GridOwners", "split_at_generators"]
