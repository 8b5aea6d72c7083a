"""The test tree mirrors the package: tests/<subpackage>/test_<module>.py tests
src/retrofit_control/<subpackage>/<module>.py, so the tests of a module are found at once.

A ``_<topic>`` suffix (tests/model/test_sparse_network.py for model/sparse.py) is allowed where two
modules share a name (file basenames must be unique: pytest's prepend import mode, no __init__.py).
End-to-end suites (CLI, Theorem 3.3, bad input, the paper reproduction) live in tests/system/, shared
helpers (conftest.py, strategies.py, ...) at tests/.
"""

from collections import Counter
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
PACKAGE = TESTS.parent / "src" / "retrofit_control"
SHARED = {"system"}


def _module_of(test_file: Path) -> Path | None:
    """The package module a mirrored test file names: the longest ``y`` of ``test_y[_topic].py`` with
    ``src/retrofit_control/<dirs>/y.py`` present, or None."""
    folder = PACKAGE / test_file.parent.relative_to(TESTS)
    words = test_file.stem.removeprefix("test_").split("_")
    for k in range(len(words), 0, -1):
        candidate = folder / ("_".join(words[:k]) + ".py")
        if candidate.is_file():
            return candidate
    return None


def _mirrored_test_files() -> list[Path]:
    return sorted(p for p in TESTS.rglob("test_*.py") if p.relative_to(TESTS).parts[0] not in SHARED and p.parent != TESTS)


def test_every_test_file_names_an_existing_module():
    files = _mirrored_test_files()
    assert len(files) >= 20, "the mirror layout was not found"
    orphans = [str(p.relative_to(TESTS)) for p in files if _module_of(p) is None]
    assert not orphans, f"test files naming no module of src/retrofit_control (rename or move to tests/system/): {orphans}"


def test_test_files_sit_in_subpackage_folders_only():
    top = sorted(p.name for p in TESTS.glob("test_*.py"))
    assert not top, f"test files directly in tests/ (move them to tests/<subpackage>/ or tests/system/): {top}"


def test_basenames_are_unique_and_there_is_no_init():
    names = Counter(p.name for p in TESTS.rglob("test_*.py"))
    assert not [n for n, c in names.items() if c > 1], f"duplicate test file names: {names.most_common(3)}"
    assert not list(TESTS.rglob("__init__.py")), "tests/ must not contain __init__.py (prepend import mode)"


def test_layout_rule_rejects_a_wrong_name():
    """The rule itself can fail: a file naming no module, and a suffix that is not at a word boundary."""
    assert _module_of(TESTS / "linalg" / "test_modal.py") == PACKAGE / "linalg" / "modal.py"
    assert _module_of(TESTS / "model" / "test_sparse_network.py") == PACKAGE / "model" / "sparse.py"
    assert _module_of(TESTS / "linalg" / "test_modalx.py") is None
    assert _module_of(TESTS / "linalg" / "test_nothing.py") is None
    assert _module_of(TESTS / "model" / "test_modal.py") is None
