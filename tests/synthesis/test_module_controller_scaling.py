"""Stabilizability of G⁺ does not depend on the state scaling (synthesis/module_controller.py, check_stabilizable).

The PBH rank decision is relative to ‖A⁺‖: with states scaled by factors spread over ~3e5 (below the spread at
which :func:`retrofit_control.linalg.scaling.balanced` acts by default), a detectable unstable mode was called
undetectable.  The counterexample below was found by a random run of the scaling-invariance property.
"""

import numpy as np
import pytest

import retrofit_control as rc
from retrofit_control.errors import UnstabilizableError
from retrofit_control.synthesis.module_controller import check_stabilizable, design_model

A = np.array([[-1.23869531, -0.13210486, 0.64042265],
              [0.10490012, -1.9000949, 0.36159505],
              [1.30400005, 0.94708096, -2.06816076]])
B = np.array([[-1.26542147], [-0.62327446], [0.04132598]])
L = np.array([[-2.32503077], [-0.21879166], [-1.24591095]])
W = np.array([[-0.73226735], [-0.54425898], [-0.31630016]])
GAMMA = np.array([[0.41163054, 1.04251337, -0.12853466]])
S = np.array([[1.36646347, -0.66519467, 0.35151007]])
MODEL = rc.Environment.static(np.array([[-0.92172538]]))
T_FOUND = np.array([3.17795846e-04, 7.91045797e01, 9.44902925e01])


def _subsystem(t: np.ndarray) -> rc.Subsystem:
    r, c = 1.0 / t[:, None], t[None, :]
    return rc.Subsystem(A * (c * r), B * r, L * r, W * r, GAMMA * c, S * c, np.zeros((0, 3)))


def _pbh_detectable(Ap: np.ndarray, Cm: np.ndarray) -> bool:
    """Independent PBH test on the unscaled matrices: every eigenvalue with Re λ ≥ 0 is seen by Cm."""
    n = Ap.shape[0]
    lam, V = np.linalg.eig(Ap)
    return all(np.linalg.norm(Cm @ V[:, k]) > 1e-6 for k in range(n) if lam[k].real >= 0)


def test_the_counterexample_is_detectable_and_unstable():
    P = design_model(_subsystem(np.ones(3)), MODEL)
    assert np.max(np.linalg.eigvals(P.A).real) > 0.4  # an unstable mode that must be seen
    assert _pbh_detectable(P.A, np.vstack([P.C, P.Gamma]))


@pytest.mark.parametrize("seed", range(20))
def test_stabilizable_under_any_state_scaling(seed):
    rng = np.random.default_rng(seed)
    t = T_FOUND if seed == 0 else 10.0 ** rng.uniform(-6, 6, 3)
    check_stabilizable(design_model(_subsystem(np.ones(3)), MODEL))  # the original passes
    check_stabilizable(design_model(_subsystem(t), MODEL))  # and so does every rescaling


def test_an_undetectable_mode_is_still_refused_after_balancing():
    """Balancing does not hide a real defect: an unstable mode of A⁺ that Γ cannot see is refused at any scaling."""
    rng = np.random.default_rng(7)
    V = rng.standard_normal((3, 3))
    A0 = V @ np.diag([0.5, -1.0, -2.0]) @ np.linalg.inv(V)
    v = V[:, 0]
    g = GAMMA - (GAMMA @ v) * v[None, :] / (v @ v)  # Γ v = 0, so A⁺ v = (A + L D Γ) v = 0.5 v is hidden
    assert abs((g @ v).item()) < 1e-12
    for t in (np.ones(3), T_FOUND, 10.0 ** rng.uniform(-6, 6, 3)):
        r, c = 1.0 / t[:, None], t[None, :]
        Gs = rc.Subsystem(A0 * (c * r), B * r, L * r, W * r, g * c, S * c, np.zeros((0, 3)))
        with pytest.raises(UnstabilizableError, match="cannot see"):
            check_stabilizable(design_model(Gs, MODEL))
