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


# ---------------------------------------------------------------------------------------------------------
# Jordan chains at 0 (issue 23, class 1): exact networks, rounded data, an exact judge
#
# A momentum-conserving network is made exactly momentum-conserving in rational arithmetic (each velocity
# row's angle entries sum to 0: the diagonal spring entry is corrected exactly), its environment gets a chain
# of integrators that v cannot see, q1' = s·Σ w (the boundary angles), q2' = s·q1, …, so that the common
# angle and the integrators form a Jordan block at 0 of size 1 + length.  The library is given the data
# rounded to doubles, the corrected entries rounded to nearest or pushed by some ulps either way (which
# moves the common angle's eigenvalue to about ±1e-15, the sign the library must not decide by), optionally
# in a dense realization of the environment (a rational similarity T: every entry rounded, no exact zero
# column).
# The exact judge (:func:`exact_verdict`) reads the intended rational matrix: the minimal polynomial's
# multiplicity of the root 0 (checked against rank A and rank A²), the null space's visibility in z, and
# the other roots isolated by Arb.

@dataclasses.dataclass
class JordanCase:
    label: str
    G: Subsystem  # the data the library is given (rounded)
    E: Environment
    Gx: dict  # the intended network, exact (flint.fmpq_mat)
    Ex: dict
    length: int  # integrators in the chain (the Jordan block at 0 has size 1 + length)
    push: int  # ulps by which the corrected entries are pushed (0: rounded to nearest)
    dense: bool


def _fq(M: np.ndarray):
    import flint

    M = np.atleast_2d(np.asarray(M, dtype=float))
    return flint.fmpq_mat(M.shape[0], M.shape[1], [flint.fmpq(*float(a).as_integer_ratio()) for a in M.ravel()])


def _zeros(r: int, c: int):
    import flint

    return flint.fmpq_mat(r, c)


def _blocks(rows) -> object:
    """A block matrix of fmpq_mat blocks (a list of rows of blocks)."""
    import flint

    out = []
    for brow in rows:
        h = brow[0].nrows()
        for i in range(h):
            out.append([x for B in brow for x in (B.tolist()[i] if B.ncols() else [])])
    return flint.fmpq_mat(len(out), len(out[0]), [x for r in out for x in r])


def _rounded(Q, push: int = 0, at=()) -> np.ndarray:
    """The doubles of an exact matrix, rounded to nearest; the nonzero entries ``at`` pushed |push| ulps up
    (push > 0) or down past the exact value (an exact zero is structure: it stays)."""
    from fractions import Fraction

    out = np.array([[float(Fraction(int(q.p), int(q.q))) for q in r] for r in Q.tolist()], dtype=float)
    out = out.reshape(Q.nrows(), Q.ncols())
    for i, j in at if push else ():
        q = Q[i, j]
        exact = Fraction(int(q.p), int(q.q))
        if exact == 0:
            continue
        f, up = float(out[i, j]), push > 0
        steps = abs(push)
        while (Fraction(f) <= exact) if up else (Fraction(f) >= exact):
            f, steps = float(np.nextafter(f, np.inf if up else -np.inf)), steps - 1
        for _ in range(max(steps, 0)):
            f = float(np.nextafter(f, np.inf if up else -np.inf))
        out[i, j] = f
    return out


def exact_subsystem(G: Subsystem) -> dict:
    return {k: _fq(getattr(G, k)) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}


def exact_environment(E: Environment) -> dict:
    return {k: _fq(getattr(E, k)) if getattr(E, k).size else _zeros(*getattr(E, k).shape) for k in "ABCD"}


def exact_preexisting(Gx: dict, Ex: dict):
    """The pre-existing network's state matrix and z rows (eq. timepre), exactly (loop_matrices in rationals)."""
    ne = Ex["A"].nrows()
    top = [Gx["A"] + Gx["L"] * Ex["D"] * Gx["Gamma"], Gx["L"] * Ex["C"]]
    bot = [Ex["B"] * Gx["Gamma"], Ex["A"]]
    A = _blocks([top, bot])
    Cz = _blocks([[Gx["S"], _zeros(Gx["S"].nrows(), ne)]])
    return A, Cz


def exact_simple_loop(Gx: dict, Ex: dict, K) -> tuple:
    """The loop of G, Ḡ and the controller u = +K(y, w, v) (closed_loop in rationals); its z rows."""
    A0, Cz = exact_preexisting(Gx, Ex)
    ne = Ex["A"].nrows()
    ny, nw = Gx["C"].nrows(), Gx["Gamma"].nrows()
    M = _blocks([[Gx["C"], _zeros(ny, ne)], [Gx["Gamma"], _zeros(nw, ne)], [Ex["D"] * Gx["Gamma"], Ex["C"]]])
    Bu = _blocks([[Gx["B"]], [_zeros(ne, Gx["B"].ncols())]])
    KA, KB, KC, KD = (_fq(X) for X in (K.A, K.B, K.C, K.D))
    A = _blocks([[A0 + Bu * KD * M, Bu * KC], [KB * M, KA]])
    return A, _blocks([[Cz, _zeros(Cz.nrows(), K.n_states)]])


def _null_space(A):
    """A basis of the null space of an exact matrix (from its reduced row echelon form)."""
    R, rank = A.rref()
    n = A.ncols()
    rows = R.tolist()
    pivots = []
    for i in range(int(rank)):
        pivots.append(next(j for j in range(n) if rows[i][j] != 0))
    free = [j for j in range(n) if j not in pivots]
    basis = []
    for f in free:
        x = [0] * n
        x[f] = 1
        for i, p in enumerate(pivots):
            x[p] = -rows[i][f]
        basis.append(x)
    return basis


def exact_verdict(A, Cz) -> tuple[str, int, str]:
    """The exact judge: ``(status, size of the largest Jordan block at 0, reason)`` of x' = A x (rational A).

    Unstable when 0 has a Jordan chain (x² divides the minimal polynomial; rank A > rank A²), when a null
    vector is seen by z (``Cz``), or when another root of the minimal polynomial has Re ≥ 0; undecided when
    Arb cannot separate a root from the axis at 512 bits; stable otherwise.
    """
    import flint

    mp = A.minpoly()
    coeffs = [mp[i] for i in range(mp.degree() + 1)]
    m0 = next(i for i, c in enumerate(coeffs) if c != 0)
    r1, r2 = int(A.rank()), int((A * A).rank())
    assert (m0 >= 2) == (r1 > r2), (m0, r1, r2)
    if m0 >= 2:
        return "unstable", m0, f"Jordan chain at 0 (rank A = {r1} > rank A² = {r2})"
    if m0 == 1:
        for x in _null_space(A):
            col = flint.fmpq_mat(len(x), 1, x)
            if any(e != 0 for e in (Cz * col).entries()):
                return "unstable", 1, "a null vector seen by z"
    rest = flint.fmpq_poly(coeffs[m0:]).numer()
    if rest.degree() <= 0:
        return "stable", m0, "no other root"
    for prec in (64, 128, 512):
        with flint.ctx.workprec(prec):
            re = [z.real for z, _ in rest.complex_roots()]
        if any(r > 0 for r in re) or any(r.is_exact() and r.is_zero() for r in re):
            return "unstable", m0, "a root with Re λ ≥ 0"
        if all(r < 0 for r in re):
            return "stable", m0, "every other root has Re λ < 0"
    return "undecided", m0, "a root straddles the axis at 512 bits"


def jordan_case(rng: np.random.Generator, net: SoakNetwork, length: int, push: int = 0, *, dense: bool = False,
                scale: float | None = None) -> JordanCase:
    """The network ``net`` (momentum-conserving) made exact, with a chain of ``length`` integrators v cannot see."""
    import flint

    assert net.momentum and length >= 1
    G, E = net.G, net.E
    Gx, Ex = exact_subsystem(G), exact_environment(E)
    n, ne = G.n, E.n_states
    n_sub, n_env = n // 2, ne // 2
    v = flint.fmpq_mat(n + ne, 1, [1] * n_sub + [0] * n_sub + [1] * n_env + [0] * n_env)
    A0, _ = exact_preexisting(Gx, Ex)
    r = (A0 * v).entries()
    GA, EA = Gx["A"], Ex["A"]
    for i in range(n_sub):
        GA[n_sub + i, i] = GA[n_sub + i, i] - r[n_sub + i]
    for j in range(n_env):
        EA[n_env + j, j] = EA[n_env + j, j] - r[n + n_env + j]
    assert not any(e != 0 for e in (exact_preexisting(Gx, Ex)[0] * v).entries())
    # the chain: q1' = s Σ w, q_k' = s q_(k-1); nothing reads q
    s = flint.fmpq(*float(scale if scale is not None else 2.0 ** int(rng.integers(-3, 4))).as_integer_ratio())
    nw = E.n_w
    A = [[EA[i, j] for j in range(ne)] + [0] * length for i in range(ne)]
    for k in range(length):
        A.append([0] * (ne + length))
        if k:
            A[-1][ne + k - 1] = s
    B = [[Ex["B"][i, j] for j in range(nw)] for i in range(ne)] + [[s] * nw] + [[0] * nw for _ in range(length - 1)]
    m = ne + length
    HA = flint.fmpq_mat(m, m, [x for row in A for x in row])
    HB = flint.fmpq_mat(m, nw, [x for row in B for x in row])
    HC = _blocks([[Ex["C"], _zeros(Ex["C"].nrows(), length)]])
    HD = Ex["D"]
    if dense:  # a rational similarity mixing every state of the environment: no exact zero is left
        N = rng.integers(-2, 3, (m, m)) / 8.0
        T = _fq(np.eye(m) + N)
        Ti = T.inv()
        HA, HB, HC = Ti * HA * T, Ti * HB, HC * T
    Hx = {"A": HA, "B": HB, "C": HC, "D": HD}
    g_at = [(n_sub + i, i) for i in range(n_sub)]  # the corrected spring entries, pushed
    e_at = [] if dense else [(n_env + j, j) for j in range(n_env)]
    Gr = dataclasses.replace(G, A=_rounded(GA, push, g_at))
    Er = Environment(_rounded(HA, push, e_at), _rounded(HB), _rounded(HC), E.D, name=f"chain of {length}")
    label = f"chain {length}, {'dense' if dense else 'triangular'}, push {push:+d}"
    return JordanCase(label, Gr, Er, Gx, Hx, length, push, dense)
