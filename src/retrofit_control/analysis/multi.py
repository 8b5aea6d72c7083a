"""Closed loops of a network with several operators' controllers: stability, T_{z_i d_j} for all
i, j, each operator's cascade (Theorem 3.3), and the maps the claims are about.

Structure (from the proof of Theorem 3.3, eq. coord / sstzd, applied once per operator).  With retrofit
controllers K_i = K̂_i XR_i on a set S of operators, the coordinates ξ̂_i = x_i − x̂_i (i ∈ S) split the loop
into N independent upstream loops (G⁺_i closed with K̂_i, driven by d_i only) feeding the pre-existing
network (every x̂_i in place of x_i).  Hence

* the closed-loop spectrum is ∪_{i∈S} spec(G⁺_i with K̂_i) ∪ spec(pre-existing network): claim A;
* with d_k = 0 an output-rectifying controller never acts (x̂_k = x_k, u_k = 0): u_k does not respond to
  v_k at all (Q_k G_(y,w,v)v = 0, eq. factQ), so the map v_k → w_k is G_k,wv (eq. intinv) and every
  environment Ḡ_i, i ≠ k, is the same transfer function with or without K_k: claim B;
* the disturbance d_i enters only operator i's upstream loop, so the column T_{· d_i} depends on K_i
  alone: T_{z_i d_i} is unchanged when others add retrofit controllers, and so is every cross term
  T_{z_j d_i}.

Every stability verdict goes through :func:`loop_verdict` (one place).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.analysis.cascade import cascade
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.evaluation import Performance, evaluate_retrofit
from retrofit_control.envmodels.identification import ExperimentData
from retrofit_control.errors import DataError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI, series
from retrofit_control.linalg.modal import ModalForm, modal_form
from retrofit_control.linalg.norms import modal_or_ab13dd_norm
from retrofit_control.linalg.null_modes import extended_null_modes, find_null_modes
from retrofit_control.linalg.verdicts import StabilityVerdict, judge, network_verdict
from retrofit_control.model.multi import MultiNetwork, network_lti, stacked_controller
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.retrofit import RetrofitController, controller_lti


# ------------------------------------------------------------------------------- verdicts
@dataclass(frozen=True, eq=False)
class CombinationVerdict:
    """Stability verdict of one closed loop (from :func:`loop_verdict`).

    Attributes
    ----------
    stable : bool
        Proven internally stable (the status is ``"stable"``; only a proven null mode hidden from every z_i
        is set aside).
    max_real : float
        Largest real part of the eigenvalues that were judged.
    modal_form : ModalForm or None
        The modal form the verdict and the norms use (``None`` where unavailable).
    worst_eigenvalue : complex
        An eigenvalue with real part ``max_real`` (nan when there is none).
    verdict : StabilityVerdict or None
        The three-valued verdict (status, reason, certified).
    """

    stable: bool
    max_real: float
    modal_form: ModalForm | None
    worst_eigenvalue: complex = complex("nan")
    verdict: StabilityVerdict | None = None


def loop_verdict(A: np.ndarray, Cz: np.ndarray, network: tuple[np.ndarray, np.ndarray] | None = None) -> CombinationVerdict:
    """The stability verdict of a closed loop x' = A x with performance output z = Cz x.

    The only place in the multi-operator code that decides stability, with the library's three-valued rule
    (:func:`~retrofit_control.linalg.verdicts.judge`): only a proven structural null mode is set aside.
    With ``network``, the null modes are those of the uncontrolled network (θ = 1, θ̇ = 0, found and proven
    there by :func:`~retrofit_control.linalg.verdicts.network_verdict`, memoized) extended to the
    controllers' states (:func:`~retrofit_control.linalg.null_modes.extended_null_modes`): a retrofit
    controller follows the common angle with its copy of the state, which a null vector computed from the
    whole loop cannot resolve to the proof's tolerance; where that extension misses its proof, the null modes
    proven on the loop itself are used.  Without it, they are sought on the loop itself
    (:func:`~retrofit_control.linalg.null_modes.find_null_modes`).

    Parameters
    ----------
    A : numpy.ndarray
        State matrix of the loop; with ``network``, its first states are the network's.
    Cz : numpy.ndarray
        Rows of every z_i (only the proven null mode that none of them sees is set aside, Definition 3.1).
    network : (numpy.ndarray, numpy.ndarray), optional
        The uncontrolled network's state matrix and its z rows.

    Returns
    -------
    CombinationVerdict
    """
    mf = modal_form(A)
    if network is None:
        v = judge(A, mf, null_mode=find_null_modes(A, Cz, mf))
    else:
        _, modes = network_verdict(*network)
        loop_modes = extended_null_modes(A, Cz, modes)
        if len(loop_modes) < len(modes):
            # the extension of a network's null mode can miss its proof for some state orderings (the pivot
            # the network's proof chose); a null mode proven on the loop itself is as good (verify_null_mode)
            found = find_null_modes(A, Cz, mf)
            if len(found) > len(loop_modes):
                loop_modes = found
        v = judge(A, mf, null_mode=loop_modes)
    stable, max_real = v.stable, v.max_real
    lam = mf.lam if mf is not None else np.linalg.eigvals(A)
    worst = (complex(lam[np.argmin(np.abs(lam.real - max_real))]) if lam.size and np.isfinite(max_real)
             else complex("nan"))
    return CombinationVerdict(stable=bool(stable), max_real=float(max_real), modal_form=mf, worst_eigenvalue=worst,
                              verdict=v)


# ---------------------------------------------------------------------------- closed loops
def _realizations(net: MultiNetwork, controllers: Mapping | None) -> dict[int, LTI]:
    return {net.index(k): controller_lti(c) for k, c in (controllers or {}).items() if c is not None}


def combination_loop(net: MultiNetwork, controllers: Mapping | None = None) -> LTI:
    """The network with the given controllers: d = (d_1, …, d_N) → (z, u) stacked, state (x_1 … x_N, x_R, x_K).

    Built by :func:`~retrofit_control.analysis.closed_loop.closed_loop` from the stacked subsystem, the rest
    of the network and the block-diagonal controller (:func:`~retrofit_control.model.multi.stacked_controller`).

    Parameters
    ----------
    net : MultiNetwork
    controllers : mapping, optional
        ``{operator: controller}`` (index or name; RetrofitController, SimpleController or LTI).

    Returns
    -------
    LTI
    """
    Ks = _realizations(net, controllers)
    K = stacked_controller(net, Ks) if Ks else None
    return closed_loop(net.stacked(), net.rest, K)


@dataclass(frozen=True, eq=False)
class Combination:
    """Stability and every T_{z_i d_j} of the network with one set of controllers (:func:`evaluate_combination`).

    Attributes
    ----------
    members : tuple of int
        Operators whose controller is in place.
    stable : bool
        The verdict of :func:`loop_verdict` on the loop.
    max_real : float
        Largest real part of the closed-loop eigenvalues that z can see.
    hinf : float
        ‖T_zd‖∞ of the whole d → z (inf when unstable).
    norms : numpy.ndarray
        ``norms[i, j] = ‖T_{z_i d_j}‖∞`` (inf when unstable).
    row_norms : numpy.ndarray
        ``row_norms[i] = ‖T_{z_i d}‖∞``: operator i's output against every disturbance d = (d_1, …, d_N).
    loop : LTI
        The loop of :func:`combination_loop`.
    worst_eigenvalue : complex
        A closed-loop eigenvalue with real part ``max_real`` (nan when there is none).
    verdict : StabilityVerdict or None
        The three-valued verdict of :func:`loop_verdict` (status, reason, certified).
    """

    members: tuple[int, ...]
    stable: bool
    max_real: float
    hinf: float
    norms: np.ndarray
    row_norms: np.ndarray
    loop: LTI
    worst_eigenvalue: complex = complex("nan")
    verdict: StabilityVerdict | None = None

    @property
    def status(self) -> str:
        """``"stable"``, ``"unstable"`` or ``"undecided"``."""
        return self.verdict.status if self.verdict is not None else ("stable" if self.stable else "unstable")


@blas_pinned
def evaluate_combination(
    net: MultiNetwork, controllers: Mapping | None = None, *, blocks: bool = True, norm: bool = True
) -> Combination:
    """Stability, ‖T_zd‖∞ and ‖T_{z_i d_j}‖∞ for all i, j of the network with some controllers.

    One modal form of the loop serves the verdict and every norm (AB13DD where it cannot certify).

    Parameters
    ----------
    net : MultiNetwork
    controllers : mapping, optional
        ``{operator: controller}``.
    blocks : bool
        Also compute the N × N block norms and the row norms (else they are all nan).
    norm : bool
        Compute ‖T_zd‖∞ (else nan; ``blocks`` needs it): ``False`` gives the stability verdict alone.

    Returns
    -------
    Combination
    """
    loop = combination_loop(net, controllers)
    zs = net.slices("z")
    nz = zs[-1].stop
    pre = combination_loop(net, None) if controllers else None
    v = loop_verdict(loop.A, loop.C[:nz], None if pre is None else (pre.A, pre.C[:nz]))
    N = net.n_operators
    norms = np.full((N, N), np.inf if blocks else np.nan)
    rows = np.full(N, np.inf if blocks else np.nan)
    hinf = np.inf if norm or blocks else np.nan
    if v.stable and (norm or blocks):
        hinf = modal_or_ab13dd_norm(v.modal_form, loop.select(outputs=list(range(nz))))
        if blocks:
            for i in range(N):
                rows[i] = modal_or_ab13dd_norm(v.modal_form, loop.select(outputs=list(range(zs[i].start, zs[i].stop))))
                for j in range(N):
                    norms[i, j] = modal_or_ab13dd_norm(v.modal_form, block(loop, net, i, j))
    members = tuple(sorted(_realizations(net, controllers)))
    return Combination(members=members, stable=v.stable, max_real=v.max_real, hinf=float(hinf), norms=norms,
                       row_norms=rows, loop=loop, worst_eigenvalue=v.worst_eigenvalue, verdict=v.verdict)


def subsets(operators: Sequence[int]) -> list[tuple[int, ...]]:
    """Every subset of ``operators`` (the empty one first), in increasing size.

    Parameters
    ----------
    operators : sequence of int
        Operator indices (sorted before the subsets are formed).

    Returns
    -------
    list of tuple of int
        Sorted tuples, from the empty one to ``operators`` itself.
    """
    ops = sorted(operators)
    return [c for r in range(len(ops) + 1) for c in itertools.combinations(ops, r)]


def evaluate_subsets(
    net: MultiNetwork, controllers: Mapping, *, blocks: bool | Sequence[tuple[int, ...]] = True, norm: bool = True
) -> list[Combination]:
    """:func:`evaluate_combination` for every subset of ``controllers`` (the empty set first: no control).

    Parameters
    ----------
    net : MultiNetwork
    controllers : mapping
        ``{operator: controller}``, one per operator that has one.
    blocks : bool or sequence of tuples
        Compute the block norms for every subset (``True``), none (``False``) or only the listed subsets
        (sorted tuples of operator indices, e.g. the empty set, the singletons and the full set).
    norm : bool
        Compute ‖T_zd‖∞ of each subset (``False`` with ``blocks=False``: the stability verdicts alone).

    Returns
    -------
    list of Combination
    """
    Ks = {net.index(k): c for k, c in controllers.items()}
    wanted = None if isinstance(blocks, bool) else {tuple(sorted(b)) for b in blocks}
    return [evaluate_combination(net, {k: Ks[k] for k in s}, blocks=blocks if wanted is None else s in wanted, norm=norm)
            for s in subsets(list(Ks))]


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


def port_map(subsystem: Subsystem, controller) -> LTI:
    """G_k closed with its controller, environment removed, d = 0: v → (w, z, y, u), state (x, x_K).

    For an output-rectifying retrofit controller the u rows are zero (u never responds to v) and the w
    rows equal G_wv (eq. intinv); for a simple controller neither holds.

    Parameters
    ----------
    subsystem : Subsystem
        G_k.
    controller : RetrofitController, SimpleController or LTI
        u = K(y, w, v).

    Returns
    -------
    LTI
    """
    G = subsystem
    d = G.dims
    K = controller_lti(controller)
    G.check_controller(K)
    My = np.vstack([G.C, G.Gamma, np.zeros((d.v, G.n))])
    Kv_D = K.D[:, d.y + d.w :]
    Kv_B = K.B[:, d.y + d.w :]
    A = np.block([[G.A + G.B @ K.D @ My, G.B @ K.C], [K.B @ My, K.A]])
    B = np.vstack([G.L + G.B @ Kv_D, Kv_B])
    nk = K.n_states
    C = np.vstack([
        np.hstack([G.Gamma, np.zeros((d.w, nk))]),
        np.hstack([G.S, np.zeros((d.z, nk))]),
        np.hstack([G.C, np.zeros((d.y, nk))]),
        np.hstack([K.D @ My, K.C]),
    ])
    D = np.vstack([np.zeros((d.w + d.z + d.y, d.v)), Kv_D])
    return LTI(A, B, C, D)


def frequency_response(system: LTI, omega: np.ndarray) -> np.ndarray:
    """``system(jω)`` on ``omega`` by one dense solve per frequency, shape ``(len(omega), p, m)``.

    Slower than :meth:`~retrofit_control.linalg.lti.LTI.freqresp` (Hessenberg form, SLICOT TB05AD) but more
    accurate on the ill-conditioned loops of high-gain controllers (seen: 4e-9 against 4e-11 relative on an
    α = 0.01 loop), which is what the 1e-9 identities of claims B and C need.

    Parameters
    ----------
    system : LTI
        The system to evaluate.
    omega : numpy.ndarray
        Frequencies (rad/s); a scalar is one frequency.

    Returns
    -------
    numpy.ndarray
        Complex responses, one ``(p, m)`` matrix per frequency.
    """
    return np.stack([system.evaluate(1j * float(w)) for w in np.atleast_1d(omega)])


def relative_response_change(a: LTI, b: LTI, omega: np.ndarray) -> float:
    """max_ω σ̄(a(jω) − b(jω)) / max(1, max_ω σ̄(b(jω))) on the grid ``omega`` (:func:`frequency_response`).

    Parameters
    ----------
    a, b : LTI
        Same input and output sizes.
    omega : numpy.ndarray
        Frequencies (rad/s).

    Returns
    -------
    float
    """
    Ra, Rb = frequency_response(a, omega), frequency_response(b, omega)
    scale = max(1.0, max(float(np.linalg.norm(R, 2)) for R in Rb))
    return max(float(np.linalg.norm(x - y, 2)) for x, y in zip(Ra, Rb)) / scale


def environment_change(
    net: MultiNetwork, operator: int | str, controllers: Mapping, omega: np.ndarray
) -> float:
    """Claim B, measured: how much Ḡ_i changes when the other operators install ``controllers``.

    :func:`relative_response_change` of Ḡ_i with the controllers against Ḡ_i of the network without any
    (operator i's own controller, if listed, is ignored).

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

    Returns
    -------
    float
        0 up to rounding for retrofit controllers (claim B); typically O(1) for simple ones.
    """
    i = net.index(operator)
    others = {k: c for k, c in controllers.items() if net.index(k) != i}
    return relative_response_change(net.environment_of(i, others).as_lti(), net.environment_of(i).as_lti(), omega)


def block(loop: LTI, net: MultiNetwork, i: int, j: int) -> LTI:
    """T_{z_i d_j} of a :func:`combination_loop` result.

    Parameters
    ----------
    loop : LTI
        A loop of :func:`combination_loop` on ``net`` (inputs d, outputs (z, u)).
    net : MultiNetwork
        The network the loop was built from (it gives the slices of z_i and d_j).
    i : int
        Operator whose performance output z_i is selected (0-based).
    j : int
        Operator whose disturbance d_j is selected (0-based).

    Returns
    -------
    LTI
        d_j → z_i, with the loop's state.
    """
    zs, ds = net.slices("z"), net.slices("d")
    return loop.select(outputs=list(range(zs[i].start, zs[i].stop)), inputs=list(range(ds[j].start, ds[j].stop)))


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
        :func:`relative_response_change` of T_{z_j d_i} against its Δ-free part on the given frequencies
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
    total_sys = block(combination_loop(net, {i: controller}), net, j, i)
    total = modal_or_ab13dd_norm(modal_form(total_sys.A), total_sys)
    hat = modal_or_ab13dd_norm(modal_form(hat_sys.A), hat_sys)
    check = np.nan
    if split:
        drive = LTI(up.A, up.B, up.C[rows_wv], up.D[rows_wv])  # (ŵ, v̂)
        leak = LTI(env.A, np.hstack([env.B, np.zeros((env.n_states, d.v))]), env.C, np.hstack([env.D, -np.eye(d.v)]))
        pre = network_lti(net, inputs=(("v", i),), outputs=(("z", j),))  # P_{z_j v_i}
        check_sys = series(series(drive, leak), pre)
        check = modal_or_ab13dd_norm(modal_form(check_sys.A), check_sys)
    slack = 1e-6 * max(1.0, hat + (check if np.isfinite(check) else 0.0))
    ok = bool(np.isfinite(total) and np.isfinite(check) and abs(check - hat) - slack <= total <= hat + check + slack)
    om = np.geomspace(1e-2, 30.0, 41) if omega is None else omega
    return CrossTerm(total=float(total), hat=float(hat), check=float(check), bounds_hold=ok,
                     hat_difference=relative_response_change(total_sys, hat_sys, om))


# ------------------------------------------------------------------------------ experiments
@blas_pinned
def operator_experiment(
    net: MultiNetwork,
    operator: int | str,
    controllers: Mapping | None,
    duration: float,
    dt: float = 0.1,
    *,
    seed: int = 0,
    snr_db: float | None = None,
    ambient: float = 0.0,
    warmup: float = 20.0,
) -> ExperimentData:
    """An identification experiment of operator i in the network with the other operators' controllers.

    Operator i (no controller of its own: it identifies before designing) excites its u_i and d_i with
    white noise of unit variance exactly as
    :func:`~retrofit_control.envmodels.identification.generate_data` does on the pair (G_i, Ḡ_i) (same
    seed, same samples); with ``ambient > 0`` the other operators' disturbances d_k are white noise of
    that standard deviation too (drawn from the seed + 1 stream), unmeasured.  w_i and v_i are recorded
    every ``dt`` with measurement noise at ``snr_db``.

    Parameters
    ----------
    net : MultiNetwork
    operator : int or str
        i.
    controllers : mapping or None
        The other operators' controllers (i's own entry must be absent).
    duration, dt : float
        Record length and sample time (s).
    seed : int
    snr_db : float, optional
    ambient : float
        Standard deviation of the other operators' disturbances.
    warmup : float
        Seconds simulated before recording.

    Returns
    -------
    ExperimentData

    Raises
    ------
    DataError
        Non-positive duration or dt, negative ambient level.
    """
    i = net.index(operator)
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and dt > 0):
        raise DataError(f"duration and dt must be positive finite numbers, got {duration!r} and {dt!r}")
    if not (np.isfinite(ambient) and ambient >= 0):
        raise DataError(f"ambient must be a non-negative finite standard deviation, got {ambient!r}")
    others = [k for k in range(net.n_operators) if k != i]
    inputs = [("u", i), ("d", i)] + [("d", k) for k in others]
    sys = network_lti(net, controllers, inputs=inputs, outputs=(("w", i), ("v", i)))
    G = net.subsystems[i]
    own = G.dims.u + G.dims.d
    n, m = sys.n_states, sys.n_inputs
    Mx = sla.expm(np.block([[sys.A, sys.B], [np.zeros((m, n + m))]]) * dt)
    Ad, Bd = Mx[:n, :n], Mx[:n, n:]
    N, Nw = int(round(duration / dt)), int(round(warmup / dt))
    rng = np.random.default_rng(seed)
    exc = np.zeros((N + Nw, m))
    exc[:, :own] = rng.standard_normal((N + Nw, own))
    if ambient > 0 and m > own:
        exc[:, own:] = ambient * np.random.default_rng(seed + 1).standard_normal((N + Nw, m - own))
    X = np.empty((N + Nw, n))
    x = np.zeros(n)
    for k in range(N + Nw):
        X[k] = x
        x = Ad @ x + Bd @ exc[k]
    Y = X[Nw:] @ sys.C.T + exc[Nw:] @ sys.D.T
    w0, v0 = Y[:, : G.dims.w], Y[:, G.dims.w :]
    w, v = w0.copy(), v0.copy()
    if snr_db is not None:
        from scipy.signal import detrend

        for arr in (w, v):
            rms = np.sqrt(np.mean(detrend(arr, axis=0) ** 2, axis=0))
            arr += rng.standard_normal(arr.shape) * rms * 10 ** (-snr_db / 20)
    info = {"seed": seed, "snr_db": snr_db, "signal": "white", "excite": ["u", "d"], "duration": duration,
            "warmup": warmup, "amplitude": 1.0, "ambient": ambient, "operator": net.names[i],
            "others_controlled": [net.names[net.index(k)] for k in (controllers or {})]}
    return ExperimentData(w=w, v=v, dt=float(dt), t=np.arange(N) * dt, excitation=exc[Nw:, :own], w_clean=w0,
                          v_clean=v0, info=info)


__all__ = [
    "Combination",
    "CrossTerm",
    "CombinationVerdict",
    "block",
    "combination_loop",
    "cross_term",
    "environment_change",
    "evaluate_combination",
    "evaluate_subsets",
    "frequency_response",
    "loop_verdict",
    "operator_experiment",
    "operator_performance",
    "port_map",
    "relative_response_change",
    "subsets",
]
