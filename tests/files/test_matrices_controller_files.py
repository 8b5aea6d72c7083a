"""rc.save_controller / rc.load_controller: controller files keep the matrices, the signal names and the sign;
names flow from a case's subsystem file (labels_<group>) into the controller files of retrofit design, and
reading a file back matches its signals to G's by name.  A file without feedback_sign is read as +1 with a
ControllerFileWarning, printed once by retrofit check."""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from case_files import run_cli, small_case, small_network, subsystem_arrays
from retrofit_control import cli
from retrofit_control.errors import ControllerFileWarning, InputFileError, ShapeError, SystemTypeError
from retrofit_control.files import matrices
from retrofit_control.files.arrays import read_labels
from retrofit_control.linalg.lti import LTI

NAMES = st.text(alphabet="abcdefghijklmnopqrstuvwxyzΔθω_[]0123456789", min_size=1, max_size=8)


def _random_lti(rng, n, m, p, inputs=(), outputs=()):
    r = rng.standard_normal
    return LTI(r((n, n)), r((n, m)), r((p, n)), r((p, m)), inputs=inputs, outputs=outputs)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(0, 6), m=st.integers(1, 5), p=st.integers(1, 3), seed=st.integers(0, 2**32 - 1),
       suffix=st.sampled_from([".npz", ".mat"]), names=st.lists(NAMES, min_size=8, max_size=8, unique=True))
def test_save_then_load_gives_the_same_controller_and_names(n, m, p, seed, suffix, names):
    K = _random_lti(np.random.default_rng(seed), n, m, p, inputs=names[:m], outputs=names[m : m + p] or names[-p:])
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("error")  # a file rc.save_controller wrote states its sign: no warning
        path = rc.save_controller(Path(tmp) / f"K{suffix}", K)
        back = rc.load_controller(path)
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(back, k), getattr(K, k))
    assert back.inputs == K.inputs and back.outputs == K.outputs


@pytest.mark.parametrize("suffix", [".npz", ".mat"])
def test_an_unnamed_controller_is_written_without_name_arrays_and_read_by_position(tmp_path, suffix):
    K = _random_lti(np.random.default_rng(5), 2, 3, 1)
    path = rc.save_controller(tmp_path / f"K{suffix}", K)
    assert read_labels(path, ("inputs", "outputs")) == {}
    back = rc.load_controller(path, None)
    np.testing.assert_array_equal(back.D, K.D)
    assert back.inputs == () and back.outputs == ()


def test_load_matches_the_file_signals_to_the_subsystem_by_name(tmp_path):
    """A file listing G's signals in another order is reordered to (y, w, v) → u: the same controller."""
    G = small_network().subsystem
    labels = {g: [f"{g}_{i}" for i in range(len(G.labels[g]))] for g in G.labels}
    G = rc.Subsystem(**subsystem_arrays(G), labels=labels)
    rng = np.random.default_rng(3)
    K = _random_lti(rng, 3, len(G.names("y", "w", "v")), G.dims.u, inputs=G.names("y", "w", "v"), outputs=G.labels["u"])
    perm = rng.permutation(K.n_inputs)
    while np.all(perm == np.arange(K.n_inputs)):
        perm = rng.permutation(K.n_inputs)
    shuffled = LTI(K.A, K.B[:, perm], K.C, K.D[:, perm], inputs=[K.inputs[i] for i in perm], outputs=K.outputs)
    for suffix in (".npz", ".mat"):
        rc.save_controller(tmp_path / f"shuffled{suffix}", shuffled)
        back = rc.load_controller(tmp_path / f"shuffled{suffix}", G)
        assert back.inputs == G.names("y", "w", "v")
        for k in "ABCD":
            np.testing.assert_array_equal(getattr(back, k), getattr(K, k))
        s = 0.3 + 1.7j  # the transfer matrix, independently: C (sI − A)⁻¹ B + D of the original
        want = K.C @ np.linalg.solve(s * np.eye(3) - K.A, K.B) + K.D
        np.testing.assert_allclose(back.evaluate(s), want, rtol=1e-12, atol=1e-12)
    foreign = {**matrices.controller_arrays(shuffled), "inputs": np.array([f"a{i}" for i in range(K.n_inputs)])}
    np.savez(tmp_path / "foreign.npz", **foreign)
    with pytest.raises(ShapeError, match="foreign.npz"):  # names that are not G's: refused, not taken by position
        rc.load_controller(tmp_path / "foreign.npz", G)


def test_save_controller_is_exported_and_refuses_swapped_arguments(tmp_path):
    assert rc.save_controller is matrices.save_controller and rc.load_controller is matrices.load_controller
    K = _random_lti(np.random.default_rng(0), 2, 3, 1)
    with pytest.raises(SystemTypeError, match=r"the path comes first: save_controller\(path, controller\)"):
        rc.save_controller(K, tmp_path / "K.npz")
    with pytest.raises(InputFileError, match=r"\.txt"):
        rc.save_controller(tmp_path / "K.txt", K)
    with pytest.raises(SystemTypeError, match="load_controller: subsystem must be"):
        rc.load_controller(rc.save_controller(tmp_path / "K.npz", K), "G")


def test_a_file_without_feedback_sign_warns_after_every_other_check(tmp_path):
    K = _random_lti(np.random.default_rng(1), 2, 3, 1)
    arrays = {k: v for k, v in matrices.controller_arrays(K).items() if k != "feedback_sign"}
    np.savez(tmp_path / "old.npz", **arrays)
    with pytest.warns(ControllerFileWarning, match=r"old\.npz: no feedback_sign array; taken as feedback_sign = 1") as rec:
        back = rc.load_controller(tmp_path / "old.npz")
    assert len(rec) == 1 and "add feedback_sign = 1" in str(rec[0].message)
    np.testing.assert_array_equal(back.C, K.C)  # +1: not negated
    G = small_network().subsystem  # sizes that do not fit: the refusal alone, no warning before it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ShapeError, match="expected"):
            rc.load_controller(tmp_path / "old.npz", G)


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    """A small case whose subsystem file names its signals (labels_<group>), designed by retrofit design."""
    tmp = tmp_path_factory.mktemp("labelled")
    case = small_case(tmp, 'kind = "static"', 'method = "hinf"\nalpha = 0.2')
    G = small_network().subsystem
    labels = {f"labels_{g}": np.array([f"{g}{i} [pu]" for i in range(len(G.labels[g]))]) for g in G.labels}
    np.savez(tmp / "subsystem.npz", **subsystem_arrays(G), **labels)
    assert cli.main(["design", str(case), "--out", str(tmp / "d"), "--no-figures"]) == 0
    return case, tmp / "d", {k.removeprefix("labels_"): list(v) for k, v in labels.items()}


def test_design_writes_the_case_signal_names_and_check_matches_them(designed, tmp_path, capsys):
    case, out, labels = designed
    want_in = labels["y"] + labels["w"] + labels["v"]
    for name in ("controller.npz", "controller.mat"):
        names = read_labels(out / name, ("inputs", "outputs"))
        assert names == {"inputs": want_in, "outputs": labels["u"]}, name
    K = rc.load_controller(out / "controller.npz")
    rev = LTI(K.A, K.B[:, ::-1], K.C, K.D[:, ::-1], inputs=K.inputs[::-1], outputs=K.outputs)
    rc.save_controller(tmp_path / "reversed.npz", rev)
    runs = []
    for f in (out / "controller.npz", tmp_path / "reversed.npz"):
        code, text, err = run_cli(["check", case, "--controller", f, "--environments", "3"], capsys)
        runs.append((code, text.splitlines()[:-1], err))  # the last line holds the time
    assert runs[0] == runs[1] and runs[0][0] == 0 and not runs[0][2]


def test_check_prints_the_missing_sign_warning_once(designed, tmp_path, capsys):
    case, out, _ = designed
    with np.load(out / "controller.npz") as f:
        np.savez(tmp_path / "nosign.npz", **{k: f[k] for k in f.files if k != "feedback_sign"})
    code, text, err = run_cli(["check", case, "--controller", tmp_path / "nosign.npz", "--environments", "2"], capsys)
    lines = err.strip().splitlines()
    assert code == 0 and "PASS" in text, (text, err)
    assert len(lines) == 1 and lines[0].startswith("retrofit: warning: "), err
    assert "nosign.npz: no feedback_sign array; taken as feedback_sign = 1" in lines[0]
    assert lines[0].endswith("(ControllerFileWarning)")
