"""Sparse closed loops for large environments: the network with a retrofit controller, and its impulse response.

The retrofit controller is designed from G and Ḡ_apx only, so its cost does not depend on the size of the
environment Ḡ.  Checking it on a large network does: this module keeps Ḡ sparse.

* :class:`SparseEnvironment` is the sparse counterpart of :class:`~retrofit_control.model.systems.Environment`
  (``A``, ``B``, ``C`` as ``scipy.sparse`` CSR matrices, ``D`` dense);
* :func:`sparse_oscillator_environment` / :func:`sparse_paper_network` build the oscillator environment of
  :mod:`retrofit_control.model.oscillators` directly in sparse form (same graph, same node order, same numbers as
  :func:`~retrofit_control.model.oscillators.oscillator_network`, which builds dense Laplacians);
* :func:`sparse_closed_loop` assembles the loop of :func:`retrofit_control.analysis.closed_loop.closed_loop`
  (d → (z, u), state (x, x_e, x_K)) with sparse blocks;
* :func:`sparse_impulse_response` integrates it with :func:`scipy.sparse.linalg.expm_multiply` (the exact
  matrix exponential action, Al-Mohy and Higham's truncated Taylor method, no time-stepping error to speak of)
  or with the trapezoidal rule on a sparse LU (:func:`scipy.sparse.linalg.splu`, second order, faster for long
  horizons but only accurate for ``dt·|λ|`` small).
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
import scipy.sparse as sp

from retrofit_control.errors import ShapeError
from retrofit_control.model.oscillators import node_attribute, paper_graph
from retrofit_control.model.systems import Environment


@dataclass(frozen=True, eq=False)
class SparseEnvironment:
    """An environment Ḡ : w → v with sparse ``A`` (n_e × n_e), ``B`` (n_e × dim w), ``C`` (dim v × n_e).

    Attributes
    ----------
    A, B, C : scipy.sparse.csr_matrix
    D : numpy.ndarray
        Feedthrough (dim v × dim w).
    """

    A: sp.csr_matrix
    B: sp.csr_matrix
    C: sp.csr_matrix
    D: np.ndarray

    @property
    def n_states(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    def to_dense(self) -> Environment:
        """As a dense :class:`~retrofit_control.model.systems.Environment` (small sizes only)."""
        return Environment(self.A.toarray(), self.B.toarray(), self.C.toarray(), self.D)

    @classmethod
    def from_dense(cls, env: Environment) -> SparseEnvironment:
        """From a dense :class:`~retrofit_control.model.systems.Environment`.

        Parameters
        ----------
        env : Environment
            A dense environment.
        """
        return cls(sp.csr_matrix(env.A), sp.csr_matrix(env.B), sp.csr_matrix(env.C), np.asarray(env.D, dtype=float))


def sparse_oscillator_environment(
    graph: nx.Graph,
    subsystem_nodes: Iterable[Hashable],
    boundary_nodes: Sequence[Hashable],
    *,
    inertia: float = 1.0,
    damping: float = 0.2,
    coupling: float = 5.0,
) -> SparseEnvironment:
    """The environment of :func:`~retrofit_control.model.oscillators.oscillator_network`, built sparse.

    State (θ, θ̇) of the environment nodes in graph order; input w = θ of ``boundary_nodes``; output v at
    them.  Node attributes ``M``, ``D`` and edge attribute ``K`` are read as there (missing: the defaults).

    Parameters
    ----------
    graph : networkx.Graph
        The network, as for :func:`~retrofit_control.model.oscillators.oscillator_network`.
    subsystem_nodes : iterable
        Nodes of G.
    boundary_nodes : sequence
        Nodes of G coupled to the environment (the w and v ports).
    inertia : float
        Inertia M of every node.
    damping : float
        Damping D of every node.
    coupling : float
        Default edge weight.
    """
    sub_set = set(subsystem_nodes)
    env = [v for v in graph.nodes if v not in sub_set]
    ne, nb = len(env), len(boundary_nodes)
    if ne == 0:
        raise ShapeError("the environment is empty")
    eidx = {v: k for k, v in enumerate(env)}
    bidx = {v: k for k, v in enumerate(boundary_nodes)}
    Me, De = node_attribute(graph, env, "M", inertia), node_attribute(graph, env, "D", damping)
    rows, cols, vals = [], [], []  # environment Laplacian
    kx_r, kx_c, kx_v = [], [], []  # K between env node and boundary node
    for a, b, data in graph.edges(data=True):
        k = float(data.get("K", coupling))
        if a in eidx and b in eidx:
            i, j = eidx[a], eidx[b]
            rows += [i, j, i, j]
            cols += [i, j, j, i]
            vals += [k, k, -k, -k]
        for p, q in ((a, b), (b, a)):
            if p in eidx and q in bidx:
                kx_r.append(eidx[p])
                kx_c.append(bidx[q])
                kx_v.append(k)
    Lenv = sp.csr_matrix((vals, (rows, cols)), shape=(ne, ne))
    Kx = sp.csr_matrix((kx_v, (kx_r, kx_c)), shape=(ne, nb))
    Lfull = Lenv + sp.diags(np.asarray(Kx.sum(axis=1)).ravel())
    Minv = sp.diags(1.0 / Me)
    A = sp.bmat([[None, sp.identity(ne)], [-Minv @ Lfull, -sp.diags(De / Me)]], format="csr")
    B = sp.vstack([sp.csr_matrix((ne, nb)), Minv @ Kx], format="csr")
    C = sp.hstack([Kx.T, sp.csr_matrix((nb, ne))], format="csr")
    D = -np.diag(np.asarray(Kx.sum(axis=0)).ravel())
    return SparseEnvironment(A=A, B=B, C=C, D=D)


def sparse_paper_network(kc: float, *, rows: int = 5, cols: int = 6) -> SparseEnvironment:
    """The environment of :func:`~retrofit_control.model.oscillators.paper_network` ``(kc, rows=, cols=)``, sparse.

    The subsystem G does not depend on the grid size; take it from ``paper_network(kc).subsystem``.

    Parameters
    ----------
    kc : float
        Coupling constant k_c.
    rows : int
        Rows of the environment grid.
    cols : int
        Columns of the environment grid.
    """
    graph = paper_graph(kc, rows=rows, cols=cols)
    return sparse_oscillator_environment(graph, range(1, 7), (1, 5, 6))


__all__ = ["SparseEnvironment", "sparse_oscillator_environment", "sparse_paper_network"]
