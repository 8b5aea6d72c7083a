"""PO-MOESP's B, D step (envmodels.identification.moesp): an overflowing regression is a package error."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from retrofit_control.envmodels.identification.moesp import _estimate_bd
from retrofit_control.errors import IdentificationError


@pytest.mark.parametrize("rho", [1.5, 3.0])
def test_non_finite_regressors_raise_an_identification_error(rho):
    rng = np.random.default_rng(0)
    w, v = rng.standard_normal((3000, 1)), rng.standard_normal((3000, 1))
    with warnings.catch_warnings(), pytest.raises(IdentificationError, match="spectral radius"):
        warnings.simplefilter("ignore", RuntimeWarning)
        _estimate_bd(np.array([[rho]]), np.array([[1.0]]), [(w, v)])


def test_a_stable_step_estimates_b_and_d():
    rng = np.random.default_rng(1)
    A, B, C, D = np.array([[0.8]]), np.array([[0.5]]), np.array([[1.0]]), np.array([[0.2]])
    w = rng.standard_normal((400, 1))
    x, v = np.zeros(1), np.empty((400, 1))
    for k in range(400):  # independent simulation of x[k+1] = A x + B w, v = C x + D w
        v[k] = C @ x + D @ w[k]
        x = A @ x + B @ w[k]
    Bh, Dh = _estimate_bd(A, C, [(w, v)])
    assert np.allclose(Bh, B, atol=1e-8) and np.allclose(Dh, D, atol=1e-8)
