"""Oscillator networks of several operators: one oscillator graph, several subsystems' node sets.

:func:`multi_oscillator_network` builds a :class:`~retrofit_control.model.multi.MultiNetwork` from a graph
with the conventions of :mod:`retrofit_control.model.oscillators` (state (θ, θ̇), w = θ at boundary nodes,
v the coupling forces from outside the subsystem); :func:`operators_graph` / :func:`operators_network` is the
enlarged grid of the study (2–4 copies of the paper's subsystem on different sides of a larger grid).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np

from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.oscillators import PAPER_SUBSYSTEM_EDGES, node_attribute, oscillator_network
from retrofit_control.model.systems import Environment, Subsystem


@dataclass(frozen=True)
class OperatorNodes:
    """The nodes and ports of one operator's subsystem in an oscillator graph (as in
    :func:`~retrofit_control.model.oscillators.oscillator_network`).

    Attributes
    ----------
    nodes : tuple
        The subsystem's nodes, in state order.
    u_nodes, d_nodes, y_nodes : tuple
        Nodes with a control input, a disturbance, a measurement (θ, θ̇).
    z_nodes : tuple or None
        Nodes in z = θ̇ (default all).
    boundary_nodes : tuple or None
        Nodes with w = θ and v (default: those linked outside the subsystem).
    name : str or None
    """

    nodes: tuple
    u_nodes: tuple
    d_nodes: tuple
    y_nodes: tuple
    z_nodes: tuple | None = None
    boundary_nodes: tuple | None = None
    name: str | None = None


def multi_oscillator_network(
    graph: nx.Graph,
    operators: Sequence[OperatorNodes],
    *,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 5.0,
) -> MultiNetwork:
    """Several operators' subsystems in one oscillator graph (Section 2.3 conventions), and the rest.

    Each subsystem is built exactly as :func:`~retrofit_control.model.oscillators.oscillator_network` builds
    one (state (θ, θ̇) of its nodes, w = θ at its boundary nodes, v the coupling forces from outside it).
    The rest R has the state (θ, θ̇) of the nodes in no subsystem; its output v_i at a boundary node b of
    G_i is Σ_{j ∉ G_i} K_bj (θ_j − θ_b), where a neighbour j in another subsystem G_k is a boundary node of
    G_k, so that θ_j is part of w_k (the feedthrough block D_ik).

    Parameters
    ----------
    graph : networkx.Graph
        Nodes may carry ``M`` and ``D``, edges ``K`` (missing: ``inertia``, ``damping``, ``coupling``).
    operators : sequence of OperatorNodes
        Disjoint node sets, at least two.
    inertia : float
        Node inertia M where a node has no ``M`` attribute.
    damping : float
        Node damping D where a node has no ``D`` attribute.
    coupling : float
        Edge weight K where an edge has no ``K`` attribute (set on ``graph`` in place).

    Returns
    -------
    MultiNetwork
        ``info`` holds the node sets.

    Raises
    ------
    ShapeError
        Node sets overlap, name unknown nodes, or ports outside their subsystem.
    """
    ops = list(operators)
    if len(ops) < 2:
        raise ShapeError(f"give at least two operators' node sets, got {len(ops)}")
    seen: set = set()
    for op in ops:
        overlap = seen & set(op.nodes)
        if overlap:
            raise ShapeError(f"node(s) {sorted(overlap, key=str)} belong to two subsystems; node sets must be disjoint")
        seen |= set(op.nodes)
    for _, _, data in graph.edges(data=True):
        data.setdefault("K", coupling)
    subs, bnds, names = [], [], []
    for k, op in enumerate(ops):
        one = oscillator_network(
            graph, op.nodes, u_nodes=op.u_nodes, d_nodes=op.d_nodes, y_nodes=op.y_nodes, z_nodes=op.z_nodes,
            boundary_nodes=op.boundary_nodes, inertia=inertia, damping=damping, coupling=coupling,
        )
        name = op.name or f"G{k + 1}"
        subs.append(Subsystem(**{m: getattr(one.subsystem, m) for m in ("A", "B", "L", "W", "Gamma", "S", "C")}, name=name))
        bnds.append(one.boundary_nodes)
        names.append(name)
    owner = {v: k for k, op in enumerate(ops) for v in op.nodes}
    rest_nodes = [v for v in graph.nodes if v not in owner]
    # stacked boundary index: (operator, node) -> column of w / row of v
    col: dict[tuple[int, Hashable], int] = {}
    for k, bnd in enumerate(bnds):
        for b in bnd:
            col[(k, b)] = len(col)
    nb = len(col)
    ridx = {v: r for r, v in enumerate(rest_nodes)}
    nr = len(rest_nodes)
    Kx = np.zeros((nr, nb))  # coupling rest node r -- boundary node
    D = np.zeros((nb, nb))
    for a, b, data in graph.edges(data=True):
        kab = float(data["K"])
        for p, q in ((a, b), (b, a)):
            if p not in owner:
                continue
            kp = owner[p]
            if q in owner and owner[q] == kp:
                continue  # inside G_kp: its own Laplacian
            row = col[(kp, p)]
            D[row, row] -= kab
            if q in owner:
                D[row, col[(owner[q], q)]] += kab
            else:
                Kx[ridx[q], row] += kab
    if nr:
        Lr = nx.laplacian_matrix(graph.subgraph(rest_nodes), nodelist=rest_nodes, weight="K").toarray().astype(float)
        Lr += np.diag(Kx.sum(axis=1))
        Mr = node_attribute(graph, rest_nodes, "M", inertia)
        Dr = node_attribute(graph, rest_nodes, "D", damping)
        Minv = np.diag(1.0 / Mr)
        Ar = np.block([[np.zeros((nr, nr)), np.eye(nr)], [-Minv @ Lr, -Minv @ np.diag(Dr)]])
        Br = np.vstack([np.zeros((nr, nb)), Minv @ Kx])
        Cr = np.hstack([Kx.T, np.zeros((nb, nr))])
        rest = Environment(Ar, Br, Cr, D, name="rest of the network")
    else:
        rest = Environment.static(D, name="rest of the network (direct couplings)")
    info = {
        "kind": "oscillator",
        "operators": [
            {"name": names[k], "nodes": [_jsonable(v) for v in op.nodes], "boundary_nodes": [_jsonable(v) for v in bnds[k]],
             "u_nodes": [_jsonable(v) for v in op.u_nodes], "d_nodes": [_jsonable(v) for v in op.d_nodes],
             "y_nodes": [_jsonable(v) for v in op.y_nodes]}
            for k, op in enumerate(ops)
        ],
        "rest_nodes": len(rest_nodes),
    }
    return MultiNetwork(tuple(subs), rest, tuple(names), info)


def _jsonable(v):
    return v if isinstance(v, int | str | float) else str(v)


#: Sides of the grid where the study's subsystems attach, in the order they are used.
SIDES = ("west", "east", "north", "south")


def operators_graph(
    kc: float,
    n_operators: int = 4,
    *,
    rows: int = 6,
    cols: int = 7,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 5.0,
    ties: float = 0.0,
) -> tuple[nx.Graph, list[OperatorNodes]]:
    """The enlarged oscillator network of the study: 2–4 copies of the paper's subsystem on different sides of a
    ``rows × cols`` grid (the paper's: one subsystem, 5 × 6 grid).

    Operator k (0-based, named after its side) has nodes 6k + 1 … 6k + 6 with the paper's internal edges and
    ports (u at local nodes 2, 3, 4; d at 1, 2, 3; y = (θ, θ̇) at 2, 3, 4; z = θ̇ at 1 … 6; w = θ and v at 1, 5,
    6); its local nodes 1, 6, 5 link with weight ``kc`` to three consecutive grid nodes in the middle of its
    side (as the paper's links 1–7, 6–13, 5–19).  Grid node (r, c) is 6N + 1 + cols·r + c.  ``ties > 0``
    also links node 4 of each operator to node 3 of the next one (direct couplings between subsystems,
    the D_ik blocks of the rest).

    Parameters
    ----------
    kc : float
        Weight of each subsystem's three links to the grid (the paper's k_c).
    n_operators : int
        Number of subsystems N: 2, 3 or 4 (west, east, north, south).
    rows, cols : int
        Size of the grid (at least 3 × 3).
    inertia : float
        Inertia M of every node.
    damping : float
        Damping D of every node.
    coupling : float
        Weight K of the grid's and the subsystems' internal edges.
    ties : float
        Weight of the direct links between consecutive subsystems (0: none).

    Returns
    -------
    graph : networkx.Graph
    operators : list of OperatorNodes

    Raises
    ------
    ParameterError
        ``n_operators`` outside 2..4, ``kc`` not positive, or a grid too small for three links per side.
    """
    if isinstance(n_operators, bool) or not isinstance(n_operators, int) or not 2 <= n_operators <= len(SIDES):
        raise ParameterError(f"n_operators must be 2, 3 or 4 (one subsystem per side of the grid), got {n_operators!r}")
    if not (np.isfinite(kc) and kc > 0):
        raise ParameterError(f"k_c must be a positive finite number, got {kc!r}")
    if rows < 3 or cols < 3:
        raise ParameterError(f"the grid needs at least 3 × 3 nodes for three links per side, got {rows} × {cols}")
    if not (np.isfinite(ties) and ties >= 0):
        raise ParameterError(f"ties must be a non-negative finite coupling, got {ties!r}")
    N = n_operators
    g = nx.Graph()

    def grid(r: int, c: int) -> int:
        return 6 * N + 1 + cols * r + c

    for r in range(rows):
        for c in range(cols):
            g.add_node(grid(r, c), M=inertia, D=damping)
    for r in range(rows):
        for c in range(cols):
            if c + 1 < cols:
                g.add_edge(grid(r, c), grid(r, c + 1), K=coupling)
            if r + 1 < rows:
                g.add_edge(grid(r, c), grid(r + 1, c), K=coupling)
    r0, c0 = (rows - 3) // 2, (cols - 3) // 2
    attach = {
        "west": [grid(r0 + j, 0) for j in range(3)],
        "east": [grid(r0 + j, cols - 1) for j in range(3)],
        "north": [grid(0, c0 + j) for j in range(3)],
        "south": [grid(rows - 1, c0 + j) for j in range(3)],
    }
    ops = []
    for k in range(N):
        base = 6 * k

        def node(j: int, base=base) -> int:
            return base + j

        for j in range(1, 7):
            g.add_node(node(j), M=inertia, D=damping)
        for a, b in PAPER_SUBSYSTEM_EDGES:
            g.add_edge(node(a), node(b), K=coupling)
        for local, target in zip((1, 6, 5), attach[SIDES[k]]):
            g.add_edge(node(local), target, K=float(kc))
        ops.append(OperatorNodes(
            nodes=tuple(node(j) for j in range(1, 7)),
            u_nodes=tuple(node(j) for j in (2, 3, 4)),
            d_nodes=tuple(node(j) for j in (1, 2, 3)),
            y_nodes=tuple(node(j) for j in (2, 3, 4)),
            z_nodes=tuple(node(j) for j in range(1, 7)),
            boundary_nodes=tuple(node(j) for j in (1, 5, 6)) + ((node(3), node(4)) if ties > 0 else ()),
            name=SIDES[k],
        ))
    if ties > 0:
        for k in range(N):
            g.add_edge(6 * k + 4, 6 * ((k + 1) % N) + 3, K=float(ties))
    return g, ops


def operators_network(kc: float = 4.0, n_operators: int = 4, **kwargs) -> MultiNetwork:
    """:func:`multi_oscillator_network` of :func:`operators_graph` (the study's network).

    Parameters
    ----------
    kc : float
        Coupling of each subsystem's three links to the grid (the paper's k_c).
    n_operators : int
        2, 3 or 4.
    **kwargs
        ``rows``, ``cols``, ``inertia``, ``damping``, ``coupling``, ``ties`` of :func:`operators_graph`.

    Returns
    -------
    MultiNetwork
    """
    g, ops = operators_graph(kc, n_operators, **kwargs)
    net = multi_oscillator_network(g, ops)
    return MultiNetwork(net.subsystems, net.rest, net.names, {**net.info, "kc": float(kc), **{
        k: v for k, v in kwargs.items() if isinstance(v, int | float)}})


__all__ = ["SIDES", "OperatorNodes", "multi_oscillator_network", "operators_graph", "operators_network"]
