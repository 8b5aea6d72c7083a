"""A module controller with no pole faster than ω_max, designed and proven to stabilize G⁺.

The fast poles of an H∞/H2 K̂ are the regularization's estimator poles (≈ 1/ε_n: 1006 rad/s on the paper's
network, 2 678–4 356 rad/s on the IEEE 68-bus grid at generators 9, 13, 15).  Measured at ω_max = 2π·20
rad/s on the grid (``docs/guide/installable.md``), residualizing them
(:func:`~retrofit_control.synthesis.reduction.limit_bandwidth`) is free at generator 9 but costs 169× in
‖T_zd‖∞ at generator 13 and does not stabilize G⁺ at generator 15; a larger ε_n slows the poles only to
190–560 rad/s (at ε_n = 0.1, 1.1–10× the cost); balanced or weighted truncation to any order keeps a fast
pole or loses stability there.  A roll-off weight on u (w(s) = (10 s + ω_c)/(s + ω_c)), then
residualization, was the cheapest that always worked, at ω_c = ω_max (1.5× at generator 13), ω_max/3 (5.8× at
15) or ω_max/30 (0.86× at 9: better than the full design).

:func:`band_limited_module_controller` therefore tries the plain design and the three roll-off designs,
residualizes each above ω_max, keeps those proven to stabilize G⁺ and returns the one with the smallest
γ̂⁺ = ‖T̂⁺_zd‖∞.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace

from retrofit_control import defaults
from retrofit_control.errors import IllConditionedDesignWarning, ParameterError, RetrofitError, UnstabilizableError
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import ModuleController, Regularization
from retrofit_control.synthesis.reduction import fastest_pole, gamma_hat, limit_bandwidth
from retrofit_control.synthesis.weights import FrequencyWeight, Weights

#: Roll-off weights tried on u: (corner as a fraction of ω_max, high-frequency gain).
ROLL_OFFS = ((1.0, 10.0), (1.0 / 3.0, 10.0), (1.0 / 30.0, 10.0))


def band_limited_module_controller(
    subsystem: Subsystem,
    model: Environment | None = None,
    *,
    omega_max: float,
    method: str = "hinf",
    alpha: float | Sequence[float] = defaults.ALPHA,
    regularization: Regularization | None = None,
    weights: Weights | None = None,
    designed: ModuleController | None = None,
    **options,
) -> ModuleController:
    """K̂ for G⁺ with no pole faster than ``omega_max``: the cheapest of residualization with and without a roll-off.

    Candidates: the design itself, and (unless ``weights`` has its own ``u_filter``) the designs with each
    roll-off of :data:`ROLL_OFFS` on u; each is band-limited by
    :func:`~retrofit_control.synthesis.reduction.limit_bandwidth` (proven to stabilize G⁺ or dropped).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    model : Environment, LTI, control.StateSpace or None
        Ḡ_apx.
    omega_max : float
        Fastest pole allowed, rad/s.
    method : {"hinf", "h2"}
        The synthesis.
    alpha : float or sequence of float
        α, scalar or per u channel.
    regularization : Regularization, optional
        ε_n and ε_x.
    weights : Weights, optional
        The design's weights (a roll-off is added to them).
    designed : ModuleController, optional
        The design without roll-off, when already made with these arguments (not designed again).
    **options
        Passed to :func:`~retrofit_control.synthesis.hinf.design_hinf` (``gap``, ``gamma_margin``, ...).

    Returns
    -------
    ModuleController
        ``info["reduction"]`` (method ``"bandwidth"``), ``info["bandwidth_candidates"]``: per candidate
        ``{"roll_off": (corner, hf_gain) or None, "gamma_hat": ... or None, "fastest_pole": ..., "error": ...}``.

    Raises
    ------
    ParameterError
        An unknown method or a bad ``omega_max``.
    UnstabilizableError
        No candidate is proven to stabilize G⁺ (the message says what was tried).
    """
    if method not in ("hinf", "h2"):
        raise ParameterError(f"band_limited_module_controller: method = {method!r}; use 'hinf' or 'h2'")
    if isinstance(omega_max, bool) or not isinstance(omega_max, int | float) or not 0 < omega_max < float("inf"):
        raise ParameterError(f"band_limited_module_controller: omega_max must be a positive number of rad/s, got "
                             f"{omega_max!r}")  # fmt: skip
    base = weights or Weights()
    rolls: list = [None]
    if base.u_filter is None:
        rolls += list(ROLL_OFFS)
    best, plain, tried = None, None, []
    for roll in rolls:
        w = base if roll is None else Weights(base.z, base.u, base.z_filter,
                                              FrequencyWeight(corner=roll[0] * omega_max, hf_gain=roll[1]))
        entry = {"roll_off": None if roll is None else [roll[0] * omega_max, roll[1]]}
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", IllConditionedDesignWarning)
                if roll is None and designed is not None:
                    k = designed
                elif method == "hinf":
                    k = design_hinf(subsystem, model, alpha=alpha, regularization=regularization,
                                    weights=None if w.trivial else w, **options)
                else:
                    k = design_h2(subsystem, model, alpha=alpha, regularization=regularization,
                                  weights=None if w.trivial else w)
            if roll is None:  # the reference of the loss: this design, before its band limit
                plain = (k.n_states, gamma_hat(subsystem, k, model), fastest_pole(k))
            kb = limit_bandwidth(subsystem, k, model, omega_max=float(omega_max))
        except RetrofitError as exc:
            entry.update(gamma_hat=None, fastest_pole=None, error=str(exc))
            tried.append(entry)
            continue
        red = kb.info["reduction"]
        entry.update(gamma_hat=red.gamma_hat, fastest_pole=red.fastest_pole, error=None)
        tried.append(entry)
        if best is None or red.gamma_hat < best.info["reduction"].gamma_hat:
            best = kb
    if best is None:
        raise UnstabilizableError(
            f"no module controller without poles faster than {omega_max:.4g} rad/s was proven to stabilize the design "
            f"model G⁺ (tried the design and {len(rolls) - 1} roll-off weight(s) on u, each residualized above "
            "omega_max); raise the bandwidth"
        )
    if plain is not None:  # the loss is reported against the design without roll-off and band limit
        best.info["reduction"] = replace(best.info["reduction"], full_order=plain[0], gamma_hat_full=plain[1],
                                         fastest_pole_full=plain[2])
    best.info["bandwidth_candidates"] = tried
    return best


__all__ = ["ROLL_OFFS", "band_limited_module_controller"]
