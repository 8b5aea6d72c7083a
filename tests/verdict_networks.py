"""Random oscillator networks, models, designs and environments for the stability-verdict soak and its
regression cases (tests/system/test_verdict_soak.py, tests/analysis/test_verdict_regressions.py).

Subsystems of 3–12 oscillators (eq. timesys), momentum-conserving (no ground spring anywhere) or grounded,
some with an unstable G (negative damping or a negative ground spring on a boundary node, admissible
because the true environment stabilizes the network); y and z on all or some nodes.  Environments: the true
one, random oscillator environments on the same boundary, the families of
:func:`~retrofit_control.model.random_environments.random_environments` (static, scaled, perturbed,
random stable, random state space) and the true one plus an integrator that v cannot see.
"""

from __future__ import annotations

import dataclasses

import networkx as nx
import numpy as np

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import RetrofitError
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.oscillators import oscillator_network
from retrofit_control.model.random_environments import random_environments
from retrofit_control.model.systems import Environment, Subsystem

MODEL_KINDS = ("none", "static", "balanced", "random_stable", "random_unstable", "flipped_static")


@dataclasses.dataclass
class SoakNetwork:
    G: Subsystem
    E: Environment
    momentum: bool
    g_unstable: bool
    graph: nx.Graph
    sub_nodes: list
    boundary: list
    kwargs: dict


def _graph(rng, n_sub: int, n_env: int) -> nx.Graph:
    n = n_sub + n_env
    g = nx.random_labeled_tree(n, seed=int(rng.integers(1 << 30))) if hasattr(nx, "random_labeled_tree") else \
        nx.random_tree(n, seed=int(rng.integers(1 << 30)))
    g = nx.Graph(g)
    for _ in range(int(rng.integers(0, n))):
        a, b = (int(x) for x in rng.choice(n, 2, replace=False))
        g.add_edge(a, b)
    if not any((a < n_sub) != (b < n_sub) for a, b in g.edges):
        g.add_edge(0, n_sub)
    for v in g.nodes:
        g.nodes[v]["M"] = float(rng.uniform(0.5, 2.0))
        g.nodes[v]["D"] = float(rng.uniform(0.05, 0.6))
    for a, b in g.edges:
        g.edges[a, b]["K"] = float(rng.uniform(0.5, 5.0))
    return g


def _ground(A: np.ndarray, n: int, nodes, springs, masses) -> np.ndarray:
    A = A.copy()
    for i, k, m in zip(nodes, springs, masses, strict=True):
        A[n + i, i] -= k / m
    return A


def random_network(rng: np.random.Generator, *, momentum: bool | None = None, unstable: bool | None = None,
                   max_tries: int = 50) -> SoakNetwork:
    """A random admissible oscillator network (see the module docstring)."""
    for _ in range(max_tries):
        n_sub = int(rng.integers(3, 13))
        n_env = int(rng.integers(2, 7))
        mom = bool(rng.random() < 0.5) if momentum is None else momentum
        uns = bool(rng.random() < 0.3) if unstable is None else unstable
        g = _graph(rng, n_sub, n_env)
        sub = list(range(n_sub))
        nu = int(rng.integers(1, n_sub + 1))
        u_nodes = sorted(int(x) for x in rng.choice(n_sub, nu, replace=False))
        d_nodes = sorted(int(x) for x in rng.choice(n_sub, int(rng.integers(1, n_sub + 1)), replace=False))
        y_nodes = sub if rng.random() < 0.5 else sorted(int(x) for x in rng.choice(n_sub, int(rng.integers(1, n_sub + 1)),
                                                                               replace=False))
        z_nodes = sub if rng.random() < 0.5 else sorted(int(x) for x in rng.choice(n_sub, int(rng.integers(1, n_sub + 1)),
                                                                               replace=False))
        kwargs = dict(u_nodes=u_nodes, d_nodes=d_nodes, y_nodes=y_nodes, z_nodes=z_nodes)
        net = oscillator_network(g, sub, **kwargs)
        G, E = net.subsystem, net.environment
        bnd = list(net.boundary_nodes)
        masses = np.array([g.nodes[v]["M"] for v in sub])
        A = G.A
        if not mom:  # ground springs on some subsystem and environment nodes
            gn = [int(x) for x in rng.choice(n_sub, int(rng.integers(1, n_sub + 1)), replace=False)]
            A = _ground(A, n_sub, gn, rng.uniform(0.1, 2.0, len(gn)), masses[gn])
            env_nodes = list(net.environment_nodes)
            ge = [int(x) for x in rng.choice(len(env_nodes), int(rng.integers(0, len(env_nodes) + 1)), replace=False)]
            me = np.array([g.nodes[env_nodes[i]]["M"] for i in ge])
            E = Environment(_ground(E.A, len(env_nodes), ge, rng.uniform(0.1, 2.0, len(ge)), me), E.B, E.C, E.D,
                            name=E.name)
        if uns:
            b = bnd[int(rng.integers(len(bnd)))]
            i = sub.index(b)
            A = A.copy()
            if rng.random() < 0.5 or mom:
                A[n_sub + i, n_sub + i] += (g.nodes[b]["D"] + rng.uniform(0.05, 0.3)) / masses[i]  # negative damping
            else:
                A[n_sub + i, i] += rng.uniform(0.2, 2.0) / masses[i]  # negative ground spring
        G = dataclasses.replace(G, A=A)
        if uns and np.max(np.linalg.eigvals(G.A).real) <= 0:
            continue
        if not check_admissible(G, E, raise_error=False).admissible:
            continue
        return SoakNetwork(G, E, mom, bool(np.max(np.linalg.eigvals(G.A).real) > 0), g, sub, bnd, kwargs)
    raise RuntimeError("no admissible random network found")


def oscillator_environments(rng: np.random.Generator, net: SoakNetwork, count: int) -> list[tuple[str, Environment]]:
    """Random oscillator environments on the same boundary (another random graph of environment nodes)."""
    out = []
    n_sub = len(net.sub_nodes)
    sub_graph = net.graph.subgraph(net.sub_nodes).copy()
    tries = 0
    while len(out) < count and tries < 10 * count:
        tries += 1
        n_env = int(rng.integers(1, 7))
        g = nx.Graph(sub_graph)
        env = list(range(n_sub, n_sub + n_env))
        for v in env:
            g.add_node(v, M=float(rng.uniform(0.5, 2.0)), D=float(rng.uniform(0.05, 0.6)))
        for k, v in enumerate(env[1:], start=1):
            g.add_edge(v, env[int(rng.integers(k))], K=float(rng.uniform(0.5, 5.0)))
        for b in net.boundary:
            g.add_edge(b, env[int(rng.integers(n_env))], K=float(rng.uniform(0.5, 5.0)))
        E = oscillator_network(g, net.sub_nodes, boundary_nodes=net.boundary, **net.kwargs).environment
        if not net.momentum:
            E = Environment(_ground(E.A, n_env, [0], [float(rng.uniform(0.1, 2.0))], [g.nodes[env[0]]["M"]]), E.B, E.C,
                            E.D, name=E.name)
        if check_admissible(net.G, E, raise_error=False).admissible:
            out.append(("oscillator", dataclasses.replace(E, name=f"random oscillator environment {len(out)}")))
    return out


def with_hidden_integrator(rng: np.random.Generator, net: SoakNetwork) -> Environment:
    """The true environment plus an integrator driven by w that v cannot see (for a momentum-conserving network
    driven by a combination of w that the common angle does not excite, so that the mode stays semisimple)."""
    E = net.E
    nw = E.B.shape[1]
    b = rng.standard_normal(nw)
    if net.momentum:
        b = b - b.mean() if nw > 1 else np.zeros(1)
    A = np.block([[E.A, np.zeros((E.n_states, 1))], [np.zeros((1, E.n_states)), np.zeros((1, 1))]])
    return Environment(A, np.vstack([E.B, b[None, :]]), np.hstack([E.C, np.zeros((E.C.shape[0], 1))]), E.D,
                       name="true + hidden integrator")


def slow_environment(E: Environment, rate: float) -> Environment:
    """Ḡ plus an undriven state x' = −rate·x that v reads: the pre-existing network gets the eigenvalue −rate."""
    nv = E.D.shape[0]
    return Environment(
        np.block([[E.A, np.zeros((E.n_states, 1))], [np.zeros((1, E.n_states)), np.array([[-rate]])]]),
        np.vstack([E.B, np.zeros((1, E.B.shape[1]))]), np.hstack([E.C, np.full((nv, 1), 0.3)]), E.D,
        name=f"slow mode at -{rate:g}")


def environments(rng: np.random.Generator, net: SoakNetwork, n_random: int, n_osc: int) -> list[tuple[str, Environment]]:
    """The true environment, random oscillator ones, the random families, the hidden integrator and the true one
    with a slow mode at −1e-6 (a nearly unstable pre-existing network)."""
    envs = [("true", net.E), ("slow -1e-6", slow_environment(net.E, 1e-6))]
    envs += oscillator_environments(rng, net, n_osc)
    envs += [(r.family, r.environment) for r in random_environments(net.G, n_random, seed=rng, reference=net.E)]
    H = with_hidden_integrator(rng, net)
    if check_admissible(net.G, H, raise_error=False).admissible:
        envs.append(("hidden integrator", H))
    return envs


def _random_system(rng, nv: int, nw: int, n: int, unstable: bool) -> Environment:
    rates = rng.uniform(0.1, 5.0, n)
    if unstable:
        rates[0] = -rng.uniform(0.05, 1.0)
    T = rng.standard_normal((n, n)) + 3 * np.eye(n)
    A = T @ np.diag(-rates) @ np.linalg.inv(T)
    return Environment(A, rng.standard_normal((n, nw)), rng.standard_normal((nv, n)), rng.standard_normal((nv, nw)),
                       name=f"random {'unstable' if unstable else 'stable'} model, order {n}")


def model(rng: np.random.Generator, kind: str, E: Environment) -> Environment | None:
    """An approximate environment model Ḡ_apx of the given kind."""
    nv, nw = E.D.shape
    if kind == "none":
        return None
    if kind == "static":
        return Environment.static(E.D, name="static model")
    if kind == "flipped_static":
        return Environment.static(-E.D, name="sign-flipped static model")
    if kind == "balanced":
        order = int(rng.integers(1, min(8, max(1, E.n_states - 1)) + 1))
        try:
            return balanced_truncation(E, order).model
        except RetrofitError:
            return Environment.static(E.D, name="static model")
    return _random_system(rng, nv, nw, int(rng.integers(1, 5)), kind == "random_unstable")
