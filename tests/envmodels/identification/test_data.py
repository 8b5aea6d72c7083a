"""Simulated identification data (envmodels/identification/data.py)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.envmodels.identification import (
    generate_data,
)
from retrofit_control.envmodels.identification.data import (
    SNR_REFERENCES,
    SNR_WINDOW,
    known_feedthrough,
    noise_scale,
    without_feedthrough,
)
from retrofit_control.errors import DataError, ParameterError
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


# ------------------------------------------------------------------ z and the SNR's reference (noise_scale)
def _detrended_ms(y):
    """Mean square of y (N, k) about its least-squares line, by an independent lstsq fit."""
    t = np.arange(y.shape[0], dtype=float)
    M = np.column_stack([np.ones_like(t), t])
    coef, *_ = np.linalg.lstsq(M, y, rcond=None)
    return np.sum((y - M @ coef) ** 2, axis=0)


@settings(max_examples=40, deadline=None)
@given(n=st.integers(30, 700), k=st.integers(1, 3), seed=st.integers(0, 2**16), dt=st.sampled_from([0.05, 0.1, 0.5]))
def test_noise_scale_is_the_rms_about_each_windows_line(n, k, seed, dt):
    """``windowed``: the root of the mean square about each window's own line (an independent lstsq fit per
    window of SNR_WINDOW s, a shorter remainder joining the last window); one window is ``detrended`` exactly."""
    y = np.cumsum(np.random.default_rng(seed).standard_normal((n, k)), axis=0)  # random walks
    per = int(round(SNR_WINDOW / dt))
    starts = list(range(0, n, per))[: max(1, n // per)] + [n]
    want = np.sqrt(sum(_detrended_ms(y[a:b]) for a, b in zip(starts, starts[1:])) / n)
    got = noise_scale(y, dt, "windowed")
    np.testing.assert_allclose(got, want, rtol=1e-9)
    np.testing.assert_allclose(noise_scale(y, dt, "detrended"), np.sqrt(_detrended_ms(y) / n), rtol=1e-9)
    if n <= per:
        assert np.array_equal(got, noise_scale(y, dt, "detrended"))


def test_windowed_noise_does_not_grow_with_the_record():
    """The paper's network conserves momentum: an angle w is a random walk.  Over six records its detrended rms
    grows with the record (about 2× from 1000 to 4000 s in mean square's root); the windowed rms, a mean over 5
    and 20 windows, does not (within 25 %).  A 200 s record gets the same noise either way."""
    net = paper_network(4.0)
    scale = {(ref, T): [] for ref in SNR_REFERENCES for T in (1000.0, 4000.0)}
    for seed in range(6):
        for T in (1000.0, 4000.0):
            w = generate_data(net, T, 0.1, seed=seed).w_clean
            for ref in SNR_REFERENCES:
                scale[ref, T].append(noise_scale(w, 0.1, ref) ** 2)
    rms = {k: np.sqrt(np.mean(v, axis=0)) for k, v in scale.items()}
    assert np.all(rms["detrended", 4000.0] > 1.4 * rms["detrended", 1000.0])
    np.testing.assert_allclose(rms["windowed", 4000.0], rms["windowed", 1000.0], rtol=0.25)
    a, b = (generate_data(net, 200.0, 0.1, seed=2, snr_db=20.0, snr_reference=r) for r in SNR_REFERENCES)
    assert np.array_equal(a.w, b.w) and np.array_equal(a.v, b.v) and np.array_equal(a.z, b.z)
    assert (a.info["snr_reference"], b.info["snr_reference"]) == SNR_REFERENCES
    with pytest.raises(ParameterError, match="snr_reference 'stationary'"):
        generate_data(net, 20.0, 0.1, snr_db=20.0, snr_reference="stationary")


def test_z_is_the_subsystems_performance_output():
    """z_clean = S x of the same run, against an independent simulation (scipy.signal.dlsim of the ZOH loop,
    w, v and z as outputs); w and v are those of the run, and z's noise is at the SNR."""
    from scipy.signal import cont2discrete, dlsim

    from retrofit_control.model.interconnect import loop_matrices

    net = paper_network(1.0, rows=2, cols=3)
    G, E = net.subsystem, net.environment
    ex = generate_data(net, 30.0, 0.1, seed=5, snr_db=30.0, warmup=0.0)
    A = loop_matrices(G, E)
    ne = E.n_states
    B = np.vstack([np.hstack([G.B, G.W]), np.zeros((ne, G.B.shape[1] + G.W.shape[1]))])
    C = np.vstack([np.hstack([G.Gamma, np.zeros((G.Gamma.shape[0], ne))]), np.hstack([E.D @ G.Gamma, E.C]),
                   np.hstack([G.S, np.zeros((G.S.shape[0], ne))])])
    Ad, Bd, Cd, Dd, _ = cont2discrete((A, B, C, np.zeros((C.shape[0], B.shape[1]))), 0.1, method="zoh")
    _, y, _ = dlsim((Ad, Bd, Cd, Dd, 0.1), ex.excitation)
    nw, nv = G.Gamma.shape[0], E.D.shape[0]
    for got, want in ((ex.w_clean, y[:, :nw]), (ex.v_clean, y[:, nw:nw + nv]), (ex.z_clean, y[:, nw + nv:])):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert ex.z.shape == (300, G.S.shape[0])
    ratio = np.std(ex.z - ex.z_clean, axis=0) / noise_scale(ex.z_clean, 0.1)
    np.testing.assert_allclose(ratio, 10 ** (-30 / 20), rtol=0.25)


def test_the_known_feedthrough_is_zero_when_not_given_and_checked_when_given():
    rng = np.random.default_rng(0)
    exps = [(rng.standard_normal((50, 3)), rng.standard_normal((50, 2)))]  # dim w 3, dim v 2
    assert np.array_equal(known_feedthrough(exps, None), np.zeros((2, 3)))
    D0 = rng.standard_normal((2, 3))
    got = known_feedthrough(exps, D0.ravel())  # read row by row
    np.testing.assert_array_equal(got, D0)
    got[0, 0] = 99.0
    assert D0[0, 0] != 99.0  # a new array: the caller's D₀ is never changed
    (w, v), = exps
    (_, v0), = without_feedthrough(exps, D0)[0]
    np.testing.assert_allclose(v0, v - w @ D0.T)
    for bad in (np.zeros((3, 2)).ravel()[:5], np.full((2, 3), np.nan), [[1, 2], [3]], "D0"):
        with pytest.raises(DataError, match=r"feedthrough must be a finite array of shape \(2, 3\)"):
            known_feedthrough(exps, bad)
