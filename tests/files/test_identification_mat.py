"""``retrofit identify`` reads MATLAB .mat records (and writes .mat models) as ``retrofit design`` reads .mat
matrices: the same model as from the .npz of the same arrays."""

from __future__ import annotations

import numpy as np
import scipy.io

from retrofit_control import cli
from retrofit_control.envmodels.identification.validation import simulate_environment
from retrofit_control.files.identification import load_identification_data, load_model
from retrofit_control.model.systems import Environment


def _records(seed: int = 3):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((3, 3))
    A -= (np.max(np.linalg.eigvals(A).real) + 0.4) * np.eye(3)
    env = Environment(A, rng.standard_normal((3, 2)), rng.standard_normal((2, 3)), rng.standard_normal((2, 2)))
    w = rng.standard_normal((800, 2))
    return env, w, simulate_environment(env, w, 0.1, hold="foh")


def test_identify_reads_mat_like_npz(tmp_path, capsys):
    env, w, v = _records()
    scipy.io.savemat(tmp_path / "data.mat", {"w": w, "v": v, "dt": 0.1, "feedthrough": env.D})
    np.savez(tmp_path / "data.npz", w=w, v=v, dt=0.1, feedthrough=env.D)
    wm, vm, dtm = load_identification_data(tmp_path / "data.mat")
    wn, vn, dtn = load_identification_data(tmp_path / "data.npz")
    np.testing.assert_array_equal(wm, wn)
    np.testing.assert_array_equal(vm, vn)
    assert dtm == dtn == 0.1
    for data, out in (("data.mat", "m1.npz"), ("data.npz", "m2.npz"), ("data.mat", "m3.mat")):
        assert cli.main(["identify", str(tmp_path / data), "--order", "3", "--rcond", "1e-10",
                         "--out", str(tmp_path / out)]) == 0
    m1, m2, m3 = (load_model(tmp_path / n) for n in ("m1.npz", "m2.npz", "m3.mat"))
    for m in (m2, m3):
        for k in "ABCD":
            np.testing.assert_allclose(getattr(m, k), getattr(m1, k), rtol=1e-12, atol=1e-12)
    omega = np.array([0.1, 1.0, 3.0])
    err = np.abs(m1.as_lti().freqresp(omega) - env.as_lti().freqresp(omega)).max()
    assert err < 1e-6 * np.abs(env.as_lti().freqresp(omega)).max()
    # a MATLAB row vector is one channel of samples
    scipy.io.savemat(tmp_path / "row.mat", {"w": w[:, 0], "v": v[:, 0], "dt": 0.1}, oned_as="row")
    wr, vr, _ = load_identification_data(tmp_path / "row.mat")
    assert wr.shape == (800, 1) and vr.shape == (800, 1)


def test_identify_refuses_unreadable_mat(tmp_path, capsys):
    (tmp_path / "bad.mat").write_bytes(b"not a mat file at all")
    assert cli.main(["identify", str(tmp_path / "bad.mat"), "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a readable MATLAB .mat file" in err and "pickled" not in err
    scipy.io.savemat(tmp_path / "nov.mat", {"w": np.zeros((100, 2)), "dt": 0.1})
    assert cli.main(["identify", str(tmp_path / "nov.mat"), "--out", str(tmp_path / "m.npz")]) == 2
    assert "missing array(s) ['v']" in capsys.readouterr().err
    assert cli.main(["identify", str(tmp_path / "data.csv"), "--out", str(tmp_path / "m.npz")]) == 2
