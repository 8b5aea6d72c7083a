"""What a module-controller synthesis checks before it starts (eq. Jalp, Theorem 3.3, eq. localstab).

The weight α of J_α = ‖(z, αu)‖ / ‖d‖ (:func:`check_alpha`), the relative gap of the γ iteration
(:func:`check_gap`), that G has the performance channels d → z the design needs
(:func:`check_performance_channels`), and that the design model G⁺ is stabilizable and detectable from u
and (ŷ, ŵ) (:func:`check_stabilizable`: no unstable or marginal mode hidden from them, else
:class:`~retrofit_control.errors.UnstabilizableError`).  Used by
:func:`~retrofit_control.synthesis.hinf.design_hinf` and :func:`~retrofit_control.synthesis.h2.design_h2`;
the names are also importable from :mod:`retrofit_control.synthesis.module_controller`, where they were
first.
"""

from __future__ import annotations

import numpy as np

from retrofit_control import defaults
from retrofit_control.errors import ShapeError, UnstabilizableError
from retrofit_control.linalg import modal
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.modal_cache import run_eigvals
from retrofit_control.linalg.scaling import balanced
from retrofit_control.model.systems import Subsystem

#: A balanced state matrix with a 1-norm above this is stiff beyond what double precision resolves for the
#: slow modes (their eigenvalues are computed with an absolute error of about 1e-16 times the norm).
STIFF_SCALE = 1e12


def check_stabilizable(plus: Subsystem) -> None:
    """Raise :class:`UnstabilizableError` unless (A⁺, B) is stabilizable and (C⁺; Γ⁺, A⁺) detectable.

    PBH test on every eigenvalue with Re λ ≥ 0, always on the balanced realization
    (:func:`retrofit_control.linalg.scaling.balanced` with ``force=True``: stabilizability does not depend on
    the state scaling, but the PBH rank decision, relative to ‖A⁺‖, does at any spread of the scaling),
    with every input column and output row at the scale of the state matrix (nor on the units).

    Parameters
    ----------
    plus : Subsystem
        G⁺.

    Raises
    ------
    UnstabilizableError
        A mode that u cannot reach or (y, w) cannot see.
    """
    A, Bu, Cm, _ = balanced(plus.A, plus.B, np.vstack([plus.C, plus.Gamma]), force=True)
    n = A.shape[0]
    eig = run_eigvals(A)  # operators with the same G⁺ decompose it once per run
    scale = modal.matrix_scale(A)
    # each input column and output row at the scale of A: reachability and visibility do not depend on units
    Bu = Bu * (scale / np.maximum(np.linalg.norm(Bu, axis=0, keepdims=True), 1e-300)) if Bu.size else Bu
    Cm = Cm * (scale / np.maximum(np.linalg.norm(Cm, axis=1, keepdims=True), 1e-300)) if Cm.size else Cm
    for lam in eig[eig.real >= -1e-9 * scale]:
        M = A - lam * np.eye(n)
        sc = np.linalg.svd(np.hstack([M, Bu]), compute_uv=False)
        so = np.linalg.svd(np.vstack([M, Cm]), compute_uv=False)
        stiff = (
            f" (its state matrix has entries up to {scale:.3g} even after balancing: eigenvalues far below that "
            "are lost to rounding; rescale time or units, or remove the fastest modes)"
            if scale > STIFF_SCALE else ""
        )
        if sc[n - 1] <= 1e-9 * scale:
            raise UnstabilizableError(
                f"the design model G⁺ has an eigenvalue {complex(np.round(lam, 6))} that u cannot reach "
                "(not stabilizable): no module controller can stabilize it; choose another approximate "
                f"environment model or give u access to that mode{stiff}"
            )
        if so[n - 1] <= 1e-9 * scale:
            raise UnstabilizableError(
                f"the design model G⁺ has an eigenvalue {complex(np.round(lam, 6))} that (y, w) cannot see "
                "(not detectable): no module controller can stabilize it; choose another approximate "
                f"environment model or measure that mode{stiff}"
            )


def check_alpha(alpha: float) -> float:
    """The control weight α of eq. (Jalp) as a float, in its usable range (:data:`retrofit_control.defaults.RANGES`).

    Parameters
    ----------
    alpha : float
        The weight.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        Not a finite number in the range (a subnormal α made SLICOT SB10FD spin for minutes).
    """
    return number_in_range(alpha, "alpha", defaults.RANGES["alpha"])


def check_performance_channels(subsystem: Subsystem, owner: str) -> None:
    """Refuse a subsystem without a disturbance input d or a performance output z: T_zd is then empty, and the
    synthesis would only report that no controller exists.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    owner : str
        The function, for the message (``"design_hinf"``).

    Raises
    ------
    ShapeError
        W has no columns (no d) or S has no rows (no z).
    """
    d = subsystem.dims
    if d.d == 0:
        raise ShapeError(
            f"{owner}: the subsystem has no disturbance input d (W has 0 columns), so T_zd is empty and J_α "
            "(eq. Jalp) has nothing to minimize; give W a column per disturbance d the controller should reject"
        )
    if d.z == 0:
        raise ShapeError(
            f"{owner}: the subsystem has no performance output z (S has 0 rows), so T_zd is empty and J_α "
            "(eq. Jalp) has nothing to minimize; give S a row per signal z the controller should keep small"
        )


def check_gap(gap: float) -> float:
    """The relative stopping gap of the H∞ γ iteration, in its usable range (:data:`retrofit_control.defaults.RANGES`).

    Parameters
    ----------
    gap : float
        The gap.

    Returns
    -------
    float

    Raises
    ------
    ParameterError
        Not a finite number in the range.
    """
    return number_in_range(gap, "gap", defaults.RANGES["gap"])
