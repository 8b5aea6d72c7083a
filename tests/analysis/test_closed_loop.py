"""Closed loops of the network with a controller (analysis/closed_loop.py; eq. intinv).

References are computed from the raw matrices at s = jω (``strategies.fr_*``), not with the
package's interconnection code.
"""

import numpy as np

from retrofit_control.analysis.closed_loop import closed_loop, interconnection_map
from retrofit_control.synthesis.retrofit import simple_controller
from strategies import (
    OMEGA_CASCADE,
    fr_blocks,
    fr_env,
    hand_closed_loop,
    rel_err,
)


def test_closed_loop_against_hand_built(problems):
    for p in problems:
        for ctrl in (p.K, simple_controller(p.G, p.mc)):
            lib = closed_loop(p.G, p.env, ctrl)
            hand = hand_closed_loop(p.G, p.env, ctrl.lti)
            np.testing.assert_allclose(lib.A, hand.A, atol=1e-12, rtol=1e-12)
            np.testing.assert_allclose(lib.B, hand.B, atol=1e-12)
            np.testing.assert_allclose(lib.C, hand.C, atol=1e-12, rtol=1e-12)
            for w in OMEGA_CASCADE[::5]:
                assert rel_err(lib.freqresp(w), hand.freqresp(w)) <= 1e-9
    # no controller: d → (z, 0)
    p = problems[0]
    loop0 = closed_loop(p.G, p.env, None)
    assert loop0.n_outputs == p.G.dims.z + p.G.dims.u
    g = fr_blocks(p.G, 1.0)
    Eb = fr_env(p.env, 1.0)
    ref = g["zd"] + g["zv"] @ np.linalg.solve(np.eye(p.G.dims.v) - Eb @ g["wv"], Eb @ g["wd"])
    assert rel_err(loop0.freqresp(1.0)[: p.G.dims.z], ref) <= 1e-9
    assert not np.any(loop0.freqresp(1.0)[p.G.dims.z :])


def test_interconnection_invariance(problems):
    """eq. (intinv): G′_wv = G_wv for a retrofit controller; the simple controller changes it."""
    for p in problems:
        Gp = interconnection_map(p.G, p.K)
        Gwv = p.G.transfer("w", "v")
        for w in np.logspace(-2, 2, 30):
            ref = fr_blocks(p.G, w)["wv"]
            assert rel_err(Gwv.freqresp(w), ref) <= 1e-12
            assert rel_err(Gp.freqresp(w), ref) <= 1e-8, (p.label, w)
        Gs = interconnection_map(p.G, simple_controller(p.G, p.mc))
        assert max(rel_err(Gs.freqresp(w), fr_blocks(p.G, w)["wv"]) for w in OMEGA_CASCADE) > 1e-3
