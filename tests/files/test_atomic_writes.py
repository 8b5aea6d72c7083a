"""The shared writer (files/atomic.py): only regular files are replaced, modes follow the umask, output
folders are swapped in whole, failures name the user's path and leave nothing behind (issue 12, classes 1, 2, 7)."""

from __future__ import annotations

import errno
import os
import socket
import stat
from pathlib import Path

import pytest

from retrofit_control.errors import InputFileError, OutputFileError
from retrofit_control.files import atomic
from retrofit_control.files.atomic import (
    atomic_write_bytes,
    atomic_write_text,
    check_output_dir,
    output_file_target,
    staged_directory,
)


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _mode(p: Path) -> int:
    return stat.S_IMODE(os.lstat(p).st_mode)


# ------------------------------------------------------------------------------ file targets
def _make_fifo(p: Path) -> None:
    os.mkfifo(p)


def _make_dir(p: Path) -> None:
    p.mkdir()


def _make_socket(p: Path) -> None:
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(p))
    s.close()


def _make_loop(p: Path) -> None:
    os.symlink(p.name, p)


def _make_dangling(p: Path) -> None:
    os.symlink("nowhere.bin", p)


def _make_link_to_fifo(p: Path) -> None:
    os.mkfifo(p.parent / "pipe")
    os.symlink("pipe", p)


def _make_link_to_dir(p: Path) -> None:
    (p.parent / "sub").mkdir()
    os.symlink("sub", p)


def _make_device(p: Path) -> None:
    try:
        os.mknod(p, 0o600 | stat.S_IFCHR, os.makedev(1, 3))  # a null device of our own, in tmp_path
    except PermissionError:
        pytest.skip("creating a device node needs root")


NOT_REGULAR = {
    "folder": (_make_dir, "is a folder"),
    "fifo": (_make_fifo, "named pipe"),
    "socket": (_make_socket, "socket"),
    "symlink loop": (_make_loop, "symbolic link loop"),
    "dangling symlink": (_make_dangling, "symbolic link to a missing file"),
    "symlink to a fifo": (_make_link_to_fifo, "named pipe"),
    "symlink to a folder": (_make_link_to_dir, "is a folder"),
    "character device": (_make_device, "character device"),
}


@pytest.mark.parametrize("kind", list(NOT_REGULAR))
def test_a_target_that_is_not_a_regular_file_is_refused_and_untouched(tmp_path, kind):
    make, words = NOT_REGULAR[kind]
    target = tmp_path / "target.bin"
    make(target)
    before = os.lstat(target)
    with pytest.raises(OutputFileError) as info:
        atomic_write_bytes(target, b"new", label="--out target.bin")
    msg = str(info.value)
    assert msg.startswith("--out target.bin: ") and words in msg and "\n" not in msg
    after = os.lstat(target)
    assert (after.st_mode, after.st_ino, after.st_size) == (before.st_mode, before.st_ino, before.st_size)
    assert _leftovers(tmp_path) == []
    with pytest.raises(OutputFileError):  # the pre-flight check says the same
        output_file_target(target, "--out target.bin")


def test_a_symlink_to_a_regular_file_is_followed_and_kept(tmp_path, umask022):
    real = tmp_path / "real.npz"
    real.write_bytes(b"old")
    link = tmp_path / "link.npz"
    os.symlink("real.npz", link)
    atomic_write_bytes(link, b"new")
    assert os.path.islink(link) and os.readlink(link) == "real.npz"
    assert real.read_bytes() == b"new" and _mode(real) == 0o644


@pytest.mark.parametrize(("mask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_modes_follow_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        atomic_write_text(tmp_path / "new.json", "{}")
        (tmp_path / "old.json").write_text("x")
        os.chmod(tmp_path / "old.json", 0o600)
        atomic_write_text(tmp_path / "old.json", "{}")
        with staged_directory(tmp_path / "out") as stage:
            atomic_write_text(stage / "report.md", "# r")
    finally:
        os.umask(old)
    assert _mode(tmp_path / "new.json") == mode
    assert _mode(tmp_path / "old.json") == mode
    assert _mode(tmp_path / "out" / "report.md") == mode
    assert _mode(tmp_path / "out") == 0o777 & ~mask


def test_a_regular_file_is_replaced_and_missing_folders_created(tmp_path):
    atomic_write_bytes(tmp_path / "a" / "b" / "c.bin", b"1")
    atomic_write_bytes(tmp_path / "a" / "b" / "c.bin", b"22")
    assert (tmp_path / "a" / "b" / "c.bin").read_bytes() == b"22"
    with pytest.raises(OutputFileError, match="has a part that is a file"):
        atomic_write_bytes(tmp_path / "a" / "b" / "c.bin" / "d.bin", b"x")


@pytest.mark.parametrize("err", [errno.ENOSPC, errno.EDQUOT, errno.EIO])
def test_a_write_failure_names_the_target_and_leaves_nothing(tmp_path, monkeypatch, err):
    target = tmp_path / "model.npz"
    target.write_bytes(b"old")

    def failing_fsync(fd):
        raise OSError(err, os.strerror(err))

    monkeypatch.setattr(atomic.os, "fsync", failing_fsync)
    with pytest.raises(OutputFileError) as info:
        atomic_write_bytes(target, b"new", label="--out model.npz")
    assert str(info.value) == f"--out model.npz: cannot write ({os.strerror(err)})"
    assert target.read_bytes() == b"old" and _leftovers(tmp_path) == []


def test_output_file_error_is_an_input_file_error():
    assert issubclass(OutputFileError, InputFileError)  # existing `except InputFileError` handlers keep working


# ------------------------------------------------------------------------------ folders
OWNED = ("a.txt", "b.txt", "c.png")


def _old_folder(tmp_path: Path) -> Path:
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "c.png").write_text("old c")
    return out


def _snapshot(folder: Path) -> dict:
    return {p.name: (p.read_bytes(), os.stat(p).st_ino) for p in sorted(folder.iterdir())}


def test_the_folder_is_replaced_whole(tmp_path):
    out = _old_folder(tmp_path)
    with staged_directory(out, owned=OWNED) as stage:
        atomic_write_text(stage / "a.txt", "new a")
        atomic_write_text(stage / "b.txt", "new b")
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "b.txt"]  # the stale c.png is gone
    assert (out / "a.txt").read_text() == "new a"
    assert _leftovers(tmp_path) == []


@pytest.mark.parametrize("where", ["block", "swap", "cleanup-of-old"])
def test_a_failure_at_any_point_leaves_the_old_folder_exactly(tmp_path, monkeypatch, where):
    out = _old_folder(tmp_path)
    before = _snapshot(out)
    if where == "swap":
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: (_ for _ in ()).throw(OSError(errno.EIO, "I/O error")))
    if where == "cleanup-of-old":  # the two-rename fallback, failing on its second rename
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
        real_rename = os.rename
        calls = []

        def rename(src, dst):
            calls.append((src, dst))
            if len(calls) == 2:
                raise OSError(errno.EIO, "I/O error")
            return real_rename(src, dst)

        monkeypatch.setattr(atomic.os, "rename", rename)
    with pytest.raises((OutputFileError, RuntimeError)):
        with staged_directory(out, owned=OWNED) as stage:
            atomic_write_text(stage / "a.txt", "new a")
            atomic_write_text(stage / "b.txt", "new b")
            if where == "block":
                raise RuntimeError("a step of the run failed")
    assert _snapshot(out) == before
    assert _leftovers(tmp_path) == []


def test_interrupting_the_block_leaves_no_staging_folder(tmp_path):
    out = _old_folder(tmp_path)
    before = _snapshot(out)
    with pytest.raises(KeyboardInterrupt):
        with staged_directory(out, owned=OWNED) as stage:
            atomic_write_text(stage / "a.txt", "new a")
            raise KeyboardInterrupt
    assert _snapshot(out) == before and _leftovers(tmp_path) == []


def test_the_two_rename_fallback_also_swaps_whole(tmp_path, monkeypatch):
    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    out = _old_folder(tmp_path)
    with staged_directory(out, owned=OWNED) as stage:
        atomic_write_text(stage / "b.txt", "new b")
    assert sorted(p.name for p in out.iterdir()) == ["b.txt"] and _leftovers(tmp_path) == []


@pytest.mark.parametrize(
    ("setup", "words"),
    [
        (lambda out: (out / "b.txt").mkdir(), "which is a folder"),
        (lambda out: os.mkfifo(out / "b.txt"), "named pipe"),
        (lambda out: os.symlink("/", out / "b.txt"), "symbolic link"),
        (lambda out: (out / "notes.txt").write_text("mine"), "does not write"),
        (lambda out: (out / ".hidden").write_text("mine"), "does not write"),
    ],
)
def test_a_folder_holding_what_the_run_would_not_replace_safely_is_refused(tmp_path, setup, words):
    out = _old_folder(tmp_path)
    setup(out)
    names = sorted(os.listdir(out))
    with pytest.raises(OutputFileError) as info:
        check_output_dir(out, OWNED, label="--out out")
    assert info.value.args[0].startswith("--out out: holds") and words in str(info.value)
    with pytest.raises(OutputFileError):
        with staged_directory(out, owned=OWNED, label="--out out") as stage:
            atomic_write_text(stage / "a.txt", "new")
    assert sorted(os.listdir(out)) == names and _leftovers(tmp_path) == []


@pytest.mark.parametrize("make", [lambda p: p.write_text("x"), lambda p: os.mkfifo(p), lambda p: os.symlink("gone", p)])
def test_an_out_that_is_not_a_folder_is_refused(tmp_path, make):
    out = tmp_path / "out"
    make(out)
    with pytest.raises(OutputFileError, match=r"^--out out: .*(not a folder|missing file)"):
        check_output_dir(out, OWNED, label="--out out")


def test_a_symlink_to_a_folder_is_followed(tmp_path):
    real = _old_folder(tmp_path)
    link = tmp_path / "link"
    os.symlink("out", link)
    with staged_directory(link, owned=OWNED) as stage:
        atomic_write_text(stage / "b.txt", "new")
    assert os.path.islink(link) and sorted(os.listdir(real)) == ["b.txt"]


def test_the_working_folder_is_never_replaced(tmp_path, monkeypatch):
    out = _old_folder(tmp_path)
    monkeypatch.chdir(out)
    for target in (".", str(tmp_path)):
        with pytest.raises(OutputFileError, match="working folder"):
            check_output_dir(target, None)


def test_staging_folders_of_killed_runs_are_removed(tmp_path):
    out = _old_folder(tmp_path)
    dead = tmp_path / ".out.999999999.abc123.partial"  # no such process
    dead.mkdir()
    alive = tmp_path / f".out.{os.getppid()}.abc123.partial"  # a running process: kept
    alive.mkdir()
    foreign = tmp_path / ".out.backup"  # not ours: kept
    foreign.mkdir()
    with staged_directory(out, owned=OWNED) as stage:
        atomic_write_text(stage / "a.txt", "new")
    assert not dead.exists() and alive.exists() and foreign.exists()


def test_errors_inside_the_block_name_out_not_the_staging_folder(tmp_path, monkeypatch):
    out = tmp_path / "results"

    def failing_fsync(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    with pytest.raises(OutputFileError) as info:
        with staged_directory(out, label="--out results") as stage:
            monkeypatch.setattr(atomic.os, "fsync", failing_fsync)
            atomic_write_text(stage / "report.md", "# r")
    msg = str(info.value)
    assert msg == "--out results/report.md: cannot write (No space left on device)", msg
    assert ".partial" not in msg and not out.exists() and _leftovers(tmp_path) == []


def test_parent_not_writable_falls_back_to_checked_file_by_file_replacement(tmp_path, monkeypatch):
    out = _old_folder(tmp_path)
    real_mkdtemp = atomic.tempfile.mkdtemp

    def mkdtemp(dir=None, prefix=None, suffix=None):
        if Path(dir) == tmp_path:
            raise PermissionError(errno.EACCES, "Permission denied")
        return real_mkdtemp(dir=dir, prefix=prefix, suffix=suffix)

    monkeypatch.setattr(atomic.tempfile, "mkdtemp", mkdtemp)
    with staged_directory(out, owned=OWNED) as stage:
        assert stage.parent == out
        atomic_write_text(stage / "b.txt", "new b")
    assert sorted(os.listdir(out)) == ["b.txt"]


def test_owned_sub_folders_are_replaced_with_the_folder(tmp_path):
    out = tmp_path / "study"
    for run in ("first", "second"):
        with staged_directory(out, owned_dirs=("candidate",)) as stage:
            (stage / "report.md").write_text(run)
            (stage / "candidate").mkdir()
            (stage / "candidate" / f"{run}.txt").write_text(run)
    assert sorted(p.name for p in (out / "candidate").iterdir()) == ["second.txt"]
    (out / "other").mkdir()
    with pytest.raises(OutputFileError, match="'other'"):
        check_output_dir(out, owned_dirs=("candidate",), written=["report.md"])
    (out / "other").rmdir()
    (out / "candidate" / "nested").mkdir()
    with pytest.raises(OutputFileError, match="candidate/nested"):
        check_output_dir(out, owned_dirs=("candidate",))
