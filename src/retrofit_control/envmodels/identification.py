"""Environment models from data: identify Ḡ_apx : w → v from sampled records (Assumption 2.2).

An operator of the subsystem measures the interconnection signals w and v (Assumption 2.2) but does
not know the environment's model.  This module builds an approximate environment model Ḡ_apx from such
records, in continuous time and with feedthrough, ready for :func:`~retrofit_control.module_controller.design_hinf`
and :func:`~retrofit_control.retrofit.retrofit_controller`.  Retrofit control keeps the network stable
whatever the model (Theorem 3.3), so a poor or even unstable identified model costs performance only.

Methods
-------
``"era"``
    Least-squares Markov parameters and the eigensystem realization algorithm.  The Markov parameters
    [D, CB, CAB, …] are the impulse response of a high-order ARX model v_k = Σ α_i v_{k−i} + Σ β_i w_{k−i}
    fitted by least squares (the observer/Kalman-filter Markov parameter idea of Juang et al.); a long
    FIR fit (``control.markov``) would need ~50 s of memory, i.e. hundreds of lags per channel, for the
    lightly damped oscillator environment, and it cannot join several experiments.  The realization is
    ``control.eigensys_realization`` on those Markov parameters.
``"n4sid"``
    A subspace method of the MOESP family (PO-MOESP, Verhaegen 1994), written with NumPy: the extended
    observability matrix from an LQ factorization of block-Hankel data matrices with past inputs and
    outputs as instruments, A and C from its shift structure, then B, D (and each experiment's initial
    state) by linear least squares on the data.  No package dependency; ``benchmarks/bench_identification.py``
    compares it with the ERA path on accuracy and time.

Order selection
---------------
Both methods expose singular values σ₁ ≥ σ₂ ≥ … (of the Hankel matrix for ERA, of the projected data
matrix for MOESP).  Unless ``order`` is given (:func:`select_order`): the r ≤ ``max_order`` (default 12)
with the largest drop σ_r/σ_{r+1} if that drop is at least 100 (a clear gap); otherwise the number of
σᵢ ≥ ``sv_rtol``·σ₁ (default 1e-2), capped at ``max_order``; at least 1.  The singular values and the
choice are reported in :class:`IdentifiedModel`.

Continuous time
---------------
The discrete model (A_d, B_d, C, D_d) is converted by A = log(A_d)/Δt (``scipy.linalg.logm``, principal
real logarithm) and by inverting the hold integral for B (and D).  ``hold="zoh"`` is exact when w is
held constant between samples; ``hold="foh"`` (default) is exact when w is piecewise linear between
samples, which is the better description of a sampled smooth physical signal such as an angle θ.
Eigenvalues of A_d on the closed negative real axis have no real logarithm: those modes (Nyquist-rate
artefacts of noise or of a wrong order) are removed by an exact block diagonalization, with a warning,
or refused with ``on_negative_real="error"``.

Steady state
------------
The true environment of an oscillator network conserves momentum: Ḡ(0)·1 = 0 and 1ᵀḠ(0) = 0, so a
common angle offset produces no force.  A model whose DC gain violates this "grounds" the network.
``dc_constraint="momentum"`` replaces Ḡ_apx(0) by P Ḡ_apx(0) P (P = I − 11ᵀ/n, the closest matrix in
the Frobenius norm with zero row and column sums) by changing D only; a matrix given as
``dc_constraint`` is matched exactly instead (e.g. a measured DC gain).

Drift
-----
The pre-existing network has a marginal mode, the common angle: under force noise w = θ drifts like a
random walk while v (forces, which depend on angle differences) does not.  The identification is linear
and uses the data as they are (``preprocess="none"``, default): the drift is common-mode excitation at
low frequency and pins down Ḡ(0)·1 ≈ 0.  ``preprocess="difference"`` identifies from increments
(Δw, Δv), which removes the drift exactly (differencing commutes with the LTI map) at the price of
amplifying high-frequency noise; ``"detrend"`` removes a linear trend from each channel.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import (
    DataError,
    IdentificationError,
    IdentificationWarning,
    InputFileError,
    RetrofitError,
    UnstableModelWarning,
)
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.norms import spectral_abscissa
from retrofit_control.model.systems import Environment, loop_matrices

#: Fewest samples per experiment accepted by :func:`identify_environment`.
MIN_SAMPLES = 20

METHODS = ("era", "n4sid")
DEFAULT_ARX_ORDER = 30
DEFAULT_ERA_HORIZON = 60
DEFAULT_RCOND = 3e-3
HOLDS = ("zoh", "foh")


# ----------------------------------------------------------------------------------- data checks
def _one_array(x, name: str, index: int | None) -> np.ndarray:
    where = name if index is None else f"{name}[{index}]"
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{where} is not a numeric array ({exc})") from exc
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise DataError(f"{where} has {a.ndim} dimensions; give an array of shape (samples, channels)")
    if a.shape[1] == 0:
        raise DataError(f"{where} has no channels (shape {a.shape})")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0][0])
        raise DataError(f"{where} contains NaN or inf (first at sample {k}); remove or interpolate those samples")
    return a


def as_experiments(w, v, dt, *, min_samples: int = MIN_SAMPLES) -> tuple[list[tuple[np.ndarray, np.ndarray]], float]:
    """Validate records and return them as a list of experiments ``[(w, v), …]`` and the sample time.

    Parameters
    ----------
    w, v : array_like or sequence of array_like
        One experiment as arrays of shape (N, dim w) and (N, dim v) (1-D arrays are one channel), or
        several experiments as lists of such arrays (lengths may differ between experiments).
    dt : float
        Sample time, > 0.
    min_samples : int
        Fewest samples per experiment.

    Raises
    ------
    DataError
        NaN or inf, too few samples, mismatched lengths or channel counts, dt ≤ 0.
    """
    try:
        dt = float(np.asarray(dt, dtype=float).reshape(-1)[0]) if np.size(dt) == 1 else None
    except (TypeError, ValueError):
        dt = None
    if dt is None or not np.isfinite(dt) or dt <= 0:
        raise DataError("the sample time dt must be one positive finite number")
    # several experiments: a list or tuple of NumPy arrays (a list of plain numbers/lists is one record)
    multi = isinstance(w, list | tuple) and len(w) > 0 and all(isinstance(x, np.ndarray) for x in w)
    ws = list(w) if multi else [w]
    vs = list(v) if multi else [v]
    if len(ws) != len(vs):
        raise DataError(f"{len(ws)} w records but {len(vs)} v records; give one v record per w record")
    if not ws:
        raise DataError("no experiments given")
    exps = []
    for i, (wi, vi) in enumerate(zip(ws, vs)):
        idx = i if multi else None
        a, b = _one_array(wi, "w", idx), _one_array(vi, "v", idx)
        if a.shape[0] != b.shape[0]:
            raise DataError(
                f"w{'' if idx is None else f'[{i}]'} has {a.shape[0]} samples but v has {b.shape[0]}; "
                "both records need one row per sample time"
            )
        if a.shape[0] < min_samples:
            raise DataError(f"record too short: {a.shape[0]} samples, at least {min_samples} are needed")
        if exps and (a.shape[1] != exps[0][0].shape[1] or b.shape[1] != exps[0][1].shape[1]):
            raise DataError("all experiments must have the same numbers of w and v channels")
        exps.append((a, b))
    return exps, dt


def _preprocess(exps, how: str):
    if how == "none":
        return exps
    if how == "difference":
        return [(np.diff(a, axis=0), np.diff(b, axis=0)) for a, b in exps]
    if how == "detrend":
        from scipy.signal import detrend

        return [(detrend(a, axis=0), detrend(b, axis=0)) for a, b in exps]
    raise RetrofitError(f"unknown preprocess {how!r}; use 'none', 'difference' or 'detrend'")


# ------------------------------------------------------------------------------ Markov / ERA
def arx_markov(exps, arx_order: int, n_markov: int, rcond: float = 1e-3) -> np.ndarray:
    """Markov parameters [D, CB, CAB, …] from a least-squares ARX fit.

    Fits v_k = Σ_{i=1..p} α_i v_{k−i} + Σ_{i=0..p} β_i w_{k−i} on all experiments (rows k ≥ p of each),
    then returns the ARX model's impulse response h_0 … h_{n_markov−1}, shape (dim v, dim w, n_markov)
    (the layout of ``control.eigensys_realization``).  The least-squares problem is solved by a truncated
    SVD of the column-scaled regressor matrix, keeping singular values above ``rcond``·σ₁.
    """
    p = int(arx_order)
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    rows, targets = [], []
    for a, b in exps:
        N = a.shape[0]
        if N <= p + 1:
            continue
        cols = [a[p:]]  # β_0
        for i in range(1, p + 1):
            cols.append(a[p - i : N - i])
            cols.append(b[p - i : N - i])
        rows.append(np.hstack(cols))
        targets.append(b[p:])
    if not rows:
        raise DataError(f"every record is shorter than the ARX order {p} + 2 samples; record longer or lower arx_order")
    Phi, Y = np.vstack(rows), np.vstack(targets)
    if Phi.shape[0] < Phi.shape[1]:
        raise DataError(
            f"too few samples ({Phi.shape[0]}) for {Phi.shape[1]} ARX parameters; record longer or lower arx_order"
        )
    scale = np.sqrt(np.mean(Phi**2, axis=0)) + 1e-300
    # truncated SVD: the regressors of a smooth w (an angle) are nearly collinear; directions with
    # σ < rcond·σ₁ carry no information and would give unstable spurious ARX roots
    U, S, Vt = np.linalg.svd(Phi / scale, full_matrices=False)
    k = int(np.sum(S > rcond * S[0]))
    theta = (Vt[:k].T @ ((U[:, :k].T @ Y) / S[:k, None])) / scale[:, None]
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


def _era(exps, max_order, order, sv_rtol, arx_order, horizon, rcond):
    import control

    m, q = exps[0][0].shape[1], exps[0][1].shape[1]

    def n_rows(p: int) -> int:  # ARX equations of order p over all experiments
        return sum(max(a.shape[0] - p, 0) for a, _ in exps)

    p = arx_order if arx_order is not None else DEFAULT_ARX_ORDER
    if arx_order is None:  # short records: keep at least three equations per ARX parameter
        while p > 2 and 3 * (m + p * (m + q)) > n_rows(p):
            p -= 1
    rows = n_rows(p)
    if rows < m + p * (m + q):
        raise DataError(f"too few samples ({rows}) for an ARX model of order {p}; record longer or lower arx_order")
    h_rows = horizon if horizon is not None else DEFAULT_ERA_HORIZON
    H = arx_markov(exps, p, 2 * h_rows + 2, rcond=rcond)
    _, S = control.eigensys_realization(H, 1, m=h_rows, n=h_rows)
    S = np.asarray(S)
    r = _choose_order(S, order, max_order, sv_rtol, min(q, m) * h_rows)
    sysd, _ = control.eigensys_realization(H, r, m=h_rows, n=h_rows)
    return (np.asarray(sysd.A), np.asarray(sysd.B), np.asarray(sysd.C), np.asarray(sysd.D)), S, r


# ------------------------------------------------------------------------------------ MOESP
def _block_hankel(x: np.ndarray, start: int, rows: int, cols: int) -> np.ndarray:
    """Rows [x_{start+i+j}] for i < rows (block rows), j < cols (columns); shape (rows·dim, cols)."""
    d = x.shape[1]
    out = np.empty((rows * d, cols))
    for i in range(rows):
        out[i * d : (i + 1) * d] = x[start + i : start + i + cols].T
    return out


def _moesp(exps, max_order, order, sv_rtol, horizon):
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
    r = _choose_order(S, order, max_order, sv_rtol, s * q - q)
    Gam = U[:, :r] * np.sqrt(S[:r])
    C = Gam[:q]
    A = np.linalg.lstsq(Gam[:-q], Gam[q:], rcond=None)[0]
    B, D = _estimate_bd(A, C, exps)
    return (A, B, C, D), S, r


def _x0_regressors(A: np.ndarray, C: np.ndarray, N: int) -> np.ndarray:
    """Regressors C A^k (k < N) of v_k on the initial state x0, shape (N, dim v, n)."""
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
    return RB, _x0_regressors(A, C, N)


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
    scale = np.sqrt(np.mean(Phi**2, axis=0)) + 1e-300
    theta = sla.lstsq(Phi / scale, y, lapack_driver="gelsy")[0] / scale
    B = theta[: n * m].reshape(m, n).T
    D = theta[n * m : n * m + q * m].reshape(q, m)
    return B, D


# ------------------------------------------------------------------------------ order choice
#: A drop σ_r/σ_{r+1} at least this large marks a clear order (noise-free data of a low-order system).
GAP_RATIO = 100.0


def select_order(singular_values, *, sv_rtol: float = 1e-2, max_order: int = 12, gap_ratio: float = GAP_RATIO) -> int:
    """The documented order rule.

    1. If some r ≤ ``max_order`` has σ_r/σ_{r+1} ≥ ``gap_ratio`` (default 100), take the r with the largest
       such ratio (a clear gap: the data come from an r-th order system).
    2. Otherwise take the number of σᵢ ≥ ``sv_rtol``·σ₁ (default 1e-2), capped at ``max_order``.

    The result is at least 1.
    """
    S = np.asarray(singular_values, dtype=float)
    if S.size == 0 or S[0] <= 0:
        return 1
    k = min(max_order, S.size - 1)
    if k >= 1:
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = S[:k] / np.maximum(S[1 : k + 1], 1e-300 * S[0])
        best = int(np.argmax(ratio))
        if ratio[best] >= gap_ratio:
            return best + 1
    r = int(np.sum(S >= sv_rtol * S[0]))
    return int(min(max(r, 1), max_order, S.size))


def _choose_order(S, order, max_order, sv_rtol, limit):
    if order is None:
        return min(select_order(S, sv_rtol=sv_rtol, max_order=max_order), limit)
    if isinstance(order, bool) or not isinstance(order, int | np.integer) or order < 1:
        raise RetrofitError(f"model order must be a positive integer, got {order!r}")
    if order > limit:
        raise RetrofitError(f"order {order} exceeds what the data matrices support ({limit}); lower it or raise horizon")
    return int(order)


# ------------------------------------------------------------------------ continuous time
def _hold_matrices(A: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """P1, P2 with ∫ hold integrals: ZOH B_d = P1 B; FOH B_d = (P1 − P2 + A_d P2) B, D_d = D + C P2 B."""
    n = A.shape[0]
    em = np.zeros((3 * n, 3 * n))
    em[:n, :n] = A * dt
    em[:n, n : 2 * n] = np.eye(n) * dt
    em[n : 2 * n, 2 * n :] = np.eye(n)
    ms = sla.expm(em)
    return ms[:n, n : 2 * n], ms[:n, 2 * n :]


def _drop_modes(Ad, Bd, C, bad_mask_fn):
    """Remove the eigenvalues selected by ``bad_mask_fn`` by ordered Schur form + block diagonalization."""
    T, Z, k = sla.schur(Ad, output="real", sort=lambda re, im: not bad_mask_fn(complex(re, im)))
    n = Ad.shape[0]
    B, Cz = Z.T @ Bd, C @ Z
    if k == n:
        return Ad, Bd, C, 0
    T11, T12, T22 = T[:k, :k], T[:k, k:], T[k:, k:]
    # T11 X − X T22 = −T12 decouples the blocks: [[I, X], [0, I]]
    X = sla.solve_sylvester(T11, -T22, -T12) if k else np.zeros((0, n - k))
    B1 = B[:k] - X @ B[k:]
    return T11, B1, Cz[:, :k], n - k


def discrete_to_continuous(Ad, Bd, C, Dd, dt, *, hold: str = "foh", on_negative_real: str = "drop"):
    """Exact continuous-time equivalent of a discrete model sampled with a zero- or first-order hold.

    Parameters
    ----------
    Ad, Bd, C, Dd : numpy.ndarray
        Discrete-time model.
    dt : float
        Sample time.
    hold : {"foh", "zoh"}
        The hold under which (Ad, Bd, C, Dd) is the exact sampled model.
    on_negative_real : {"drop", "error"}
        What to do with eigenvalues of Ad on the closed negative real axis (no real logarithm).

    Returns
    -------
    (A, B, C, D, dropped) : the continuous-time matrices and the number of removed modes.
    """
    if hold not in HOLDS:
        raise RetrofitError(f"unknown hold {hold!r}; use 'zoh' or 'foh'")
    Ad, Bd, C, Dd = (np.asarray(x, dtype=float) for x in (Ad, Bd, C, Dd))
    n = Ad.shape[0]
    eig = np.linalg.eigvals(Ad) if n else np.zeros(0)
    tol = 1e-8 * max(1.0, float(np.abs(eig).max()) if n else 1.0)

    def bad(lam: complex) -> bool:
        return abs(lam.imag) <= 1e-9 * max(1.0, abs(lam)) and lam.real <= tol

    dropped = 0
    if n and any(bad(complex(x)) for x in eig):
        if on_negative_real == "error":
            raise IdentificationError(
                "the discrete model has eigenvalue(s) on the negative real axis, which have no continuous-time "
                "equivalent; lower the order, record longer or less noisy data, or sample faster"
            )
        Ad, Bd, C, dropped = _drop_modes(Ad, Bd, C, bad)
        n = Ad.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, Dd.shape[1])), np.zeros((Dd.shape[0], 0)), Dd.copy(), dropped
    L = sla.logm(Ad)
    if np.iscomplexobj(L):
        if np.abs(L.imag).max() > 1e-6 * max(1.0, np.abs(L.real).max()):
            raise IdentificationError("no real matrix logarithm of the discrete state matrix; lower the model order")
        L = L.real
    A = L / dt
    P1, P2 = _hold_matrices(A, dt)
    if hold == "zoh":
        B = np.linalg.solve(P1, Bd)
        D = Dd.copy()
    else:
        B = np.linalg.solve(P1 - P2 + Ad @ P2, Bd)
        D = Dd - C @ P2 @ B
    return A, B, C.copy(), D, dropped


def continuous_to_discrete(env: Environment, dt: float, hold: str = "foh"):
    """Sampled model (Ad, Bd, C, Dd) of a continuous-time Environment under a ZOH or FOH input."""
    n = env.n_states
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, env.n_w)), np.zeros((env.n_v, 0)), env.D.copy()
    Ad = sla.expm(env.A * dt)
    P1, P2 = _hold_matrices(env.A, dt)
    if hold == "zoh":
        return Ad, P1 @ env.B, env.C.copy(), env.D.copy()
    return Ad, (P1 - P2 + Ad @ P2) @ env.B, env.C.copy(), env.D + env.C @ P2 @ env.B


# --------------------------------------------------------------------------- steady state
def dc_gain(env: Environment) -> np.ndarray:
    """Ḡ(0) = D − C A⁻¹ B (raises :class:`IdentificationError` when A is singular)."""
    if env.n_states == 0:
        return env.D.copy()
    try:
        return env.D - env.C @ np.linalg.solve(env.A, env.B)
    except np.linalg.LinAlgError as exc:
        raise IdentificationError("the model has a pole at s = 0; its DC gain is undefined") from exc


def momentum_residual(env: Environment) -> float:
    """max(‖1ᵀḠ(0)‖∞, ‖Ḡ(0)1‖∞) relative to ‖Ḡ(0)‖: zero for a momentum-conserving environment."""
    G0 = dc_gain(env)
    one = np.ones(G0.shape[0])
    res = max(np.abs(one @ G0).max(), np.abs(G0 @ np.ones(G0.shape[1])).max())
    return float(res / max(np.abs(G0).max(), 1e-300))


def impose_dc_constraint(env: Environment, constraint: str | np.ndarray) -> Environment:
    """Change only D so that the DC gain satisfies ``constraint``.

    ``"momentum"``: Ḡ_apx(0) ← P Ḡ_apx(0) P with P = I − 11ᵀ/n (zero row and column sums, the
    Frobenius-closest such matrix); a matrix: Ḡ_apx(0) ← that matrix (e.g. a measured DC gain).
    """
    G0 = dc_gain(env)
    if isinstance(constraint, str):
        if constraint != "momentum":
            raise RetrofitError(f"unknown dc_constraint {constraint!r}; use 'momentum', a matrix, or None")
        if G0.shape[0] != G0.shape[1]:
            raise RetrofitError("dc_constraint='momentum' needs as many v as w signals")
        P = np.eye(G0.shape[0]) - np.ones(G0.shape) / G0.shape[0]
        target = P @ G0 @ P
    else:
        target = np.asarray(constraint, dtype=float)
        if target.shape != G0.shape or not np.all(np.isfinite(target)):
            raise RetrofitError(f"dc_constraint matrix must be finite with shape {G0.shape}")
    return Environment(env.A, env.B, env.C, env.D + (target - G0), name=env.name + " (DC constrained)")


# ------------------------------------------------------------------------------- validation
def simulate_environment(env: Environment, w: np.ndarray, dt: float, *, hold: str = "foh", v: np.ndarray | None = None):
    """Predicted v for the input record w; with ``v`` given, the initial state is fitted by least squares."""
    w = np.asarray(w, dtype=float).reshape(len(w), -1)
    Ad, Bd, C, Dd = continuous_to_discrete(env, dt, hold)
    n, N = Ad.shape[0], w.shape[0]
    X = np.zeros((N, n))
    x = np.zeros(n)
    with np.errstate(over="ignore", invalid="ignore"):
        for k in range(N):
            X[k] = x
            x = Ad @ x + Bd @ w[k]
        vhat = X @ C.T + w @ Dd.T
        if v is not None and n:
            RX = _x0_regressors(Ad, C, N)
            resid = (np.asarray(v, dtype=float) - vhat).reshape(-1)
            ok = np.all(np.isfinite(RX)) and np.all(np.isfinite(resid))
            if ok:
                x0 = np.linalg.lstsq(RX.reshape(N * C.shape[0], n), resid, rcond=None)[0]
                vhat = vhat + (RX @ x0)
    return vhat


def fit_nrmse(v: np.ndarray, vhat: np.ndarray) -> np.ndarray:
    """Per-channel fit 1 − ‖v − v̂‖ / ‖v − mean v‖ (1 is perfect; −inf for a diverging prediction)."""
    v, vhat = np.asarray(v, float), np.asarray(vhat, float)
    den = np.linalg.norm(v - v.mean(axis=0), axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        num = np.linalg.norm(v - vhat, axis=0)
    out = 1.0 - num / np.maximum(den, 1e-300)
    return np.where(np.isfinite(out), out, -np.inf)


def _mean_fit(model: Environment, exps, dt: float, hold: str) -> np.ndarray:
    """Per-channel :func:`fit_nrmse` of ``model`` (initial state fitted), mean over the experiments."""
    return np.mean([fit_nrmse(b, simulate_environment(model, a, dt, hold=hold, v=b)) for a, b in exps], axis=0)


@blas_pinned
def validate_model(model: Environment, w, v, dt, *, hold: str = "foh", truth: Environment | None = None) -> dict:
    """Fit (NRMSE) on held-out records and, when the truth is known, ‖Ḡ − Ḡ_apx‖∞.

    Returns ``{"fit": per-channel fit (mean over experiments), "fit_mean": float, "hinf_error": float
    or None, "stable": bool}``.
    """
    exps, dt = as_experiments(w, v, dt)
    fit = _mean_fit(model, exps, dt, hold)
    out: dict[str, Any] = {"fit": fit, "fit_mean": float(np.mean(fit)), "stable": is_stable_model(model)}
    out["hinf_error"] = None
    if truth is not None:
        from retrofit_control.envmodels.reduction import modeling_error_hinf

        out["hinf_error"] = float(modeling_error_hinf(truth, model)) if out["stable"] else float("inf")
    return out


def is_stable_model(env: Environment) -> bool:
    """All poles in the open left half plane (a static model is stable)."""
    return bool(spectral_abscissa(env.A) < 0)


# ------------------------------------------------------------------------------ the result
@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """An identified environment model and how it was obtained.

    Attributes
    ----------
    model : Environment
        Ḡ_apx in continuous time, with feedthrough.
    method : str
        ``"era"`` or ``"n4sid"``.
    order : int
        State dimension of ``model`` (after any removed modes).
    chosen_order : int
        The order chosen from (or given for) the singular values.
    singular_values : numpy.ndarray
        Hankel (ERA) or projected-data (MOESP) singular values, decreasing.
    order_rule : str
        How ``chosen_order`` was obtained.
    dt : float
    hold : str
    discrete : tuple
        The discrete model (Ad, Bd, C, Dd) before conversion.
    fit : numpy.ndarray
        Per-channel NRMSE fit on the identification data.
    stable : bool
        ``model`` is stable (an unstable model is allowed, with :class:`UnstableModelWarning`).
    dropped_modes : int
        Modes removed because A_d had eigenvalues on the negative real axis.
    dc_constraint : str or None
    warnings : list of str
    """

    model: Environment
    method: str
    order: int
    chosen_order: int
    singular_values: np.ndarray
    order_rule: str
    dt: float
    hold: str
    discrete: tuple
    fit: np.ndarray
    stable: bool
    dropped_modes: int = 0
    dc_constraint: str | None = None
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> str:
        """One line describing the model."""
        st = "stable" if self.stable else "UNSTABLE"
        return (
            f"{self.method} order {self.order} ({self.order_rule}), {st}, fit {np.mean(self.fit):.3f}, "
            f"dt {self.dt:g} s, {self.hold}" + (f", DC constraint {self.dc_constraint}" if self.dc_constraint else "")
        )


@blas_pinned
def identify_environment(
    w,
    v,
    dt: float,
    order: int | None = None,
    method: str = "era",
    *,
    max_order: int = 12,
    sv_rtol: float = 1e-2,
    hold: str = "foh",
    preprocess: str = "none",
    dc_constraint: str | np.ndarray | None = None,
    arx_order: int | None = None,
    horizon: int | None = None,
    on_negative_real: str = "drop",
    feedthrough: np.ndarray | None = None,
    rcond: float = DEFAULT_RCOND,
    name: str | None = None,
) -> IdentifiedModel:
    """Identify Ḡ_apx : w → v from sampled records (continuous time, with feedthrough).

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records of shape (N, dim w) and (N, dim v) sampled every ``dt``; lists for several experiments.
    dt : float
        Sample time in seconds.
    order : int, optional
        Model order; default: chosen from the singular values (see :func:`select_order`).
    method : {"era", "n4sid"}
        ARX Markov parameters + ERA, or the PO-MOESP subspace method.
    max_order, sv_rtol : int, float
        The order rule (ignored when ``order`` is given).
    hold : {"foh", "zoh"}
        The intersample behaviour of w assumed by the continuous-time conversion.
    preprocess : {"none", "difference", "detrend"}
        Applied to w and v alike before the identification.
    dc_constraint : "momentum", array or None
        Adjust D so that the DC gain conserves momentum, or equals the given matrix.
    arx_order : int, optional
        ARX order for the Markov parameters (ERA; default 30, lowered for short records so that there are
        at least three equations per parameter).
    horizon : int, optional
        Block rows of the Hankel matrices (ERA: default 60; MOESP: default max(2·max_order, 30)).
    on_negative_real : {"drop", "error"}
        Eigenvalues of A_d on the negative real axis: remove those modes (warning) or refuse.
    feedthrough : array, optional
        A known feedthrough D₀ (dim v × dim w), e.g. the stiffness of the operator's own links
        (the paper's static model).  The dynamic part v − D₀w is then identified as strictly proper
        and the model's D is exactly D₀.  Without it, D is estimated from the data, which is poorly
        conditioned when w is smooth (little excitation above the network's band).
    rcond : float
        Truncation of the ARX least squares (ERA path; see :func:`arx_markov`).  The default 3e-3 suits
        smooth angle records of an oscillator network, whose lagged regressors are nearly collinear
        (without truncation the ARX model gets unstable spurious roots).  For exact recovery from
        noise-free data of a low-order system use a small value such as 1e-10.
    name : str, optional
        Name of the model.

    Returns
    -------
    IdentifiedModel

    Raises
    ------
    DataError
        Unusable data (NaN, too short, mismatched lengths, dt ≤ 0).
    IdentificationError
        No continuous-time model exists (e.g. ``on_negative_real="error"``).

    Warns
    -----
    UnstableModelWarning
        The identified model is unstable (allowed: the retrofit loop stays stable).
    IdentificationWarning
        Modes were removed in the continuous-time conversion.
    """
    if method not in METHODS:
        raise RetrofitError(f"unknown identification method {method!r}; use 'era' or 'n4sid'")
    if hold not in HOLDS:
        raise RetrofitError(f"unknown hold {hold!r}; use 'zoh' or 'foh'")
    if isinstance(max_order, bool) or not isinstance(max_order, int | np.integer) or max_order < 1:
        raise RetrofitError(f"max_order must be a positive integer, got {max_order!r}")
    exps_raw, dt = as_experiments(w, v, dt)
    D0 = None
    if feedthrough is not None:
        D0 = np.asarray(feedthrough, dtype=float).reshape(exps_raw[0][1].shape[1], exps_raw[0][0].shape[1])
        if not np.all(np.isfinite(D0)):
            raise RetrofitError("feedthrough must be finite")
    exps = _preprocess(exps_raw, preprocess)
    if D0 is not None:
        exps = [(a, b - a @ D0.T) for a, b in exps]
    msgs: list[str] = []
    if method == "era":
        (Ad, Bd, Cd, Dd), S, r = _era(exps, max_order, order, sv_rtol, arx_order, horizon, rcond)
    else:
        (Ad, Bd, Cd, Dd), S, r = _moesp(exps, max_order, order, sv_rtol, horizon)
    rule = "given" if order is not None else f"σ gap ≥ {GAP_RATIO:g} or σᵢ ≥ {sv_rtol:g}·σ₁, at most {max_order}"
    A, B, C, D, dropped = discrete_to_continuous(Ad, Bd, Cd, Dd, dt, hold=hold, on_negative_real=on_negative_real)
    if D0 is not None:
        D = D0.copy()  # the dynamic part is strictly proper; B comes from B_d alone
    if dropped:
        msg = (
            f"{dropped} mode(s) of the order-{r} discrete model lie on the negative real axis (no continuous-time "
            f"equivalent) and were removed; the model has {A.shape[0]} states"
        )
        warnings.warn(msg, IdentificationWarning, stacklevel=2)
        msgs.append(msg)
    label = name or f"identified ({method}, order {A.shape[0]})"
    env = Environment(A, B, C, D, name=label)
    if dc_constraint is not None:
        env = impose_dc_constraint(env, dc_constraint)
    stable = is_stable_model(env)
    if not stable:
        mr = spectral_abscissa(env.A)
        msg = (
            f"the identified model is unstable (largest Re λ = {mr:.3g}); allowed: a retrofit controller keeps "
            "the network stable with it (Theorem 3.3), but expect poor performance"
        )
        warnings.warn(msg, UnstableModelWarning, stacklevel=2)
        msgs.append(msg)
    fit = _mean_fit(env, exps_raw, dt, hold)
    dc_label = None if dc_constraint is None else (dc_constraint if isinstance(dc_constraint, str) else "matrix")
    return IdentifiedModel(
        model=env,
        method=method,
        order=env.n_states,
        chosen_order=r,
        singular_values=np.asarray(S, dtype=float),
        order_rule=rule,
        dt=dt,
        hold=hold,
        discrete=(Ad, Bd, Cd, Dd),
        fit=fit,
        stable=stable,
        dropped_modes=dropped,
        dc_constraint=dc_label,
        warnings=msgs,
    )


# ------------------------------------------------------------------------- experiments
@dataclass(frozen=True, eq=False)
class ExperimentData:
    """A simulated identification experiment on the pre-existing network.

    Attributes
    ----------
    w, v : numpy.ndarray
        Measured records (N, dim w), (N, dim v), with measurement noise.
    dt : float
    t : numpy.ndarray
        Sample times.
    excitation : numpy.ndarray
        The applied input (N, dim u + dim d), held constant between samples.
    w_clean, v_clean : numpy.ndarray
        Noise-free records.
    info : dict
        Settings (seed, SNR, signal, excited ports).
    """

    w: np.ndarray
    v: np.ndarray
    dt: float
    t: np.ndarray
    excitation: np.ndarray
    w_clean: np.ndarray
    v_clean: np.ndarray
    info: dict


def _excitation(kind: str, N: int, k: int, dt: float, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    if kind == "white":
        return amplitude * rng.standard_normal((N, k))
    if kind == "multisine":
        t = np.arange(N) * dt
        f_nyq = 0.5 / dt
        freqs = np.linspace(0.005, 0.5 * f_nyq, 60)
        out = np.zeros((N, k))
        for j in range(k):
            ph = rng.uniform(0, 2 * np.pi, freqs.size)
            out[:, j] = np.sin(2 * np.pi * np.outer(t, freqs) + ph).sum(axis=1)
        return amplitude * out / np.sqrt(freqs.size / 2)
    raise RetrofitError(f"unknown excitation signal {kind!r}; use 'white' or 'multisine'")


@blas_pinned
def generate_data(
    network,
    duration: float,
    dt: float = 0.1,
    *,
    excite: Sequence[str] = ("u", "d"),
    signal: str = "white",
    amplitude: float = 1.0,
    snr_db: float | None = None,
    seed: int = 0,
    warmup: float = 20.0,
) -> ExperimentData:
    """Simulate an identification experiment on the pre-existing network (no controller).

    The network (``network.subsystem`` closed with ``network.environment``) is driven through the
    operator's own inputs ``excite`` (u and/or d) by a white-noise or multisine signal held constant
    over each sample interval (exact ZOH discretization), after ``warmup`` seconds of the same
    excitation, so the record starts from a running network.  w and v are recorded every ``dt`` and
    independent Gaussian measurement noise is added to every channel, with standard deviation
    rms(channel)·10^(−snr_db/20) (rms after removing a linear trend; ``snr_db=None``: no noise).

    Parameters
    ----------
    network : OscillatorNetwork or object with ``subsystem`` and ``environment``
    duration : float
        Record length in seconds.
    dt : float
        Sample time.
    excite : sequence of {"u", "d"}
    signal : {"white", "multisine"}
    amplitude : float
        Standard deviation of the white noise (or rms of each multisine).
    snr_db : float, optional
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same data.
    warmup : float
        Seconds simulated before recording starts.
    """
    G, E = network.subsystem, network.environment
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and dt > 0):
        raise DataError("duration and dt must be positive finite numbers")
    excite = tuple(excite)
    if not excite or set(excite) - {"u", "d"}:
        raise RetrofitError(f"excite must name 'u' and/or 'd', got {excite!r}")
    A = loop_matrices(G, E)
    ne = E.n_states
    Bu = np.vstack([G.B, np.zeros((ne, G.B.shape[1]))])
    Bd_ = np.vstack([G.W, np.zeros((ne, G.W.shape[1]))])
    B = np.hstack([Bu if "u" in excite else Bu[:, :0], Bd_ if "d" in excite else Bd_[:, :0]])
    n, k = A.shape[0], B.shape[1]
    Mx = sla.expm(np.block([[A, B], [np.zeros((k, n + k))]]) * dt)
    Ad, Bdk = Mx[:n, :n], Mx[:n, n:]
    N = int(round(duration / dt))
    Nw = int(round(warmup / dt))
    rng = np.random.default_rng(seed)
    exc = _excitation(signal, N + Nw, k, dt, rng, amplitude)
    X = np.empty((N + Nw, n))
    x = np.zeros(n)
    for i in range(N + Nw):
        X[i] = x
        x = Ad @ x + Bdk @ exc[i]
    X = X[Nw:]
    Cw = np.hstack([G.Gamma, np.zeros((G.Gamma.shape[0], ne))])
    Cv = np.hstack([E.D @ G.Gamma, E.C])
    w0, v0 = X @ Cw.T, X @ Cv.T
    w, v = w0.copy(), v0.copy()
    if snr_db is not None:
        from scipy.signal import detrend

        for arr in (w, v):
            rms = np.sqrt(np.mean(detrend(arr, axis=0) ** 2, axis=0))
            arr += rng.standard_normal(arr.shape) * rms * 10 ** (-snr_db / 20)
    info = {"seed": seed, "snr_db": snr_db, "signal": signal, "excite": list(excite), "duration": duration,
            "warmup": warmup, "amplitude": amplitude}
    return ExperimentData(w=w, v=v, dt=float(dt), t=np.arange(N) * dt, excitation=exc[Nw:], w_clean=w0,
                          v_clean=v0, info=info)


#: The name used in the issue; identical to :func:`generate_data`.
simulate_experiment = generate_data


# ----------------------------------------------------------------------------------- files
def load_identification_data(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, float]:
    """Read an ``.npz`` file with arrays ``w`` (N, dim w), ``v`` (N, dim v) and scalar ``dt``.

    Raises
    ------
    InputFileError
        The file is missing or not a readable ``.npz`` archive.
    DataError
        An array is missing, non-numeric, NaN/inf, too short, of mismatched length, or dt ≤ 0.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputFileError(f"data file {path!r} not found")
    try:
        with np.load(path, allow_pickle=False) as f:
            names = set(f.files)
            missing = [k for k in ("w", "v", "dt") if k not in names]
            if missing:
                raise DataError(
                    f"{path}: missing array(s) {missing}; the file needs w (samples × channels), v and dt"
                )
            w, v, dt = f["w"], f["v"], f["dt"]
    except DataError:
        raise
    except Exception as exc:  # zipfile.BadZipFile, ValueError (pickled objects), OSError
        raise InputFileError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})") from exc
    if np.size(dt) != 1:
        raise DataError(f"{path}: dt must be one number, got an array of shape {np.shape(dt)}")
    if w.dtype.kind not in "fiu" or v.dtype.kind not in "fiu" or np.asarray(dt).dtype.kind not in "fiu":
        raise DataError(f"{path}: w, v and dt must be numeric arrays")
    if w.ndim not in (1, 2) or v.ndim not in (1, 2):
        raise DataError(f"{path}: w and v must be 1-D or 2-D (samples × channels)")
    (exp,), dtf = as_experiments(np.asarray(w), np.asarray(v), float(np.asarray(dt).reshape(-1)[0]))
    a, b = exp
    return a, b, dtf


def load_feedthrough(path: str | os.PathLike) -> np.ndarray | None:
    """The optional array ``feedthrough`` (dim v × dim w, a known D₀) of a data file, or None."""
    try:
        with np.load(os.fspath(path), allow_pickle=False) as f:
            if "feedthrough" not in f.files:
                return None
            D0 = np.array(f["feedthrough"], dtype=float)
            nv, nw = f["v"].reshape(len(f["v"]), -1).shape[1], f["w"].reshape(len(f["w"]), -1).shape[1]
    except Exception as exc:
        raise InputFileError(f"{path}: cannot read the feedthrough array ({type(exc).__name__}: {exc})") from exc
    D0 = np.atleast_2d(D0)
    if D0.shape != (nv, nw) or not np.all(np.isfinite(D0)):
        raise DataError(f"{path}: feedthrough must be a finite array of shape ({nv}, {nw}) (dim v × dim w)")
    return D0


def save_model(path: str | os.PathLike, ident: IdentifiedModel | Environment) -> None:
    """Write A, B, C, D (and the identification details) to an ``.npz`` file atomically."""
    import io as _io

    from retrofit_control.files.atomic import atomic_write_bytes

    env = ident.model if isinstance(ident, IdentifiedModel) else ident
    arrays = {"A": env.A, "B": env.B, "C": env.C, "D": env.D}
    if isinstance(ident, IdentifiedModel):
        arrays.update(
            singular_values=ident.singular_values,
            order=np.array(ident.order),
            dt=np.array(ident.dt),
            method=np.array(ident.method),
            hold=np.array(ident.hold),
            stable=np.array(ident.stable),
            fit=ident.fit,
        )
    buf = _io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())


def load_model(path: str | os.PathLike) -> Environment:
    """Read an Environment from an ``.npz`` file with arrays A, B, C, D."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise InputFileError(f"model file {path!r} not found")
    try:
        with np.load(path, allow_pickle=False) as f:
            missing = [k for k in "ABCD" if k not in f.files]
            if missing:
                raise DataError(f"{path}: missing array(s) {missing}; a model file needs A, B, C, D")
            A, B, C, D = (np.array(f[k], dtype=float) for k in "ABCD")
    except DataError:
        raise
    except Exception as exc:
        raise InputFileError(f"{path}: not a readable .npz file ({type(exc).__name__}: {exc})") from exc
    return Environment(A, B, C, D, name=f"model from {os.path.basename(path)}")


def identify_from_file(
    path: str | os.PathLike, order: int | None = None, method: str = "era", **options
) -> IdentifiedModel:
    """Read ``path`` (arrays w, v, dt; optional feedthrough) and identify Ḡ_apx, with all details.

    Parameters
    ----------
    path : path-like
        An ``.npz`` file as read by :func:`load_identification_data`.
    order : int, optional
        Model order; default: chosen from the singular values (:func:`select_order`).
    method : {"era", "n4sid"}
    **options
        Passed to :func:`identify_environment` (e.g. ``dc_constraint="momentum"``, ``hold``, ``rcond``).
        An optional array ``feedthrough`` in the file (a known D₀) is used unless ``options`` set one.

    Returns
    -------
    IdentifiedModel
        The model with singular values, order rule, stability, fit and warnings.

    Raises
    ------
    InputFileError, DataError
        Unreadable file or unusable data.
    RetrofitError
        Bad settings (unknown method, an order the data cannot support, …).
    """
    w, v, dt = load_identification_data(path)
    if "feedthrough" not in options:
        options["feedthrough"] = load_feedthrough(path)
    return identify_environment(w, v, dt, order=order, method=method, **options)


def identified_model_from_file(
    path: str | os.PathLike, order: int | None = None, method: str = "era", **options
) -> Environment:
    """Ḡ_apx for a design case with ``[model] kind = "identified"``: read ``path`` (w, v, dt) and identify.

    ``options`` go to :func:`identify_environment` (e.g. ``dc_constraint="momentum"``, ``hold``).  An
    optional array ``feedthrough`` in the file (a known D₀) is used unless ``options`` set one.
    Warnings (e.g. :class:`UnstableModelWarning`) are emitted as usual; an unstable model is returned.
    :func:`identify_from_file` returns the full :class:`IdentifiedModel` instead.
    """
    return identify_from_file(path, order, method, **options).model


__all__ = [
    "ExperimentData",
    "IdentificationError",
    "IdentificationWarning",
    "IdentifiedModel",
    "UnstableModelWarning",
    "arx_markov",
    "as_experiments",
    "continuous_to_discrete",
    "dc_gain",
    "discrete_to_continuous",
    "fit_nrmse",
    "generate_data",
    "identified_model_from_file",
    "identify_from_file",
    "identify_environment",
    "impose_dc_constraint",
    "is_stable_model",
    "load_feedthrough",
    "load_identification_data",
    "load_model",
    "momentum_residual",
    "save_model",
    "select_order",
    "simulate_environment",
    "simulate_experiment",
    "validate_model",
]
