"""Networks of second-order oscillators (Section 2.3), split into a subsystem and its environment.

Node dynamics, with the physically stable sign (eq. secsys has a sign typo):

    M_i θ̈_i + D_i θ̇_i + Σ_j K_ij (θ_i − θ_j) = u_i + d_i,

so that for a subsystem node the environment's force is v_i = Σ_{j∈env} K_ij (θ_j − θ_i) (eq. intvi),
entering G with +L.  The environment Ḡ : w = (θ_i)_{boundary} ↦ v has the feedthrough −diag(Σ_j K_ij)
of the θ_i terms; the static model (n̄_apx = 0) is exactly that feedthrough.

States are ordered (θ, θ̇) of the nodes in the order given.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass, replace

import networkx as nx
import numpy as np

from retrofit_control.errors import ShapeError
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.model.topologies import geometric_environment, parse_environment, validate_subsystem_edges


@dataclass(frozen=True, eq=False)
class OscillatorNetwork:
    """A partitioned oscillator network.

    Attributes
    ----------
    subsystem : Subsystem
        G, state (θ, θ̇) of ``subsystem_nodes``.
    environment : Environment
        Ḡ, state (θ, θ̇) of ``environment_nodes``; inputs w = θ of ``boundary_nodes``, outputs v at them.
    graph : networkx.Graph
    subsystem_nodes, environment_nodes, boundary_nodes : tuple
    ports : dict
        Node lists of u, d, y, z.
    """

    subsystem: Subsystem
    environment: Environment
    graph: nx.Graph
    subsystem_nodes: tuple
    environment_nodes: tuple
    boundary_nodes: tuple
    ports: dict

    def static_model(self) -> Environment:
        """The static environment model: the feedthrough of Ḡ (n̄_apx = 0)."""
        return Environment.static(self.environment.D, name="static model")


def _laplacian(graph: nx.Graph, nodes: Sequence[Hashable], weight: str) -> np.ndarray:
    idx = {v: k for k, v in enumerate(nodes)}
    Lap = np.zeros((len(nodes), len(nodes)))
    for a, b, data in graph.edges(data=True):
        if a in idx and b in idx:
            k = float(data.get(weight, 1.0))
            i, j = idx[a], idx[b]
            Lap[i, i] += k
            Lap[j, j] += k
            Lap[i, j] -= k
            Lap[j, i] -= k
    return Lap


def node_attribute(graph: nx.Graph, nodes: Sequence[Hashable], key: str, default: float) -> np.ndarray:
    """The node attribute ``key`` (``"M"`` inertia or ``"D"`` damping of eq. secsys) over ``nodes``, checked.

    Parameters
    ----------
    graph : networkx.Graph
        The oscillator network.
    nodes : sequence
        Nodes, in state order.
    key : str
        ``"M"`` (must be > 0) or ``"D"`` (must be ≥ 0).
    default : float
        Value for a node without the attribute.

    Returns
    -------
    numpy.ndarray
        One value per node.

    Raises
    ------
    ShapeError
        A value is not finite, or out of its range.
    """
    vals = np.array([float(graph.nodes[v].get(key, default)) for v in nodes])
    if np.any(~np.isfinite(vals)) or (key == "M" and np.any(vals <= 0)) or (key == "D" and np.any(vals < 0)):
        raise ShapeError(f"node attribute {key} must be finite ({'positive' if key == 'M' else 'non-negative'})")
    return vals


def oscillator_network(
    graph: nx.Graph,
    subsystem_nodes: Iterable[Hashable],
    *,
    u_nodes: Sequence[Hashable],
    d_nodes: Sequence[Hashable],
    y_nodes: Sequence[Hashable],
    z_nodes: Sequence[Hashable] | None = None,
    boundary_nodes: Sequence[Hashable] | None = None,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 5.0,
) -> OscillatorNetwork:
    """Build G and Ḡ from a networkx graph of oscillators (Section 2.3).

    Parameters
    ----------
    graph : networkx.Graph
        Nodes may carry ``M`` (inertia) and ``D`` (damping); edges may carry ``K`` (coupling).
        Missing values take ``inertia``, ``damping``, ``coupling``.
    subsystem_nodes : iterable
        Nodes of the subsystem G (in state order); all others form the environment.
    u_nodes, d_nodes : sequence
        Subsystem nodes with a control input u_i, a disturbance d_i.
    y_nodes : sequence
        Subsystem nodes measured by y = (θ_i, θ̇_i): all θ first, then all θ̇.
    z_nodes : sequence, optional
        Subsystem nodes in z = θ̇_i (default: all subsystem nodes).
    boundary_nodes : sequence, optional
        Subsystem nodes with w_i = θ_i and v_i (default: those linked to the environment).  Must include
        every subsystem node that has an environment neighbour.
    inertia : float
        Inertia M of every node.
    damping : float
        Damping D of every node.
    coupling : float
        Default edge weight (stiffness) where the graph has none.
    """
    sub = list(subsystem_nodes)
    if not sub:
        raise ShapeError("subsystem_nodes is empty; give the nodes of the subsystem")
    missing = [v for v in sub if v not in graph]
    if missing:
        raise ShapeError(f"subsystem nodes {missing} are not in the graph")
    sub_set = set(sub)
    env = [v for v in graph.nodes if v not in sub_set]
    linked = [v for v in sub if any(nb not in sub_set for nb in graph.neighbors(v))]
    bnd = list(boundary_nodes) if boundary_nodes is not None else linked
    if set(linked) - set(bnd):
        raise ShapeError(f"boundary_nodes must include every subsystem node linked to the environment: {linked}")
    for label, lst in (("u_nodes", u_nodes), ("d_nodes", d_nodes), ("y_nodes", y_nodes), ("boundary_nodes", bnd)):
        bad = [v for v in lst if v not in sub_set]
        if bad:
            raise ShapeError(f"{label} {bad} are not subsystem nodes")
    zn = list(z_nodes) if z_nodes is not None else sub
    n, ne = len(sub), len(env)
    Ms, Ds = node_attribute(graph, sub, "M", inertia), node_attribute(graph, sub, "D", damping)
    idx = {v: k for k, v in enumerate(sub)}
    eidx = {v: k for k, v in enumerate(env)}
    for _, _, data in graph.edges(data=True):
        data.setdefault("K", coupling)
    Lint = _laplacian(graph, sub, "K")
    Minv = np.diag(1.0 / Ms)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ Lint, -Minv @ np.diag(Ds)]])

    def force(nodes):
        F = np.zeros((2 * n, len(nodes)))
        for c, v in enumerate(nodes):
            F[n + idx[v], c] = 1.0 / Ms[idx[v]]
        return F

    def angle(nodes, offset=0):
        R = np.zeros((len(nodes), 2 * n))
        for r, v in enumerate(nodes):
            R[r, offset + idx[v]] = 1.0
        return R

    G = Subsystem(
        A=A,
        B=force(u_nodes),
        L=force(bnd),
        W=force(d_nodes),
        Gamma=angle(bnd),
        S=angle(zn, n),
        C=np.vstack([angle(y_nodes), angle(y_nodes, n)]),
        name="subsystem",
    )
    # environment
    Me, De = node_attribute(graph, env, "M", inertia), node_attribute(graph, env, "D", damping)
    Lenv = _laplacian(graph, env, "K")
    Kx = np.zeros((ne, len(bnd)))  # K_ji between env node j and boundary node i
    bidx = {v: k for k, v in enumerate(bnd)}
    for a, b, data in graph.edges(data=True):
        for p, q in ((a, b), (b, a)):
            if p in eidx and q in bidx:
                Kx[eidx[p], bidx[q]] += float(data["K"])
    Lenv_full = Lenv + np.diag(Kx.sum(axis=1))
    Meinv = np.diag(1.0 / Me) if ne else np.zeros((0, 0))
    Ae = np.block([[np.zeros((ne, ne)), np.eye(ne)], [-Meinv @ Lenv_full, -Meinv @ np.diag(De)]])
    Be = np.vstack([np.zeros((ne, len(bnd))), Meinv @ Kx])
    Ce = np.hstack([Kx.T, np.zeros((len(bnd), ne))])
    Denv = -np.diag(Kx.sum(axis=0))
    E = Environment(Ae, Be, Ce, Denv, name="environment")
    return OscillatorNetwork(
        subsystem=G,
        environment=E,
        graph=graph,
        subsystem_nodes=tuple(sub),
        environment_nodes=tuple(env),
        boundary_nodes=tuple(bnd),
        ports={"u": tuple(u_nodes), "d": tuple(d_nodes), "y": tuple(y_nodes), "z": tuple(zn)},
    )


#: The paper's network (its Fig. 3 is missing; reconstructed from the text): subsystem 1..6, a 5×6 grid environment.
PAPER_SUBSYSTEM_EDGES = ((1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 1), (2, 5))
PAPER_LINKS = ((1, 7), (6, 13), (5, 19))


def grid_node(r: int, c: int, cols: int = 6) -> int:
    """Label of the environment grid node at row r, column c: 7 + cols·r + c.

    Parameters
    ----------
    r : int
        Row.
    c : int
        Column.
    cols : int
        Columns of the grid.
    """
    return 7 + cols * r + c


def paper_graph(
    kc: float,
    *,
    rows: int = 5,
    cols: int = 6,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 5.0,
    subsystem_edges: Iterable | str | None = None,
    environment: str = "grid",
) -> nx.Graph:
    """The graph of the paper's network (Section 2.3) with link weight k_c.

    ``rows``/``cols`` enlarge the environment grid (the paper's is 5 × 6 = 30 nodes).  ``subsystem_edges``
    and ``environment`` replace the reconstruction's guesses (its Fig. 3 is missing) by another subsystem
    graph and environment family (:mod:`retrofit_control.model.topologies`); the ports stay on the paper's
    node labels.

    Parameters
    ----------
    kc : float
        Weight k_c of the three links between subsystem and environment.
    rows : int
        Rows of the environment grid.
    cols : int
        Columns of the environment grid.
    inertia : float
        Inertia M of every node.
    damping : float
        Damping D of every node.
    coupling : float
        Weight K of every other edge.
    subsystem_edges : iterable of pairs of int, or str, optional
        The subsystem's internal edges on nodes 1..6 (default :data:`PAPER_SUBSYSTEM_EDGES`, topology A), or
        the same as an edge string ``"1-2,2-3,…"`` (as ``retrofit reproduce --subsystem-edges`` takes it).
    environment : str
        ``"grid"`` (``rows`` × ``cols``, links :data:`PAPER_LINKS`) or ``"geometric-<seed>"`` (30 nodes,
        :func:`~retrofit_control.model.topologies.geometric_environment`).

    Raises
    ------
    ShapeError
        ``kc`` is not a positive finite number.
    TopologyError
        ``subsystem_edges`` is not a connected graph on 1..6, or ``environment`` is unknown.
    """
    if isinstance(kc, bool) or not isinstance(kc, int | float | np.integer | np.floating) or not (
        np.isfinite(kc) and kc > 0
    ):
        raise ShapeError(f"k_c must be a positive finite number, got {kc!r}")
    sub_edges = PAPER_SUBSYSTEM_EDGES if subsystem_edges is None else validate_subsystem_edges(subsystem_edges)
    family, seed = parse_environment(environment)
    g = nx.Graph()
    g.add_nodes_from(range(1, 7), M=inertia, D=damping)
    if family == "grid":
        for r in range(rows):
            for c in range(cols):
                g.add_node(grid_node(r, c, cols), M=inertia, D=damping)
        env_edges = []
        for r in range(rows):
            for c in range(cols):
                if c + 1 < cols:
                    env_edges.append((grid_node(r, c, cols), grid_node(r, c + 1, cols)))
                if r + 1 < rows:
                    env_edges.append((grid_node(r, c, cols), grid_node(r + 1, c, cols)))
        links = PAPER_LINKS
    else:
        env, links = geometric_environment(seed)
        g.add_nodes_from(sorted(env.nodes), M=inertia, D=damping)
        env_edges = sorted(tuple(sorted(e)) for e in env.edges)
    for a, b in sub_edges:
        g.add_edge(a, b, K=coupling)
    for a, b in env_edges:
        g.add_edge(a, b, K=coupling)
    for a, b in links:
        g.add_edge(a, b, K=float(kc))
    return g


def paper_network(kc: float = 1.0, **kwargs) -> OscillatorNetwork:
    """The paper's 36-node network at coupling k_c (Section 2.3; ports as reconstructed in the user guide).

    u at nodes 2, 3, 4; d at 1, 2, 3; y = (θ, θ̇) at 2, 3, 4; z = θ̇ at 1..6; w = θ and v at 1, 5, 6.

    Parameters
    ----------
    kc : float
        Coupling constant k_c.
    **kwargs
        Passed to :func:`paper_graph` (``rows``, ``cols``, ``inertia``, ``damping``, ``coupling``,
        ``subsystem_edges``, ``environment``).
    """
    return oscillator_network(
        paper_graph(kc, **kwargs),
        range(1, 7),
        u_nodes=(2, 3, 4),
        d_nodes=(1, 2, 3),
        y_nodes=(2, 3, 4),
        z_nodes=range(1, 7),
        boundary_nodes=(1, 5, 6),
    )


def chain_network(
    n_masses: int = 10,
    subsystem_masses: int = 2,
    *,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 1.0,
    ground: float = 0.0,
) -> OscillatorNetwork:
    """A chain of ``n_masses`` oscillators 1 — 2 — … — n; the first ``subsystem_masses`` are G, the rest Ḡ.

    Each mass obeys the node dynamics of Section 2.3 (eq. secsys, stable sign) with springs ``coupling``
    between neighbours and, when ``ground`` > 0, a spring ``ground`` from every mass to the ground
    (M_i θ̈_i + D_i θ̇_i + k₀ θ_i + Σ_j K_ij (θ_i − θ_j) = u_i + d_i); with ``ground = 0`` the chain conserves
    momentum (a null mode of the common angle, like the paper's network).  Every subsystem mass has u and d;
    y = (θ, θ̇) and z = θ̇ of every subsystem mass; the last subsystem mass s is the boundary: w = θ_s,
    v = k(θ_{s+1} − θ_s).

    Parameters
    ----------
    n_masses : int
        Masses in the chain (at least 2).
    subsystem_masses : int
        Masses 1..s of the subsystem (1 ≤ s < ``n_masses``).
    inertia : float
        Inertia M of every mass.
    damping : float
        Damping D of every mass.
    coupling : float
        Stiffness of the springs between neighbours.
    ground : float
        Stiffness of the spring from every mass to the ground (0: none).

    Returns
    -------
    OscillatorNetwork
        Nodes labelled 1..n; the ground stiffness is the node attribute ``"k0"`` of the graph.

    Raises
    ------
    ShapeError
        ``n_masses`` or ``subsystem_masses`` not integers in range, or ``ground`` negative or not finite.
    """
    def integer(x) -> bool:
        return isinstance(x, int | np.integer) and not isinstance(x, bool)

    if not integer(n_masses) or n_masses < 2:
        raise ShapeError(f"chain_network: n_masses must be an integer ≥ 2, got {n_masses!r}")
    if not integer(subsystem_masses) or not 1 <= subsystem_masses < n_masses:
        raise ShapeError(f"chain_network: subsystem_masses must be an integer from 1 to {n_masses - 1} "
                         f"(the environment needs a mass), got {subsystem_masses!r}")
    if isinstance(ground, bool) or not isinstance(ground, int | float | np.integer | np.floating) or not (
        np.isfinite(ground) and ground >= 0
    ):
        raise ShapeError(f"chain_network: ground must be a non-negative finite stiffness, got {ground!r}")
    n, s = int(n_masses), int(subsystem_masses)
    graph = nx.path_graph(range(1, n + 1))
    nx.set_node_attributes(graph, float(ground), "k0")
    sub = tuple(range(1, s + 1))
    net = oscillator_network(graph, sub, u_nodes=sub, d_nodes=sub, y_nodes=sub, z_nodes=sub, boundary_nodes=(s,),
                             inertia=inertia, damping=damping, coupling=coupling)
    if not ground:
        return net

    def grounded(A: np.ndarray, nodes: tuple) -> np.ndarray:  # θ̈ += −(k₀ / M) θ on the (θ̇ ← θ) block
        k = len(nodes)
        A = A.copy()
        A[k:, :k] -= np.diag(float(ground) / node_attribute(graph, nodes, "M", inertia))
        return A

    G, E = net.subsystem, net.environment
    return replace(net, subsystem=replace(G, A=grounded(G.A, net.subsystem_nodes)),
                   environment=replace(E, A=grounded(E.A, net.environment_nodes)))
