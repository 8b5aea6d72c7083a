"""Subsystem graphs and environment families of the paper's 36-node network (Section 2.3, its missing Fig. 3).

The paper fixes the subsystem's ports (u at nodes 2, 3, 4; d at 1, 2, 3; y at 2, 3, 4; w, v at 1, 5, 6;
links from 1, 5, 6 to the environment) but its figure of the network is missing, so the subsystem's
internal edges and the environment's graph are unknown.  This module names the alternatives:

* a **subsystem graph** is a connected simple graph on the nodes 1..6, given as a tuple of edges
  ``((1, 2), (2, 3), …)`` (:func:`validate_subsystem_edges`) or an edge string ``"1-2,2-3,…"``
  (:func:`parse_subsystem_edges`, :func:`edges_string`); :func:`connected_subsystem_graphs` enumerates all
  26,704 of them (the connected spanning subgraphs of K6, in a stable order);
* an **environment family** is a name (:func:`parse_environment`): ``"grid"`` (the 5 × 6 grid of
  the reconstruction, nodes 7..36) or ``"geometric-<seed>"`` (a seeded random geometric graph of 30 nodes,
  :func:`geometric_environment`, whose three left-most nodes are linked to 1, 6, 5).

Computation only; :func:`retrofit_control.model.oscillators.paper_graph` builds the network from these.
"""

from __future__ import annotations

import functools
import itertools
import re
from collections.abc import Iterable

import networkx as nx
import numpy as np

from retrofit_control.errors import TopologyError

#: The subsystem's nodes (Section 2.3).
SUBSYSTEM_NODES = (1, 2, 3, 4, 5, 6)
#: Every possible edge of the subsystem, in the order of the enumeration's bit mask.
K6_EDGES = tuple(itertools.combinations(SUBSYSTEM_NODES, 2))
#: Nodes of a random geometric environment, and its connection radius in the unit square.
GEOMETRIC_NODES = 30
GEOMETRIC_RADIUS = 0.3
_ENV_RE = re.compile(r"^(grid|geometric-(\d+))$")


def validate_subsystem_edges(edges: Iterable) -> tuple[tuple[int, int], ...]:
    """Check a subsystem graph and return it normalized: each edge (i, j) with i < j, sorted, no duplicates.

    Parameters
    ----------
    edges : iterable of pairs of int, or str
        The subsystem's internal edges on the nodes 1..6 (Section 2.3); a string is the edge string of
        :func:`parse_subsystem_edges` (``"1-2,2-3,…"``, as ``--subsystem-edges`` takes it).

    Returns
    -------
    tuple of (int, int)

    Raises
    ------
    TopologyError
        An edge is not a pair of node labels 1..6, is a self-loop, or the graph is not connected (or
        leaves a node out).
    """
    if isinstance(edges, str):
        return parse_subsystem_edges(edges)
    out = set()
    for e in edges:
        try:
            a, b = e
            ia, ib = int(a), int(b)
        except (TypeError, ValueError):
            raise TopologyError(f"subsystem edge {e!r} is not a pair of node labels; write edges as 1-2") from None
        if ia != a or ib != b or ia not in SUBSYSTEM_NODES or ib not in SUBSYSTEM_NODES:
            raise TopologyError(f"subsystem edge {a}-{b} names a node outside 1..6; the subsystem's nodes are 1..6")
        if ia == ib:
            raise TopologyError(f"subsystem edge {ia}-{ib} is a self-loop; give edges between two different nodes")
        out.add((min(ia, ib), max(ia, ib)))
    g = nx.Graph()
    g.add_nodes_from(SUBSYSTEM_NODES)
    g.add_edges_from(out)
    if not nx.is_connected(g):
        parts = sorted(sorted(c) for c in nx.connected_components(g))
        raise TopologyError(
            f"subsystem graph {edges_string(sorted(out)) or '(no edges)'} is not connected (components "
            f"{', '.join('{' + ','.join(map(str, c)) + '}' for c in parts)}); every node 1..6 must be reachable"
        )
    return tuple(sorted(out))


def parse_subsystem_edges(text: str) -> tuple[tuple[int, int], ...]:
    """Parse an edge string ``"1-2,2-3,…"`` into a validated subsystem graph.

    Parameters
    ----------
    text : str
        Comma-separated edges ``i-j`` (spaces allowed).

    Returns
    -------
    tuple of (int, int)
        As :func:`validate_subsystem_edges`.

    Raises
    ------
    TopologyError
        An item is not ``i-j`` with integers, or the graph fails :func:`validate_subsystem_edges`.
    """
    edges = []
    for item in str(text).split(","):
        item = item.strip()
        if not item:
            continue
        m = re.fullmatch(r"(-?\d+)\s*-\s*(-?\d+)", item)
        if not m:
            raise TopologyError(f"subsystem edge {item!r} is not of the form i-j (e.g. 1-2,2-3)")
        edges.append((int(m.group(1)), int(m.group(2))))
    return validate_subsystem_edges(edges)


def edges_string(edges: Iterable) -> str:
    """The edge string ``"1-2,2-3,…"`` of a subsystem graph (the id used by the topology study).

    Parameters
    ----------
    edges : iterable of pairs of int
        Edges, already normalized (see :func:`validate_subsystem_edges`).
    """
    return ",".join(f"{a}-{b}" for a, b in edges)


def connected_subsystem_graphs() -> list[tuple[tuple[int, int], ...]]:
    """Every connected labelled graph on the nodes 1..6: 26,704 edge sets of K6, in a stable order.

    The order is by number of edges, then by the bit mask over :data:`K6_EDGES` (edge k ↔ bit k).

    Returns
    -------
    list of tuple of (int, int)
        Normalized edge tuples (as :func:`validate_subsystem_edges`).
    """
    return list(_connected_graphs())


def _connected(mask: int) -> bool:
    """Is the edge set ``mask`` (bits over :data:`K6_EDGES`) a connected spanning graph of 1..6?"""
    adj = [0] * 7
    for k, (a, b) in enumerate(K6_EDGES):
        if mask >> k & 1:
            adj[a] |= 1 << b
            adj[b] |= 1 << a
    seen, frontier = 1 << 1, 1 << 1
    while frontier:
        nxt = 0
        for v in SUBSYSTEM_NODES:
            if frontier >> v & 1:
                nxt |= adj[v]
        frontier = nxt & ~seen
        seen |= nxt
    return seen == sum(1 << v for v in SUBSYSTEM_NODES)


@functools.lru_cache(maxsize=1)
def _connected_graphs() -> tuple:
    masks = sorted(range(1 << len(K6_EDGES)), key=lambda m: (m.bit_count(), m))
    return tuple(
        tuple(e for k, e in enumerate(K6_EDGES) if m >> k & 1)
        for m in masks
        if m.bit_count() >= len(SUBSYSTEM_NODES) - 1 and _connected(m)
    )


def parse_environment(name: str) -> tuple[str, int | None]:
    """Check an environment family name: ``"grid"`` or ``"geometric-<seed>"``.

    Parameters
    ----------
    name : str
        The family name.

    Returns
    -------
    tuple of (str, int or None)
        ``("grid", None)`` or ``("geometric", seed)``.

    Raises
    ------
    TopologyError
        Any other name.
    """
    m = _ENV_RE.match(str(name))
    if not m:
        raise TopologyError(f"environment {name!r} is unknown; use grid or geometric-<seed> (e.g. geometric-0)")
    return ("grid", None) if m.group(1) == "grid" else ("geometric", int(m.group(2)))


def geometric_environment(
    seed: int, *, n: int = GEOMETRIC_NODES, radius: float = GEOMETRIC_RADIUS
) -> tuple[nx.Graph, tuple[tuple[int, int], ...]]:
    """A seeded random geometric environment of ``n`` nodes and its links to the subsystem (Section 2.3).

    Nodes uniform in the unit square, an edge between two nodes closer than ``radius``
    (:func:`networkx.random_geometric_graph`); redrawn with the next sub-seed until connected.  Nodes are
    labelled 7 … 6 + n by increasing x; the three left-most (nodes 7, 8, 9), taken from the top, are
    linked to subsystem nodes 1, 6, 5 as the grid's left column is.

    Parameters
    ----------
    seed : int
        The family's seed (non-negative).
    n : int
        Number of environment nodes.
    radius : float
        Connection radius.

    Returns
    -------
    tuple of (networkx.Graph, tuple of (int, int))
        The environment graph (nodes 7 … 6 + n with positions ``pos``) and the links (subsystem node,
        environment node).
    """
    for trial in range(1000):
        g = nx.random_geometric_graph(n, radius, seed=int(seed) * 1000 + trial)
        if nx.is_connected(g):
            break
    else:  # pragma: no cover - a connected draw is found within a few trials for the defaults
        raise TopologyError(f"no connected random geometric graph for seed {seed}; use a larger radius")
    pos = nx.get_node_attributes(g, "pos")
    order = sorted(g.nodes, key=lambda v: (pos[v][0], -pos[v][1]))
    label = {v: 7 + k for k, v in enumerate(order)}
    env = nx.relabel_nodes(g, label)
    left = sorted(order[:3], key=lambda v: -pos[v][1])
    links = tuple(zip((1, 6, 5), (label[v] for v in left)))
    return env, links


def random_subsystem_sample(count: int, seed: int) -> list[tuple[tuple[int, int], ...]]:
    """A seeded sample (without replacement) of :func:`connected_subsystem_graphs`, in enumeration order.

    Parameters
    ----------
    count : int
        Sample size (capped at 26,704).
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    """
    graphs = connected_subsystem_graphs()
    rng = np.random.default_rng(seed)
    idx = sorted(rng.choice(len(graphs), size=min(int(count), len(graphs)), replace=False).tolist())
    return [graphs[i] for i in idx]


__all__ = [
    "GEOMETRIC_NODES",
    "GEOMETRIC_RADIUS",
    "K6_EDGES",
    "SUBSYSTEM_NODES",
    "connected_subsystem_graphs",
    "edges_string",
    "geometric_environment",
    "parse_environment",
    "parse_subsystem_edges",
    "random_subsystem_sample",
    "validate_subsystem_edges",
]
