"""Writing a design folder (reporting/design_report.py)."""

from __future__ import annotations

import pytest

from case_files import small_case
from retrofit_control.files.case import load_case
from retrofit_control.reporting.design_report import write_design
from retrofit_control.workflows.design import design_case


def test_write_design_is_atomic_on_failure(tmp_path, monkeypatch):
    result = design_case(load_case(small_case(tmp_path, 'kind = "static"', 'method = "hinf"')))
    import retrofit_control.reporting.design_figures as figs

    def boom(*a, **k):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(figs, "bode_figure", boom)
    with pytest.raises(RuntimeError):
        write_design(result, tmp_path / "o")
    assert not (tmp_path / "o").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".o")]
