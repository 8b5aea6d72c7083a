"""Each operator's numbers in a network of several operators: its cascade (Theorem 3.3), how its environment
changes with the others' controllers (claim B) and the split of its cross terms T_{z_j d_i} (claim C).

The argument is in :mod:`retrofit_control.analysis.multi`; the loops and their verdicts in
:mod:`retrofit_control.analysis.multi_loops`; the frequency responses in
:mod:`retrofit_control.analysis.responses`.  Modal forms go through the run's cache
(:func:`~retrofit_control.linalg.modal_cache.run_modal_form`): the realizations of one operator's cross
terms share their state matrix for every observed operator, and the loop with the operator's controller
alone is the one :func:`~retrofit_control.analysis.multi_loops.evaluate_combination` judged.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.evaluation import Performance, evaluate_retrofit
from retrofit_control.analysis.multi_loops import Combination, block, combination_loop
from retrofit_control.analysis.responses import frequency_response, response_change
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI, series
from retrofit_control.linalg.modal_cache import run_modal_form
from retrofit_control.linalg.norms import modal_or_ab13dd_norm
from retrofit_control.model.multi import MultiNetwork, network_lti
from retrofit_control.synthesis.retrofit import RetrofitController


# ------------------------------------------------------------------------- each operator
def operator_performance(net: MultiNetwork, operator: int | str, controllers: Mapping) -> Performance:
    """Operator i's Theorem 3.2 numbers in the combination: ‖T_{z_i d_i}‖∞, γ̂⁺_i, γ̌⁺_i and the bounds.

    Operator i's retrofit controller is evaluated on its own cascade (eq. sstzd) with the environment
    Ḡ_i derived from the network *including the other operators' controllers*
    (:meth:`~retrofit_control.model.multi.MultiNetwork.environment_of`).

    Parameters
    ----------
    net : MultiNetwork
    operator : int or str
        i; ``controllers[i]`` must be a :class:`RetrofitController`.
    controllers : mapping
        The controllers in place (i's included).

    Returns
    -------
    Performance
    """
    i = net.index(operator)
    Ks = {net.index(k): c for k, c in controllers.items() if c is not None}
    K = Ks[i]
    if not isinstance(K, RetrofitController):
        raise TypeError(f"operator {net.names[i]}: the cascade needs a RetrofitController, got {type(K).__name__}")
    env = net.environment_of(i, {k: c for k, c in Ks.items() if k != i})
    G = net.subsystems[i]
    return evaluate_retrofit(G, env, K, cascade(G, env, K))


def environment_change(
    net: MultiNetwork,
    operator: int | str,
    controllers: Mapping,
    omega: np.ndarray,
    *,
    reference: np.ndarray | None = None,
) -> float:
    """Claim B, measured: how much Ḡ_i changes when the other operators install ``controllers``.

    :func:`~retrofit_control.analysis.responses.relative_response_change` of Ḡ_i with the controllers against
    Ḡ_i of the network without any (operator i's own controller, if listed, is ignored).

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    operator : int or str
        i, by index or name.
    controllers : mapping
        ``{operator: controller}`` installed by the other operators.
    omega : numpy.ndarray
        Frequencies (rad/s) of the comparison.
    reference : numpy.ndarray, optional
        The response of Ḡ_i without controllers on ``omega`` (:func:`environment_response`), when computed
        already: the same for every set of the others' controllers.

    Returns
    -------
    float
        0 up to rounding for retrofit controllers (claim B); typically O(1) for simple ones.
    """
    i = net.index(operator)
    others = {k: c for k, c in controllers.items() if net.index(k) != i}
    ref = environment_response(net, i, omega) if reference is None else reference
    return response_change(frequency_response(net.environment_of(i, others).as_lti(), omega), ref)


def environment_response(net: MultiNetwork, operator: int | str, omega: np.ndarray) -> np.ndarray:
    """Ḡ_i(jω) of the network without controllers on ``omega`` (dense solves), the reference of claim B.

    Parameters
    ----------
    net : MultiNetwork
        The network of several operators.
    operator : int or str
        i, by index or name.
    omega : numpy.ndarray
        Frequencies (rad/s).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(omega), v_i, w_i)``.
    """
    return frequency_response(net.environment_of(net.index(operator)).as_lti(), omega)


# ------------------------------------------------------------------------------ cross terms
@dataclass(frozen=True)
class CrossTerm:
    """The cross term T_{z_j d_i} (j ≠ i) of operator i's retrofit controller, split like Theorem 3.2.

    Everything outside G_i sees only w_i, so T_{z_j d_i} = E_{z_j w_i} T_{w_i d_i}, where E_{z_j w_i} is the map
    w_i → z_j inside Ḡ_i and, as eq. (casTzd) with w in place of z,
    T_{w_i d_i} = T̂⁺_{w_i d_i} + G_wv (I − Ḡ_i G_wv)⁻¹ Δ_i T̂⁺_{w_i d_i}.  Hence
    T_{z_j d_i} = E_{z_j w_i} T̂⁺_{w_i d_i} (``hat``, does not vanish when Δ_i = 0) + the rest (``check``, ∝ Δ_i),
    and abs(check − hat) ≤ ‖T_{z_j d_i}‖∞ ≤ hat + check.

    Attributes
    ----------
    total, hat, check : float
        ‖T_{z_j d_i}‖∞, ‖E_{z_j w_i} T̂⁺_{w_i d_i}‖∞ and the norm of the difference (inf where a part is unstable:
        E_{z_j w_i} alone need not be stable although the sum is; nan when not computed).
    bounds_hold : bool
        The two-sided bound holds (false when ``check`` is not computed).
    hat_difference : float
        :func:`~retrofit_control.analysis.responses.relative_response_change` of T_{z_j d_i} against its Δ-free
        part on the given frequencies
        (0 up to rounding when Δ_i = 0).
    """

    total: float
    hat: float
    check: float
    bounds_hold: bool
    hat_difference: float


@blas_pinned
def cross_term(
    net: MultiNetwork,
    i: int | str,
    j: int | str,
    controller: RetrofitController,
    *,
    split: bool = True,
    omega: np.ndarray | None = None,
    alone: Combination | None = None,
) -> CrossTerm:
    """Split T_{z_j d_i} of operator i's retrofit controller (alone in the network, which by claim C is the
    same as with any other retrofit controllers) into the Δ-free and the Δ-driven parts (:class:`CrossTerm`).

    ``total`` is the block of the network loop; ``hat`` the series E_{z_j w_i} ∘ T̂⁺_{w_i d_i} (E_{z_j w_i} read
    from the environment of i with z_j as output); ``check`` the series
    P_{z_j v_i} ∘ (Ḡ_i ŵ_i − v̂_i) of the upstream loop, Ḡ_i and the pre-existing network driven by an additive
    signal at v_i (the downstream of eq. sstzd), a realization without cancellations whose transfer function
    is total − hat.

    Parameters
    ----------
    net : MultiNetwork
    i, j : int or str
        The disturbed operator i and the observed operator j ≠ i.
    controller : RetrofitController
        Operator i's.
    split : bool
        Compute ``check`` (``False``: ``nan``, e.g. when Δ_i = 0 by construction and the realization of
        Ḡ_i ŵ − v̂ cancels exactly).
    omega : numpy.ndarray, optional
        Frequencies of ``hat_difference`` (default 41 from 0.01 to 30 rad/s).
    alone : Combination, optional
        :func:`~retrofit_control.analysis.multi_loops.evaluate_combination` of ``{i: controller}`` when computed
        already, with its block norms (``total`` is its ``norms[j, i]``) and, if its ``response`` is on
        ``omega``, the response of the loop (``hat_difference`` compares its block (j, i)).

    Returns
    -------
    CrossTerm
    """
    i, j = net.index(i), net.index(j)
    if i == j:
        raise ValueError("cross_term needs two different operators; the own term is operator_performance")
    G = net.subsystems[i]
    env = net.environment_of(i)
    cas = cascade(G, env, controller)
    d = G.dims
    up = cas.upstream  # outputs (ẑ, ŵ, v̂, u)
    rows_w = slice(d.z, d.z + d.w)
    rows_wv = slice(d.z, d.z + d.w + d.v)
    what = LTI(up.A, up.B, up.C[rows_w], up.D[rows_w])
    hat_sys = series(what, network_lti(net, cut=i, outputs=(("z", j),)))  # E_{z_j w_i} ∘ T̂⁺_{w_i d_i}
    om = np.geomspace(1e-2, 30.0, 41) if omega is None else np.asarray(omega, dtype=float)
    zs, ds = net.slices("z"), net.slices("d")
    if alone is not None and alone.stable and np.isfinite(alone.norms[j, i]):
        total = float(alone.norms[j, i])  # the same block norm, from the same modal form
        total_sys = None
    else:
        alone = None
        total_sys = block(combination_loop(net, {i: controller}), net, j, i)
        total = modal_or_ab13dd_norm(run_modal_form(total_sys.A), total_sys)
    if alone is not None and alone.response is not None and alone.response.shape[0] == om.size:
        total_resp = alone.response[:, zs[j], ds[i]]
    else:
        total_resp = frequency_response(block(alone.loop, net, j, i) if total_sys is None else total_sys, om)
    hat_mf = run_modal_form(hat_sys.A)
    hat = modal_or_ab13dd_norm(hat_mf, hat_sys)
    check = np.nan
    if split:
        drive = LTI(up.A, up.B, up.C[rows_wv], up.D[rows_wv])  # (ŵ, v̂)
        leak = LTI(env.A, np.hstack([env.B, np.zeros((env.n_states, d.v))]), env.C, np.hstack([env.D, -np.eye(d.v)]))
        pre = network_lti(net, inputs=(("v", i),), outputs=(("z", j),))  # P_{z_j v_i}
        check_sys = series(series(drive, leak), pre)
        check = modal_or_ab13dd_norm(run_modal_form(check_sys.A), check_sys)
    slack = 1e-6 * max(1.0, hat + (check if np.isfinite(check) else 0.0))
    ok = bool(np.isfinite(total) and np.isfinite(check) and abs(check - hat) - slack <= total <= hat + check + slack)
    return CrossTerm(total=float(total), hat=float(hat), check=float(check), bounds_hold=ok,
                     hat_difference=response_change(total_resp, frequency_response(hat_sys, om)))


__all__ = [
    "CrossTerm",
    "cross_term",
    "environment_change",
    "environment_response",
    "operator_performance",
]
