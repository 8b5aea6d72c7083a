"""No module of the package is longer than :data:`MAX_LINES` lines (``wc -l``): a module that grows past it is
split along a seam (one topic per module), so that each module can be read at once."""

from __future__ import annotations

from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[2] / "src" / "retrofit_control"
#: The longest a module may be, in lines as ``wc -l`` counts them (newline characters).
MAX_LINES = 600


def line_count(path: Path) -> int:
    """Lines of a file as ``wc -l`` counts them: its newline characters.

    Parameters
    ----------
    path : pathlib.Path
        A text file.

    Returns
    -------
    int
    """
    return path.read_bytes().count(b"\n")


def oversized(root: Path, limit: int = MAX_LINES) -> dict[str, int]:
    """``relative path -> lines`` of every ``.py`` file under ``root`` longer than ``limit`` lines.

    Parameters
    ----------
    root : pathlib.Path
        The folder searched (recursively).
    limit : int
        The most lines allowed.

    Returns
    -------
    dict
    """
    out = {}
    for path in sorted(root.rglob("*.py")):
        n = line_count(path)
        if n > limit:
            out[path.relative_to(root).as_posix()] = n
    return out


def test_no_module_is_longer_than_the_limit():
    over = oversized(PACKAGE)
    assert not over, f"modules over {MAX_LINES} lines (split them along a seam): {over}"


def test_the_count_sees_a_long_module(tmp_path):
    """The check can fail: a file of limit + 1 lines is reported (at its relative path), one of limit lines is not."""
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "long.py").write_text("x = 1\n" * (MAX_LINES + 1))
    (tmp_path / "pkg" / "ok.py").write_text("x = 1\n" * MAX_LINES)
    (tmp_path / "notes.txt").write_text("x\n" * (10 * MAX_LINES))
    assert oversized(tmp_path) == {"pkg/long.py": MAX_LINES + 1}
    assert line_count(tmp_path / "pkg" / "ok.py") == MAX_LINES
    assert PACKAGE.is_dir() and len(list(PACKAGE.rglob("*.py"))) > 50, "the package's modules were not found"
