"""save_figure's formats (reporting/plotting.py): PNG and PDF by default, PNG only inside figure_formats(())."""

from __future__ import annotations

from retrofit_control.reporting import plotting
from retrofit_control.reporting.plotting import companion_files, figure_formats, plt, save_figure, vector_formats


def _save(folder, name):
    fig, ax = plt.subplots(figsize=(1.5, 1.5))
    ax.plot([0, 1], [1, 0])
    return save_figure(fig, folder, name)


def test_formats_in_force_and_restored(tmp_path):
    assert vector_formats() == plotting.VECTOR_FORMATS == ("pdf",)
    _save(tmp_path, "a.png")
    with figure_formats(()):
        assert vector_formats() == ()
        _save(tmp_path, "b.png")
        with figure_formats(("pdf", "svg")):
            _save(tmp_path, "c.png")
        assert companion_files(["b.png"]) == ["b.png"]
    assert vector_formats() == ("pdf",)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.pdf", "a.png", "b.png", "c.pdf", "c.png", "c.svg"]
    assert companion_files(["a.png", "x.txt"]) == ["a.png", "a.pdf", "x.txt"]
    assert companion_files(["a.png"], ()) == ["a.png"]
