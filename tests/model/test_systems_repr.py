"""Compact reprs (class, sizes, signal names abbreviated beyond a few, known facts; never a matrix), and the
shape messages of Subsystem's input matrices (the shape actually expected, a transpose named as such)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from retrofit_control.errors import ShapeError
from retrofit_control.linalg.lti import REPR_NAMES, short_names
from strategies import make_case

#: A value that appears in every matrix below, so that a repr printing a matrix would show it.
MARK = 7.123456


def _subsystem(n, sizes, names):
    u, v, d, w, z, y = sizes
    full = lambda r, c: np.full((r, c), MARK)  # noqa: E731
    labels = {g: [f"{names}{g}{i}" for i in range(k)] for g, k in zip("uvdwzy", sizes)}
    return rc.Subsystem(full(n, n), full(n, u), full(n, v), full(n, d), full(w, n), full(z, n), full(y, n),
                        name="G", labels=labels)


def _check_names(text: str, names: list[str]) -> None:
    """All names up to REPR_NAMES, else the first REPR_NAMES − 1, an ellipsis and the last; nothing between."""
    if len(names) <= REPR_NAMES:
        assert ", ".join(names) in text
    else:
        assert ", ".join(names[: REPR_NAMES - 1]) + ", …, " + names[-1] in text
        assert names[REPR_NAMES - 1] + "," not in text


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 120), sizes=st.tuples(*[st.integers(1, 30)] * 6))
def test_subsystem_and_environment_reprs_are_short_and_say_sizes_and_names(n, sizes):
    G = _subsystem(n, sizes, "s")
    text = repr(G)
    assert text.startswith("<Subsystem 'G': ") and f"{n} states" in text
    for g, k in zip("uvdwzy", sizes):
        assert f"{g}: {k} (" in text
        _check_names(text, list(G.labels[g]))
    assert str(MARK) not in text and "array" not in text and len(text) < 700
    nw, nv = sizes[3], sizes[1]
    E = rc.Environment(np.full((n, n), MARK), np.full((n, nw), MARK), np.full((nv, n), MARK), np.full((nv, nw), MARK))
    text = repr(E)
    assert text.startswith("<Environment 'environment': ") and f"{n} states" in text
    assert f"{nw} input" in text and f"{nv} output" in text and str(MARK) not in text and len(text) < 300
    _check_names(text, list(E.labels[0]))
    assert "static" in repr(rc.Environment.static(np.full((nv, nw), MARK)))
    K = rc.LTI(np.full((n, n), MARK), np.full((n, nw), MARK), np.full((nv, n), MARK), np.zeros((nv, nw)))
    assert repr(K) == f"<LTI: {n} states, {nw} input{'s' * (nw != 1)} → {nv} output{'s' * (nv != 1)}>"


def test_short_names_keeps_all_up_to_the_limit():
    assert short_names(["a", "b", "c", "d"]) == "a, b, c, d"
    assert short_names([f"y{i}" for i in range(9)]) == "y0, y1, y2, …, y8"


@pytest.fixture(scope="module")
def case():
    rng = np.random.default_rng(11)
    for _ in range(50):
        c = make_case(rng, n=4, nu=2, ny=5, nw=1, nv=1, ne=3, na=2)
        if c is not None:
            return c
    pytest.fail("no random case drawn")


def test_controller_and_closed_loop_reprs(case):
    G, khat = case.G, case.module_controller
    K = rc.retrofit_controller(G, khat, case.model)
    text = repr(K)
    assert text.startswith(f"<RetrofitController: {K.n_states} states, {len(G.names('y', 'w', 'v'))} inputs (")
    assert "u = +K(inputs)" in text and "Ḡ_apx of order 2" in text and "K̂ stabilizes G⁺: proven" in text
    _check_names(text, list(G.names("y", "w", "v")))
    assert str(K) == text + " (to_statespace() prints the matrices)"
    assert "not a retrofit controller" in repr(rc.simple_controller(G, khat))
    assert "method test" in repr(khat)
    loop = rc.closed_loop(G, case.env, K)
    text = repr(loop)
    assert re.fullmatch(rf"<LTI: {loop.n_states} states, \d+ inputs? \(.*\) → \d+ outputs? \(.*\)>", text), text
    assert len(text) < 200 and "[[" not in text


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 9), k=st.integers(1, 4), which=st.sampled_from([("B", "u"), ("L", "v"), ("W", "d")]),
       labelled=st.booleans())
def test_an_input_matrix_of_the_wrong_shape_names_the_shape_expected(n, k, which, labelled):
    key, group = which
    mats = {"A": -np.eye(n), "B": np.ones((n, 1)), "L": np.ones((n, 1)), "W": np.ones((n, 1)),
            "Gamma": np.ones((1, n)), "S": np.ones((1, n)), "C": np.ones((1, n))}
    labels = {group: [f"s{i}" for i in range(k)]} if labelled else None
    if k != n:  # the transpose of a correct (n, k) matrix
        with pytest.raises(ShapeError, match=rf"matrix {key} has shape \({k}, {n}\), expected \({n}, {k}\).*transpose"):
            rc.Subsystem(**{**mats, key: np.ones((k, n))}, labels=labels)
    wrong = np.ones((n + 1, k))  # a row too many: the columns kept (the group's names counted when given)
    if k == n:  # (n + 1, n) reads as the transpose of an (n, n + 1) matrix, unless the names say n columns
        cols, tail = (k if labelled else n + 1), ".*transpose"
    else:
        cols, tail = k, "[^?]*$"
    want = rf"shape \({n + 1}, {k}\), expected \({n}, {cols}\): {key} needs n = {n} rows{tail}"
    with pytest.raises(ShapeError, match=want):
        rc.Subsystem(**{**mats, key: wrong}, labels=labels)
