"""Figures and reports read as a paper's: PNG at 200 dpi with a PDF beside it (on request), axis labels on every
panel, mathtext symbols, tick labels that do not overlap; output files 0644; a quick run says it is one."""

from __future__ import annotations

import os
import re
from dataclasses import asdict
from functools import partial
from pathlib import Path

import pytest
from PIL import Image

from retrofit_control import cli
from retrofit_control.reporting import design_figures, figures, identification_figures, plotting
from retrofit_control.reporting.report import CLAIM_NAMES, is_paper_grid, render_report, summary_line
from retrofit_control.workflows import reproduce
from retrofit_control.workflows.reproduce import SweepConfig, run_experiments

CASE = str(Path(__file__).resolve().parents[2] / "examples" / "oscillator" / "case.toml")
#: Symbols that must be typeset as mathtext ($…$), not written as plain text.
PLAIN_SYMBOLS = re.compile(r"‖|k_c|T_zd|γ|ẑ|ž|n̄|Ḡ|K̂|_apx|σ_max")


@pytest.fixture(scope="module")
def results():
    cfg = SweepConfig(kcs=(1.0, 4.0), alphas=(0.2,), models=("none", "bt2"), error_models=("static", "bt2", "dc2"),
                      sensitivity_eps=(1e-3,), sensitivity_kc=(1.0,), dc_models=("bt2", "dc2"), dc_kc=(1.0,),
                      responses=True, identification="quick")
    return run_experiments(cfg, jobs=1)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _texts(fig):
    for ax in fig.axes:
        yield ax.get_title()
        yield ax.get_xlabel()
        yield ax.get_ylabel()
        legend = ax.get_legend()
        if legend is not None:
            yield from (t.get_text() for t in legend.get_texts())
    for legend in fig.legends:
        yield from (t.get_text() for t in legend.get_texts())
    if fig._suptitle is not None:
        yield fig._suptitle.get_text()


def _overlaps(boxes) -> list[tuple[int, int]]:
    out = []
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            if a.x0 < b.x1 - 0.5 and b.x0 < a.x1 - 0.5 and a.y0 < b.y1 - 0.5 and b.y0 < a.y1 - 0.5:
                out.append((i, j))
    return out


def check_figure(fig, name: str) -> None:
    """Every panel labelled, symbols in mathtext, tick labels apart."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels = [ax for ax in fig.axes if ax.get_visible() and (ax.lines or ax.patches or ax.collections)]
    assert panels, name
    for ax in panels:
        assert ax.get_xlabel().strip(), f"{name}: a panel has no x label"
        assert ax.get_ylabel().strip(), f"{name}: a panel has no y label"
        for axis in (ax.xaxis, ax.yaxis):
            labels = [t for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
            boxes = [t.get_window_extent(renderer) for t in labels]
            clash = [labels[i].get_text() for i, _ in _overlaps(boxes)]
            assert not clash, f"{name}: overlapping tick labels {clash}"
    for text in _texts(fig):
        plain = re.sub(r"\$[^$]*\$", "", text)
        assert not PLAIN_SYMBOLS.search(plain), f"{name}: {text!r} writes a symbol as plain text"


def _checking(seen: list):
    original = plotting.save_figure

    def save(fig, folder, name, **kw):
        check_figure(fig, name)
        seen.append(name)
        return original(fig, folder, name, **kw)

    return save


@pytest.fixture(scope="module")
def written(results, tmp_path_factory):
    """The reproduction's figures, each checked before it is saved, written once under umask 022."""
    folder, seen = tmp_path_factory.mktemp("figures"), []
    old = os.umask(0o022)
    try:
        with pytest.MonkeyPatch.context() as mp:
            for module in (figures, identification_figures):
                mp.setattr(module, "save_figure", _checking(seen))
            names = figures.write_all(results, folder, pdf=True)
    finally:
        os.umask(old)
    return folder, names, seen


@pytest.mark.slow
def test_reproduction_figures(written):
    folder, names, checked = written
    assert names == checked and len(names) >= 12
    for name in names:
        png = folder / name
        with Image.open(png) as img:
            assert all(abs(d - plotting.DPI) < 0.5 for d in img.info["dpi"]), name
        pdf = png.with_suffix(".pdf")
        assert pdf.read_bytes().startswith(b"%PDF"), pdf.name
        assert (png.stat().st_mode & 0o777) == 0o644 and (pdf.stat().st_mode & 0o777) == 0o644
    assert plotting.DPI == 200


@pytest.mark.slow
def test_design_figures(tmp_path, monkeypatch, umask_022, capsys):
    checked = []
    monkeypatch.setattr(design_figures, "save_figure", _checking(checked))
    assert cli.main(["design", CASE, "--out", str(tmp_path / "d")]) == 0
    assert checked == ["impulse.png", "bode.png", "controller.png"]
    for name in ("impulse.pdf", "bode.pdf", "controller.npz", "report.md", "report.json"):
        assert ((tmp_path / "d" / name).stat().st_mode & 0o777) == 0o644, name
    assert "acting as u = +K(y, w, v)" in capsys.readouterr().out


@pytest.mark.slow
def test_quick_runs_say_so(results, tmp_path, monkeypatch, capsys, umask_022):
    assert not is_paper_grid(results)
    md = render_report(results, ["fig4a.png", "fig4a.pdf"])
    assert "Quick grid, not the paper's verdicts" in md and "* fig4a.png\n* fig4a.pdf" in md and "](fig4a.pdf)" not in md
    full = {**results, "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(SweepConfig()).items()}}
    assert is_paper_grid(full) and "Quick grid" not in render_report(full, [])
    line = summary_line(results)
    assert line.startswith("claims (quick grid, not the paper's verdicts): retrofit always stable: holds")
    ids = [c["id"] for c in results["claims"] + results["identification"]["claims"]]
    assert all(CLAIM_NAMES[i] in line for i in ids) and not any(f"{i}:" in line for i in ids if "_" in i)
    # the CLI prints that line and writes every file 0644
    monkeypatch.setattr(reproduce, "run_experiments", lambda *a, **k: results)
    units = lambda res: [(1.0, partial(figures.fig7, res)), (2.0, partial(figures.fig8, res))]  # noqa: E731
    monkeypatch.setattr(figures, "figure_units", units)
    out = tmp_path / "r"
    assert cli.main(["reproduce", "--quick", "--pdf", "--out", str(out), "--jobs", "2"]) == 0
    printed = capsys.readouterr().out
    assert "claims (quick grid, not the paper's verdicts): retrofit always stable: holds" in printed
    files = sorted(p.name for p in out.iterdir())
    assert {"results.json", "report.md", "fig8.png", "fig8.pdf"} <= set(files)
    assert f"wrote {len(files)} files" in printed
    assert all((out / f).stat().st_mode & 0o777 == 0o644 for f in files)


@pytest.mark.slow
def test_no_tracker_references_in_generated_text(results, written):
    md = render_report(results, written[1])
    assert not re.search(r"\bissues? \d", md)
    from retrofit_control.reporting.report import results_json

    assert not re.search(r"\bissues? \d", results_json(results))
