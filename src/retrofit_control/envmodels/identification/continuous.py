"""Discrete ↔ continuous time under a zero- or first-order hold, and removal of modes with no logarithm.

The discrete model (A_d, B_d, C, D_d) is converted by A = log(A_d)/Δt (``scipy.linalg.logm``, principal
real logarithm) and by inverting the hold integral for B (and D).  ``hold="zoh"`` is exact when w is
held constant between samples; ``hold="foh"`` (default) is exact when w is piecewise linear between
samples, which is the better description of a sampled smooth physical signal such as an angle θ.
Eigenvalues of A_d on the closed negative real axis have no real logarithm: those modes (Nyquist-rate
artefacts of noise or of a wrong order) are removed by an exact block diagonalization, with a warning,
or refused with ``on_negative_real="error"``.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import IdentificationError, RetrofitError
from retrofit_control.model.systems import Environment

#: The input holds between samples: zero order (piecewise constant w) and first order (piecewise linear).
HOLDS = ("zoh", "foh")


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
    """Sampled model (Ad, Bd, C, Dd) of a continuous-time Environment under a ZOH or FOH input.

    Parameters
    ----------
    env : Environment
        Continuous-time model.
    dt : float
        Sample time.
    hold : {"foh", "zoh"}
        The intersample behaviour of the input.

    Returns
    -------
    (Ad, Bd, C, Dd) : numpy.ndarray
    """
    n = env.n_states
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, env.n_w)), np.zeros((env.n_v, 0)), env.D.copy()
    Ad = sla.expm(env.A * dt)
    P1, P2 = _hold_matrices(env.A, dt)
    if hold == "zoh":
        return Ad, P1 @ env.B, env.C.copy(), env.D.copy()
    return Ad, (P1 - P2 + Ad @ P2) @ env.B, env.C.copy(), env.D + env.C @ P2 @ env.B
