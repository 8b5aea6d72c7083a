"""Hostile input, round 3 (issue 23): classes 2, 3, 5, 6, 7 and 8 of the issue, through the CLI and the API.

2 no output resolves to one of the run's inputs; 3 one reader of controller files (``feedback_sign`` in the
several-operator check too); 5 every option refused before the work; 6 one exit-code mapping (streams that
cannot be written, NUL characters, negative seeds, ``grid contingencies``); 7 operator names that become file
names; 8 messages.  The earlier rounds are in test_hostile_input.py.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from case_files import GOOD_METHOD, GOOD_MODEL, one_line_refusal, small_case
from case_files import run_cli as run
from retrofit_control import cli

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def retrofit(*argv, env=None, cwd=None, **kw) -> subprocess.CompletedProcess:
    """The ``retrofit`` command in a subprocess (for streams, encodings and exit codes of the interpreter)."""
    kw.setdefault("stdout", subprocess.PIPE)
    kw.setdefault("stderr", subprocess.PIPE)
    return subprocess.run([sys.executable, "-m", "retrofit_control.cli", *map(str, argv)], text=True,
                          env={**os.environ, **(env or {})}, cwd=cwd, timeout=600, **kw)


@pytest.fixture(scope="module")
def designed(tmp_path_factory) -> tuple[Path, Path]:
    """The small case and its designed controller folder."""
    folder = tmp_path_factory.mktemp("case")
    case = small_case(folder, GOOD_MODEL, GOOD_METHOD)
    assert cli.main(["design", str(case), "--out", str(folder / "out"), "--no-figures"]) == 0
    return case, folder / "out"


@pytest.fixture(scope="module")
def operators(tmp_path_factory) -> tuple[Path, Path]:
    """The three-operator example case (west, east, north) and its designed controllers."""
    folder = tmp_path_factory.mktemp("operators") / "case"
    shutil.copytree(EXAMPLES / "operators", folder)
    out = folder.parent / "design"
    assert cli.main(["design", str(folder / "case.toml"), "--out", str(out), "--no-figures"]) == 0
    return folder / "case.toml", out


def _with_sign(src: Path, dst: Path, sign, *, negate: bool = False) -> Path:
    with np.load(src) as f:
        arrays = dict(f)
    if negate:
        arrays["C"], arrays["D"] = -arrays["C"], -arrays["D"]
    if sign is None:
        arrays.pop("feedback_sign", None)
    else:
        arrays["feedback_sign"] = np.array(sign)
    np.savez(dst, **arrays)
    return dst


# ------------------------------------------------------------------ 3. one reader of controller files
def test_several_operator_check_reads_feedback_sign(operators, tmp_path, capsys):
    case, out = operators
    names = ("west", "east", "north")
    good = [out / f"controller_{n}.npz" for n in names]
    flipped = [_with_sign(out / f"controller_{n}.npz", tmp_path / f"neg_{n}.npz", -1) for n in names]
    negated = [_with_sign(out / f"controller_{n}.npz", tmp_path / f"man_{n}.npz", None, negate=True) for n in names]

    def check(files):
        argv = ["check", case, "--environments", "2"]
        for f in files:
            argv += ["--controller", f]
        return run(argv, capsys)

    rc, outp, _ = check(good)
    assert rc == 0 and "PASS" in outp
    rc_flip, out_flip, _ = check(flipped)  # a -1 file is negated on reading ...
    rc_neg, out_neg, _ = check(negated)  # ... so it is judged as the controller with C, D negated
    assert rc_flip == rc_neg == 1 and "FAIL" in out_flip
    assert out_flip.splitlines()[1:-1] == out_neg.splitlines()[1:-1]  # the same table (file names aside)
    bad = _with_sign(out / "controller_west.npz", tmp_path / "two_west.npz", 2)
    rc, _, err = check([bad, *good[1:]])
    one_line_refusal(rc, err, "two_west.npz", "operator west", "feedback_sign must be +1")


# ------------------------------------------------------------------ 2. no output resolves to an input
@pytest.fixture(scope="module")
def data_file(tmp_path_factory) -> Path:
    from identification_cases import random_env, sampled_response

    folder = tmp_path_factory.mktemp("data")
    env = random_env(3)
    w = np.random.default_rng(4).standard_normal((300, 3))
    np.savez(folder / "data.npz", w=w, v=sampled_response(env, w, 0.1, "foh"), dt=0.1)
    return folder / "data.npz"


def _unchanged(path: Path, before: bytes) -> None:
    assert path.read_bytes() == before


@pytest.mark.parametrize("how", ["itself", "symlink", "hard link", "relative"])
def test_identify_never_writes_over_its_data(tmp_path, capsys, data_file, how, monkeypatch):
    data = tmp_path / "data.npz"
    shutil.copy(data_file, data)
    before = data.read_bytes()
    out = {"itself": data, "symlink": tmp_path / "link.npz", "hard link": tmp_path / "hard.npz",
           "relative": Path("sub/../data.npz")}[how]
    if how == "symlink":
        os.symlink(data, out)
    if how == "hard link":
        os.link(data, out)
    monkeypatch.chdir(tmp_path)
    rc, _, err = run(["identify", data, "--order", "2", "--out", out], capsys)
    one_line_refusal(rc, err, f"--out {out}", "an input of this run")
    _unchanged(data, before)


@pytest.mark.parametrize("target", ["controller", "case", "subsystem", "environment", "case through a link"])
def test_check_json_never_writes_over_an_input(tmp_path, capsys, target):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    assert cli.main(["design", str(case), "--out", str(tmp_path / "out"), "--no-figures"]) == 0
    capsys.readouterr()
    K = tmp_path / "out" / "controller.npz"
    json_target = {"controller": K, "case": case, "subsystem": tmp_path / "subsystem.npz",
                   "environment": tmp_path / "environment.mat", "case through a link": tmp_path / "c.json"}[target]
    if target == "case through a link":
        os.symlink(case, json_target)
    before = {p: p.read_bytes() for p in (case, K, tmp_path / "subsystem.npz", tmp_path / "environment.mat")}
    rc, _, err = run(["check", case, "--controller", K, "--environments", "1", "--json", json_target], capsys)
    one_line_refusal(rc, err, f"--json {json_target}", "an input of this run")
    for p, b in before.items():
        _unchanged(p, b)


def test_several_operator_check_json_never_writes_over_a_controller(operators, capsys):
    case, out = operators
    K = out / "controller_east.npz"
    before = K.read_bytes()
    rc, _, err = run(["check", case, "--controller", f"east={K}", "--environments", "1", "--json", K], capsys)
    one_line_refusal(rc, err, "--json", "an input of this run")
    _unchanged(K, before)
    rest = case.parent / "rest.npz"
    rc, _, err = run(["check", case, "--controller", f"east={K}", "--json", rest], capsys)
    one_line_refusal(rc, err, "rest.npz", "an input of this run")


def test_design_never_replaces_a_folder_holding_its_inputs(tmp_path, capsys):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    (tmp_path / "out").mkdir()
    shutil.move(tmp_path / "subsystem.npz", tmp_path / "out" / "controller.npz")  # a name design writes
    case.write_text(case.read_text().replace('"subsystem.npz"', '"out/controller.npz"'))
    before = (tmp_path / "out" / "controller.npz").read_bytes()
    rc, _, err = run(["design", case, "--out", tmp_path / "out", "--no-figures"], capsys)
    one_line_refusal(rc, err, "--out", "controller.npz", "an input of this run")
    _unchanged(tmp_path / "out" / "controller.npz", before)


@pytest.fixture(scope="module")
def grid_design(tmp_path_factory) -> Path:
    """Generator 9 of the IEEE 68-bus grid: the exported case and its design."""
    root = tmp_path_factory.mktemp("grid")
    assert cli.main(["grid", "export", "ieee68", "--generator", "9", "--out", str(root / "case")]) == 0
    assert cli.main(["design", str(root / "case" / "case.toml"), "--out", str(root / "design"), "--no-figures"]) == 0
    return root


def _grid_folder(tmp_path: Path) -> Path:
    from retrofit_control.model.power.grid import builtin_grid_folder

    folder = tmp_path / "grid"
    shutil.copytree(builtin_grid_folder("ieee68"), folder)
    return folder


@pytest.mark.parametrize("target", ["controller", "simple beside it", "a grid CSV file"])
def test_grid_contingencies_json_never_writes_over_an_input(tmp_path, capsys, grid_design, target):
    K = tmp_path / "controller.npz"
    shutil.copy(grid_design / "design" / "controller.npz", K)
    shutil.copy(grid_design / "design" / "simple_controller.npz", tmp_path / "simple_controller.npz")
    grid = _grid_folder(tmp_path)
    json_target = {"controller": K, "simple beside it": tmp_path / "simple_controller.npz",
                   "a grid CSV file": grid / "bus.csv"}[target]
    before = json_target.read_bytes()
    rc, _, err = run(["grid", "contingencies", grid, "--generator", "9", "--controller", K, "--json", json_target],
                     capsys)
    one_line_refusal(rc, err, f"--json {json_target}", "an input of this run")
    _unchanged(json_target, before)


def test_grid_export_and_study_never_replace_the_grid_folder(tmp_path, capsys, monkeypatch):
    grid = _grid_folder(tmp_path)
    monkeypatch.setattr("retrofit_control.workflows.grid.study.run_study", _never)
    for argv in (["grid", "export", grid, "--generator", "9", "--out", grid],
                 ["grid", "study", grid, "--out", grid, "--quick"]):
        rc, _, err = run(argv, capsys)
        one_line_refusal(rc, err, f"--out {grid}", "an input of this run")
    assert sorted(p.name for p in grid.iterdir()) == sorted(p.name for p in _grid_folder(tmp_path / "again").iterdir())


def _never(*args, **kwargs):
    raise AssertionError("the work started although an option was bad")


# ------------------------------------------------------------------ 5. every option refused before the work
STUDIES = {
    "operators": (["operators", "--quick"], "retrofit_control.workflows.operators.run_operators_study"),
    "grid study": (["grid", "study", "ieee68", "--quick"], "retrofit_control.workflows.grid.study.run_study"),
    "topologies": (["topologies", "--quick"], "retrofit_control.workflows.topologies.run_topology_study"),
}


def _read_only(monkeypatch, folder: Path) -> None:
    """``folder`` as a read-only folder (the tests may run as root, for whom every folder is writable)."""
    real_access = os.access

    def access(path, mode, *args, **kwargs):
        if os.path.realpath(path) == os.path.realpath(folder) and mode & os.W_OK:
            return False
        return real_access(path, mode, *args, **kwargs)

    monkeypatch.setattr(os, "access", access)


@pytest.mark.parametrize("out", ["foreign file", ".", "..", "read-only", "read-only parent"])
@pytest.mark.parametrize("verb", list(STUDIES))
def test_studies_check_out_before_computing(tmp_path, capsys, monkeypatch, verb, out):
    argv, work = STUDIES[verb]
    monkeypatch.setattr(work, _never)
    monkeypatch.chdir(tmp_path)
    folder = tmp_path / "results"
    folder.mkdir()
    target = {"foreign file": folder, ".": Path("."), "..": Path(".."), "read-only": folder,
              "read-only parent": folder / "new"}[out]
    if out == "foreign file":
        (folder / "notes.txt").write_text("mine")
    if out == "read-only":
        _read_only(monkeypatch, folder)
    if out == "read-only parent":
        _read_only(monkeypatch, folder)
    words = {"foreign file": "notes.txt", ".": "working folder", "..": "working folder", "read-only": "read-only",
             "read-only parent": "read-only"}[out]
    rc, _, err = run([*argv, "--out", target], capsys)
    one_line_refusal(rc, err, f"--out {target}", words)
    assert [p.name for p in folder.iterdir()] == (["notes.txt"] if out == "foreign file" else [])


def test_grid_export_alpha_outside_the_range_design_accepts(tmp_path, capsys, monkeypatch):
    from retrofit_control.defaults import RANGES

    monkeypatch.setattr("retrofit_control.workflows.grid.export.export_case", _never)
    lo, hi = RANGES["alpha"]
    for alpha in ("1e300", "1e-300", "0", "-1", "nan", "inf"):
        rc, _, err = run(["grid", "export", "ieee68", "--generator", "9", "--out", tmp_path / "x", "--alpha", alpha],
                         capsys)
        one_line_refusal(rc, err, "--alpha", f"{lo:g}", f"{hi:g}")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("option", [["--z", "omega", "omega"], ["--y", "delta", "delta"], ["--y", "delta", "omega",
                                                                                          "delta"]])
def test_grid_export_refuses_a_state_named_twice(tmp_path, capsys, option):
    rc, _, err = run(["grid", "export", "ieee68", "--generator", "9", "--out", tmp_path / "x", *option], capsys)
    one_line_refusal(rc, err, option[0], "given twice")
    assert not (tmp_path / "x").exists()


def test_split_at_generator_refuses_a_state_named_twice():
    from retrofit_control.errors import ShapeError
    from retrofit_control.workflows.grid.export import grid_split

    with pytest.raises(ShapeError, match="given twice"):
        grid_split("ieee68", 9, z=("omega", "omega"))


@pytest.mark.parametrize("gamma_start", [1e-100, 1e-300, 1e-3, 1e3, 1e300])
def test_design_hinf_from_any_gamma_start_in_its_range(gamma_start):
    from case_files import small_network
    from retrofit_control.synthesis.hinf import design_hinf

    G = small_network().subsystem
    ref = design_hinf(G, None).gamma
    K = design_hinf(G, None, gamma_start=gamma_start)
    assert K.gamma == pytest.approx(ref, rel=2e-3)


def test_check_with_nothing_to_check_is_refused(tmp_path, capsys, designed):
    from retrofit_control.errors import ParameterError
    from retrofit_control.files.case import load_case
    from retrofit_control.workflows.check import check_controller

    case, out = designed
    bare = tmp_path / "bare.toml"  # the same case without [environment]
    bare.write_text(case.read_text().replace('[environment]\nfile = "environment.mat"\n', "").replace(
        '"subsystem.npz"', f'"{case.parent / "subsystem.npz"}"').replace(GOOD_MODEL, 'kind = "none"'))
    rc, outp, err = run(["check", bare, "--controller", out / "controller.npz", "--environments", "0"], capsys)
    one_line_refusal(rc, err, "--environments 0", "nothing would be checked")
    assert "PASS" not in outp
    with pytest.raises(ParameterError, match="nothing would be checked"):
        check_controller(load_case(bare), out / "controller.npz", 0)
    # with the case's environment, 0 random ones still check one loop
    rc, outp, _ = run(["check", case, "--controller", out / "controller.npz", "--environments", "0"], capsys)
    assert rc == 0 and "all 1 admissible" in outp


# ------------------------------------------------------------------ 6. one exit-code mapping
@pytest.mark.parametrize("argv", [["grid", "export", "ieee68", "--generator", "9", "--model", "identified"],
                                  ["topologies", "--quick"]])
def test_a_negative_seed_is_bad_input(tmp_path, capsys, monkeypatch, argv):
    monkeypatch.setattr("retrofit_control.workflows.topologies.run_topology_study", _never)
    rc, _, err = run([*argv, "--out", tmp_path / "x", "--seed", "-1"], capsys)
    one_line_refusal(rc, err, "--seed", "from 0 to")


def test_a_nul_in_a_case_file_path_is_bad_input(tmp_path, capsys, designed):
    case, out = designed
    bad = tmp_path / "nul.toml"
    bad.write_text(case.read_text().replace('"subsystem.npz"', '"sub\\u0000system.npz"'))
    rc, _, err = run(["check", bad, "--controller", out / "controller.npz", "--environments", "1"], capsys)
    one_line_refusal(rc, err, "[subsystem] file", "NUL")


def test_a_nul_in_an_operator_name_is_bad_input(operators, tmp_path, capsys):
    case, _ = operators
    bad = case.parent / "nul.toml"
    bad.write_text(case.read_text().replace('name = "west"', 'name = "we\\u0000st"'))
    rc, _, err = run(["design", bad, "--out", tmp_path / "o", "--no-figures"], capsys)
    one_line_refusal(rc, err, "name =", "letters")


@pytest.mark.slow
def test_an_ascii_stdout_prints_the_verdict(tmp_path, designed):
    case, out = designed
    r = retrofit("check", case, "--controller", out / "controller.npz", "--environments", "1",
                 env={"PYTHONIOENCODING": "ascii"})
    assert r.returncode == 0 and "PASS" in r.stdout and "Traceback" not in r.stderr, r.stderr
    assert "\\u03bb" in r.stdout  # λ, escaped
    r = retrofit("design", case, "--out", tmp_path / "d", "--no-figures", env={"PYTHONIOENCODING": "ascii"})
    assert r.returncode == 0 and "wrote" in r.stdout and not r.stderr.strip(), r.stderr
    assert (tmp_path / "d" / "controller.npz").is_file()


@pytest.mark.slow
def test_a_full_stdout_is_named(tmp_path, designed):
    case, _ = designed
    with open("/dev/full", "w") as full:
        r = retrofit("design", case, "--out", tmp_path / "d", "--no-figures", stdout=full, stderr=subprocess.PIPE)
    line = one_line_refusal(r.returncode, r.stderr, "standard output", "No space left on device")
    assert "Exception ignored" not in r.stderr, line
    with open("/dev/full", "w") as full:  # --help leaves through SystemExit: the same line, not the interpreter's
        r = retrofit("--help", stdout=full, stderr=subprocess.PIPE)
    one_line_refusal(r.returncode, r.stderr, "standard output", "No space left on device")


def test_a_closed_stderr_never_moves_errors_to_stdout(tmp_path, designed):
    case, _ = designed
    r = subprocess.run([sys.executable, "-m", "retrofit_control.cli", "check", str(case), "--controller",
                        str(tmp_path / "missing.npz")], stdout=subprocess.PIPE, preexec_fn=lambda: os.close(2),
                       timeout=300)
    assert r.returncode == 2 and r.stdout == b""


@pytest.mark.slow
def test_grid_contingencies_with_unstable_loops_fails_with_a_line(tmp_path, capsys, grid_design):
    """Exit 1 (the check's FAIL) and one line on stderr; a feedback_sign = -1 file is judged as the same controller
    with C and D negated (one reader of controller files)."""
    K = grid_design / "design" / "controller.npz"
    flipped = _with_sign(K, tmp_path / "flipped.npz", -1)
    negated = _with_sign(K, tmp_path / "negated.npz", 1, negate=True)  # stated: no missing-sign warning
    results = []
    for f in (flipped, negated):
        rc, outp, err = run(["grid", "contingencies", "ieee68", "--generator", "9", "--controller", f, "--simple", K,
                             "--load-step", "0"], capsys)
        line = one_line_refusal(rc, err, "FAIL", "unstable", code=1)
        results.append((outp.splitlines()[:-1], line))
    assert results[0] == results[1]


# ------------------------------------------------------------------ 7. operator names become file names
@pytest.mark.parametrize("name", ["a/b", "../../x", "a\\nb", "", ".hidden", "-x", "a=b", "é", "x" * 65])
def test_operator_names_that_are_no_file_names_are_refused_at_load(operators, tmp_path, capsys, name, monkeypatch):
    from retrofit_control.errors import ConfigError
    from retrofit_control.files.multi_case import load_multi_case

    case, _ = operators
    bad = case.parent / "bad_name.toml"
    bad.write_text(case.read_text().replace('name = "west"', f'name = "{name}"'), encoding="utf-8")
    with pytest.raises(ConfigError, match="letters A-Z a-z, digits"):
        load_multi_case(bad)
    monkeypatch.setattr("retrofit_control.workflows.operators.case.design_multi_case", _never)
    rc, _, err = run(["design", bad, "--out", tmp_path / "o", "--no-figures"], capsys)
    one_line_refusal(rc, err, "[[operator]] 1", "name =", "'-' and '.'")
    assert not (tmp_path / "o").exists() and not (tmp_path.parent / "x").exists()


def test_good_operator_names_still_load(operators):
    from retrofit_control.files.multi_case import load_multi_case

    case, _ = operators
    good = case.parent / "good_name.toml"
    good.write_text(case.read_text().replace('name = "west"', 'name = "West_1.a-b"'), encoding="utf-8")
    assert load_multi_case(good).names[0] == "West_1.a-b"


# ------------------------------------------------------------------ 8. messages
@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_a_grid_table_that_is_not_a_regular_file_is_named(tmp_path, capsys, kind):
    grid = _grid_folder(tmp_path)
    (grid / "bus.csv").unlink()
    os.mkfifo(grid / "bus.csv") if kind == "fifo" else (grid / "bus.csv").mkdir()
    rc, _, err = run(["grid", "export", grid, "--generator", "9", "--out", tmp_path / "x"], capsys)
    one_line_refusal(rc, err, "bus.csv", "not a regular file", "named pipe" if kind == "fifo" else "folder")


def test_absolute_paths_are_printed_as_given(tmp_path, capsys, monkeypatch):
    deep = tmp_path / "a" / "b" / "c"
    deep.mkdir(parents=True)
    monkeypatch.chdir(deep)
    rc, _, err = run(["identify", "/dev/zero", "--order", "2", "--out", "m.npz"], capsys)
    line = one_line_refusal(rc, err, "/dev/zero", "character device")
    assert "../" not in line
    from retrofit_control.files.paths import display_path

    assert display_path("/dev/zero") == "/dev/zero" and display_path("x/./y") == "x/y"


def test_an_unknown_operator_name_is_named(operators, capsys):
    case, out = operators
    rc, _, err = run(["check", case, "--controller", f"nosuch={out / 'controller_west.npz'}"], capsys)
    one_line_refusal(rc, err, "no operator named 'nosuch'", "west, east, north")


def test_a_subsystem_without_disturbance_input_is_named(tmp_path, capsys):
    from case_files import small_network, subsystem_arrays
    from retrofit_control.errors import ShapeError
    from retrofit_control.model.systems import Subsystem
    from retrofit_control.synthesis.h2 import design_h2
    from retrofit_control.synthesis.hinf import design_hinf

    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    arrays = subsystem_arrays(small_network().subsystem)
    arrays["W"] = arrays["W"][:, :0]
    np.savez(tmp_path / "subsystem.npz", **arrays)
    rc, _, err = run(["design", case, "--out", tmp_path / "o", "--no-figures"], capsys)
    line = one_line_refusal(rc, err, "no disturbance input d", "W has 0 columns")
    assert "no stabilizing controller" not in line
    G = Subsystem(**arrays)
    for design in (design_hinf, design_h2):
        with pytest.raises(ShapeError, match="no disturbance input d"):
            design(G, None)


@pytest.mark.parametrize("dt", ["0.1", b"0.1", [0.1], None, True, object()])
def test_identify_environment_refuses_a_dt_that_is_no_number(dt):
    from retrofit_control.envmodels.identification import identify_environment
    from retrofit_control.errors import ParameterError

    w = np.random.default_rng(0).standard_normal((200, 2))
    with pytest.raises(ParameterError, match="dt must be a number"):
        identify_environment(w, w[:, ::-1].copy(), dt, order=2)


def test_paper_network_takes_the_edge_string():
    from retrofit_control.errors import TopologyError
    from retrofit_control.model.oscillators import paper_network

    text = "1-2,2-3,3-4,4-5,5-6,1-6,2-5"
    a = paper_network(4.0, subsystem_edges=text)
    b = paper_network(4.0, subsystem_edges=[(1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (1, 6), (2, 5)])
    np.testing.assert_array_equal(a.subsystem.A, b.subsystem.A)
    with pytest.raises(TopologyError, match="of the form i-j"):
        paper_network(4.0, subsystem_edges="1-2,2-x")


def test_grid_study_counts_every_file_it_wrote(tmp_path, capsys, monkeypatch):
    """The figures' PDF copies are counted too ("wrote 8 files" for 13)."""
    from retrofit_control.reporting import grid_report

    def figures(results, folder):
        names = []
        for stem in ("grid_errors", "grid_performance"):
            for ext in ("png", "pdf"):
                (folder / f"{stem}.{ext}").write_bytes(b"figure")
            names.append(f"{stem}.png")
        return names

    monkeypatch.setattr("retrofit_control.workflows.grid.study.run_study",
                        lambda *a, **k: {"timing": {"total_seconds": 0.0}, "_arrays": {"t": np.zeros(2)}})
    monkeypatch.setattr(grid_report, "draw_figures", figures)
    monkeypatch.setattr(grid_report, "report_markdown", lambda *a: "# report\n")
    rc, outp, _ = run(["grid", "study", "ieee68", "--out", tmp_path / "s", "--quick"], capsys)
    n = len(list((tmp_path / "s").iterdir()))
    assert rc == 0 and n == 7 and f"wrote {n} files" in outp
