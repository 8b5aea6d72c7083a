"""The design model G⁺: the subsystem closed with the approximate environment model (eq. defGpls).

G⁺ is again a :class:`~retrofit_control.systems.Subsystem`: its interconnection input is the new
signal v − Ḡ_apx w, so that the modeling error Δ = Ḡ − Ḡ_apx (eq. modeler) is its environment.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.lti import block_diag
from retrofit_control.model.systems import Environment, Subsystem


def plus_subsystem(subsystem: Subsystem, model: Environment) -> Subsystem:
    """G⁺ of eq. (defGpls) as a state-space subsystem, state (x, x_apx).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    model : Environment
        The approximate environment model Ḡ_apx (may be unstable, may be static or zero).

    Returns
    -------
    Subsystem
        ẋ = (A + L D_a Γ) x + L C_a x_a + B u + L v⁺ + W d,  ẋ_a = B_a Γ x + A_a x_a,
        with the outputs w, z, y of G read from x (eq. upsys for a dynamic Ḡ_apx).
    """
    subsystem.check_environment(model)
    G, M = subsystem, model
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
    )


def modeling_error(environment: Environment, model: Environment) -> Environment:
    """Δ = Ḡ − Ḡ_apx (eq. modeler) as a parallel realization, state (x_e, x_apx)."""
    E, M = environment, model
    A = block_diag(E.A, M.A)
    return Environment(A, np.vstack([E.B, M.B]), np.hstack([E.C, -M.C]), E.D - M.D, name="modeling error Δ")
