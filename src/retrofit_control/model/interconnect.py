"""Interconnections of the subsystem with an environment, in one place.

* the pre-existing system G_pre (eq. presys / timepre) and the admissibility of Ḡ (Definition 2.1; in state
  space, Definition 3.1);
* the design model G⁺: the subsystem closed with the approximate environment model (eq. defGpls).  G⁺ is
  again a :class:`~retrofit_control.model.systems.Subsystem`: its interconnection input is the new signal
  v − Ḡ_apx w, so that the modeling error Δ = Ḡ − Ḡ_apx (eq. modeler) is its environment.

Closed loops with a controller are in :mod:`retrofit_control.analysis.closed_loop`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import InadmissibleEnvironmentError
from retrofit_control.linalg.lti import LTI, block_diag
from retrofit_control.linalg.verdicts import StabilityVerdict, network_verdict
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.systems import Environment, Subsystem


def loop_matrices(subsystem: Subsystem, environment: Environment) -> np.ndarray:
    """State matrix of G closed with Ḡ, state (x, x_e) (eq. timepre with a dynamic Ḡ).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    numpy.ndarray
        The (n + n_e) × (n + n_e) state matrix.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    G.check_environment(E)
    top = np.hstack([G.A + G.L @ E.D @ G.Gamma, G.L @ E.C])
    bot = np.hstack([E.B @ G.Gamma, E.A])
    return np.vstack([top, bot])


def preexisting_system(subsystem: Subsystem, environment: Environment) -> LTI:
    """The pre-existing system G_pre : (d, u) → (z, y) (eq. presys / timepre), state (x, x_e).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    LTI
        Named by G's d, u, z and y signals (``.to_statespace()`` gives a :class:`control.StateSpace`).
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    A = loop_matrices(G, E)
    ne = E.n_states
    B = np.vstack([np.hstack([G.W, G.B]), np.zeros((ne, G.W.shape[1] + G.B.shape[1]))])
    C = np.hstack([np.vstack([G.S, G.C]), np.zeros((G.S.shape[0] + G.C.shape[0], ne))])
    return LTI(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=G.names("d", "u"), outputs=G.names("z", "y"))


@dataclass(frozen=True)
class Admissibility:
    """Result of :func:`check_admissible` (Definition 2.1; in state space, Definition 3.1).

    Attributes
    ----------
    admissible : bool
        The pre-existing system is proven stable, its proven null mode (the common angle) set aside.
    marginal : numpy.ndarray
        The eigenvalue of that null mode (double precision), when set aside.
    max_real : float
        Largest real part of the other eigenvalues.
    message : str
        Human-readable verdict.
    verdict : StabilityVerdict or None
        The three-valued verdict (:func:`retrofit_control.linalg.verdicts.network_verdict`).
    """

    admissible: bool
    marginal: np.ndarray
    max_real: float
    message: str
    verdict: StabilityVerdict | None = None


def preexisting_verdict(subsystem: Subsystem, environment: Environment) -> tuple[StabilityVerdict, tuple]:
    """Three-valued stability of the pre-existing network G ∘ Ḡ (eq. timepre), its proven null mode set aside.

    Memoized per environment (:func:`retrofit_control.linalg.verdicts.network_verdict`).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.

    Returns
    -------
    (StabilityVerdict, tuple of NullMode)
        The verdict and the proven null modes (the common angle θ = 1 of a momentum-conserving network).
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    A0 = loop_matrices(G, E)
    Cz = np.hstack([G.S, np.zeros((G.dims.z, E.n_states))])
    return network_verdict(A0, Cz)


def check_admissible(subsystem: Subsystem, environment: Environment, *, raise_error: bool = True) -> Admissibility:
    """Is Ḡ an admissible environment of G (Definition 2.1: the pre-existing network stable)?

    Definition 2.1 of the paper calls Ḡ admissible when the pre-existing system G_pre is internally stable;
    its state-space form, Definition 3.1, asks that A + L Ḡ Γ be stable, the matrix checked here (G closed
    with a realization of Ḡ, eq. timepre).  The pre-existing system must be proven stable
    (:func:`retrofit_control.linalg.verdicts.network_verdict`:
    verified eigenvalue radii, ball arithmetic where double precision cannot decide).  The only mode set
    aside is the proven structural null mode that z cannot see, the common angle of a momentum-conserving
    oscillator network; it is reported.  An undecided verdict is not admissible.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v.
    raise_error : bool
        Raise when not admissible (else return the verdict).

    Returns
    -------
    Admissibility

    Raises
    ------
    InadmissibleEnvironmentError
        When not admissible and ``raise_error`` is true.
    """
    subsystem = as_subsystem(subsystem)
    environment = as_environment(environment, subsystem=subsystem)
    subsystem, environment = subsystem.balanced(), environment.balanced()  # the verdict ignores state scaling
    verdict, _ = preexisting_verdict(subsystem, environment)
    ok, max_real, removed = verdict.stable, verdict.max_real, verdict.hidden
    if ok:
        msg = "the pre-existing system is stable"
        if removed.size:
            msg += f" (with {removed.size} marginal mode(s) {np.round(removed, 12).tolist()} unobservable from z)"
    elif verdict.status == "undecided":
        msg = (
            f"the stability of the pre-existing network with {environment.name} cannot be decided ({verdict.reason}); "
            "retrofit control needs a stable pre-existing network (Definition 2.1)"
        )
    else:
        eig = np.linalg.eigvals(loop_matrices(subsystem, environment))  # the message only
        bad = eig[eig.real >= min(0.0, max_real) - 1e-12]
        msg = (
            f"{environment.name} makes the pre-existing network unstable: eigenvalue(s) "
            f"{np.round(bad, 6).tolist()} of G closed with Ḡ have Re λ ≥ 0 (largest {max_real:.3g}); retrofit "
            "control needs a stable pre-existing network (Definition 2.1); check the environment's sign "
            "convention (v enters G through +L) and its data"
        )
    result = Admissibility(admissible=ok, marginal=removed, max_real=max_real, message=msg, verdict=verdict)
    if not ok and raise_error:
        raise InadmissibleEnvironmentError(msg)
    return result


def plus_subsystem(subsystem: Subsystem, model: Environment) -> Subsystem:
    """G⁺ of eq. (defGpls) as a state-space subsystem, state (x, x_apx).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G.
    model : Environment, LTI or control.StateSpace
        The approximate environment model Ḡ_apx (may be unstable, may be static or zero).

    Returns
    -------
    Subsystem
        ẋ = (A + L D_a Γ) x + L C_a x_a + B u + L v⁺ + W d,  ẋ_a = B_a Γ x + A_a x_a,
        with the outputs w, z, y of G read from x (eq. upsys for a dynamic Ḡ_apx), and G's signal names.
    """
    G = as_subsystem(subsystem)
    M = as_environment(model, argument="model")
    G.check_environment(M)
    na = M.n_states
    A = np.block([[G.A + G.L @ M.D @ G.Gamma, G.L @ M.C], [M.B @ G.Gamma, M.A]])

    def pad_rows(X: np.ndarray) -> np.ndarray:
        return np.vstack([X, np.zeros((na, X.shape[1]))])

    def pad_cols(X: np.ndarray) -> np.ndarray:
        return np.hstack([X, np.zeros((X.shape[0], na))])

    return Subsystem(
        A=A,
        B=pad_rows(G.B),
        L=pad_rows(G.L),
        W=pad_rows(G.W),
        Gamma=pad_cols(G.Gamma),
        S=pad_cols(G.S),
        C=pad_cols(G.C),
        name=f"{G.name}⁺",
        labels=G.labels,
    )


def modeling_error(environment: Environment, model: Environment) -> Environment:
    """Δ = Ḡ − Ḡ_apx (eq. modeler) as a parallel realization, state (x_e, x_apx).

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        Ḡ.
    model : Environment, LTI or control.StateSpace
        Ḡ_apx.

    Returns
    -------
    Environment
    """
    E = as_environment(environment)
    M = as_environment(model, argument="model")
    A = block_diag(E.A, M.A)
    return Environment(A, np.vstack([E.B, M.B]), np.hstack([E.C, -M.C]), E.D - M.D, name="modeling error Δ")
