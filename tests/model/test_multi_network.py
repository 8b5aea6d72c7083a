"""The multi-operator data model (issue 15): MultiNetwork, environments of each operator, oscillator builders."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from multi_strategies import draws, fr_environment
from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.multi import MultiNetwork, network_lti
from retrofit_control.model.multi_oscillators import (
    OperatorNodes,
    multi_oscillator_network,
    operators_graph,
    operators_network,
)
from retrofit_control.model.oscillators import oscillator_network
from retrofit_control.model.systems import Environment, Subsystem

OMEGA = (0.13, 0.9, 2.7, 8.1)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b, 2) / max(1.0, np.linalg.norm(b, 2)))


def _single_environment(graph: nx.Graph, op: OperatorNodes) -> Environment:
    """Operator's environment built the single-subsystem way: everything outside its nodes is one environment."""
    return oscillator_network(graph, op.nodes, u_nodes=op.u_nodes, d_nodes=op.d_nodes, y_nodes=op.y_nodes,
                              z_nodes=op.z_nodes, boundary_nodes=op.boundary_nodes).environment


@st.composite
def oscillator_partitions(draw):
    """A connected random oscillator graph with 2–4 disjoint subsystems (random weights, possibly no rest nodes)."""
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    n_ops = draw(st.integers(2, 4))
    sizes = [int(rng.integers(1, 4)) for _ in range(n_ops)]
    n_rest = draw(st.sampled_from((0, 2, 5)))
    n = sum(sizes) + n_rest
    g = nx.connected_watts_strogatz_graph(n, 2, 0.5, seed=seed) if n >= 3 else nx.path_graph(n)
    for a, b in list(g.edges):
        g.edges[a, b]["K"] = float(rng.uniform(0.3, 6.0))
    for v in g.nodes:
        g.nodes[v]["M"] = float(rng.uniform(0.5, 2.0))
        g.nodes[v]["D"] = float(rng.uniform(0.05, 0.5))
    order = [int(x) for x in rng.permutation(n)]
    ops, p = [], 0
    for k, s in enumerate(sizes):
        nodes = tuple(order[p : p + s])
        p += s
        ops.append(OperatorNodes(nodes=nodes, u_nodes=nodes[:1], d_nodes=nodes, y_nodes=nodes[-1:], name=f"op{k}"))
    return g, ops


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(oscillator_partitions())
def test_environment_of_each_operator_is_the_single_partition_environment(case):
    """Ḡ_i derived from the multi-operator network equals the environment of G_i built by the single-subsystem
    code (everything outside G_i as one environment), to 1e-9 on frequency responses."""
    g, ops = case
    net = multi_oscillator_network(g, ops)
    for i, op in enumerate(ops):
        E = net.environment_of(i)
        ref = _single_environment(g, op)
        assume(ref.n_w > 0)
        assert (E.n_v, E.n_w) == (ref.n_v, ref.n_w)
        for w in OMEGA:
            assert _rel(E.as_lti().evaluate(1j * w), ref.as_lti().evaluate(1j * w)) <= 1e-9
        np.testing.assert_allclose(E.D, ref.D, atol=1e-12)  # the feedthrough: each operator's own link stiffness


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(draws())
def test_environment_of_matches_an_independent_frequency_computation(d):
    """Ḡ_i (state space, with and without the others' retrofit controllers) against Ḡ_i(jω) solved from R(jω)
    and each other subsystem's v_k → w_k map (strategies' frequency responses, no package interconnection)."""
    assume(d is not None)
    net = d.net
    for i in range(net.n_operators):
        others = {k: d.retrofit[k] for k in range(net.n_operators) if k != i}
        E0, E1 = net.environment_of(i), net.environment_of(i, others)
        for w in OMEGA:
            ref = fr_environment(net, i, {}, w)
            assert _rel(E0.as_lti().evaluate(1j * w), ref) <= 1e-9
            assert _rel(E1.as_lti().evaluate(1j * w), fr_environment(net, i, others, w)) <= 1e-9


@pytest.mark.parametrize("n_operators", [2, 3, 4])
def test_study_network(n_operators):
    """operators_network: each side's subsystem is the paper's (12 states, 3 w/v); no direct couplings without
    ties; the network without control is stable up to the common angle, which z cannot see."""
    net = operators_network(4.0, n_operators)
    g, ops = operators_graph(4.0, n_operators)
    assert net.names == ("west", "east", "north", "south")[:n_operators]
    assert net.rest.n_states == 2 * 6 * 7
    for i, (G, op) in enumerate(zip(net.subsystems, ops)):
        assert (G.n, G.dims.w, G.dims.v, G.dims.u, G.dims.d, G.dims.z, G.dims.y) == (12, 3, 3, 3, 3, 6, 6)
        ref = _single_environment(g, op)
        assert _rel(net.environment_of(i).as_lti().evaluate(0.7j), ref.as_lti().evaluate(0.7j)) <= 1e-9
    ws, vs = net.slices("w"), net.slices("v")
    for i in range(n_operators):
        for k in range(n_operators):
            if i != k:
                assert not np.any(net.rest.D[vs[i], ws[k]])
    adm = check_admissible(net.stacked(), net.rest)
    assert adm.admissible and adm.marginal.size == 1


def test_ties_are_direct_couplings():
    """With ties, the rest's feedthrough has off-diagonal blocks (w_k of one operator → v_i of the next)."""
    net = operators_network(4.0, 3, ties=2.0)
    ws, vs = net.slices("w"), net.slices("v")
    assert np.any(net.rest.D[vs[0], ws[1]]) and np.any(net.rest.D[vs[1], ws[0]])
    np.testing.assert_allclose(net.rest.D, net.rest.D.T)  # symmetric couplings K_ij = K_ji


def test_network_lti_ports():
    """The cut network is the environment; an additive input at u_k of an uncontrolled operator is u_k itself."""
    net = operators_network(1.0, 2, rows=3, cols=3)
    env = network_lti(net, cut=0, outputs=(("v", 0),))
    E = net.environment_of(0)
    np.testing.assert_allclose(env.evaluate(0.5j), E.as_lti().evaluate(0.5j), rtol=1e-12)
    sys = network_lti(net, inputs=(("u", 1), ("d", 1)), outputs=(("z", 1),))
    G = net.subsystems[1]
    # u and d enter through B and W: here (paper ports) B = W on nodes 2, 3 and 4 vs 1, 2, 3, so the columns
    # of the shared nodes 2 and 3 agree
    R = sys.evaluate(0.4j)
    np.testing.assert_allclose(R[:, 0:2], R[:, 4:6], rtol=1e-12)
    assert sys.inputs[0] == "east.u[0]" and sys.outputs[0] == "east.z[0]"
    assert G.dims.u == 3


def test_bad_input():
    G = operators_network(1.0, 2, rows=3, cols=3).subsystems[0]
    rest = Environment.zero(6, 6)
    with pytest.raises(ShapeError, match="at least two"):
        MultiNetwork((G,), Environment.zero(3, 3))
    with pytest.raises(ShapeError, match=r"D must have shape \(6, 6\)"):
        MultiNetwork((G, G), Environment.zero(5, 6))
    with pytest.raises(ParameterError, match="unique"):
        MultiNetwork((G, G), rest, names=("a", "a"))
    net = MultiNetwork((G, G), rest, names=("a", "b"))
    with pytest.raises(ParameterError, match="unknown operator 'c'"):
        net.environment_of("c")
    with pytest.raises(ParameterError, match="out of range"):
        net.environment_of(2)
    bad = LTI(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.zeros((1, 2)))
    with pytest.raises(ShapeError, match="controller of b"):
        net.environment_of("a", {"b": bad})
    with pytest.raises(ParameterError, match="cut out"):
        network_lti(net, {0: LTI(np.zeros((0, 0)), np.zeros((0, 12)), np.zeros((3, 0)), np.zeros((3, 12)))}, cut=0)
    with pytest.raises(ParameterError, match="n_operators"):
        operators_graph(4.0, 5)
    with pytest.raises(ParameterError, match="k_c"):
        operators_graph(-1.0, 2)
    g = nx.path_graph(5)
    with pytest.raises(ShapeError, match="disjoint"):
        multi_oscillator_network(g, [OperatorNodes((0, 1), (0,), (0,), (0,)), OperatorNodes((1, 2), (1,), (1,), (1,))])
    with pytest.raises(ShapeError, match="two operators"):
        multi_oscillator_network(g, [OperatorNodes((0, 1), (0,), (0,), (0,))])
    assert isinstance(net.stacked(), Subsystem) and net.stacked().dims.w == 6
