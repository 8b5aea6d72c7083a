"""Simulated identification data (envmodels/identification/data.py)."""

from __future__ import annotations

import numpy as np

from retrofit_control.envmodels.identification import (
    generate_data,
)
from retrofit_control.model.oscillators import paper_network


def test_generate_data_is_seeded_and_noisy():
    net = paper_network(1.0, rows=2, cols=3)
    a = generate_data(net, 20.0, 0.1, seed=3, snr_db=20)
    b = generate_data(net, 20.0, 0.1, seed=3, snr_db=20)
    c = generate_data(net, 20.0, 0.1, seed=4, snr_db=20)
    assert a.w.shape == (200, 3) and a.v.shape == (200, 3)
    assert np.array_equal(a.w, b.w) and not np.array_equal(a.w, c.w)
    noise = a.v - a.v_clean
    assert 0.03 < noise.std() / a.v_clean.std() < 0.3
    m = generate_data(net, 20.0, 0.1, seed=3, signal="multisine", excite=("u",))
    assert np.all(np.isfinite(m.w)) and m.excitation.shape[1] == 3
