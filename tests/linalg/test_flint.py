"""The python-flint wrapper: enclosures contain the eigenvalues, the exact tests are exact."""

from fractions import Fraction

import flint
import numpy as np
import pytest

from retrofit_control.linalg.flint import imaginary_axis_roots, is_exactly_singular, real_part_enclosures, residual_bound


def _triangular(diag, off: float, seed: int) -> np.ndarray:
    """A permuted upper-triangular matrix: its eigenvalues are exactly ``diag`` (no rounding)."""
    rng = np.random.default_rng(seed)
    n = len(diag)
    T = np.triu(off * rng.standard_normal((n, n)), 1) + np.diag(diag)
    p = rng.permutation(n)
    return T[np.ix_(p, p)]


@pytest.mark.parametrize("exact_limit", [120, 0], ids=["charpoly", "acb_eig"])
@pytest.mark.parametrize("seed", range(3))
def test_enclosures_contain_the_exact_eigenvalues_of_a_permuted_triangular_matrix(seed, exact_limit):
    diag = np.array([1e-9, -1e-9, -1e-3, -1.0, -7.0, 2.5])
    A = _triangular(diag, 1e3, seed)
    enc = real_part_enclosures(A, exact_limit=exact_limit)
    assert enc is not None
    for lam in diag:
        assert np.any((enc.lower <= lam) & (lam <= enc.upper)), lam
    # every enclosure is decided: the ±1e-9 modes are separated from the axis
    assert np.sum(enc.lower > 0) == 2 and np.sum(enc.upper < 0) == 4


def test_enclosures_match_double_precision_eigenvalues_of_random_matrices():
    rng = np.random.default_rng(1)
    for n in (3, 8, 15):
        A = rng.standard_normal((n, n))
        enc = real_part_enclosures(A)
        re = np.sort(np.linalg.eigvals(A).real)
        mid = np.sort(0.5 * (enc.lower + enc.upper))
        assert np.allclose(re, mid, atol=1e-9 * np.linalg.norm(A))
        assert np.all(enc.upper - enc.lower < 1e-6)


def test_jordan_block_is_enclosed_as_a_cluster():
    A = np.array([[-1e-3, 1.0], [0.0, -1e-3]])
    enc = real_part_enclosures(A)
    assert enc.clustered and np.all(enc.upper < 0)


def test_exact_zero_is_recognised():
    A = np.array([[0.0, 1.0], [0.0, -1.0]])
    enc = real_part_enclosures(A)
    assert np.any(enc.exact_zero) or is_exactly_singular(A)
    assert is_exactly_singular(A)


def test_exact_singularity_is_exact():
    assert is_exactly_singular(np.array([[1.0, 2.0], [2.0, 4.0]]))
    assert not is_exactly_singular(np.array([[1.0, 2.0], [2.0, 4.0 + 2.0**-50]]))  # singular in no rounding sense
    assert not is_exactly_singular(np.array([[0.1, 0.2], [0.3, 0.7]]))


def test_residual_bound_bounds_the_exact_product():
    rng = np.random.default_rng(2)
    A = rng.standard_normal((5, 6)) * 1e3
    v = rng.standard_normal(6)
    res, mag = residual_bound(A, v)
    for i in range(5):
        exact = abs(sum(Fraction(float(A[i, j])) * Fraction(float(v[j])) for j in range(6)))
        assert Fraction(float(res[i])) >= exact
        assert float(mag[i]) >= float(np.abs(A[i]) @ np.abs(v))


@pytest.mark.parametrize("exact_limit", [120, 0], ids=["charpoly", "acb_eig"])
def test_deflated_enclosures_drop_the_null_vector(exact_limit):
    # x' = A x with the exact null vector (1, 1, 0, 0) of a two-mass momentum-conserving pair
    A = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [-2.0, 2.0, -0.3, 0.0], [2.0, -2.0, 0.0, -0.3]])
    v = np.array([1.0, 1.0, 0.0, 0.0])
    full = real_part_enclosures(A, exact_limit=exact_limit)
    assert np.sum(full.exact_zero) == 1 or exact_limit == 0
    enc = real_part_enclosures(A, null_vectors=[(v, 0)], exact_limit=exact_limit)
    assert enc.upper.size == 3 and np.all(enc.upper < 0)


def test_roots_exactly_on_the_imaginary_axis_are_counted():
    # (x⁴ + 3x² + 1)(x + 1)(x² + 2x + 5): four roots ±0.618j, ±1.618j on the axis, none of the others
    p = flint.fmpz_poly([1, 0, 3, 0, 1]) * flint.fmpz_poly([1, 1]) * flint.fmpz_poly([5, 2, 1])
    assert imaginary_axis_roots(p) == 4
    assert imaginary_axis_roots(flint.fmpz_poly([0, 0, 1])) == 2  # x², a double root at 0
    assert imaginary_axis_roots(flint.fmpz_poly([2, 3, 1])) == 0


def test_axis_eigenvalues_are_proven_exactly_or_left_undecided():
    A = np.zeros((5, 5))
    A[:4, :4] = [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-1, 0, -3, 0]]  # charpoly x⁴ + 3x² + 1
    A[4, 4] = -1.0
    enc = real_part_enclosures(A)
    assert enc.on_axis == 4
    ball = real_part_enclosures(A, exact_limit=0)  # ball arithmetic alone cannot place them
    assert ball is None or np.any((ball.lower <= 0) & (ball.upper >= 0))
