"""Signals (issue 12, class 3): SIGTERM cleans up like Ctrl-C (no ``.partial`` staging folder, the old output
folder untouched), worker processes die with the parent, and Ctrl-C never prints a worker's traceback.

Each case runs ``retrofit`` in a subprocess (its own session, so that a Ctrl-C can be sent to its whole
process group as a terminal does), signals it at a chosen moment and then checks the folder and that no
process it started is left.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from case_files import small_case

pytestmark = [pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc (Linux)"),
              pytest.mark.slow]  # subprocesses timed against signals: about a minute, and sensitive to load

GOOD_MODEL = 'kind = "balanced_truncation"\norder = 2'
GOOD_METHOD = 'method = "hinf"\nalpha = 0.2'


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    fields = fh.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry))
    return out


def _descendants(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        kids = _children(todo.pop())
        found += kids
        todo += kids
    return found


def _alive(pids: list[int]) -> list[int]:
    alive = []
    for p in pids:
        try:
            with open(f"/proc/{p}/stat") as fh:
                if fh.read().rsplit(")", 1)[1].split()[0] != "Z":
                    alive.append(p)
        except OSError:
            pass
    return alive


def _wait_gone(pids: list[int], timeout: float = 15.0) -> list[int]:
    end = time.monotonic() + timeout
    while _alive(pids) and time.monotonic() < end:
        time.sleep(0.1)
    return _alive(pids)


def _start(argv: list, cwd: Path, script: str | None = None) -> subprocess.Popen:
    cmd = [sys.executable, "-c", script] if script else [sys.executable, "-m", "retrofit_control.cli", *map(str, argv)]
    return subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)


def _wait_for(predicate, p: subprocess.Popen, timeout: float = 120.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and p.poll() is None:
        if predicate():
            return True
        time.sleep(0.02)
    return False


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _workers_started(p: subprocess.Popen):
    return lambda: len(_descendants(p.pid)) >= 2


# --------------------------------------------------------------------------- reproduce, --jobs 2
@pytest.mark.parametrize("moment", ["startup", "workers started", "sweep running"])
def test_sigterm_during_reproduce_stops_everything(tmp_path, moment):
    p = _start(["reproduce", "--quick", "--jobs", "2", "--out", "out"], tmp_path)
    if moment == "startup":
        time.sleep(0.3)
    else:
        assert _wait_for(_workers_started(p), p), "the workers never started"
        if moment == "sweep running":
            time.sleep(2.0)
    procs = _descendants(p.pid)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 143, err.decode()
    assert err.decode().strip().splitlines()[-1] == "retrofit: terminated"
    assert "Traceback" not in err.decode()
    assert _wait_gone(procs) == [], "worker processes outlived the parent"
    assert not (tmp_path / "out").exists() and _leftovers(tmp_path) == []


def test_ctrl_c_stops_workers_without_their_tracebacks(tmp_path):
    p = _start(["reproduce", "--quick", "--jobs", "2", "--out", "out"], tmp_path)
    assert _wait_for(_workers_started(p), p)
    procs = _descendants(p.pid)
    os.killpg(p.pid, signal.SIGINT)  # what the terminal does: every process of the group gets it
    _, err = p.communicate(timeout=120)
    text = err.decode()
    assert p.returncode == 130, text
    assert "Traceback" not in text and "KeyboardInterrupt" not in text, text
    assert text.strip().splitlines()[-1] == "retrofit: interrupted"
    assert _wait_gone(procs) == [] and _leftovers(tmp_path) == []


@pytest.mark.slow
def test_sigterm_in_the_write_phase_of_reproduce_leaves_the_old_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "results.json").write_text('{"old": true}')
    p = _start(["reproduce", "--quick", "--jobs", "2", "--out", "out"], tmp_path)
    assert _wait_for(lambda: any(n.endswith(".partial") for n in os.listdir(tmp_path)), p, timeout=300)
    procs = _descendants(p.pid)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode in (143, 0), err.decode()  # 0: the signal came after the last file was swapped in
    assert _leftovers(tmp_path) == [] and _wait_gone(procs) == []
    names = sorted(os.listdir(out))
    if p.returncode == 143:  # interrupted before the swap: the old folder exactly
        assert names == ["results.json"] and (out / "results.json").read_text() == '{"old": true}'
    else:  # the swap had happened: the new folder whole
        assert "report.md" in names and (out / "results.json").read_text() != '{"old": true}'


# ------------------------------------------------------------------------ design, write phase
_SLOW_WRITE = textwrap.dedent(
    """
    import sys, time
    from retrofit_control import cli
    from retrofit_control.reporting import design_report

    real = design_report.atomic_write_text

    def slow(path, text, **kw):
        real(path, text, **kw)
        print("STAGED", path.parent.name, flush=True)  # inside the staging folder, before the swap
        time.sleep(30)

    design_report.atomic_write_text = slow
    sys.exit(cli.main(sys.argv[1:]))
    """
)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGHUP])
def test_a_signal_in_the_write_phase_of_design_leaves_the_old_folder_exactly(tmp_path, sig):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("old report")
    p = subprocess.Popen([sys.executable, "-c", _SLOW_WRITE, "design", str(case), "--out", str(out), "--no-figures"],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
    line = p.stdout.readline().decode()
    assert line.startswith("STAGED .out."), line + p.stderr.read().decode()
    assert any(n.endswith(".partial") for n in os.listdir(tmp_path))
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == {signal.SIGTERM: 143, signal.SIGINT: 130, signal.SIGHUP: 129}[sig], err.decode()
    assert "Traceback" not in err.decode()
    assert sorted(os.listdir(out)) == ["report.md"] and (out / "report.md").read_text() == "old report"
    assert _leftovers(tmp_path) == []


def test_signals_wait_while_a_folder_is_swapped(tmp_path):
    """SIGTERM in the held section (the swap) is delivered after it: the section completes, then exit 143."""
    script = textwrap.dedent(
        f"""
        import sys, time
        from pathlib import Path
        from retrofit_control import cli
        from retrofit_control.files.atomic import signals_held

        def run(args):
            with signals_held():
                print("HELD", flush=True)
                time.sleep(1.0)
                Path({str(tmp_path / "done")!r}).write_text("done")
            time.sleep(30)
            return 0

        from retrofit_control.cli import design
        design.run = run
        sys.exit(cli.main(["design", "x.toml", "--out", "o"]))
        """
    )
    p = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout.readline().decode().strip() == "HELD"
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err.decode()
    assert (tmp_path / "done").read_text() == "done"


def test_a_killed_runs_staging_folder_is_cleared_by_the_next_run(tmp_path):
    """SIGKILL cannot be caught: the .partial folder it leaves is removed by the next run into the same --out."""
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD)
    p = subprocess.Popen([sys.executable, "-c", _SLOW_WRITE, "design", str(case), "--out", "out", "--no-figures"],
                         cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout.readline().decode().startswith("STAGED")
    p.kill()
    p.communicate(timeout=60)
    assert any(n.endswith(".partial") for n in os.listdir(tmp_path))
    r = subprocess.run([sys.executable, "-m", "retrofit_control.cli", "design", str(case), "--out", "out",
                        "--no-figures"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert _leftovers(tmp_path) == [] and (tmp_path / "out" / "controller.npz").exists()
