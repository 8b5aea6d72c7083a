"""Subsystem graphs and environment families of the paper's network (model.topologies, paper_graph)."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.errors import TopologyError
from retrofit_control.model.oscillators import PAPER_LINKS, PAPER_SUBSYSTEM_EDGES, grid_node, paper_graph, paper_network
from retrofit_control.model.topologies import (
    K6_EDGES,
    connected_subsystem_graphs,
    edges_string,
    geometric_environment,
    parse_environment,
    parse_subsystem_edges,
    random_subsystem_sample,
    validate_subsystem_edges,
)


def _connected_count(n: int) -> int:
    """Connected labelled graphs on n nodes: c(m) = 2^C(m,2) − Σ_k C(m−1, k−1) c(k) 2^C(m−k,2)."""
    c = {1: 1}
    for m in range(2, n + 1):
        c[m] = 2 ** math.comb(m, 2) - sum(math.comb(m - 1, k - 1) * c[k] * 2 ** math.comb(m - k, 2) for k in range(1, m))
    return c[n]


def test_enumeration_is_every_connected_graph_once():
    graphs = connected_subsystem_graphs()
    assert len(graphs) == _connected_count(6) == len(set(graphs))
    assert all(nx.is_connected(nx.Graph(g)) and set(nx.Graph(g).nodes) == set(range(1, 7)) for g in graphs[::97])
    assert validate_subsystem_edges(PAPER_SUBSYSTEM_EDGES) in set(graphs)
    assert [len(g) for g in graphs] == sorted(len(g) for g in graphs)  # by edge count, stable
    assert random_subsystem_sample(20, 4) == random_subsystem_sample(20, 4)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [("1-2,2-7", "2-7"), ("1-1,1-2", "1-1"), ("1-2,3-4", "not connected"), ("1-2,a-b", "'a-b'"), ("0-1", "0-1")],
)
def test_bad_edges_are_refused_naming_the_edge(text, fragment):
    with pytest.raises(TopologyError, match=fragment):
        parse_subsystem_edges(text)


@settings(max_examples=30, deadline=None)
@given(st.sets(st.sampled_from(K6_EDGES), min_size=5))
def test_edge_strings_round_trip(edges):
    g = nx.Graph(list(edges))
    if g.number_of_nodes() < 6 or not nx.is_connected(g):
        with pytest.raises(TopologyError):
            validate_subsystem_edges(edges)
        return
    norm = validate_subsystem_edges([(b, a) for a, b in edges])  # reversed pairs normalize the same
    assert parse_subsystem_edges(edges_string(norm)) == norm == tuple(sorted(edges))


def test_default_graph_is_the_reconstruction():
    g = paper_graph(2.0)
    want = {frozenset(e) for e in PAPER_SUBSYSTEM_EDGES} | {frozenset(e) for e in PAPER_LINKS}
    for r, c in itertools.product(range(5), range(6)):
        if c + 1 < 6:
            want.add(frozenset((grid_node(r, c), grid_node(r, c + 1))))
        if r + 1 < 5:
            want.add(frozenset((grid_node(r, c), grid_node(r + 1, c))))
    assert {frozenset(e) for e in g.edges} == want
    assert all(g.edges[a, b]["K"] == 2.0 for a, b in PAPER_LINKS)


def test_subsystem_and_environment_decouple():
    """G depends on the subsystem graph only, Ḡ on the environment family only (what the study caches)."""
    star = ((1, 2), (1, 3), (1, 4), (1, 5), (1, 6))
    a, b = paper_network(4.0), paper_network(4.0, subsystem_edges=star)
    c = paper_network(4.0, subsystem_edges=star, environment="geometric-1")
    for X, Y in ((a.environment, b.environment),):
        for M in ("A", "B", "C", "D"):
            np.testing.assert_array_equal(getattr(X, M), getattr(Y, M))
    np.testing.assert_array_equal(b.subsystem.A, c.subsystem.A)
    assert not np.array_equal(a.subsystem.A, b.subsystem.A)
    # the subsystem's Laplacian block is the star's, built by hand
    L = np.zeros((6, 6))
    for i, j in star:
        L[i - 1, i - 1] += 5.0
        L[j - 1, j - 1] += 5.0
        L[i - 1, j - 1] -= 5.0
        L[j - 1, i - 1] -= 5.0
    np.testing.assert_allclose(b.subsystem.A[6:, :6], -L)


def test_geometric_environment_is_seeded_connected_and_linked_at_the_left():
    env, links = geometric_environment(2)
    env2, links2 = geometric_environment(2)
    assert sorted(env.edges) == sorted(env2.edges) and links == links2
    assert nx.is_connected(env) and sorted(env.nodes) == list(range(7, 37))
    pos = nx.get_node_attributes(env, "pos")
    left = sorted(env.nodes, key=lambda v: pos[v][0])[:3]
    assert {e for _, e in links} == set(left) and [s for s, _ in links] == [1, 6, 5]
    net = paper_network(1.0, environment="geometric-2")
    assert net.environment.n_states == 60 and net.boundary_nodes == (1, 5, 6)
    with pytest.raises(TopologyError, match="geometric-<seed>"):
        parse_environment("torus")
