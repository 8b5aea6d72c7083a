"""The reproduction's figures drawn in worker processes (reporting/figures.py write_all): the same files, names
and bytes as drawn in turn, PDFs only on request."""

from __future__ import annotations

import numpy as np

from retrofit_control.reporting import figures
from retrofit_control.reporting.plotting import plt, save_figure


def _units(results):
    """Three small figures of different cost (the parallel path, without the reproduction's 13)."""

    def draw(name, n, folder):
        fig, ax = plt.subplots(figsize=(2.5, 2))
        x = np.linspace(0.0, 1.0, n)
        ax.plot(x, np.sin(7 * x) + n)
        ax.set_xlabel("$t$ [s]")
        return [save_figure(fig, folder, name)]

    return [(1.0, lambda f: draw("a.png", 10, f)), (3.0, lambda f: draw("b.png", 200, f)), (2.0, lambda f: [])]


def test_workers_write_what_one_process_writes(tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "figure_units", _units)
    one, two = tmp_path / "one", tmp_path / "two"
    one.mkdir()
    two.mkdir()
    names_one = figures.write_all({}, one, jobs=1)
    names_two = figures.write_all({}, two, jobs=2)
    assert names_one == names_two == ["a.png", "b.png"]
    assert sorted(p.name for p in one.iterdir()) == sorted(p.name for p in two.iterdir()) == ["a.png", "b.png"]
    for name in names_one:
        assert (one / name).read_bytes() == (two / name).read_bytes(), name


def test_pdf_on_request_in_workers(tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "figure_units", _units)
    assert figures.write_all({}, tmp_path, pdf=True, jobs=2) == ["a.png", "b.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pdf", "a.png", "b.pdf", "b.png"]
    assert (tmp_path / "b.pdf").read_bytes().startswith(b"%PDF")
