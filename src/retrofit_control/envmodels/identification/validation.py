"""Validation of a model on records: simulation with a fitted initial state, NRMSE fit, stability.

* :func:`simulate_environment` predicts v for a record of w (sampled under the given hold);
* :func:`fit_nrmse` and :func:`mean_fit` score a prediction per channel;
* :func:`validate_model` scores a model on held-out records and, when the truth is known, gives
  ‖Ḡ − Ḡ_apx‖∞ (the modeling error of Section 4);
* :func:`is_stable_model` is the stability rule for models (all Re λ < 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from retrofit_control.envmodels.identification.continuous import continuous_to_discrete
from retrofit_control.envmodels.identification.data import Experiments, as_experiments
from retrofit_control.envmodels.identification.moesp import initial_state_regressors
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.stability import is_hurwitz
from retrofit_control.model.convert import as_environment
from retrofit_control.model.systems import Environment


def simulate_environment(env: Environment, w: np.ndarray, dt: float, *, hold: str = "foh", v: np.ndarray | None = None):
    """Predicted v for the input record w; with ``v`` given, the initial state is fitted by least squares.

    Parameters
    ----------
    env : Environment
        Continuous-time model, sampled exactly under ``hold`` (:func:`continuous_to_discrete`).
    w : numpy.ndarray
        Input record (N, dim w).
    dt : float
        Sample time.
    hold : {"foh", "zoh"}
    v : numpy.ndarray, optional
        The measured output (N, dim v); the initial state is then the least-squares fit to it.

    Returns
    -------
    numpy.ndarray
        The prediction v̂ (N, dim v); it may contain inf/NaN for an unstable model.
    """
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
            resid = np.asarray(v, dtype=float) - vhat
            if N * C.shape[0] * n <= CHUNK_ENTRIES:
                RX = initial_state_regressors(Ad, C, N)
                ok = np.all(np.isfinite(RX)) and np.all(np.isfinite(resid))
                if ok:
                    x0 = np.linalg.lstsq(RX.reshape(N * C.shape[0], n), resid.reshape(-1), rcond=None)[0]
                    vhat = vhat + (RX @ x0)
            elif np.all(np.isfinite(resid)):
                vhat = vhat + _streamed_initial_state(Ad, C, resid)
    return vhat


#: Records whose initial-state regressors (samples × dim v × states) have more entries than this fit the
#: initial state over row blocks (a streaming QR factorization), so the memory does not grow with the record.
CHUNK_ENTRIES = 4_000_000


def _state_blocks(Ad: np.ndarray, C: np.ndarray, N: int, rows: int):
    """``(start, block)`` of the regressors C A_d^k (k < N) of :func:`~.moesp.initial_state_regressors`, in order
    (the same overflow rule: powers beyond 1e150 are cut to zero)."""
    n = Ad.shape[0]
    P = np.eye(n)
    for start in range(0, N, rows):
        k = min(rows, N - start)
        RX = np.empty((k, C.shape[0], n))
        for j in range(k):
            RX[j] = C @ P
            P = Ad @ P
            if not np.all(np.isfinite(P)) or np.abs(P).max() > 1e150:
                P = np.zeros_like(P)
        yield start, RX


def _streamed_initial_state(Ad: np.ndarray, C: np.ndarray, resid: np.ndarray) -> np.ndarray:
    """C A_d^k x0 for the least-squares initial state x0 of ``resid`` (N × dim v), in row blocks."""
    N, q = resid.shape
    n = Ad.shape[0]
    rows = max(1, CHUNK_ENTRIES // (q * n))
    R = np.zeros((0, n + 1))
    for start, RX in _state_blocks(Ad, C, N, rows):
        block = np.hstack([RX.reshape(-1, n), resid[start : start + RX.shape[0]].reshape(-1, 1)])
        R = np.linalg.qr(np.vstack([R, block]), mode="r")
    x0 = np.linalg.lstsq(R[:n, :n], R[:n, n], rcond=None)[0]
    out = np.empty_like(resid)
    for start, RX in _state_blocks(Ad, C, N, rows):
        out[start : start + RX.shape[0]] = RX @ x0
    return out


def fit_nrmse(v: np.ndarray, vhat: np.ndarray) -> np.ndarray:
    """Per-channel fit 1 − ‖v − v̂‖ / ‖v − mean v‖ (1 is perfect; −inf for a diverging prediction).

    Parameters
    ----------
    v, vhat : numpy.ndarray
        Measured and predicted records (N, channels).

    Returns
    -------
    numpy.ndarray
        One fit per channel.
    """
    v, vhat = np.asarray(v, float), np.asarray(vhat, float)
    den = np.linalg.norm(v - v.mean(axis=0), axis=0)
    with np.errstate(over="ignore", invalid="ignore"):
        num = np.linalg.norm(v - vhat, axis=0)
    out = 1.0 - num / np.maximum(den, 1e-300)
    return np.where(np.isfinite(out), out, -np.inf)


def mean_fit(model: Environment, exps: Experiments, dt: float, hold: str) -> np.ndarray:
    """Per-channel :func:`fit_nrmse` of ``model`` (initial state fitted), mean over the experiments.

    Parameters
    ----------
    model : Environment
    exps : list of (w, v)
        Experiments as returned by :func:`as_experiments`.
    dt : float
        Sample time.
    hold : {"foh", "zoh"}

    Returns
    -------
    numpy.ndarray
        One fit per v channel.
    """
    return np.mean([fit_nrmse(b, simulate_environment(model, a, dt, hold=hold, v=b)) for a, b in exps], axis=0)


@blas_pinned
def validate_model(model: Environment, w, v, dt, *, hold: str = "foh", truth: Environment | None = None) -> dict:
    """Fit (NRMSE) on held-out records and, when the truth is known, ‖Ḡ − Ḡ_apx‖∞.

    Parameters
    ----------
    model : Environment, LTI or control.StateSpace
        Ḡ_apx.
    w, v : array_like or list of array_like
        Held-out records, as for :func:`as_experiments`.
    dt : float
        Sample time.
    hold : {"foh", "zoh"}
        Intersample behaviour of w.
    truth : Environment, LTI or control.StateSpace, optional
        The true Ḡ; the modeling error is inf for an unstable model.

    Returns
    -------
    dict
        ``{"fit": per-channel fit (mean over experiments), "fit_mean": float, "hinf_error": float or None,
        "stable": bool}``.
    """
    model = as_environment(model, argument="model")
    truth = as_environment(truth, argument="truth", allow_none=True)
    exps, dt = as_experiments(w, v, dt)
    fit = mean_fit(model, exps, dt, hold)
    out: dict[str, Any] = {"fit": fit, "fit_mean": float(np.mean(fit)), "stable": is_stable_model(model)}
    out["hinf_error"] = None
    if truth is not None:
        from retrofit_control.envmodels.reduction import modeling_error_hinf

        out["hinf_error"] = float(modeling_error_hinf(truth, model)) if out["stable"] else float("inf")
    return out


def is_stable_model(env: Environment) -> bool:
    """All poles in the open left half plane (a static model is stable).

    The rule is :func:`~retrofit_control.linalg.stability.is_hurwitz` on the state matrix.

    Parameters
    ----------
    env : Environment

    Returns
    -------
    bool
    """
    return is_hurwitz(env.A)
