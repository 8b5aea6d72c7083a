"""The three-valued Schur verdict (linalg.schur): stable, unstable, undecided; never decided by rounding."""

from __future__ import annotations

import numpy as np

from retrofit_control.linalg.null_modes import NullMode
from retrofit_control.linalg.schur import DATA_MARGIN, schur_judge


def test_schur_judge_three_valued():
    assert schur_judge(np.diag([-0.5, -1.5])).status == "stable"
    assert schur_judge(np.diag([-0.5, 0.1])).status == "unstable"
    assert schur_judge(np.diag([-0.5, -2.2])).status == "unstable"
    # on the unit circle within the data's rounding: neither proven stable nor unstable
    v = schur_judge(np.array([[-1e-17, 0.0], [0.0, -0.5]]))
    assert v.status == "undecided" and v.certified
    # a rotation on the circle (|μ| = 1 exactly within rounding)
    th = 0.3
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]]) - np.eye(2)
    assert schur_judge(R).status == "undecided"


def test_null_mode_set_aside_and_the_rest_judged():
    # Φ = I + N with N v = 0 for v = (1, 1, 0): μ = 1 set aside, the rest (μ = 0.5, 0.8) stable
    N = np.array([[-0.1, 0.1, 0.0], [0.1, -0.1, 0.3], [0.0, 0.0, -0.5]])
    mode = NullMode(vector=np.array([1.0, 1.0, 0.0]), index=0, eigenvalue=0j, residual=0.0)
    assert schur_judge(N).status == "undecided"
    v = schur_judge(N, null_mode=mode)
    assert v.status == "stable" and v.hidden.size == 1 and np.isclose(np.exp(v.max_real), 0.8)


def test_certified_path_decides_near_the_circle():
    # |μ| = 1 ∓ 1e-10 with an error bound of 1e-9 in every entry: the fast path's disks reach the circle, the
    # ball-arithmetic enclosures of the matrix as given decide
    v = schur_judge(np.diag([-1e-10, -0.5]), error=1e-9)
    assert v.status == "stable" and v.certified
    v = schur_judge(np.diag([1e-10, -0.5]), error=np.full((2, 2), 1e-9))
    assert v.status == "unstable" and v.certified
    assert DATA_MARGIN < 1e-10


def test_the_fast_path_margin_is_the_datas_rounding():
    """With no error in N the fast path decides down to DATA_MARGIN from the circle, and neither path inside it."""
    for d, want in ((-1e-10, "stable"), (1e-10, "unstable")):
        v = schur_judge(np.diag([d, -0.5]))
        assert v.status == want and not v.certified
    for d in (-DATA_MARGIN / 4, DATA_MARGIN / 4):
        v = schur_judge(np.diag([d, -0.5]))
        assert v.status == "undecided" and v.certified


def test_a_given_error_widens_the_disks():
    """An error bound in N (the exponential's) leaves a close call to the certified path."""
    N = np.diag([-1e-8, -0.5])
    assert not schur_judge(N).certified
    v = schur_judge(N, error=1e-7)
    assert v.certified and v.status == "stable"
