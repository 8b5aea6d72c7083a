"""Closed loops of the network with a controller u = +K(y, w, v) (eq. contime) and their stability verdicts.

All closed loops are built here from the matrices of G, Ḡ and the controller, state (x, x_e, x_K).
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.modal import (
    ModalForm,
)
from retrofit_control.linalg.verdicts import (
    StabilityVerdict,
    extended_null_modes,
    find_null_modes,
    judge,
)
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.interconnect import loop_matrices, preexisting_verdict
from retrofit_control.model.systems import Environment, Subsystem


def closed_loop(subsystem: Subsystem, environment: Environment, controller=None) -> LTI:
    """The network with a controller u = +K(y, w, v): d → (z, u), state (x, x_e, x_K).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        Any controller with inputs ordered (y, w, v), acting as u = +K(y, w, v) (positive feedback);
        ``None`` for the network without control (the u outputs are then zero rows, for a uniform shape).

    Returns
    -------
    LTI
        Inputs named by G's d signals, outputs by its z and u signals; ``.to_statespace()`` gives the
        labelled :class:`control.StateSpace`.

    Raises
    ------
    SystemTypeError
        An argument of the wrong type.
    ShapeError
        A controller that does not map (y, w, v) to u.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    d = G.dims
    A0 = loop_matrices(G, E)
    ne = E.n_states
    n0 = G.n + ne
    K = as_controller(controller, subsystem=G)
    # measurement (y, w, v) as a function of (x, x_e)
    Mx = np.vstack([G.C, G.Gamma, E.D @ G.Gamma])
    Me = np.vstack([np.zeros((d.y + d.w, ne)), E.C])
    M = np.hstack([Mx, Me])
    Bu = np.vstack([G.B, np.zeros((ne, d.u))])
    Bd = np.vstack([G.W, np.zeros((ne, d.d))])
    Cz = np.hstack([G.S, np.zeros((d.z, ne))])
    if K is None:
        A, B = A0, Bd
        C = np.vstack([Cz, np.zeros((d.u, n0))])
    else:
        G.check_controller(K)
        nk = K.n_states
        A = np.block([[A0 + Bu @ K.D @ M, Bu @ K.C], [K.B @ M, K.A]])
        B = np.vstack([Bd, np.zeros((nk, d.d))])
        C = np.vstack([np.hstack([Cz, np.zeros((d.z, nk))]), np.hstack([K.D @ M, K.C])])
    return LTI(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=G.labels["d"], outputs=G.names("z", "u"))


def t_zd(loop: LTI, subsystem: Subsystem) -> LTI:
    """The d → z part of a :func:`closed_loop` result.

    Parameters
    ----------
    loop : LTI
        From :func:`closed_loop`.
    subsystem : Subsystem
        Its G (for dim z).

    Returns
    -------
    LTI
        T_zd.
    """
    return loop.select(outputs=list(range(subsystem.dims.z)))


def interconnection_map(subsystem: Subsystem, controller) -> LTI:
    """G′_wv : v → w of G with the controller, environment removed (eq. intinv).

    For a retrofit controller it equals G_wv (Prop. 2.1, eq. gengqg).  State (x, x_K).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    controller : RetrofitController, SimpleController, LTI or control.StateSpace
        u = +K(y, w, v).

    Returns
    -------
    LTI
        v → w, named by G's signals.
    """
    G = as_subsystem(subsystem)
    d = G.dims
    K = as_controller(controller, allow_none=False, subsystem=G)
    G.check_controller(K)
    My = np.vstack([G.C, G.Gamma, np.zeros((d.v, G.n))])
    Kv = K.D[:, d.y + d.w :]
    Bkv = K.B[:, d.y + d.w :]
    A = np.block([[G.A + G.B @ K.D @ My, G.B @ K.C], [K.B @ My, K.A]])
    B = np.vstack([G.L + G.B @ Kv, Bkv])
    C = np.hstack([G.Gamma, np.zeros((d.w, K.n_states))])
    return LTI(A, B, C, np.zeros((d.w, d.v)), inputs=G.labels["v"], outputs=G.labels["w"])


def loop_verdict(
    subsystem: Subsystem, environment: Environment, controller, loop: LTI | None = None, mf: ModalForm | None = None,
    *, null_modes: tuple | None = None,
) -> StabilityVerdict:
    """Three-valued internal stability of the whole loop of G, Ḡ and any controller (``None``: no control).

    Every mode counts, except the pre-existing network's proven null mode when it is still a null mode of
    the loop: the null vector (θ = 1, θ̇ = 0, x_e) of the pre-existing network, extended to the
    controller's states (:func:`~retrofit_control.linalg.verdicts.extended_null_modes`), must again pass
    :func:`~retrofit_control.linalg.verdicts.verify_null_mode` on the loop's state matrix and z.  Any other
    mode with ``Re λ ≥ 0`` (an unstable controller state that nothing drives or reads included) makes the
    loop unstable; a mode that double precision and ball arithmetic cannot place makes it undecided.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    controller : RetrofitController, SimpleController, LTI, control.StateSpace or None
        u = +K(y, w, v).
    loop : LTI, optional
        :func:`closed_loop` of the same arguments, when already built.
    mf : ModalForm, optional
        A modal form of ``loop.A``.
    null_modes : tuple of NullMode, optional
        The pre-existing network's proven null modes, when the caller has them (e.g. the structural null mode
        verified by :func:`~retrofit_control.linalg.null_modes.verify_null_mode`): the pre-existing network is
        then not judged (its verdict is not needed for a loop with a controller).

    Returns
    -------
    StabilityVerdict
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    if loop is None:
        loop = closed_loop(G, E, controller)
    if null_modes is not None and controller is not None:
        return judge(loop.A, mf, null_mode=extended_null_modes(loop.A, loop.C[: G.dims.z], null_modes))
    pre, modes = preexisting_verdict(G, E)
    if controller is None and loop.A.shape[0] == G.n + E.n_states:
        return pre
    return judge(loop.A, mf, null_mode=extended_null_modes(loop.A, loop.C[: G.dims.z], modes))


def loop_stability(A: np.ndarray, Cz: np.ndarray, mf: ModalForm | None = None) -> tuple[bool, float]:
    """Internal stability of a closed loop given by its matrices: ``(stable, largest real part)``.

    The three-valued verdict (:func:`retrofit_control.linalg.verdicts.judge`) with the structural null mode
    set aside where proven (:func:`retrofit_control.linalg.verdicts.find_null_modes`); "stable" only when
    proven, so an undecided loop counts as not stable here.  Prefer :func:`loop_verdict`.

    Parameters
    ----------
    A : numpy.ndarray
        The closed loop's state matrix.
    Cz : numpy.ndarray
        Its performance output matrix (z).
    mf : ModalForm, optional
        A modal form of ``A``.

    Returns
    -------
    tuple of (bool, float)
        ``(stable, largest real part of the eigenvalues judged)``.
    """
    v = judge(A, mf, null_mode=find_null_modes(A, Cz, mf))
    return v.stable, v.max_real
