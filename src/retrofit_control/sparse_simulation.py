"""Sparse closed loops for large environments: the network with a retrofit controller, and its impulse response.

The retrofit controller is designed from G and Ḡ_apx only, so its cost does not depend on the size of the
environment Ḡ.  Checking it on a large network does: this module keeps Ḡ sparse.

* :class:`SparseEnvironment` is the sparse counterpart of :class:`~retrofit_control.systems.Environment`
  (``A``, ``B``, ``C`` as ``scipy.sparse`` CSR matrices, ``D`` dense);
* :func:`sparse_oscillator_environment` / :func:`sparse_paper_network` build the oscillator environment of
  :mod:`retrofit_control.oscillators` directly in sparse form (same graph, same node order, same numbers as
  :func:`~retrofit_control.oscillators.oscillator_network`, which builds dense Laplacians);
* :func:`sparse_closed_loop` assembles the loop of :func:`retrofit_control.evaluation.closed_loop`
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
import scipy.sparse.linalg as spla

from .errors import ShapeError
from .evaluation import _check_controller, _controller_lti
from .oscillators import _node_attr, paper_graph
from .systems import Environment, Subsystem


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
        """As a dense :class:`~retrofit_control.systems.Environment` (small sizes only)."""
        return Environment(self.A.toarray(), self.B.toarray(), self.C.toarray(), self.D)

    @classmethod
    def from_dense(cls, env: Environment) -> SparseEnvironment:
        """From a dense :class:`~retrofit_control.systems.Environment`."""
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
    """The environment of :func:`~retrofit_control.oscillators.oscillator_network`, built sparse.

    State (θ, θ̇) of the environment nodes in graph order; input w = θ of ``boundary_nodes``; output v at
    them.  Node attributes ``M``, ``D`` and edge attribute ``K`` are read as there (missing: the defaults).
    """
    sub_set = set(subsystem_nodes)
    env = [v for v in graph.nodes if v not in sub_set]
    ne, nb = len(env), len(boundary_nodes)
    if ne == 0:
        raise ShapeError("the environment is empty")
    eidx = {v: k for k, v in enumerate(env)}
    bidx = {v: k for k, v in enumerate(boundary_nodes)}
    Me, De = _node_attr(graph, env, "M", inertia), _node_attr(graph, env, "D", damping)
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
    """The environment of :func:`~retrofit_control.oscillators.paper_network` ``(kc, rows=, cols=)``, sparse.

    The subsystem G does not depend on the grid size; take it from ``paper_network(kc).subsystem``.
    """
    graph = paper_graph(kc, rows=rows, cols=cols)
    return sparse_oscillator_environment(graph, range(1, 7), (1, 5, 6))


def sparse_closed_loop(
    subsystem: Subsystem, environment: SparseEnvironment | Environment, controller=None
) -> tuple[sp.csr_matrix, np.ndarray, sp.csr_matrix]:
    """The loop of :func:`retrofit_control.evaluation.closed_loop` with sparse matrices.

    Parameters
    ----------
    subsystem : Subsystem
        G (dense, small).
    environment : SparseEnvironment or Environment
        Ḡ (converted to sparse if dense).
    controller : RetrofitController or LTI or None
        u = K(y, w, v), inputs ordered (y, w, v).

    Returns
    -------
    A : scipy.sparse.csr_matrix
        State matrix, state (x, x_e, x_K).
    B : numpy.ndarray
        d → state.
    C : scipy.sparse.csr_matrix
        State → (z, u).
    """
    G = subsystem
    E = environment if isinstance(environment, SparseEnvironment) else SparseEnvironment.from_dense(environment)
    d = G.dims
    if E.D.shape != (d["v"], d["w"]):
        raise ShapeError(f"environment maps {E.D.shape[1]} inputs to {E.D.shape[0]} outputs; G needs w → v")
    ne = E.n_states
    A0 = sp.bmat(
        [[sp.csr_matrix(G.A + G.L @ E.D @ G.Gamma), sp.csr_matrix(G.L) @ E.C], [E.B @ sp.csr_matrix(G.Gamma), E.A]],
        format="csr",
    )
    K = _controller_lti(controller)
    Bd = np.vstack([G.W, np.zeros((ne, d["d"]))])
    Cz = sp.hstack([sp.csr_matrix(G.S), sp.csr_matrix((d["z"], ne))], format="csr")
    if K is None:
        C = sp.vstack([Cz, sp.csr_matrix((d["u"], G.n + ne))], format="csr")
        return A0, Bd, C
    _check_controller(G, K)
    # measurement (y, w, v) from (x, x_e)
    M = sp.vstack(
        [
            sp.hstack([sp.csr_matrix(np.vstack([G.C, G.Gamma])), sp.csr_matrix((d["y"] + d["w"], ne))]),
            sp.hstack([sp.csr_matrix(E.D @ G.Gamma), E.C]),
        ],
        format="csr",
    )
    Bu = sp.vstack([sp.csr_matrix(G.B), sp.csr_matrix((ne, d["u"]))], format="csr")
    KD, KC, KB = sp.csr_matrix(K.D), sp.csr_matrix(K.C), sp.csr_matrix(K.B)
    A = sp.bmat([[A0 + Bu @ (KD @ M), Bu @ KC], [KB @ M, sp.csr_matrix(K.A)]], format="csr")
    B = np.vstack([Bd, np.zeros((K.n_states, d["d"]))])
    C = sp.vstack([sp.hstack([Cz, sp.csr_matrix((d["z"], K.n_states))]), sp.hstack([KD @ M, KC])], format="csr")
    return A, B, C


def sparse_impulse_response(
    A: sp.spmatrix,
    B: np.ndarray,
    C: sp.spmatrix,
    t: np.ndarray,
    *,
    impulse: int = 0,
    method: str = "expm",
) -> np.ndarray:
    """Outputs ``C x(t)`` of ẋ = A x, x(0) = B[:, impulse] (a unit impulse in that channel) on a uniform grid.

    Parameters
    ----------
    A, B, C
        From :func:`sparse_closed_loop`.
    t : numpy.ndarray
        Uniform grid starting at 0.
    impulse : int
        Disturbance channel.
    method : {"expm", "trapezoidal"}
        ``"expm"``: :func:`scipy.sparse.linalg.expm_multiply` over the grid, in chunks of 200 points so that
        at most 200 states are held (accurate to about machine precision).  ``"trapezoidal"``: the
        trapezoidal rule (Crank–Nicolson) with one sparse LU of ``I − (dt/2) A``; error O(dt²).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(t), outputs)``, rows at the times of ``t``.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or len(t) < 2 or abs(t[0]) > 0 or not np.allclose(np.diff(t), t[1] - t[0]):
        raise ShapeError("t must be a uniform time grid starting at 0 with at least two points")
    A = sp.csc_matrix(A)
    C = sp.csr_matrix(C)
    x = np.asarray(B, dtype=float)[:, impulse].copy()
    dt = t[1] - t[0]
    Y = np.empty((len(t), C.shape[0]))
    if method == "expm":
        k, chunk = 0, 200
        Y[0] = C @ x
        while k < len(t) - 1:
            steps = min(chunk, len(t) - 1 - k)
            X = spla.expm_multiply(A, x, start=0.0, stop=steps * dt, num=steps + 1, endpoint=True)
            Y[k + 1 : k + steps + 1] = (C @ X[1:].T).T
            x = X[-1]
            k += steps
        return Y
    if method == "trapezoidal":
        n = A.shape[0]
        eye = sp.identity(n, format="csc")
        lu = spla.splu((eye - 0.5 * dt * A).tocsc())
        R = (eye + 0.5 * dt * A).tocsr()
        for k in range(len(t)):
            Y[k] = C @ x
            x = lu.solve(R @ x)
        return Y
    raise ShapeError(f"method must be 'expm' or 'trapezoidal', got {method!r}")


__all__ = [
    "SparseEnvironment",
    "sparse_closed_loop",
    "sparse_impulse_response",
    "sparse_oscillator_environment",
    "sparse_paper_network",
]
