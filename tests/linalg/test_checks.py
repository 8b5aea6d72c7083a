"""linalg/checks.py: the shared validators (matrices, numbers in range, argument types)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from retrofit_control.errors import ArgumentError, ConfigError, ParameterError, ShapeError
from retrofit_control.linalg.checks import as_matrix, expect_type, number_in_range, real_array


@pytest.mark.parametrize(
    ("value", "expected"),
    [(2, 2.0), (0.5, 0.5), (np.float32(0.25), 0.25), (np.int64(3), 3.0), (1e-6, 1e-6), (1e6, 1e6)],
)
def test_numbers_in_range_pass_as_floats(value, expected):
    out = number_in_range(value, "alpha", (1e-6, 1e6))
    assert out == expected and isinstance(out, float)


@pytest.mark.parametrize(
    "value", [0, -1.0, 5e-324, 1e-320, 1e-7, 1e7, math.inf, -math.inf, math.nan, True, "0.2", None, [0.2], 1 + 0j]
)
def test_numbers_outside_their_range_are_refused_with_the_range(value):
    with pytest.raises(ParameterError) as info:
        number_in_range(value, "alpha", (1e-6, 1e6))
    assert str(info.value).startswith("alpha must be a positive finite number from 1e-06 to 1e+06, got ")


@pytest.mark.parametrize("value", [2.0, -1, 10**30, True, "3"])
def test_integers_in_range(value):
    with pytest.raises(ConfigError, match=r"^--seed must be an integer from 0 to 10, got "):
        number_in_range(value, "--seed", (0, 10), integer=True, error=ConfigError)
    assert number_in_range(np.int32(7), "--seed", (0, 10), integer=True) == 7


def test_argument_types():
    expect_type(1, int, "n", owner="f")
    with pytest.raises(ArgumentError, match=r"^f: argument n must be a int or float, got str 'x'$"):
        expect_type("x", (int, float), "n", owner="f")
    with pytest.raises(TypeError):  # an ArgumentError is also a TypeError
        expect_type(None, str, "path", owner="load_case")


def test_real_array_keeps_dimensions_and_copies():
    src = np.arange(4.0)
    out = real_array(src, "x", owner="o")
    assert out.shape == (4,) and out is not src and out.dtype == float
    assert as_matrix(src, "x", owner="o").shape == (4, 1) and as_matrix(3, "x", owner="o").shape == (1, 1)
    with pytest.raises(ShapeError, match="rectangular"):
        real_array([[1.0], [2.0, 3.0]], "x", owner="o")
