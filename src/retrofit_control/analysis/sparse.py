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

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from retrofit_control.errors import ShapeError
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.sparse import SparseEnvironment
from retrofit_control.model.systems import Environment, Subsystem


def sparse_closed_loop(
    subsystem: Subsystem, environment: SparseEnvironment | Environment, controller=None
) -> tuple[sp.csr_matrix, np.ndarray, sp.csr_matrix]:
    """The loop of :func:`retrofit_control.analysis.closed_loop.closed_loop` with sparse matrices.

    Parameters
    ----------
    subsystem : Subsystem
        G (dense, small).
    environment : SparseEnvironment or Environment
        Ḡ (converted to sparse if dense).
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v), inputs ordered (y, w, v).

    Returns
    -------
    A : scipy.sparse.csr_matrix
        State matrix, state (x, x_e, x_K).
    B : numpy.ndarray
        d → state.
    C : scipy.sparse.csr_matrix
        State → (z, u).
    """
    G = as_subsystem(subsystem)
    E = environment
    if not isinstance(E, SparseEnvironment):
        E = SparseEnvironment.from_dense(as_environment(environment, subsystem=G))
    d = G.dims
    if E.D.shape != (d.v, d.w):
        raise ShapeError(f"environment maps {E.D.shape[1]} inputs to {E.D.shape[0]} outputs; G needs w → v")
    ne = E.n_states
    A0 = sp.bmat(
        [[sp.csr_matrix(G.A + G.L @ E.D @ G.Gamma), sp.csr_matrix(G.L) @ E.C], [E.B @ sp.csr_matrix(G.Gamma), E.A]],
        format="csr",
    )
    K = as_controller(controller, subsystem=G)
    Bd = np.vstack([G.W, np.zeros((ne, d.d))])
    Cz = sp.hstack([sp.csr_matrix(G.S), sp.csr_matrix((d.z, ne))], format="csr")
    if K is None:
        C = sp.vstack([Cz, sp.csr_matrix((d.u, G.n + ne))], format="csr")
        return A0, Bd, C
    G.check_controller(K)
    # measurement (y, w, v) from (x, x_e)
    M = sp.vstack(
        [
            sp.hstack([sp.csr_matrix(np.vstack([G.C, G.Gamma])), sp.csr_matrix((d.y + d.w, ne))]),
            sp.hstack([sp.csr_matrix(E.D @ G.Gamma), E.C]),
        ],
        format="csr",
    )
    Bu = sp.vstack([sp.csr_matrix(G.B), sp.csr_matrix((ne, d.u))], format="csr")
    KD, KC, KB = sp.csr_matrix(K.D), sp.csr_matrix(K.C), sp.csr_matrix(K.B)
    A = sp.bmat([[A0 + Bu @ (KD @ M), Bu @ KC], [KB @ M, sp.csr_matrix(K.A)]], format="csr")
    B = np.vstack([Bd, np.zeros((K.n_states, d.d))])
    C = sp.vstack([sp.hstack([Cz, sp.csr_matrix((d.z, K.n_states))]), sp.hstack([KD @ M, KC])], format="csr")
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


__all__ = ["sparse_closed_loop", "sparse_impulse_response"]
