"""Several owners on one grid read by ANDES: the grid's DAE split at several machines at once (numpy only).

Each owner i holds one machine with its exciter, governor and PSS: G_i exactly as the single-machine split
:func:`~retrofit_control.model.power.andes_case.split_andes_generator` builds it (v_i = θ, V of its bus, w_i = the
power it injects at the operating-point voltage, u_i = the exciter's ``vref``, d_i = the governor's ``pref``; see
:mod:`~retrofit_control.model.power.andes_split`).  The rest of the grid R : (w_1, …, w_N) ↦ (v_1, …, v_N) holds every
other machine and the network: the DAE rows and variables of no owner, with each owner's Norton admittance (the
dependence of its injection on its terminal voltage at fixed states, part of Ḡ_i in the single split) added at its
bus, and the algebraic variables eliminated by the Schur complement, as for one machine (eqs. timesys and envsys of
the paper, one subsystem per owner).  The result is a :class:`~retrofit_control.model.multi.MultiNetwork`, so
everything written for several operators (:mod:`retrofit_control.analysis.multi`,
:mod:`retrofit_control.workflows.operators`) applies unchanged; owner i's environment Ḡ_i (everything outside G_i,
the other owners' machines included) is :meth:`~retrofit_control.model.multi.MultiNetwork.environment_of`, and it is
the single split's Ḡ_i (the same transfer function w_i → v_i).

The closure identity holds by construction and is checked (:func:`owners_closure_error`): the network of every G_i
closed with R is the grid's state matrix :attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.A` in the
owners' permutation and scaling.  The owners must not touch each other except through the rest: a machine whose
equations read another owner's variables (or whose states reach another owner's equations) is refused.  Like
:mod:`~retrofit_control.model.power.andes_split` this module never imports ANDES: it works on the loaded grid's
Jacobians and on the single splits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import DataError, ShapeError
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.power.andes_reduction import AndesGrid
from retrofit_control.model.power.andes_split import AndesSplit
from retrofit_control.model.systems import Environment


@dataclass(frozen=True)
class AndesOwners:
    """A grid read by ANDES split at several machines: :class:`~retrofit_control.model.power.owners.GridOwners` of a
    case read by ANDES.

    The same fields as ``GridOwners`` (the GUILDA grids of :mod:`~retrofit_control.model.power.owners`), so the
    several-operators code takes either; what differs: each owner's split is an
    :class:`~retrofit_control.model.power.andes_split.AndesSplit` (the owner's machine with its exciter, governor and
    PSS; v_i = θ, V of its bus rather than (Re V, Im V), w_i the power it injects rather than (δ_i, E_i), u_i the
    exciter's ``vref``, d_i the governor's setpoint), the states are those ANDES keeps
    (:attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.x_names`, not the GUILDA grid's whole state), a
    bus is ANDES's bus idx (the bus number of a PSS/E case), and the owners carry the loaded grid (:attr:`grid`), whose
    ANDES ``System`` :meth:`portable` drops for worker processes and the task cache.

    Attributes
    ----------
    network : MultiNetwork
        G_1 … G_N (one machine each, from the single splits) and the rest of the grid R.
    splits : tuple of AndesSplit
        The single-machine split of each owner (the same G_i; its Ḡ is the environment without the others'
        controllers).
    buses : tuple
        Bus of each owner's machine (ANDES's bus idx: the bus number of a PSS/E case).
    rest_states : numpy.ndarray of int
        Positions of R's states in :attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.x_names` (in
        ``GridOwners``: in the GUILDA grid's whole state).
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

    @property
    def grid(self) -> AndesGrid:
        """The grid split (that of every split)."""
        return self.splits[0].grid

    def portable(self) -> AndesOwners:
        """The same owners with the grid's ANDES ``System`` dropped (it does not pickle): numpy arrays and names
        only, what a task for a worker process or the task cache carries.  Everything here works on it; the
        finite differences of :func:`~retrofit_control.model.power.andes_case.input_check` need the ``System``.

        Returns
        -------
        AndesOwners
        """
        grid = replace(self.grid, system=None)
        return replace(self, splits=tuple(replace(s, grid=grid) for s in self.splits))


@dataclass(frozen=True)
class _Boundary:
    """One owner's coupling to everything outside G_i, in the grid's indices (the single split's, recomputed)."""

    x: np.ndarray  # G_i's states
    y: np.ndarray  # G_i's algebraic variables (eliminated inside G_i)
    vx: np.ndarray  # outside states G_i reads
    vy: np.ndarray  # outside algebraic variables G_i reads (the bus's a, v)
    rows: np.ndarray  # outside equations (x rows, then n_states + y rows) of Mx, Mv
    Mx: np.ndarray  # their coupling to x_G (y_G eliminated): w enters there
    Mv: np.ndarray  # their coupling to v through y_G: the machine's Norton admittance
    wrows: np.ndarray  # positions in ``rows`` where w enters
    sign: np.ndarray  # w = sign · Mx x_G on those rows (−1 on a bus's power balance)


def _boundary(grid: AndesGrid, split: AndesSplit) -> _Boundary:
    """The coupling of one owner's devices to the rest, as :func:`~.andes_split.split_jacobians` computes it."""
    xg = np.asarray(split.subsystem_states, dtype=int)
    devs = set(split.machine.devices) | {grid.x_owner[i] for i in xg}
    yg = np.array([i for i, o in enumerate(grid.y_owner) if o in devs], dtype=int)
    nx, ny = grid.n_states, len(grid.y_names)
    in_x, in_y = np.zeros(nx, bool), np.zeros(ny, bool)
    in_x[xg], in_y[yg] = True, True
    dep_x = (np.abs(grid.fx[xg]).sum(0) + np.abs(grid.gx[yg]).sum(0)) > 0
    dep_y = (np.abs(grid.fy[xg]).sum(0) + np.abs(grid.gy[yg]).sum(0)) > 0
    vx, vy = np.flatnonzero(dep_x & ~in_x), np.flatnonzero(dep_y & ~in_y)
    xo, yn = np.flatnonzero(~in_x), np.flatnonzero(~in_y)
    Gxx, Gyy = grid.gx[np.ix_(yg, xg)], grid.gy[np.ix_(yg, yg)]
    Gv = np.hstack([grid.gx[np.ix_(yg, vx)], grid.gy[np.ix_(yg, vy)]])
    Kx = np.vstack([grid.fx[np.ix_(xo, xg)], grid.gx[np.ix_(yn, xg)]])
    Ky = np.vstack([grid.fy[np.ix_(xo, yg)], grid.gy[np.ix_(yn, yg)]])
    if yg.size:
        lu = sla.lu_factor(Gyy)
        Mx, Mv = Kx - Ky @ sla.lu_solve(lu, Gxx), -Ky @ sla.lu_solve(lu, Gv)
    else:
        Mx, Mv = Kx, np.zeros((Kx.shape[0], vx.size + vy.size))
    tol = 1e-12 * max(1.0, np.abs(Mx).max(initial=0))
    wrows = np.flatnonzero(np.abs(Mx).max(axis=1) > tol)
    sign = np.array([-1.0 if (r >= xo.size and grid.y_names[yn[r - xo.size]].split(" ")[0] in ("a", "v")
                              and grid.y_owner[yn[r - xo.size]][0] == "Bus") else 1.0 for r in wrows])  # fmt: skip
    return _Boundary(x=xg, y=yg, vx=vx, vy=vy, rows=np.concatenate([xo, nx + yn]), Mx=Mx, Mv=Mv, wrows=wrows,
                     sign=sign)  # fmt: skip


def _whole_scaling(split: AndesSplit) -> np.ndarray:
    """The split's scaling in the grid's state order (it is that of the whole A for every machine)."""
    out = np.empty(split.scaling.size)
    out[split.permutation()] = split.scaling
    return out


def split_andes_owners(grid: AndesGrid, splits: Sequence[AndesSplit]) -> AndesOwners:
    """Several owners on the ANDES grid: the single splits' G_i and the rest of the grid R (module docstring).

    Parameters
    ----------
    grid : AndesGrid
        The grid (:func:`~retrofit_control.model.power.andes_case.load_andes_grid`).
    splits : sequence of AndesSplit
        One split of ``grid`` per owner (:func:`~retrofit_control.model.power.andes_case.split_andes_generator`),
        at least two, at different machines, all realized in the same coordinates (the default balanced ones).

    Returns
    -------
    AndesOwners

    Raises
    ------
    ShapeError
        Fewer than two splits, a machine twice, a split of another grid, or splits in different coordinates.
    DataError
        Two owners touch each other directly (one's equations read the other's variables), or an owner's
        coupling recomputed here differs from its split's Γ (the split and the grid do not belong together).
    """
    splits = tuple(splits)
    if len(splits) < 2:
        raise ShapeError(f"several owners need at least two machines, got {len(splits)}")
    keys = [(s.machine.model, s.machine.idx) for s in splits]
    if len(set(keys)) != len(keys):
        raise ShapeError(f"machines {keys}: a machine appears twice; give each owner's machine once")
    if any(s.grid is not grid for s in splits):
        raise ShapeError(f"every split must be of the grid {grid.name} given (split_andes_generator(grid, machine))")
    scale = _whole_scaling(splits[0])
    if any(not np.array_equal(_whole_scaling(s), scale) for s in splits[1:]):
        raise ShapeError("the splits are realized in different coordinates; split every machine with the same balance")
    bounds = [_boundary(grid, s) for s in splits]
    nx, ny = grid.n_states, len(grid.y_names)
    own_x, own_y = np.full(nx, -1), np.full(ny, -1)
    for i, b in enumerate(bounds):
        own_x[b.x], own_y[b.y] = i, i
    xr, yr = np.flatnonzero(own_x < 0), np.flatnonzero(own_y < 0)
    nr = xr.size
    # the rest's equations and variables, indexed by the grid's (x rows, then nx + y rows)
    where = np.full(nx + ny, -1)
    where[xr], where[nx + yr] = np.arange(nr), nr + np.arange(yr.size)
    owner_of = np.concatenate([own_x, own_y])
    full = np.vstack([np.hstack([grid.fx[np.ix_(xr, xr)], grid.fy[np.ix_(xr, yr)]]),
                      np.hstack([grid.gx[np.ix_(yr, xr)], grid.gy[np.ix_(yr, yr)]])])  # fmt: skip
    nw = sum(s.subsystem.dims.w for s in splits)
    nv = sum(s.subsystem.dims.v for s in splits)
    Ew, Sel = np.zeros((full.shape[0], nw)), np.zeros((nv, full.shape[0]))
    kw = kv = 0
    for s, b in zip(splits, bounds, strict=True):
        who = f"{s.machine.model} {s.machine.idx} (bus {s.machine.bus})"
        read = owner_of[np.concatenate([b.vx, nx + b.vy])]
        other = b.rows[owner_of[b.rows] >= 0]
        reach = np.abs(np.hstack([b.Mx, b.Mv])[owner_of[b.rows] >= 0]).max(initial=0)
        if (read >= 0).any() or reach > 1e-12 * max(1.0, np.abs(b.Mx).max(initial=0)):
            j = int(read[read >= 0][0]) if (read >= 0).any() else int(owner_of[other[0]])
            o = splits[j].machine
            raise DataError(f"{grid.name}: the owners {who} and {o.model} {o.idx} (bus {o.bus}) touch each other "
                            "directly (one's equations read the other's variables), not through the rest of the grid; "
                            "choose machines that meet only through the network")  # fmt: skip
        G = s.subsystem
        te_g = scale[b.x]
        Gamma = b.sign[:, None] * b.Mx[b.wrows] * te_g[None, :]
        if b.wrows.size != G.dims.w or not np.allclose(Gamma, G.Gamma, rtol=1e-12, atol=1e-14 * np.abs(Gamma).max()):
            raise DataError(f"{grid.name}: the coupling of {who} recomputed from the grid differs from its split's Γ; "
                            "give the splits of this grid (split_andes_generator(grid, machine))")  # fmt: skip
        rows = where[b.rows]  # every row of Mx, Mv is the rest's (checked above)
        vpos = where[np.concatenate([b.vx, nx + b.vy])]
        full[np.ix_(rows, vpos)] += b.Mv
        Ew[rows[b.wrows], kw + np.arange(b.wrows.size)] = b.sign
        Sel[kv + np.arange(vpos.size), vpos] = 1.0
        kw, kv = kw + b.wrows.size, kv + vpos.size
    sol = np.linalg.solve(full[nr:, nr:], np.hstack([full[nr:, :nr], Ew[nr:]]))
    To = grid.Tf[xr][:, None]
    Ae = (full[:nr, :nr] - full[:nr, nr:] @ sol[:, :nr]) / To
    Be = (Ew[:nr] - full[:nr, nr:] @ sol[:, nr:]) / To
    Ce = Sel[:, :nr] - Sel[:, nr:] @ sol[:, :nr]
    De = -Sel[:, nr:] @ sol[:, nr:]
    te = scale[xr]
    Ae, Be, Ce = Ae * te[None, :] / te[:, None], Be / te[:, None], Ce * te[None, :]
    buses = tuple(s.bus_number for s in splits)
    # named by bus as the GUILDA owners are, by ANDES idx where a bus holds two of them
    names = tuple(f"generator {b}" for b in buses) if len(set(map(str, buses))) == len(buses) else tuple(
        f"generator {s.machine.model} {s.machine.idx}" for s in splits)  # fmt: skip
    rest = Environment(Ae, Be, Ce, De, name=f"{grid.name} without the machines of {', '.join(names)}")
    net = MultiNetwork(subsystems=tuple(s.subsystem for s in splits), rest=rest, names=names,
                       info={"grid": grid.name, "buses": [str(b) for b in buses],
                             "machines": [f"{s.machine.model} {s.machine.idx}" for s in splits]})  # fmt: skip
    scaling = np.concatenate([*(scale[s.subsystem_states] for s in splits), te])
    return AndesOwners(network=net, splits=splits, buses=buses, rest_states=xr, scaling=scaling)


def owners_closure_error(owners: AndesOwners, reference: np.ndarray | None = None) -> float:
    """Relative distance of the owners' network without control from the grid's state matrix (eq. presys).

    Parameters
    ----------
    owners : AndesOwners
        From :func:`split_andes_owners`.
    reference : numpy.ndarray, optional
        The state matrix, states of :attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.x_names` (default
        the grid's :attr:`~retrofit_control.model.power.andes_reduction.AndesGrid.A`).

    Returns
    -------
    float
        ‖S⁻¹ A_net S − A[p, p]‖_F / ‖A‖_F, S the scaling and p :meth:`AndesOwners.permutation`, A_net every G_i
        closed with R (:func:`~retrofit_control.model.multi.network_lti`).
    """
    from retrofit_control.model.multi import network_lti

    A = owners.grid.A if reference is None else np.asarray(reference)
    p, t = owners.permutation(), owners.scaling
    phys = network_lti(owners.network).A * t[:, None] / t[None, :]
    Ap = A[np.ix_(p, p)]
    return float(np.linalg.norm(phys - Ap) / np.linalg.norm(Ap))


__all__ = ["AndesOwners", "owners_closure_error", "split_andes_owners"]
