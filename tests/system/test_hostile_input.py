"""Hostile input to the ``retrofit`` command (issue 12): every refusal is one line on stderr with exit 2, no
traceback, nothing written; exit 1 is only check's FAIL, anything unforeseen exits 3 with one line.

Classes (numbered as in the issue): 1 path targets, 2 output folders, 4 numeric ranges (the hang), 5 exit
codes and up-front validation, 7 vacuous or misleading results.  Memory (6) is in test_memory_limits.py,
signals (3) in test_signals.py, API parity (8) in test_api_parity.py.
"""

from __future__ import annotations

import os
import pickle
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from case_files import (
    GOOD_METHOD,
    GOOD_MODEL,
    environment_arrays,
    one_line_refusal,
    small_case,
    small_network,
    subsystem_arrays,
)
from case_files import run_cli as run
from identification_cases import random_env, sampled_response
from retrofit_control import cli


@pytest.fixture(scope="module")
def data_file(tmp_path_factory) -> Path:
    """A short identification record (w, v, dt) of a random 4-state environment."""
    folder = tmp_path_factory.mktemp("data")
    env = random_env(3)
    w = np.random.default_rng(4).standard_normal((300, 3))
    np.savez(folder / "data.npz", w=w, v=sampled_response(env, w, 0.1, "foh"), dt=0.1)
    return folder / "data.npz"


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> tuple[Path, Path]:
    """The small case and its designed controller folder."""
    folder = tmp_path_factory.mktemp("case")
    case = small_case(folder, GOOD_MODEL, GOOD_METHOD)
    assert cli.main(["design", str(case), "--out", str(folder / "out"), "--no-figures"]) == 0
    return case, folder / "out"


# ------------------------------------------------------------------------- 1. path targets
def _fifo(p):
    os.mkfifo(p)


def _folder(p):
    p.mkdir()


def _loop(p):
    os.symlink(p.name, p)


def _dangling(p):
    os.symlink("missing.bin", p)


def _socket(p):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    s.close()


def _device(p):
    try:
        os.mknod(p, 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # our own null device, in tmp_path
    except PermissionError:
        pytest.skip("creating a device node needs root")


TARGETS = {"fifo": _fifo, "folder": _folder, "symlink loop": _loop, "dangling symlink": _dangling, "socket": _socket,
           "character device": _device}


def _writer_argv(writer, target, data_file, designed):
    if writer == "identify --out":
        return ["identify", data_file, "--order", "2", "--out", target]
    case, out = designed
    if writer == "check --json":
        return ["check", case, "--controller", out / "controller.npz", "--environments", "1", "--json", target]
    return ["bench", "--quick", "--cases", "hinf_norm_closed_loop", "--json", target]


@pytest.mark.parametrize("writer", ["identify --out", "check --json", "bench --json"])
@pytest.mark.parametrize("kind", list(TARGETS))
def test_only_regular_files_are_replaced(tmp_path, capsys, data_file, designed, writer, kind):
    target = tmp_path / "target"
    TARGETS[kind](target)
    before = os.lstat(target)
    t0 = time.perf_counter()
    rc, _, err = run(_writer_argv(writer, target, data_file, designed), capsys)
    one_line_refusal(rc, err, writer.split()[1], "target")
    after = os.lstat(target)
    assert (after.st_mode, after.st_ino, after.st_rdev) == (before.st_mode, before.st_ino, before.st_rdev)
    assert time.perf_counter() - t0 < 30  # refused before the work, not after it


@pytest.mark.parametrize("writer", ["identify --out", "check --json"])
def test_new_files_follow_the_umask_and_symlinks_are_followed(tmp_path, capsys, data_file, designed, writer):
    old = os.umask(0o022)
    try:
        real = tmp_path / "real"
        real.write_text("old")
        os.chmod(real, 0o600)
        link = tmp_path / "link"
        os.symlink("real", link)
        rc, _, err = run(_writer_argv(writer, link, data_file, designed), capsys)
        assert rc == 0, err
    finally:
        os.umask(old)
    assert os.path.islink(link) and real.read_bytes() != b"old"
    assert stat.S_IMODE(os.stat(real).st_mode) == 0o644


def test_design_folder_files_follow_the_umask(designed):
    _, out = designed
    for p in out.iterdir():
        assert stat.S_IMODE(os.stat(p).st_mode) == 0o666 & ~_current_umask(), p


def _current_umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


# ------------------------------------------------------------------------ 2. output folders
def test_a_folder_entry_makes_design_refuse_before_writing_anything(tmp_path, capsys):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    out = tmp_path / "out"
    assert cli.main(["design", str(case), "--out", str(out), "--no-figures"]) == 0
    capsys.readouterr()
    (out / "report.md").unlink()
    (out / "report.md").mkdir()  # the case: a folder where design writes a file
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    rc, _, err = run(["design", case, "--out", out, "--no-figures"], capsys)
    one_line_refusal(rc, err, "--out", "report.md", "not a regular file")
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert (out / "report.md").is_dir()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out")]


def test_stale_files_do_not_survive_and_foreign_files_are_protected(tmp_path, capsys):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    out = tmp_path / "out"
    (out).mkdir()
    (out / "impulse.png").write_bytes(b"stale figure of an earlier run")
    assert cli.main(["design", str(case), "--out", str(out), "--no-figures"]) == 0
    assert not (out / "impulse.png").exists()  # replaced whole: only this run's files
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["controller.npz", "controller.mat", "simple_controller.npz", "report.json", "report.md"])
    (out / "my_notes.txt").write_text("mine")
    capsys.readouterr()
    rc, _, err = run(["design", case, "--out", out, "--no-figures"], capsys)
    one_line_refusal(rc, err, "--out", "my_notes.txt", "does not write")
    assert (out / "my_notes.txt").read_text() == "mine"


@pytest.mark.parametrize("verb", ["design", "reproduce"])
@pytest.mark.parametrize("make", ["file", "fifo", "dangling symlink"])
def test_an_out_that_is_not_a_folder_is_refused_at_once(tmp_path, capsys, verb, make):
    out = tmp_path / "out"
    {"file": lambda p: p.write_text("x"), "fifo": _fifo, "dangling symlink": _dangling}[make](out)
    argv = ["reproduce", "--quick", "--out", out] if verb == "reproduce" else [
        "design", small_case(tmp_path, GOOD_MODEL, GOOD_METHOD), "--out", out]
    t0 = time.perf_counter()
    rc, _, err = run(argv, capsys)
    one_line_refusal(rc, err, "--out", "out")
    assert time.perf_counter() - t0 < 10


def test_the_working_folder_is_refused(tmp_path, capsys, monkeypatch):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(["design", case, "--out", "."], capsys)
    one_line_refusal(rc, err, "working folder")


# ------------------------------------------------------------------ 4. numeric ranges (no hang)
@pytest.mark.parametrize(
    ("line", "key", "rng"),
    [
        ("alpha = 1e-320", "alpha", "1e-06 to 1e+06"),  # the hang: SB10FD spun for minutes
        ("alpha = 5e-324", "alpha", "1e-06 to 1e+06"),
        ("alpha = 1e-7", "alpha", "1e-06 to 1e+06"),
        ("alpha = 1e300", "alpha", "1e-06 to 1e+06"),
        ("alpha = 0.2\neps_n = 1e-320", "eps_n", "1e-08 to 1000"),
        ("alpha = 0.2\neps_x = 1e9", "eps_x", "1e-08 to 1000"),
        ("alpha = 0.2\ngap = 1e-300", "gap", "1e-09 to 0.5"),
        ("alpha = 0.2\ngap = 0.75", "gap", "1e-09 to 0.5"),
    ],
)
def test_module_controller_values_outside_their_range(tmp_path, capsys, line, key, rng):
    case = small_case(tmp_path, GOOD_MODEL, 'method = "hinf"\n' + line)
    t0 = time.perf_counter()
    rc, _, err = run(["design", case, "--out", tmp_path / "o"], capsys)
    one_line_refusal(rc, err, f"[module_controller] {key}", rng)
    assert time.perf_counter() - t0 < 10 and not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--rcond", "nan"], ["--rcond", "1e-15 to 0.5"]),
        (["--rcond", "inf"], ["--rcond"]),
        (["--rcond", "-1"], ["--rcond"]),
        (["--rcond", "1e-320"], ["--rcond"]),
        (["--rcond", "2"], ["--rcond"]),
        (["--order", "100000"], ["--order", "1 to 500"]),
        (["--max-order", "100000"], ["--max-order"]),
        (["--horizon", "100000"], ["--horizon", "1 to 1000"]),
        (["--arx-order", "100000"], ["--arx-order"]),
        (["--method", "n4sid", "--rcond", "1e-3"], ["--rcond", "era"]),
    ],
)
def test_identify_options_outside_their_range(tmp_path, capsys, data_file, extra, words):
    rc, _, err = run(["identify", data_file, *extra, "--out", tmp_path / "m.npz"], capsys)
    one_line_refusal(rc, err, *words)
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--seed", "-1"], ["--seed"]),
        (["--seed", str(2**70)], ["--seed"]),
        (["--environments", "-1"], ["--environments"]),
        (["--environments", "1000000000"], ["--environments", "0 to 10000"]),
    ],
)
def test_check_options_outside_their_range(capsys, designed, extra, words):
    case, out = designed
    rc, _, err = run(["check", case, "--controller", out / "controller.npz", *extra], capsys)
    one_line_refusal(rc, err, *words)


@pytest.mark.parametrize("jobs", ["0", "-2", "100000", str(10**20)])
@pytest.mark.parametrize("verb", ["reproduce", "bench"])
def test_jobs_far_above_the_machine(tmp_path, capsys, verb, jobs):
    argv = [verb, "--quick", "--jobs", jobs] + (["--out", tmp_path / "r"] if verb == "reproduce" else [])
    rc, _, err = run(argv, capsys)
    one_line_refusal(rc, err, "--jobs", "-1 (all cores)")


@pytest.mark.parametrize("address", ["foo", "tcp://host", "tcp://host:99999", "http://x:1", ""])
def test_bad_scheduler_addresses(tmp_path, capsys, address):
    t0 = time.perf_counter()
    rc, _, err = run(["reproduce", "--quick", "--scheduler", address, "--out", tmp_path / "r"], capsys)
    one_line_refusal(rc, err, "--scheduler", "tcp://")
    assert time.perf_counter() - t0 < 5  # refused before connecting or computing


@pytest.mark.parametrize(
    ("line", "words"),
    [
        ('method = "era"\norder = 2\nrcond = 1e-300', ["[model] rcond", "1e-15 to 0.5"]),
        ('method = "era"\norder = 2\nhorizon = 5000', ["[model] horizon", "1 to 1000"]),
        ('method = "era"\norder = 2\narx_order = 5000', ["[model] arx_order"]),
    ],
)
def test_identified_model_keys_outside_their_range(tmp_path, capsys, data_file, line, words):
    case = small_case(tmp_path, 'kind = "identified"\nfile = "data.npz"\n' + line, GOOD_METHOD)
    (tmp_path / "data.npz").write_bytes(data_file.read_bytes())
    rc, _, err = run(["design", case, "--out", tmp_path / "o"], capsys)
    one_line_refusal(rc, err, *words)


# ------------------------------------------------------------- 5. exit codes, the last resort
@pytest.mark.parametrize(
    ("exc", "code", "words"),
    [
        (ValueError("something unforeseen\nwith two lines"), 3, ["internal error", "ValueError", "with two lines"]),
        (ZeroDivisionError("x"), 3, ["internal error", "ZeroDivisionError"]),
        (MemoryError(), 3, ["out of memory"]),
        (KeyboardInterrupt(), 130, ["interrupted"]),
        (cli.Terminated(15), 143, ["terminated"]),
    ],
)
def test_the_last_resort_handler(monkeypatch, capsys, exc, code, words):
    from retrofit_control.cli import design

    def boom(args):
        raise exc

    monkeypatch.setattr(design, "run", boom)
    rc, _, err = run(["design", "x.toml", "--out", "o"], capsys)
    one_line_refusal(rc, err, *words, code=code)


def test_exit_1_belongs_to_check_only(monkeypatch, capsys):
    from retrofit_control.cli import identify

    monkeypatch.setattr(identify, "run", lambda args: 1)
    rc, _, _ = run(["identify", "x.npz", "--out", "m.npz"], capsys)
    assert rc == cli.EXIT_INTERNAL


def test_warnings_are_one_line(monkeypatch, capsys):
    import warnings

    from retrofit_control.cli import design

    def warn(args):
        warnings.warn("overflow encountered\nin matmul", RuntimeWarning, stacklevel=1)
        return 0

    monkeypatch.setattr(design, "run", warn)
    rc, _, err = run(["design", "x.toml", "--out", "o"], capsys)
    assert rc == 0 and err.strip() == "retrofit: warning: overflow encountered in matmul (RuntimeWarning)"


def test_a_closed_stdout_stops_quietly(tmp_path, designed):
    case, out = designed
    p = subprocess.Popen([sys.executable, "-m", "retrofit_control.cli", "check", str(case), "--controller",
                          str(out / "controller.npz"), "--environments", "3"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)
    p.stdout.close()  # like `retrofit check ... | head -0`
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) in (0, 141) and "Traceback" not in err, err


@pytest.mark.parametrize(
    ("arrays", "words"),
    [
        ({"w": np.ones((500, 3)), "v": np.ones((500, 3))}, ["do not excite", "constant"]),
        ({"w": np.zeros((500, 3)), "v": np.zeros((500, 3))}, ["do not excite"]),
        ({"w": np.c_[np.random.default_rng(0).standard_normal((500, 2)), np.full(500, 3.0)],
          "v": np.random.default_rng(1).standard_normal((500, 3))}, ["w channel(s) [2]"]),
        ({"w": np.random.default_rng(0).standard_normal((500, 3)), "v": np.full((500, 3), 2.0)},
         ["no response", "every v channel is constant"]),
        ({"w": np.ones((500, 3), dtype=bool), "v": np.ones((500, 3))}, ["w", "real numbers"]),
        ({"w": np.ones((500, 3)) + 0j, "v": np.ones((500, 3))}, ["w", "real numbers"]),
    ],
)
def test_degenerate_identification_data_are_refused(tmp_path, capsys, arrays, words):
    np.savez(tmp_path / "d.npz", dt=0.1, **arrays)
    rc, _, err = run(["identify", tmp_path / "d.npz", "--out", tmp_path / "m.npz"], capsys)
    one_line_refusal(rc, err, "d.npz", *words)
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.slow
@pytest.mark.parametrize("scale", [1e300, 1e-300, 1e200])
def test_identification_on_extremely_scaled_data_gives_the_same_model(tmp_path, capsys, scale):
    env = random_env(5)
    w = np.random.default_rng(6).standard_normal((600, 3))
    v = sampled_response(env, w, 0.1, "foh")
    np.savez(tmp_path / "d.npz", w=w, v=v, dt=0.1)
    np.savez(tmp_path / "s.npz", w=w * scale, v=v, dt=0.1)
    for name in ("d", "s"):
        rc, _, err = run(["identify", tmp_path / f"{name}.npz", "--order", "4", "--rcond", "1e-10", "--out",
                          tmp_path / f"m_{name}.npz"], capsys)
        assert rc == 0, err
    from retrofit_control.files.identification import load_model

    a, b = load_model(tmp_path / "m_d.npz"), load_model(tmp_path / "m_s.npz")
    om = np.logspace(-2, 1, 30)
    Ga, Gb = a.as_lti().freqresp(om), b.as_lti().freqresp(om) * scale  # G_s = G / scale
    assert np.max(np.abs(Ga - Gb)) <= 1e-6 * np.max(np.abs(Ga))


# ---------------------------------------------------------- 7. misleading messages, named right
def _npy(p):
    np.save(p.with_suffix(".npy"), np.ones(3))
    p.with_suffix(".npy").rename(p)


def _pickle(p):
    p.write_bytes(pickle.dumps({"w": [1, 2, 3]}))


def _text(p):
    p.write_text("w,v,dt\n1,2,0.1\n")


def _empty(p):
    p.write_bytes(b"")


def _objects(p):
    np.savez(p, w=np.array([object()] * 30, dtype=object), v=np.ones((30, 1)), dt=0.1)


BAD_DATA_FILES = {
    "folder": (_folder, "is a folder"),
    "fifo": (_fifo, "named pipe"),  # a reader would block forever on it
    "symlink loop": (_loop, "symbolic link loop"),
    "dangling symlink": (_dangling, "symbolic link to a missing file"),
    "a .npy file": (_npy, "single-array .npy"),
    "a pickle": (_pickle, "pickle"),
    "a text file": (_text, "not a zip archive"),
    "an empty file": (_empty, "empty file"),
    "object arrays": (_objects, "Python objects"),
}


@pytest.mark.parametrize("kind", [k for k in BAD_DATA_FILES if k != "object matrix"])
def test_bad_data_files_are_named_for_what_they_are(tmp_path, capsys, kind):
    make, words = BAD_DATA_FILES[kind]
    p = tmp_path / "data.npz"
    make(p)
    t0 = time.perf_counter()
    rc, _, err = run(["identify", p, "--out", tmp_path / "m.npz"], capsys)
    line = one_line_refusal(rc, err, "data.npz", words)
    assert "not found" not in line and "allow_pickle" not in line
    assert time.perf_counter() - t0 < 10


def _object_matrix(p):
    arrays = subsystem_arrays(small_network().subsystem)
    arrays["A"] = np.array([[object()] * 4] * 4, dtype=object)
    np.savez(p, **arrays)


BAD_DATA_FILES["object matrix"] = (_object_matrix, "Python objects")


@pytest.mark.parametrize("kind", ["folder", "fifo", "symlink loop", "a pickle", "a text file", "object matrix"])
def test_bad_matrix_files_are_named_for_what_they_are(tmp_path, capsys, kind):
    make, words = BAD_DATA_FILES[kind]
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    (tmp_path / "subsystem.npz").unlink()
    make(tmp_path / "subsystem.npz")
    rc, _, err = run(["design", case, "--out", tmp_path / "o"], capsys)
    line = one_line_refusal(rc, err, "subsystem.npz")
    assert "allow_pickle" not in line and "not found" not in line
    if kind in ("a pickle", "a text file", "object matrix"):
        assert words in line


CASE_FILES = {
    "UTF-16": ("[subsystem]\n".encode("utf-16"), "UTF-16"),
    "UTF-32": ("[subsystem]\n".encode("utf-32"), "UTF-32"),
    "Latin-1": ("# caf\xe9\n[subsystem]\n".encode("latin-1"), "not UTF-8"),
    "binary": (b"\x00\x01\x02 not text", "NUL bytes"),
    "huge": (b"#" * 2_000_001, "far more than a case file"),
    "deeply nested": (b"x = " + b"[" * 100_000 + b"]" * 100_000, "TOML syntax error"),
}


@pytest.mark.parametrize("kind", list(CASE_FILES))
def test_unreadable_case_files(tmp_path, capsys, kind):
    data, words = CASE_FILES[kind]
    (tmp_path / "case.toml").write_bytes(data)
    rc, _, err = run(["design", tmp_path / "case.toml", "--out", tmp_path / "o"], capsys)
    one_line_refusal(rc, err, "case.toml", words)


def test_a_utf8_bom_is_accepted(tmp_path, capsys):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    case.write_bytes(b"\xef\xbb\xbf" + case.read_bytes())
    assert cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--no-figures"]) == 0


@pytest.mark.parametrize("kind", ["folder", "fifo", "symlink loop"])
def test_case_file_paths_that_are_not_files(tmp_path, capsys, kind):
    p = tmp_path / "case.toml"
    BAD_DATA_FILES[kind][0](p)
    rc, _, err = run(["design", p, "--out", tmp_path / "o"], capsys)
    line = one_line_refusal(rc, err, "case.toml", BAD_DATA_FILES[kind][1])
    assert "not found" not in line


@pytest.mark.slow
@pytest.mark.parametrize("limit_bytes", [100, 3000])
@pytest.mark.parametrize("verb", ["identify", "design"])
def test_a_full_disk_names_the_file_never_the_staging_folder(tmp_path, data_file, verb, limit_bytes):
    """A file-size limit (RLIMIT_FSIZE: EFBIG, like ENOSPC) in a subprocess: the message names --out and the file."""
    import resource

    out = tmp_path / ("m.npz" if verb == "identify" else "out")
    argv = (["identify", str(data_file), "--order", "2", "--out", str(out)] if verb == "identify" else
            ["design", str(small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)), "--out", str(out), "--no-figures"])

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    r = subprocess.run([sys.executable, "-m", "retrofit_control.cli", *argv], capture_output=True, text=True,
                       preexec_fn=limit, timeout=300)
    line = one_line_refusal(r.returncode, r.stderr, f"--out {out}", "File too large")
    assert ".partial" not in line and ".tmp" not in line
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_identification_advice_names_options_that_exist(tmp_path, capsys):
    """Too short a record for the ARX order: the advice names arx_order, which both the CLI and the case have."""
    env = random_env(7)
    w = np.random.default_rng(8).standard_normal((60, 3))
    np.savez(tmp_path / "short.npz", w=w, v=sampled_response(env, w, 0.1, "foh"), dt=0.1)
    rc, _, err = run(["identify", tmp_path / "short.npz", "--arx-order", "30", "--out", tmp_path / "m.npz"], capsys)
    line = one_line_refusal(rc, err, "arx_order", "--arx-order")
    parser = cli.build_parser()
    helps = parser._subparsers._group_actions[0].choices["identify"].format_help()
    assert "--arx-order" in helps and "--horizon" in helps
    from retrofit_control.files.model_kinds import IDENTIFIED_KEYS

    assert {"arx_order", "horizon"} <= set(IDENTIFIED_KEYS)
    assert "--horizon" in line or "horizon" not in line


def test_environment_rescaled_by_1e150_is_still_admissible(tmp_path, capsys):
    """B × 1e150 and C × 1e-150: the same environment; the case loads and check passes as for the original."""
    net = small_network()
    env = environment_arrays(net.environment)
    env["B"], env["C"] = env["B"] * 1e150, env["C"] * 1e-150
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    np.savez(tmp_path / "scaled.npz", **env)
    case.write_text(case.read_text().replace("environment.mat", "scaled.npz"))
    out = tmp_path / "o"
    rc, stdout, err = run(["design", case, "--out", out, "--no-figures"], capsys)
    assert rc == 0, err
    rc, stdout, err = run(["check", case, "--controller", out / "controller.npz", "--environments", "3"], capsys)
    assert rc == 0 and "PASS" in stdout, stdout + err


def test_badly_scaled_subsystem_is_not_called_unstabilizable(tmp_path, capsys):
    """G with its states scaled by 10^±60: the same subsystem; the design succeeds (no 'not stabilizable')."""
    net = small_network()
    G = net.subsystem
    t = 10.0 ** np.array([60.0, -60.0, 30.0, -45.0])
    sub = subsystem_arrays(G)
    sub["A"] = G.A * (t[None, :] / t[:, None])
    for k in ("B", "L", "W"):
        sub[k] = sub[k] / t[:, None]
    for k in ("Gamma", "S", "C"):
        sub[k] = sub[k] * t[None, :]
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    np.savez(tmp_path / "subsystem.npz", **sub)
    rc, stdout, err = run(["design", case, "--out", tmp_path / "o", "--no-figures"], capsys)
    assert rc == 0 and "stable=True" in stdout, err


@pytest.mark.parametrize("dt", [1e-300, 5e-324, 1e300])
def test_a_sample_time_outside_its_range_is_refused(tmp_path, capsys, dt):
    w = np.random.default_rng(0).standard_normal((300, 3))
    np.savez(tmp_path / "d.npz", w=w, v=w @ np.ones((3, 3)), dt=dt)
    rc, _, err = run(["identify", tmp_path / "d.npz", "--out", tmp_path / "m.npz"], capsys)
    one_line_refusal(rc, err, "d.npz", "dt", "1e-12 to 1e+12")
