"""The ``"n4sid"`` path: a subspace method of the MOESP family (PO-MOESP, Verhaegen 1994), in NumPy.

The extended observability matrix comes from an LQ factorization of block-Hankel data matrices with past
inputs and outputs as instruments, A and C from its shift structure, then B, D (and each experiment's
initial state) by linear least squares on the data.  No package dependency;
``benchmarks/bench_identification.py`` compares it with the ERA path on accuracy and time.
:func:`initial_state_regressors` is also used by the validation to fit a record's initial state.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from retrofit_control.envmodels.identification.data import Experiments
from retrofit_control.envmodels.identification.era import Realization
from retrofit_control.envmodels.identification.order import choose_order
from retrofit_control.errors import DataError, IdentificationError


def _block_hankel(x: np.ndarray, start: int, rows: int, cols: int) -> np.ndarray:
    """Rows [x_{start+i+j}] for i < rows (block rows), j < cols (columns); shape (rows·dim, cols)."""
    d = x.shape[1]
    out = np.empty((rows * d, cols))
    for i in range(rows):
        out[i * d : (i + 1) * d] = x[start + i : start + i + cols].T
    return out


def moesp_realization(exps: Experiments, max_order: int, order: int | None, sv_rtol: float,
                      horizon: int | None) -> Realization:
    """Discrete model by PO-MOESP: A, C from the observability subspace, then B, D by least squares.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments (already preprocessed).
    max_order, order, sv_rtol
        The order: given, or chosen from the singular values of the projected data matrix
        (:func:`~retrofit_control.envmodels.identification.order.choose_order`).
    horizon : int, optional
        Block rows s of the past and future Hankel matrices; default max(2·max_order, 30), at least
        ``order`` + 1.

    Returns
    -------
    ((Ad, Bd, C, Dd), S, r) : the discrete model, the singular values and the order.

    Raises
    ------
    DataError
        Records too short for the data matrices.
    """
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    s = horizon if horizon is not None else max(2 * max_order, 30)
    if order is not None:
        s = max(s, order + 1)
    blocks = []
    for a, b in exps:
        nc = a.shape[0] - 2 * s + 1
        if nc <= 0:
            continue
        blocks.append(np.vstack([_block_hankel(a, s, s, nc), _block_hankel(a, 0, s, nc),
                                 _block_hankel(b, 0, s, nc), _block_hankel(b, s, s, nc)]))
    if not blocks:
        raise DataError(f"every record is shorter than 2·{s} samples needed by the subspace method; record longer")
    M = np.hstack(blocks)
    if M.shape[1] < M.shape[0]:
        raise DataError(f"too few samples for the subspace method ({M.shape[1]} columns, {M.shape[0]} rows needed)")
    scale = np.sqrt(np.mean(M**2, axis=1)) + 1e-300
    R = np.linalg.qr((M / scale[:, None]).T, mode="r")
    L = (R.T) * scale[:, None]
    a_, b_ = s * m, s * (m + q)
    L32 = L[a_ + b_ :, a_ : a_ + b_]
    U, S, _ = np.linalg.svd(L32, full_matrices=False)
    r = choose_order(S, order, max_order, sv_rtol, s * q - q)
    Gam = U[:, :r] * np.sqrt(S[:r])
    C = Gam[:q]
    A = np.linalg.lstsq(Gam[:-q], Gam[q:], rcond=None)[0]
    B, D = _estimate_bd(A, C, exps)
    return (A, B, C, D), S, r


def initial_state_regressors(A: np.ndarray, C: np.ndarray, N: int) -> np.ndarray:
    """Regressors C A^k (k < N) of v_k on the initial state x0, shape (N, dim v, n).

    Parameters
    ----------
    A, C : numpy.ndarray
        Discrete state and output matrices.
    N : int
        Number of samples.

    Returns
    -------
    numpy.ndarray
        Shape (N, dim v, n).  For an unstable A the powers are cut to zero once they overflow
        (``|entry| > 1e150``): x0 cannot be estimated far out, its influence is dropped there.
    """
    n = A.shape[0]
    RX = np.empty((N, C.shape[0], n))
    P = np.eye(n)
    for k in range(N):
        RX[k] = C @ P
        P = A @ P
        if not np.all(np.isfinite(P)) or np.abs(P).max() > 1e150:
            P = np.zeros_like(P)  # unstable model: x0 cannot be estimated far out; drop its influence
    return RX


def _state_regressors(A: np.ndarray, C: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Regressors of v_k on vec(B) and on x0 for x_{k+1} = A x_k + B w_k, v_k = C x_k + D w_k."""
    n, m = A.shape[0], w.shape[1]
    N = w.shape[0]
    RB = np.empty((N, C.shape[0], n * m))
    X = np.zeros((n, n * m))
    eye = np.eye(n)
    for k in range(N):
        RB[k] = C @ X
        X = A @ X + np.kron(w[k][None, :], eye)
    return RB, initial_state_regressors(A, C, N)


def _estimate_bd(A, C, exps):
    """B and D (and every experiment's initial state) by linear least squares, given A and C."""
    n = A.shape[0]
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    E = len(exps)
    rows, ys = [], []
    for e, (a, b) in enumerate(exps):
        RB, RX = _state_regressors(A, C, a)
        N = a.shape[0]
        RD = np.einsum("kj,il->kilj", a, np.eye(q)).reshape(N, q, q * m)
        X0 = np.zeros((N, q, n * E))
        X0[:, :, e * n : (e + 1) * n] = RX
        rows.append(np.concatenate([RB, RD, X0], axis=2).reshape(N * q, -1))
        ys.append(b.reshape(-1))
    Phi, y = np.vstack(rows), np.concatenate(ys)
    if not (np.all(np.isfinite(Phi)) and np.all(np.isfinite(y))):
        # the simulated state regressors overflow when the subspace step's A has eigenvalues outside the unit
        # circle over a long record: B and D cannot be estimated from them
        rho = float(np.max(np.abs(np.linalg.eigvals(A)))) if n else 0.0
        raise IdentificationError(
            f"n4sid: the B, D least squares has non-finite regressors over {y.size // q} samples (the subspace step's "
            f"A has spectral radius {rho:.6g}, so its simulated response overflows); use method 'era' or 'kernel', a "
            "lower order, or a shorter record"
        )
    scale = np.sqrt(np.mean(Phi**2, axis=0)) + 1e-300
    theta = sla.lstsq(Phi / scale, y, lapack_driver="gelsy")[0] / scale
    B = theta[: n * m].reshape(m, n).T
    D = theta[n * m : n * m + q * m].reshape(q, m)
    return B, D
