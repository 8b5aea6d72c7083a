"""The gallery of worked examples (examples/gallery/plot_*.py, rendered by sphinx-gallery in the docs build).

Fast: every script has a sphinx-gallery title docstring (a title underlined with ``=``, then a paragraph)
and is listed on the documentation's front page (docs/index.rst), and every listed example exists.
Slow: every script runs from a clean process, as a user would run it, and leaves at least one matplotlib
figure that is not blank.
"""

from __future__ import annotations

import ast
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
GALLERY = ROOT / "examples" / "gallery"
SCRIPTS = sorted(GALLERY.glob("plot_*.py"))

#: Runs one script in a fresh interpreter, then saves every figure it left open and prints their files.
RUNNER = """
import json, runpy, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
script, out = sys.argv[1], sys.argv[2]
runpy.run_path(script, run_name="__main__")
files = []
for n in plt.get_fignums():
    path = f"{out}/figure_{n}.png"
    plt.figure(n).savefig(path, dpi=60)
    files.append(path)
print("FIGURES " + json.dumps(files))
"""


def _drawn(path: str | Path) -> bool:
    """A figure with something on it: light and dark pixels, and more dark ones than a bare frame has."""
    from PIL import Image

    img = Image.open(path).convert("L")
    lo, hi = img.getextrema()
    dark = sum(img.point(lambda v: 255 if v < 128 else 0).histogram()[255:])
    return hi - lo > 100 and dark > 0.002 * img.width * img.height


def _title(script: Path) -> tuple[str, str, str]:
    doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8")), clean=False) or ""
    lines = doc.strip("\n").splitlines()
    title, rule = (lines + ["", ""])[:2]
    body = "\n".join(lines[2:]).strip()
    return title.strip(), rule.strip(), body


def test_the_gallery_has_the_examples_of_the_front_page():
    assert len(SCRIPTS) >= 6, SCRIPTS
    index = (ROOT / "docs" / "index.rst").read_text(encoding="utf-8")
    listed = set(re.findall(r"auto_examples/(plot_\w+)", index))
    stems = {s.stem for s in SCRIPTS}
    assert stems <= listed, f"examples not listed on docs/index.rst: {sorted(stems - listed)}"
    assert listed <= stems, f"docs/index.rst lists examples that do not exist: {sorted(listed - stems)}"
    assert (GALLERY / "GALLERY_HEADER.rst").is_file()


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_every_example_has_a_title_docstring(script):
    title, rule, body = _title(script)
    assert title and rule == "=" * len(title), f"{script.name}: the docstring must open with a title underlined by '='"
    assert len(body.split()) >= 20, f"{script.name}: say in a paragraph what the example shows"
    source = script.read_text(encoding="utf-8")
    assert "import retrofit_control" in source or "from retrofit_control" in source, script.name
    assert "matplotlib" in source, f"{script.name}: every example draws a figure"


def test_the_figure_check_can_fail(tmp_path):
    import matplotlib.pyplot as plt

    blank = plt.figure(figsize=(3, 2))
    blank.savefig(tmp_path / "blank.png", dpi=60)
    drawn, ax = plt.subplots(figsize=(3, 2))
    ax.plot([0, 1, 2], [0, 1, 0])
    ax.set_title("a line")
    drawn.savefig(tmp_path / "drawn.png", dpi=60)
    plt.close("all")
    assert not _drawn(tmp_path / "blank.png") and _drawn(tmp_path / "drawn.png")


def test_the_title_rule_can_fail(tmp_path):
    bad = tmp_path / "plot_bad.py"
    bad.write_text('"""\nA title\n=====\n\nToo short a rule.\n"""\n', encoding="utf-8")
    title, rule, _ = _title(bad)
    assert title == "A title" and rule != "=" * len(title)


@pytest.mark.slow
@pytest.mark.parametrize("script", SCRIPTS, ids=[s.stem for s in SCRIPTS])
def test_every_example_produces_its_figure(script, tmp_path):
    path = str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": path}
    out = subprocess.run([sys.executable, "-c", RUNNER, str(script), str(tmp_path)], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    line = [x for x in out.stdout.splitlines() if x.startswith("FIGURES ")][-1]
    files = json.loads(line.removeprefix("FIGURES "))
    assert files, f"{script.name} drew no figure"
    blank = [Path(f).name for f in files if not _drawn(f)]
    assert not blank, f"{script.name}: blank figure(s) {blank}"
