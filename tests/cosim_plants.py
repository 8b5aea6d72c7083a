"""Shared by the co-simulation tests (tests/model/power/test_andes_cosim*.py): the exact sampling of the stand-in
plant x' = A x + b p + e d over one sample with p and d held."""

import numpy as np
import scipy.linalg as sla


def exact_zoh(A, b, e, h):
    """``(Φ, γ_p, γ_d)`` of x[k+1] = Φ x[k] + γ_p p[k] + γ_d d[k] (the matrix exponential of the augmented system)."""
    n = A.shape[0]
    big = np.zeros((n + 2, n + 2))
    big[:n, :n], big[:n, n], big[:n, n + 1] = A, b, e
    F = sla.expm(big * h)
    return F[:n, :n], F[:n, n], F[:n, n + 1]
