"""``retrofit identify`` end to end: round trip through the data and model files, refusals (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest

from identification_cases import random_env, sampled_response, tf_rel_error
from retrofit_control import cli
from retrofit_control.files.identification import identified_model_from_file, load_identification_data, load_model


def _write_data(path, **arrays):
    np.savez(path, **arrays)
    return str(path)


def test_cli_round_trip(tmp_path, capsys):
    env = random_env(13)
    rng = np.random.default_rng(14)
    w = rng.standard_normal((1000, 3))
    v = sampled_response(env, w, 0.1, "foh")
    data = _write_data(tmp_path / "data.npz", w=w, v=v, dt=0.1)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "4", "--rcond", "1e-10", "--out", str(out)]) == 0
    assert "order 4" in capsys.readouterr().out
    model = load_model(out)
    assert tf_rel_error(env, model) < 1e-6
    with np.load(out) as f:
        assert {"A", "B", "C", "D", "singular_values", "order", "method"} <= set(f.files)
    assert cli.main(["identify", data, "--order", "4", "--method", "n4sid", "--out", str(out)]) == 0
    assert tf_rel_error(env, load_model(out)) < 1e-6
    assert tf_rel_error(env, identified_model_from_file(data, 4, "era", rcond=1e-10)) < 1e-6
    assert load_identification_data(data)[2] == 0.1


@pytest.mark.parametrize(
    ("arrays", "needle"),
    [
        ({"w": np.full((100, 3), np.nan), "v": np.zeros((100, 3)), "dt": 0.1}, "NaN"),
        ({"w": np.zeros((5, 3)), "v": np.zeros((5, 3)), "dt": 0.1}, "too short"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((90, 3)), "dt": 0.1}, "samples"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((100, 3)), "dt": 0.0}, "dt"),
        ({"w": np.zeros((100, 3)), "v": np.zeros((100, 3)), "dt": -1.0}, "dt"),
        ({"w": np.zeros((100, 3)), "dt": 0.1}, "missing"),
    ],
)
def test_cli_refuses_bad_data(tmp_path, capsys, arrays, needle):
    data = _write_data(tmp_path / "bad.npz", **arrays)
    out = tmp_path / "model.npz"
    assert cli.main(["identify", data, "--order", "2", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("retrofit: error:") and err.count("\n") == 1 and needle in err
    assert not out.exists()


def test_cli_uses_known_feedthrough_from_file(tmp_path):
    env = random_env(15)
    rng = np.random.default_rng(16)
    w = rng.standard_normal((800, 3))
    v = sampled_response(env, w, 0.1, "foh")
    data = _write_data(tmp_path / "d.npz", w=w, v=v, dt=0.1, feedthrough=env.D)
    out = tmp_path / "m.npz"
    assert cli.main(["identify", data, "--order", "4", "--rcond", "1e-10", "--out", str(out)]) == 0
    model = load_model(out)
    assert np.array_equal(model.D, env.D) and tf_rel_error(env, model) < 1e-5
    bad = _write_data(tmp_path / "b.npz", w=w, v=v, dt=0.1, feedthrough=np.zeros((2, 3)))
    assert cli.main(["identify", bad, "--out", str(out)]) == 2


def test_cli_missing_file_and_bad_order(tmp_path, capsys):
    assert cli.main(["identify", str(tmp_path / "nope.npz"), "--out", str(tmp_path / "m.npz")]) == 2
    assert "not found" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        cli.main(["identify", "x.npz", "--order", "0", "--out", "m.npz"])
    assert exc.value.code == 2
