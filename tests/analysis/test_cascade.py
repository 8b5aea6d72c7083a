"""The cascade of the retrofit loop (analysis/cascade.py; Theorems 3.1–3.2, eqs. casTzd, sstzd, Tul2).

References are computed from the raw matrices at s = jω (``strategies.fr_*``), not with the
package's interconnection code.
"""

import numpy as np
import pytest

from retrofit_control.analysis.cascade import cascade, cascade_formula
from retrofit_control.analysis.closed_loop import closed_loop, t_zd
from retrofit_control.analysis.evaluation import evaluate_retrofit
from retrofit_control.linalg.norms import hinf_norm
from strategies import (
    OMEGA_CASCADE,
    fr_blocks,
    fr_env,
    fr_that,
    fr_tzd_formula,
    rel_err,
    sweep_peak,
)


def test_cascade_identity_in_frequency(problems):
    """Theorem 3.1, eq. (casTzd): T_zd of the library's closed loop = T̂⁺_zd + G_zv(I − ḠG_wv)⁻¹ΔT̂⁺_wd."""
    for p in problems:
        loop = t_zd(closed_loop(p.G, p.env, p.K), p.G)
        lib_formula = cascade_formula(p.G, p.env, p.K, OMEGA_CASCADE)
        for k, w in enumerate(OMEGA_CASCADE):
            ref = fr_tzd_formula(p.G, p.env, p.model, p.mc.lti, w)
            assert rel_err(loop.freqresp(w), ref) <= 1e-8, (p.label, w)
            assert rel_err(lib_formula[k], ref) <= 1e-8, (p.label, w)


def test_cascade_parts_match_their_formulas(problems):
    """The cascade realization (eq. sstzd): ẑ part = T̂⁺_zd, ž part = G_zv(I − ḠG_wv)⁻¹ΔT̂⁺_wd, sum = T_zd."""
    for p in problems:
        cas = cascade(p.G, p.env, p.K)
        total = cas.t_zd()
        nz, nw = p.G.dims.z, p.G.dims.w
        for w in OMEGA_CASCADE[::3]:
            Tz, Tw = fr_that(p.G, p.model, p.mc.lti, w)
            g = fr_blocks(p.G, w)
            Eb = fr_env(p.env, w)
            check = g["zv"] @ np.linalg.solve(np.eye(p.G.dims.v) - Eb @ g["wv"], (Eb - fr_env(p.model, w)) @ Tw)
            assert rel_err(cas.zhat.freqresp(w), Tz) <= 1e-8
            up = cas.upstream.freqresp(w)
            assert rel_err(up[nz : nz + nw], Tw) <= 1e-8
            assert np.linalg.norm(cas.zcheck.freqresp(w) - check, 2) <= 1e-8 * max(1.0, np.linalg.norm(Tz, 2))
            assert rel_err(total.freqresp(w), Tz + check) <= 1e-8
        # the downstream state matrix is the pre-existing system's (stable), eq. (sstzd)
        G, E = p.G, p.env
        pre = np.block([[G.A + G.L @ E.D @ G.Gamma, G.L @ E.C], [E.B @ G.Gamma, E.A]])
        np.testing.assert_allclose(cas.downstream.A, pre, atol=1e-12)


def test_theorem32_bounds(problems):
    """eq. (Tul2): |γ̌⁺ − γ̂⁺| ≤ ‖T_zd‖∞ ≤ γ̂⁺ + γ̌⁺, with ‖T_zd‖∞ from the direct loop."""
    for p in problems:
        perf = evaluate_retrofit(p.G, p.env, p.K)
        assert perf.stable and perf.bounds_hold
        loop = t_zd(closed_loop(p.G, p.env, p.K), p.G)
        direct = hinf_norm(loop)
        assert direct == pytest.approx(perf.hinf, rel=1e-6)
        slack = 1e-7 * (perf.gamma_hat + perf.gamma_check)
        assert abs(perf.gamma_check - perf.gamma_hat) - slack <= direct <= perf.gamma_hat + perf.gamma_check + slack
        # γ̂⁺ is the norm of T̂⁺_zd: a sweep of the independent formula stays below and reaches it
        peak = max(np.linalg.norm(fr_that(p.G, p.model, p.mc.lti, w)[0], 2) for w in np.logspace(-2, 2, 400))
        assert peak <= perf.gamma_hat * (1 + 1e-8)
        assert peak >= perf.gamma_hat * 0.98
        assert sweep_peak(loop, num=600, wmin=1e-2, wmax=1e2) <= direct * (1 + 1e-8)
