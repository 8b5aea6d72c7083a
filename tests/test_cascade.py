"""The cascade structure of the retrofit loop (Theorems 3.1–3.3, eqs. casTzd, coord, sstzd, intinv, Tul2).

References are computed here from the raw matrices at s = jω (``strategies.fr_*``), not with the
package's interconnection code.
"""

import numpy as np
import pytest

from retrofit_control.analysis.cascade import cascade, cascade_formula
from retrofit_control.analysis.closed_loop import closed_loop, interconnection_map, t_zd
from retrofit_control.analysis.evaluation import evaluate_retrofit
from retrofit_control.analysis.simulation import simulate
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import extended_rectifier, retrofit_controller, simple_controller
from strategies import (
    fr,
    fr_blocks,
    fr_env,
    fr_that,
    fr_tzd_formula,
    fr_xr_formula,
    make_case,
    rel_err,
    sweep_peak,
)

OMEGA = np.logspace(-1.5, 1.5, 25)


class Problem:
    """G, Ḡ, Ḡ_apx, K̂ and the assembled retrofit controller."""

    def __init__(self, G, env, model, mc, label):
        self.G, self.env, self.model, self.mc, self.label = G, env, model, mc, label
        self.K = retrofit_controller(G, mc, model)


def _random_problem(seed: int, model_kind: str, env_kind: str = "dynamic") -> Problem:
    rng = np.random.default_rng(seed)
    while True:
        c = make_case(rng, n=4, nu=2, nv=2, nw=2, nd=2, nz=2, ny=1, ne=3, na=2, env_kind=env_kind,
                      model_kind=model_kind, feedthrough=True)
        if c is not None:
            return Problem(c.G, c.env, c.model, c.module_controller, f"random-{seed}-{model_kind}-{env_kind}")


@pytest.fixture(scope="module")
def problems() -> list[Problem]:
    net = paper_network(4.0)
    G, E = net.subsystem, net.environment
    bt = balanced_truncation(E, 4).model
    static = net.static_model()
    out = [
        Problem(G, E, bt, design_hinf(G, bt, alpha=0.2), "paper-bt4"),
        Problem(G, E, static, design_hinf(G, static, alpha=0.2), "paper-static"),
        _random_problem(1, "unstable"),
        _random_problem(2, "unstable", "static"),
        _random_problem(3, "stable", "stabilizer"),
        _random_problem(4, "static"),
    ]
    assert np.max(np.linalg.eigvals(out[2].model.A).real) > 0  # a dynamic unstable Ḡ_apx is covered
    return out


def _ids(problems):
    return [p.label for p in problems]


def test_cascade_identity_in_frequency(problems):
    """Theorem 3.1, eq. (casTzd): T_zd of the library's closed loop = T̂⁺_zd + G_zv(I − ḠG_wv)⁻¹ΔT̂⁺_wd."""
    for p in problems:
        loop = t_zd(closed_loop(p.G, p.env, p.K), p.G)
        lib_formula = cascade_formula(p.G, p.env, p.K, OMEGA)
        for k, w in enumerate(OMEGA):
            ref = fr_tzd_formula(p.G, p.env, p.model, p.mc.lti, w)
            assert rel_err(loop.freqresp(w), ref) <= 1e-8, (p.label, w)
            assert rel_err(lib_formula[k], ref) <= 1e-8, (p.label, w)


def test_cascade_parts_match_their_formulas(problems):
    """The cascade realization (eq. sstzd): ẑ part = T̂⁺_zd, ž part = G_zv(I − ḠG_wv)⁻¹ΔT̂⁺_wd, sum = T_zd."""
    for p in problems:
        cas = cascade(p.G, p.env, p.K)
        total = cas.t_zd()
        nz, nw = p.G.dims.z, p.G.dims.w
        for w in OMEGA[::3]:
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


def _hand_closed_loop(G, E, K: LTI) -> LTI:
    """Network + controller u = K(y, w, v), stacked by hand in another way: first the open loop
    (d, u) → (z, y, w, v) with state (x, x_e), then a positive-feedback lower LFT with K."""
    n, ne = G.A.shape[0], E.A.shape[0]
    A = np.zeros((n + ne, n + ne))
    A[:n, :n] = G.A + G.L @ E.D @ G.Gamma
    A[:n, n:] = G.L @ E.C
    A[n:, :n] = E.B @ G.Gamma
    A[n:, n:] = E.A
    Bd = np.concatenate([G.W, np.zeros((ne, G.W.shape[1]))])
    Bu = np.concatenate([G.B, np.zeros((ne, G.B.shape[1]))])
    Cz = np.concatenate([G.S, np.zeros((G.S.shape[0], ne))], axis=1)
    Cm = np.concatenate(
        [
            np.concatenate([G.C, np.zeros((G.C.shape[0], ne))], axis=1),
            np.concatenate([G.Gamma, np.zeros((G.Gamma.shape[0], ne))], axis=1),
            np.concatenate([E.D @ G.Gamma, E.C], axis=1),
        ]
    )
    nk = K.A.shape[0]
    Acl = np.zeros((n + ne + nk, n + ne + nk))
    Acl[: n + ne, : n + ne] = A + Bu @ K.D @ Cm
    Acl[: n + ne, n + ne :] = Bu @ K.C
    Acl[n + ne :, : n + ne] = K.B @ Cm
    Acl[n + ne :, n + ne :] = K.A
    B = np.concatenate([Bd, np.zeros((nk, Bd.shape[1]))])
    C = np.concatenate(
        [
            np.concatenate([Cz, np.zeros((Cz.shape[0], nk))], axis=1),
            np.concatenate([K.D @ Cm, K.C], axis=1),
        ]
    )
    return LTI(Acl, B, C, np.zeros((C.shape[0], B.shape[1])))


def test_closed_loop_against_hand_built(problems):
    for p in problems:
        for ctrl in (p.K, simple_controller(p.G, p.mc)):
            lib = closed_loop(p.G, p.env, ctrl)
            hand = _hand_closed_loop(p.G, p.env, ctrl.lti)
            np.testing.assert_allclose(lib.A, hand.A, atol=1e-12, rtol=1e-12)
            np.testing.assert_allclose(lib.B, hand.B, atol=1e-12)
            np.testing.assert_allclose(lib.C, hand.C, atol=1e-12, rtol=1e-12)
            for w in OMEGA[::5]:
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


def test_extended_rectifier_matches_matrix_formula(problems):
    """XR of eq. (exrecti) (dynamic Ḡ_apx, possibly unstable) = the 2 × 3 matrix in the proof of Thm 3.3."""
    for p in problems:
        XR = extended_rectifier(p.G, p.model)
        for w in OMEGA:
            assert rel_err(XR.freqresp(w), fr_xr_formula(p.G, p.model, w)) <= 1e-8, (p.label, w)
    # Ḡ_apx = None / zero: the output rectifier R of eq. (outrec): ŷ = y − G_yv v, ŵ = w − G_wv v
    p = problems[2]
    R = extended_rectifier(p.G, None)
    for w in OMEGA[::4]:
        g = fr_blocks(p.G, w)
        ny, nw = p.G.dims.y, p.G.dims.w
        ref = np.block([[np.eye(ny), np.zeros((ny, nw)), -g["yv"]], [np.zeros((nw, ny)), np.eye(nw), -g["wv"]]])
        assert rel_err(R.freqresp(w), ref) <= 1e-10


def test_recout_rectifies_the_interconnection(problems):
    """eq. (recout): XR applied to the outputs of G driven by v alone gives ŷ = ŵ = 0 (XR G_(y,w,v)v = 0)."""
    for p in problems:
        XR = extended_rectifier(p.G, p.model)
        for w in OMEGA[::4]:
            g = fr_blocks(p.G, w)
            col = np.vstack([g["yv"], g["wv"], np.eye(p.G.dims.v)])
            assert np.linalg.norm(XR.freqresp(w) @ col) <= 1e-9 * max(1.0, np.linalg.norm(col))


def test_retrofit_controller_is_khat_times_xr(problems):
    for p in problems:
        K = p.K.lti
        assert K.inputs[0].startswith("y") or p.G.dims.y == 0
        Kh = p.mc.lti
        for w in OMEGA[::2]:
            ref = fr(Kh.A, Kh.B, Kh.C, Kh.D, w) @ fr_xr_formula(p.G, p.model, w)
            assert rel_err(K.freqresp(w), ref) <= 1e-8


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
        assert max(rel_err(Gs.freqresp(w), fr_blocks(p.G, w)["wv"]) for w in OMEGA) > 1e-3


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
    exact = Problem(p.G, p.env, p.env, p.mc, "exact")  # K̂ need not stabilize G⁺ for the identity
    r = simulate(exact.G, exact.env, exact.K, t[:200], impulse=0)
    assert np.max(np.abs(r.zcheck)) <= 1e-10 * max(1.0, np.max(np.abs(r.z)))


def test_impulse_response_matches_transfer_function(problems):
    """The simulated impulse response of the direct loop agrees with C e^{At} B of the hand-built loop."""
    import scipy.linalg as sla

    p = problems[2]
    t = np.linspace(0.0, 5.0, 101)
    r = simulate(p.G, p.env, p.K, t, impulse=1)
    hand = _hand_closed_loop(p.G, p.env, p.K.lti)
    ref = np.array([hand.C[: p.G.dims.z] @ sla.expm(hand.A * tk) @ hand.B[:, 1] for tk in t])
    np.testing.assert_allclose(r.z, ref, atol=1e-9 * np.max(np.abs(ref)))
