"""A case's installable module controller: band limit and reduced order after the design.

:func:`installable_module_controller` applies ``[module_controller] bandwidth`` and ``order`` / ``reduce``
(:mod:`retrofit_control.files.installable`) to the K̂ of the case; :func:`installable_report` is their part
of ``report.json``'s ``module_controller``.  The weights act in the design itself
(:func:`retrofit_control.workflows.design.design_case` passes them to the synthesis).
"""

from __future__ import annotations

from retrofit_control.errors import RetrofitError, prefixed
from retrofit_control.files.case import Case
from retrofit_control.synthesis.bandwidth import band_limited_module_controller
from retrofit_control.synthesis.module_controller import ModuleController, Regularization
from retrofit_control.synthesis.reduction import fastest_pole, limit_bandwidth, reduce_module_controller


def installable_module_controller(case: Case, khat: ModuleController) -> ModuleController:
    """K̂ band-limited (``bandwidth``), then reduced (``order`` or ``reduce = "auto"``), each re-verified.

    For ``hinf`` and ``h2`` the band limit is
    :func:`~retrofit_control.synthesis.bandwidth.band_limited_module_controller` (the design residualized, or a
    roll-off design residualized, whichever keeps γ̂⁺ smallest); for a K̂ from a file, residualization.

    Parameters
    ----------
    case : Case
        The case (its ``[module_controller]``).
    khat : ModuleController
        The designed (or loaded) K̂, stabilizing G⁺.

    Returns
    -------
    ModuleController
        ``khat`` itself when nothing is asked; otherwise with ``info["bandwidth"]`` and/or
        ``info["reduction"]`` (:class:`~retrofit_control.synthesis.reduction.Reduction`).

    Raises
    ------
    UnstabilizableError
        The band-limited or reduced K̂ does not stabilize G⁺ (the message names the key).
    """
    spec = case.module_controller.installable
    if spec is None:
        return khat
    G, M = case.subsystem, case.model.model
    band = None
    if spec.bandwidth is not None:
        mc = case.module_controller
        try:
            if mc.method in ("hinf", "h2"):  # the cheapest of residualization with and without a roll-off on u
                opts = {} if mc.method == "h2" else {"gap": mc.gap, **({} if mc.gamma_margin is None else
                                                                        {"gamma_margin": mc.gamma_margin})}
                khat = band_limited_module_controller(
                    G, M, omega_max=spec.bandwidth, method=mc.method,
                    alpha=spec.alpha if spec.alpha is not None else mc.alpha,
                    regularization=Regularization(mc.eps_n, mc.eps_x), weights=spec.weights, designed=khat, **opts)
            else:
                khat = limit_bandwidth(G, khat, M, omega_max=spec.bandwidth)
        except RetrofitError as exc:
            raise prefixed(case.where("module_controller", "bandwidth") + f" = {spec.bandwidth:g}", exc) from exc
        band = khat.info["reduction"]
    if spec.order is not None:
        key = "reduce" if spec.order == "auto" else "order"
        try:
            khat = reduce_module_controller(G, khat, M, order=spec.order, method=spec.reduce_method, tol=spec.reduce_tol)
        except RetrofitError as exc:
            raise prefixed(case.where("module_controller", key) + f" = {spec.order!r}", exc) from exc
    if band is not None:
        khat.info["bandwidth"] = band
    return khat


def installable_report(khat: ModuleController, case: Case) -> dict:
    """``report.json`` keys of ``module_controller``: ``fastest_pole``, ``reduction``, ``bandwidth``, ``weights``.

    Parameters
    ----------
    khat : ModuleController
        The K̂ of the design.
    case : Case

    Returns
    -------
    dict
        ``fastest_pole`` (rad/s, max abs(λ) of A_K); ``reduction`` (method, full_order, order, gamma_hat_full,
        gamma_hat, relative_loss, tol, stabilizes, reason) or ``None``; ``bandwidth`` (omega_max and the
        same numbers) or ``None``; ``weights`` (z_weights, u_weights, z_filter, u_filter) or ``None``.
    """
    spec = case.module_controller.installable
    red = khat.info.get("reduction")
    band = khat.info.get("bandwidth")
    out = {"fastest_pole": fastest_pole(khat), "reduction": None, "bandwidth": None, "weights": None}
    if spec is not None and spec.order is not None and red is not None:
        out["reduction"] = red.as_json()
    if band is not None:
        out["bandwidth"] = {"omega_max": spec.bandwidth if spec else None, **band.as_json(),
                            "candidates": khat.info.get("bandwidth_candidates")}
    w = khat.info.get("weights")
    if w is not None:
        out["weights"] = w.as_json()
    return out


__all__ = ["installable_module_controller", "installable_report"]
