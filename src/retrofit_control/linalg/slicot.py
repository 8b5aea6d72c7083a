"""Every call into SLICOT (through slycot), in one module.

Each function is a thin, documented wrapper with the arguments this package uses; the rest of the package
never imports :mod:`slycot` itself.  slycot signals failures (infeasible γ, non-convergence, bad
dimensions) through several exception types; the wrappers let them pass unchanged, and each caller
decides what a failure means there.
"""

from __future__ import annotations

import numpy as np


def _slycot():
    """slycot, imported on the first SLICOT call (not when the package is imported)."""
    import slycot

    return slycot


def ab13dd_peak_gain(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, *, tol: float
) -> tuple[float, float]:
    """L∞ norm of the continuous-time system (A, B, C, D) and a frequency where it is attained (SLICOT AB13DD).

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        A realization with ``n ≥ 1`` states, ``m ≥ 1`` inputs and ``p ≥ 1`` outputs.
    tol : float
        AB13DD's relative accuracy.

    Returns
    -------
    gain, frequency : float
        The peak gain (finite even for an unstable system: AB13DD computes the L∞ norm) and its
        frequency in rad/s.
    """
    n, m, p = A.shape[0], D.shape[1], D.shape[0]
    jobd = "D" if np.any(D) else "Z"
    gain, freq = _slycot().ab13dd("C", "I", "S", jobd, n, m, p, A, np.eye(n), B, C, D, tol=tol)
    return float(gain), float(freq)


def tb05ad_freqresp(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """``C (jωI − A)⁻¹ B + D`` at every ω of ``omega`` (SLICOT TB05AD; Laub, 1981).

    The first frequency reduces ``A`` to upper Hessenberg form (``job="NG"``, no balancing, as python-control calls
    it), every further one solves the Hessenberg system (``job="NH"``): O(n²) per frequency.  A frequency that
    TB05AD refuses (too near an eigenvalue of ``A``) is evaluated by a dense solve, which gives ``inf`` where
    ``jωI − A`` is exactly singular; so is every frequency where the wrapper refuses its arguments (slycot 0.6
    refuses one state: "illegal value: ldwork").

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        A realization with ``n ≥ 1`` states, ``m ≥ 1`` inputs and ``p ≥ 1`` outputs.
    omega : numpy.ndarray
        Frequencies (rad/s), shape ``(N,)``.

    Returns
    -------
    numpy.ndarray
        Complex, shape ``(N, p, m)``.
    """
    slycot = _slycot()
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    out = np.empty((omega.size, p, m), dtype=complex)
    A, B, C = (np.asarray(X, dtype=float) for X in (A, B, C))
    hess = None  # (A_t, B_t, C_t) of the first call; slycot gets copies, so A, B, C stay for the dense fallback
    for k, w in enumerate(omega):
        try:
            if hess is None:
                At, Bt, Ct, g, _hinvb, _info = slycot.tb05ad(n, m, p, 1j * float(w), A.copy(order="F"),
                                                            B.copy(order="F"), C.copy(order="F"), job="NG")  # fmt: skip
                hess = (At, Bt, Ct)
            else:
                g, _hinvb, _info = slycot.tb05ad(n, m, p, 1j * float(w), *hess, job="NH")
            out[k] = g + D
        except (slycot.exceptions.SlycotArithmeticError, slycot.exceptions.SlycotParameterError):
            try:
                out[k] = C @ np.linalg.solve(1j * float(w) * np.eye(n) - A, B) + D
            except np.linalg.LinAlgError:
                out[k] = complex(np.inf, np.nan)
    return out


def sb10fd_hinf_controller(plant_A, plant_B, plant_C, plant_D, *, n_u: int, n_y: int, gamma: float):
    """H∞ sub-optimal controller for the generalized plant at level γ (SLICOT SB10FD).

    Parameters
    ----------
    plant_A, plant_B, plant_C, plant_D : numpy.ndarray
        The generalized plant; its last ``n_u`` inputs are the control, its last ``n_y`` outputs the
        measurement.
    n_u, n_y : int
        Numbers of control inputs and measured outputs.
    gamma : float
        The H∞ level; SB10FD raises when it is infeasible.

    Returns
    -------
    tuple
        ``(Ak, Bk, Ck, Dk, rcond)`` of the controller, as SB10FD returns them.
    """
    n, m, p = plant_A.shape[0], plant_B.shape[1], plant_C.shape[0]
    return _slycot().sb10fd(n, m, p, n_u, n_y, gamma, plant_A, plant_B, plant_C, plant_D)


def sb10hd_h2_controller(plant_A, plant_B, plant_C, plant_D, *, n_u: int, n_y: int):
    """H2 optimal controller for the generalized plant (SLICOT SB10HD).

    Parameters
    ----------
    plant_A, plant_B, plant_C, plant_D : numpy.ndarray
        The generalized plant (control last among the inputs, measurement last among the outputs).
    n_u, n_y : int
        Numbers of control inputs and measured outputs.

    Returns
    -------
    tuple
        ``(Ak, Bk, Ck, Dk, rcond)`` of the controller.
    """
    n, m, p = plant_A.shape[0], plant_B.shape[1], plant_C.shape[0]
    return _slycot().sb10hd(n, m, p, n_u, n_y, plant_A, plant_B, plant_C, plant_D)


def ab09_balanced_truncation(A: np.ndarray, B: np.ndarray, C: np.ndarray, order: int, *, stable: bool):
    """Balanced truncation to ``order`` states (SLICOT AB09AD for a stable system, AB09MD otherwise).

    AB09MD keeps the unstable part and truncates the stable one (``alpha = 0``).

    Parameters
    ----------
    A, B, C : numpy.ndarray
        The realization (copied; SLICOT overwrites its arguments).
    order : int
        Wanted order; the result may be smaller (the minimal order).
    stable : bool
        Whether every eigenvalue of ``A`` has a negative real part.

    Returns
    -------
    nr : int
        The order reached.
    Ar, Br, Cr : numpy.ndarray
        The reduced matrices (the leading ``nr`` rows/columns are the model).
    hsv : numpy.ndarray
        Hankel singular values (of the stable part for AB09MD).
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    if stable:
        nr, Ar, Br, Cr, hsv = _slycot().ab09ad("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(), nr=order)
    else:
        nr, Ar, Br, Cr, _, hsv = _slycot().ab09md("C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(), alpha=0.0, nr=order)
    return nr, Ar, Br, Cr, np.asarray(hsv)


def ab09nd_singular_perturbation(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, order: int):
    """Singular-perturbation approximation to ``order`` states, DC gain kept (SLICOT AB09ND).

    AB09ND is AB09BD's method with an (here empty) unstable part kept; slycot 0.7.1's AB09BD wrapper crashes
    the interpreter (segmentation fault) on the same call.

    Parameters
    ----------
    A, B, C, D : numpy.ndarray
        A stable realization (copied).
    order : int
        Wanted order.

    Returns
    -------
    nr : int
        The order reached.
    Ar, Br, Cr, Dr : numpy.ndarray
        The reduced matrices (leading ``nr`` rows/columns).
    hsv : numpy.ndarray
        Hankel singular values.
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    nr, Ar, Br, Cr, Dr, _, hsv = _slycot().ab09nd(
        "C", "B", "N", n, m, p, A.copy(), B.copy(), C.copy(), D.copy(), alpha=0.0, nr=order
    )
    return nr, Ar, Br, Cr, Dr, np.asarray(hsv)
