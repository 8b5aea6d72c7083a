"""The test of the N−1 judge that lets the nominal task judge its held and standard loops once
(workflows.grid.contingencies.judge._identical): true only for the nominal G and scaling bit for bit."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.workflows.grid.contingencies.judge import _identical
from strategies import random_subsystem


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**16), key=st.sampled_from(["A", "B", "L", "W", "Gamma", "S", "C"]),
       at=st.integers(0, 10**6))  # fmt: skip
def test_identical_only_bit_for_bit(seed, key, at):
    G = random_subsystem(seed)
    t = np.random.default_rng(seed).uniform(0.5, 2.0, G.n)
    copy = replace(G, **{k: getattr(G, k).copy() for k in ("A", "B", "L", "W", "Gamma", "S", "C")})
    assert _identical(copy, t.copy(), G, t)
    m = getattr(copy, key).copy()
    flat = m.reshape(-1)
    i = at % flat.size
    flat[i] = np.nextafter(flat[i], np.inf)  # one unit in the last place
    assert not _identical(replace(copy, **{key: m}), t, G, t)
    t2 = t.copy()
    t2[at % t.size] = np.nextafter(t2[at % t.size], 0)
    assert not _identical(copy, t2, G, t)
