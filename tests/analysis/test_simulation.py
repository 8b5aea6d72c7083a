"""Time-domain simulation (analysis/simulation.py): z = ẑ + ž (Fig. fignewsigflow) and impulse responses
against transfer functions."""

import numpy as np

from retrofit_control.analysis.simulation import simulate
from strategies import (
    Problem,
    hand_closed_loop,
)


def test_time_domain_z_equals_zhat_plus_zcheck(problems):
    """z = ẑ + ž (Fig. fignewsigflow) for an impulse, an initial state of the network and a forcing."""
    t = np.linspace(0.0, 15.0, 751)
    for p in problems:
        n0 = p.G.n + p.env.n_states
        rng = np.random.default_rng(0)
        runs = [
            simulate(p.G, p.env, p.K, t, impulse=0),
            simulate(p.G, p.env, p.K, t, x0=rng.standard_normal(n0)),
            simulate(p.G, p.env, p.K, t, d=np.sin(np.outer(t, np.arange(1, p.G.dims.d + 1)))),
            simulate(p.G, p.env, p.K, t, impulse=p.G.dims.d - 1, x0=rng.standard_normal(n0)),
        ]
        for r in runs:
            scale = max(1e-12, np.max(np.abs(r.z)))
            assert np.max(np.abs(r.z - r.zhat - r.zcheck)) <= 1e-8 * scale, p.label
            assert r.u.shape == (t.size, p.G.dims.u)
        # ž = 0 when Δ = 0 (Ḡ_apx = Ḡ): the environment model is exact
    p = problems[2]
    exact = Problem(p.G, p.env, p.env, p.mc, "exact", require_stabilizing=False)  # K̂ need not stabilize G⁺ here
    r = simulate(exact.G, exact.env, exact.K, t[:200], impulse=0)
    assert np.max(np.abs(r.zcheck)) <= 1e-10 * max(1.0, np.max(np.abs(r.z)))


def test_impulse_response_matches_transfer_function(problems):
    """The simulated impulse response of the direct loop agrees with C e^{At} B of the hand-built loop."""
    import scipy.linalg as sla

    p = problems[2]
    t = np.linspace(0.0, 5.0, 101)
    r = simulate(p.G, p.env, p.K, t, impulse=1)
    hand = hand_closed_loop(p.G, p.env, p.K.lti)
    ref = np.array([hand.C[: p.G.dims.z] @ sla.expm(hand.A * tk) @ hand.B[:, 1] for tk in t])
    np.testing.assert_allclose(r.z, ref, atol=1e-9 * np.max(np.abs(ref)))
