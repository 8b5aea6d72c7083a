"""The ``"era"`` path: least-squares ARX Markov parameters and the eigensystem realization algorithm.

The Markov parameters [D, CB, CAB, …] are the impulse response of a high-order ARX model
v_k = Σ α_i v_{k−i} + Σ β_i w_{k−i} fitted by least squares (the observer/Kalman-filter Markov parameter
idea of Juang et al.); a long FIR fit (``control.markov``) would need ~50 s of memory, i.e. hundreds of
lags per channel, for the lightly damped oscillator environment, and it cannot join several experiments.
The realization is the eigensystem realization algorithm (:func:`eigensys_realization`, python-control's
steps without importing it) on those Markov parameters; the order comes from the
Hankel singular values (:func:`~retrofit_control.envmodels.identification.order.choose_order`).
"""

from __future__ import annotations

import numpy as np

from retrofit_control.envmodels.identification.data import Experiments
from retrofit_control.envmodels.identification.order import choose_order
from retrofit_control.errors import DataError

#: ARX order of the Markov-parameter fit unless given (lowered for short records).
DEFAULT_ARX_ORDER = 30
#: Block rows (and columns) of the ERA Hankel matrix unless given.
DEFAULT_ERA_HORIZON = 60

#: A discrete model (A_d, B_d, C, D_d), its singular values and its order, as the realizations return them.
Realization = tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray, int]


#: Regressor matrices with more entries than this are processed in row chunks of about this size
#: (a streaming QR factorization): the memory of the ARX fit is then bounded whatever the record length.
CHUNK_ENTRIES = 4_000_000


def _regressor_blocks(exps: Experiments, p: int, rows_per_block: int | None):
    """(Φ, Y) row blocks of the ARX regression: Φ rows [w_k, w_{k−1}, v_{k−1}, …, w_{k−p}, v_{k−p}], Y rows v_k."""
    for a, b in exps:
        N = a.shape[0]
        if N <= p + 1:
            continue
        step = N - p if rows_per_block is None else rows_per_block
        for start in range(p, N, step):
            stop = min(N, start + step)
            cols = [a[start:stop]]  # β_0
            for i in range(1, p + 1):
                cols.append(a[start - i : stop - i])
                cols.append(b[start - i : stop - i])
            yield np.hstack(cols), b[start:stop]


def arx_regression_size(exps: Experiments, arx_order: int) -> tuple[int, int]:
    """Rows and columns of the ARX regressor matrix Φ of :func:`arx_markov`.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments as returned by :func:`~retrofit_control.envmodels.identification.as_experiments`.
    arx_order : int
        The ARX order p.

    Returns
    -------
    (rows, columns) : tuple of int
    """
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    rows = sum(max(a.shape[0] - arx_order, 0) for a, _ in exps if a.shape[0] > arx_order + 1)
    return rows, m + arx_order * (m + q)


def arx_markov(exps: Experiments, arx_order: int, n_markov: int, rcond: float = 1e-3) -> np.ndarray:
    """Markov parameters [D, CB, CAB, …] from a least-squares ARX fit.

    Fits v_k = Σ_{i=1..p} α_i v_{k−i} + Σ_{i=0..p} β_i w_{k−i} on all experiments (rows k ≥ p of each),
    then returns the ARX model's impulse response h_0 … h_{n_markov−1}, shape (dim v, dim w, n_markov)
    (the layout of ``control.eigensys_realization``).  The least-squares problem is solved by a truncated
    SVD of the column-scaled regressor matrix, keeping singular values above ``rcond``·σ₁.  A regressor
    matrix of more than :data:`CHUNK_ENTRIES` entries is never formed: its triangular factor R (and QᵀY)
    is accumulated over row blocks (Φ/s = QR, then the SVD of R gives the same truncated solution), so
    the memory does not grow with the record length.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments as returned by :func:`~retrofit_control.envmodels.identification.as_experiments`.
    arx_order : int
        The ARX order p.
    n_markov : int
        Number of Markov parameters returned.
    rcond : float
        Relative truncation of the regressors' singular values.

    Returns
    -------
    numpy.ndarray
        Shape (dim v, dim w, n_markov).
    """
    p = int(arx_order)
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    n_rows, n_cols = arx_regression_size(exps, p)
    if n_rows == 0:
        raise DataError(
            f"every record is shorter than the ARX order {p} + 2 samples; record longer or lower arx_order "
            "([model] arx_order, --arx-order)"
        )
    if n_rows < n_cols:
        raise DataError(
            f"too few samples ({n_rows}) for {n_cols} ARX parameters; record longer or lower arx_order "
            "([model] arx_order, --arx-order)"
        )
    if n_rows * n_cols <= CHUNK_ENTRIES:
        blocks = list(_regressor_blocks(exps, p, None))
        Phi, Y = np.vstack([f for f, _ in blocks]), np.vstack([y for _, y in blocks])
        scale = np.sqrt(np.mean(Phi**2, axis=0)) + 1e-300
        # truncated SVD: the regressors of a smooth w (an angle) are nearly collinear; directions with
        # σ < rcond·σ₁ carry no information and would give unstable spurious ARX roots
        U, S, Vt = np.linalg.svd(Phi / scale, full_matrices=False)
        k = int(np.sum(S > rcond * S[0]))
        theta = (Vt[:k].T @ ((U[:, :k].T @ Y) / S[:k, None])) / scale[:, None]
    else:
        block = max(n_cols + q, CHUNK_ENTRIES // n_cols)
        sumsq = np.zeros(n_cols)
        for F, _ in _regressor_blocks(exps, p, block):
            sumsq += np.sum(F**2, axis=0)
        scale = np.sqrt(sumsq / n_rows) + 1e-300
        R = np.zeros((0, n_cols + q))
        for F, Yb in _regressor_blocks(exps, p, block):
            R = np.linalg.qr(np.vstack([R, np.hstack([F / scale, Yb])]), mode="r")
        Ur, S, Vt = np.linalg.svd(R[:n_cols, :n_cols], full_matrices=False)  # Φ/s = (Q Ur) S Vᵀ
        k = int(np.sum(S > rcond * S[0]))
        theta = (Vt[:k].T @ ((Ur[:, :k].T @ R[:n_cols, n_cols:]) / S[:k, None])) / scale[:, None]
    return arx_impulse_response(theta, m, q, p, n_markov)


def arx_impulse_response(theta: np.ndarray, m: int, q: int, p: int, n_markov: int) -> np.ndarray:
    """Impulse response h_0 … h_{n_markov−1} of an ARX model given by its stacked coefficients.

    Parameters
    ----------
    theta : numpy.ndarray
        Shape (dim w + p·(dim w + dim v), dim v): the rows of β_0, then of (β_i, α_i) for i = 1 … p, in
        the column order of the regressors [w_k, w_{k−1}, v_{k−1}, …, w_{k−p}, v_{k−p}].
    m, q : int
        dim w and dim v.
    p : int
        The ARX order.
    n_markov : int
        Number of Markov parameters returned.

    Returns
    -------
    numpy.ndarray
        Shape (dim v, dim w, n_markov) (the layout of ``control.eigensys_realization``).
    """
    beta = [theta[:m].T]
    alpha = []
    for i in range(p):
        off = m + i * (m + q)
        beta.append(theta[off : off + m].T)
        alpha.append(theta[off + m : off + m + q].T)
    h = np.zeros((n_markov, q, m))
    for k in range(n_markov):
        acc = beta[k].copy() if k <= p else np.zeros((q, m))
        for i in range(1, min(k, p) + 1):
            acc += alpha[i - 1] @ h[k - i]
        h[k] = acc
    return h.transpose(1, 2, 0)


def era_realization(
    exps: Experiments,
    max_order: int,
    order: int | None,
    sv_rtol: float,
    arx_order: int | None,
    horizon: int | None,
    rcond: float,
) -> Realization:
    """Discrete model by ARX Markov parameters (:func:`arx_markov`) and ERA.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments (already preprocessed).
    max_order, order, sv_rtol
        The order: given, or chosen from the Hankel singular values
        (:func:`~retrofit_control.envmodels.identification.order.choose_order`).
    arx_order : int, optional
        ARX order; default :data:`DEFAULT_ARX_ORDER`, lowered for short records so that there are at
        least three equations per ARX parameter.
    horizon : int, optional
        Block rows of the Hankel matrix; default :data:`DEFAULT_ERA_HORIZON`.
    rcond : float
        Truncation of the ARX least squares.

    Returns
    -------
    ((Ad, Bd, C, Dd), S, r) : the discrete model, the Hankel singular values and the order.

    Raises
    ------
    DataError
        Too few samples for the ARX model.
    """
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]

    def n_rows(p: int) -> int:  # ARX equations of order p over all experiments
        return sum(max(a.shape[0] - p, 0) for a, _ in exps)

    p = arx_order if arx_order is not None else DEFAULT_ARX_ORDER
    if arx_order is None:  # short records: keep at least three equations per ARX parameter
        while p > 2 and 3 * (m + p * (m + q)) > n_rows(p):
            p -= 1
    rows = n_rows(p)
    if rows < m + p * (m + q):
        raise DataError(
            f"too few samples ({rows}) for an ARX model of order {p}; record longer or lower arx_order "
            "([model] arx_order, --arx-order)"
        )
    h_rows = horizon if horizon is not None else DEFAULT_ERA_HORIZON
    H = arx_markov(exps, p, 2 * h_rows + 2, rcond=rcond)
    return markov_realization(H, max_order, order, sv_rtol, h_rows)


def markov_realization(H: np.ndarray, max_order: int, order: int | None, sv_rtol: float, h_rows: int) -> Realization:
    """The ERA step: a discrete model from Markov parameters, its order from the Hankel singular values.

    Parameters
    ----------
    H : numpy.ndarray
        Markov parameters, shape (dim v, dim w, at least 2·h_rows + 1), as :func:`arx_markov` returns them.
    max_order, order, sv_rtol
        The order: given, or chosen from the Hankel singular values
        (:func:`~retrofit_control.envmodels.identification.order.choose_order`).
    h_rows : int
        Block rows (and columns) of the Hankel matrix.

    Returns
    -------
    ((Ad, Bd, C, Dd), S, r) : the discrete model, the Hankel singular values and the order.
    """
    q, m = H.shape[0], H.shape[1]
    if order is None:
        _, S = eigensys_realization(H, 1, h_rows)
        r = choose_order(np.asarray(S), order, max_order, sv_rtol, min(q, m) * h_rows)
    else:  # a given order is checked without the singular values: one SVD suffices
        r = choose_order(np.zeros(0), order, max_order, sv_rtol, min(q, m) * h_rows)
    matrices, S = eigensys_realization(H, r, h_rows)
    return matrices, np.asarray(S), r


def eigensys_realization(H: np.ndarray, order: int, h_rows: int) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """The eigensystem realization algorithm (Juang and Pappa, 1985) of ``order`` states from Markov parameters.

    The same operations, in the same order, as ``control.eigensys_realization(H, order, m=h_rows, n=h_rows)``
    (python-control 0.10, ``dt = 1``), without importing python-control (and with it scipy.signal and
    matplotlib): the block Hankel matrix of H[1:], its SVD, the balanced realization
    ``A = Σ^{-1/2} U_rᵀ H_l V_r Σ^{-1/2}``, ``B = Σ^{-1/2} U_rᵀ H_f[:, :m]``, ``C = H_f[:q] V_r Σ^{-1/2}``,
    ``D = H[:, :, 0]``.

    Parameters
    ----------
    H : numpy.ndarray
        Markov parameters, shape (q, m, l) with l ≥ 2·h_rows + 2 (``H[:, :, 0]`` is the feedthrough).
    order : int
        States of the realization (at most ``min(q, m) · h_rows``).
    h_rows : int
        Block rows (and block columns) of the Hankel matrix.

    Returns
    -------
    ((A, B, C, D), S)
        The discrete model and the singular values of the Hankel matrix.
    """
    Y = np.array(H, ndmin=3)
    q, m, length = Y.shape
    if h_rows * q < order or h_rows * m < order:
        raise DataError(f"the ERA Hankel matrix ({h_rows} block rows) is too small for order {order}; lower the order")
    if length - 1 < 2 * h_rows:
        raise DataError(f"{length} Markov parameters are too few for {h_rows} block rows; lower the horizon")
    YY = Y[:, :, 1:].transpose(0, 2, 1)
    n_cols = h_rows + 1
    hankel = np.zeros((q * h_rows, m * n_cols))
    for i in range(h_rows):
        hankel[q * i : q * (i + 1), :] = YY[:, i : i + n_cols, :].reshape((q, m * n_cols))
    Hf, Hl = hankel[:, :-m], hankel[:, m:]
    U, S, Vh = np.linalg.svd(Hf, True)
    Ur, Vhr = U[:, 0:order], Vh[0:order, :]
    sigma_inv = np.diag(1.0 / np.sqrt(S[0:order]))
    A = sigma_inv @ Ur.T @ Hl @ Vhr.T @ sigma_inv
    B = sigma_inv @ Ur.T @ Hf[:, 0:m]
    C = Hf[0:q, :] @ Vhr.T @ sigma_inv
    D = Y[:, :, 0]
    return (np.asarray(A, dtype=float), np.asarray(B, dtype=float), np.asarray(C, dtype=float),
            np.asarray(D, dtype=float)), S  # fmt: skip
