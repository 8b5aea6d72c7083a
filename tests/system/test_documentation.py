"""The documentation tells the truth: the README's and the guide's Python blocks run and print exactly the
output shown under them; the README stays short; the tutorial runs; the Sphinx build passes with warnings as
errors (slow); no internal tracker references in what users read."""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[2]
BLOCK = re.compile(r"```(\w+)\n(.*?)```", re.S)
#: Guide pages whose blocks run in the fast suite (the others take longer: the slow step runs them).
FAST_PAGES = ("README.md", "docs/guide/own-model.md", "docs/guide/limits.md")
SLOW_PAGES = ("docs/guide/case-file.md", "docs/guide/identification.md", "docs/guide/sampled.md")


def python_blocks(text: str) -> list[tuple[str, str | None]]:
    """``(code, expected output or None)`` for each python block; the output is a text block right after it."""
    blocks = [(m.group(1), m.group(2), m.start(), m.end()) for m in BLOCK.finditer(text)]
    out = []
    for i, (lang, body, _, end) in enumerate(blocks):
        if lang != "python":
            continue
        expected = None
        if i + 1 < len(blocks) and blocks[i + 1][0] == "text" and not text[end : blocks[i + 1][2]].strip():
            expected = blocks[i + 1][1]
        out.append((body, expected))
    return out


def run_page(page: str, monkeypatch) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "__doc_page__"}
    for k, (code, expected) in enumerate(python_blocks((ROOT / page).read_text(encoding="utf-8"))):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(code, f"{page} block {k + 1}", "exec"), namespace)
        plt.close("all")
        if expected is not None:
            got = [line.rstrip() for line in buf.getvalue().rstrip("\n").splitlines()]
            want = [line.rstrip() for line in expected.rstrip("\n").splitlines()]
            assert got == want, f"{page}, block {k + 1}: printed\n" + "\n".join(got)


@pytest.mark.parametrize("page", FAST_PAGES)
def test_code_blocks_print_what_the_page_shows(page, monkeypatch):
    assert python_blocks((ROOT / page).read_text(encoding="utf-8")), page
    run_page(page, monkeypatch)


@pytest.mark.slow
@pytest.mark.parametrize("page", SLOW_PAGES)
def test_slow_code_blocks_print_what_the_page_shows(page, monkeypatch):
    run_page(page, monkeypatch)


def test_readme_shape():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 150
    quick = text[text.index("## Quick start") :].split("\n## ")[0]
    assert "make demo" in quick and "make test" in quick
    (example, output), *_ = python_blocks(text)
    assert len([line for line in example.splitlines() if line.strip()]) <= 20
    assert "control.StateSpace" in text and "ct.bode(K)" in example and output
    assert "u = +K(y, w, v)" in text and "sign=1" in text


@pytest.mark.slow
def test_tutorial_runs(tmp_path):
    """The tutorial runs as a script (the test suite is its CI) and saves its figures when given a folder."""
    path = str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path}
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "tutorial.py"), str(tmp_path)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.rstrip().endswith("the retrofit controller is stable in every case")
    assert (tmp_path / "tutorial_bode.png").exists() and (tmp_path / "tutorial_impulse.png").exists()


def test_no_tracker_references_in_user_facing_text():
    from retrofit_control.cli import build_parser

    texts = {str(p.relative_to(ROOT)): p.read_text(encoding="utf-8")
             for pattern in ("README.md", "CHANGELOG.md", "docs/**/*.md", "docs/**/*.rst", "src/**/*.py", "examples/**/*.py")
             for p in ROOT.glob(pattern)}
    parser = build_parser()
    texts["retrofit --help"] = parser.format_help()
    for action in parser._subparsers._group_actions:
        for name, sub in action.choices.items():
            texts[f"retrofit {name} --help"] = sub.format_help()
    bad = {k: m.group(0) for k, v in texts.items() if (m := re.search(r"\b[Ii]ssues? #?\d+", v))}
    assert not bad, bad


def test_license_and_citation():
    assert (ROOT / "LICENSE").read_text(encoding="utf-8").startswith("MIT License")
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    assert "cff-version: 1.2.0" in cff and "Retrofit Control with Approximate Environment Modeling" in cff
    assert "preferred-citation:" in cff and "Ishizaki" in cff and "license: MIT" in cff
    assert re.search(r"^version: \S+", cff, re.M)


@pytest.mark.slow
def test_sphinx_build_has_no_warnings(tmp_path):
    """``make docs``: the user guide and the API reference build with warnings as errors, offline."""
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs"),
                          str(tmp_path / "html")], cwd=ROOT, capture_output=True, text=True, timeout=900,
                         env={**os.environ, "PYTHONPATH": str(ROOT / "src"), "MPLBACKEND": "Agg"})
    assert out.returncode == 0, out.stderr[-4000:]
    assert (tmp_path / "html" / "api" / "synthesis.html").exists()


def test_every_module_is_in_the_api_reference():
    """Each module of the package has an ``automodule`` entry in docs/api (so a new module is documented)."""
    documented = {m for p in (ROOT / "docs" / "api").glob("*.rst")
                  for m in re.findall(r"automodule:: (\S+)", p.read_text(encoding="utf-8"))}
    src = ROOT / "src"
    modules = {".".join(p.relative_to(src).with_suffix("").parts).removesuffix(".__init__")
               for p in (src / "retrofit_control").rglob("*.py") if p.name != "__main__.py"}
    assert not sorted(modules - documented), sorted(modules - documented)
