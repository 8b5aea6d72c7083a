"""Retrofit controllers (synthesis/retrofit.py; eqs. defX, recout, ssK): the extended rectifier and
K = K̂ XR.

References are computed from the raw matrices at s = jω (``strategies.fr_*``), not with the
package's interconnection code.
"""

import numpy as np

from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.retrofit import extended_rectifier, retrofit_controller
from strategies import (
    OMEGA_CASCADE,
    fr,
    fr_blocks,
    fr_xr_formula,
    rel_err,
)


def test_extended_rectifier_matches_matrix_formula(problems):
    """XR of eq. (exrecti) (dynamic Ḡ_apx, possibly unstable) = the 2 × 3 matrix in the proof of Thm 3.3."""
    for p in problems:
        XR = extended_rectifier(p.G, p.model)
        for w in OMEGA_CASCADE:
            assert rel_err(XR.freqresp(w), fr_xr_formula(p.G, p.model, w)) <= 1e-8, (p.label, w)
    # Ḡ_apx = None / zero: the output rectifier R of eq. (outrec): ŷ = y − G_yv v, ŵ = w − G_wv v
    p = problems[2]
    R = extended_rectifier(p.G, None)
    for w in OMEGA_CASCADE[::4]:
        g = fr_blocks(p.G, w)
        ny, nw = p.G.dims.y, p.G.dims.w
        ref = np.block([[np.eye(ny), np.zeros((ny, nw)), -g["yv"]], [np.zeros((nw, ny)), np.eye(nw), -g["wv"]]])
        assert rel_err(R.freqresp(w), ref) <= 1e-10


def test_recout_rectifies_the_interconnection(problems):
    """eq. (recout): XR applied to the outputs of G driven by v alone gives ŷ = ŵ = 0 (XR G_(y,w,v)v = 0)."""
    for p in problems:
        XR = extended_rectifier(p.G, p.model)
        for w in OMEGA_CASCADE[::4]:
            g = fr_blocks(p.G, w)
            col = np.vstack([g["yv"], g["wv"], np.eye(p.G.dims.v)])
            assert np.linalg.norm(XR.freqresp(w) @ col) <= 1e-9 * max(1.0, np.linalg.norm(col))


def test_retrofit_controller_is_khat_times_xr(problems):
    for p in problems:
        K = p.K.lti
        assert K.inputs[0].startswith("y") or p.G.dims.y == 0
        Kh = p.mc.lti
        for w in OMEGA_CASCADE[::2]:
            ref = fr(Kh.A, Kh.B, Kh.C, Kh.D, w) @ fr_xr_formula(p.G, p.model, w)
            assert rel_err(K.freqresp(w), ref) <= 1e-8


def test_retrofit_controller_signal_names():
    """The state-space form of K = K̂ XR takes (y, w, v) and gives u, named by index (eq. ssK)."""
    net = paper_network(1.0)
    from retrofit_control.synthesis.h2 import design_h2

    K = retrofit_controller(net.subsystem, design_h2(net.subsystem, None), None)
    ss = K.to_statespace()
    d = net.subsystem.dims
    expected = [f"y[{i}]" for i in range(d.y)] + [f"w[{i}]" for i in range(d.w)] + [f"v[{i}]" for i in range(d.v)]
    assert list(ss.input_labels) == expected
    assert list(ss.output_labels) == [f"u[{i}]" for i in range(d.u)]
    assert K.kind == "retrofit" and K.n_states == net.subsystem.n + K.module_controller.n_states
