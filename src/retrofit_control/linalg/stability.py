"""Stability predicates: one family, one place.

* :func:`spectral_abscissa` — the largest real part of the eigenvalues;
* :func:`is_hurwitz` — every eigenvalue in the open left half plane (the plain rule, used for models:
  "is this approximate environment model stable?");
* :func:`is_stable` — the verdict used for loops: every eigenvalue left of ``−tol·max(1, ‖A‖₁)``, a margin
  that keeps rounding from calling a marginal mode stable.

The hidden-marginal-mode rule (:func:`retrofit_control.linalg.norms.stability_up_to_hidden_modes`) builds on
these with the same :data:`STABILITY_TOL`.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.modal import matrix_scale

#: Relative margin (times ``max(1, ‖A‖₁)``) of the stability verdict: every mode that is kept must have
#: ``Re λ < −STABILITY_TOL·max(1, ‖A‖₁)``.  Much smaller than the marginal band of
#: :data:`retrofit_control.linalg.norms.MARGINAL_TOL`, so that a genuinely stable but slow mode (e.g. the −ε
#: poles made by the H∞ regularization) is not mistaken for a marginal one.
STABILITY_TOL = 1e-10


def spectral_abscissa(A: np.ndarray) -> float:
    """Largest real part of the eigenvalues of ``A`` (``−inf`` for an empty matrix).

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.

    Examples
    --------
    >>> spectral_abscissa(np.diag([-1.0, -3.0]))
    -1.0
    """
    return float(np.max(np.linalg.eigvals(A).real)) if A.size else -np.inf


def is_hurwitz(A: np.ndarray) -> bool:
    """True when every eigenvalue of ``A`` has a negative real part (an empty matrix: a static model, stable).

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.

    Examples
    --------
    >>> is_hurwitz(np.array([[0.0, 1.0], [-1.0, -0.1]])), is_hurwitz(np.zeros((0, 0)))
    (True, True)
    """
    return bool(spectral_abscissa(A) < 0)


def is_stable(A: np.ndarray, *, tol: float = STABILITY_TOL) -> bool:
    """True when every eigenvalue of ``A`` has real part below ``−tol·max(1, ‖A‖₁)``.

    Parameters
    ----------
    A : numpy.ndarray
        State matrix.
    tol : float
        Relative stability margin (times ``max(1, ‖A‖₁)``).

    Examples
    --------
    >>> is_stable(np.array([[-1e-12]])), is_stable(np.array([[-1.0]]))
    (False, True)
    """
    if not A.size:
        return True
    return bool(np.max(np.linalg.eigvals(A).real) < -tol * matrix_scale(A))
