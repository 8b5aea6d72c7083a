"""Closed loops of a network with several operators' controllers: the one stability verdict, the loop of any
set of controllers, every T_{z_i d_j} of it, and G_k with its controller alone.

The argument these loops measure is in :mod:`retrofit_control.analysis.multi`.  Every stability verdict
goes through :func:`loop_verdict` (one place); its modal form is looked up in the run's cache
(:func:`~retrofit_control.linalg.modal_cache.run_modal_form`), so a loop judged once is not decomposed
again by the norms, the cross terms or the frequency responses of the same run.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.responses import frequency_response
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import ModalForm
from retrofit_control.linalg.modal_cache import run_modal_form
from retrofit_control.linalg.norms import modal_or_ab13dd_norm
from retrofit_control.linalg.null_modes import extended_null_modes, find_null_modes
from retrofit_control.linalg.verdicts import StabilityVerdict, judge, network_verdict
from retrofit_control.model.multi import MultiNetwork, stacked_controller
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.retrofit import controller_lti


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
    mf = run_modal_form(A)
    if network is None:
        v = judge(A, mf, null_mode=find_null_modes(A, Cz, mf))
    else:
        # the network without control is the loop of the empty set: its modal form is the run's (decomposed once)
        _, modes = network_verdict(*network, mf=run_modal_form(network[0]))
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
    response : numpy.ndarray or None
        ``loop(jω)`` on the frequencies asked of :func:`evaluate_combination` (``omega``), shape
        ``(len(omega), p, m)``, by dense solves (:func:`~retrofit_control.analysis.responses.frequency_response`);
        ``None`` when not asked.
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
    response: np.ndarray | None = None

    @property
    def status(self) -> str:
        """``"stable"``, ``"unstable"`` or ``"undecided"``."""
        return self.verdict.status if self.verdict is not None else ("stable" if self.stable else "unstable")


@blas_pinned
def evaluate_combination(
    net: MultiNetwork,
    controllers: Mapping | None = None,
    *,
    blocks: bool = True,
    norm: bool = True,
    omega: np.ndarray | None = None,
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
    omega : numpy.ndarray, optional
        Frequencies (rad/s) of ``Combination.response`` (the whole loop d → (z, u)).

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
    response = None if omega is None else frequency_response(loop, omega)
    return Combination(members=members, stable=v.stable, max_real=v.max_real, hinf=float(hinf), norms=norms,
                       row_norms=rows, loop=loop, worst_eigenvalue=v.worst_eigenvalue, verdict=v.verdict,
                       response=response)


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
    net: MultiNetwork,
    controllers: Mapping,
    *,
    blocks: bool | Sequence[tuple[int, ...]] = True,
    norm: bool = True,
    omega: np.ndarray | None = None,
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
    omega : numpy.ndarray, optional
        Frequencies of every subset's ``response`` (:func:`evaluate_combination`).

    Returns
    -------
    list of Combination
    """
    Ks = {net.index(k): c for k, c in controllers.items()}
    wanted = None if isinstance(blocks, bool) else {tuple(sorted(b)) for b in blocks}
    return [evaluate_combination(net, {k: Ks[k] for k in s}, blocks=blocks if wanted is None else s in wanted, norm=norm,
                                 omega=omega)
            for s in subsets(list(Ks))]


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


__all__ = [
    "Combination",
    "CombinationVerdict",
    "block",
    "combination_loop",
    "evaluate_combination",
    "evaluate_subsets",
    "loop_verdict",
    "port_map",
    "subsets",
]


