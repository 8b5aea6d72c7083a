"""The identification study (workflows/reproduce/identification.py) and its report."""

from __future__ import annotations

import pytest


@pytest.mark.slow
def test_quick_study_and_report(tmp_path):
    from retrofit_control.reporting.identification_figures import identification_figures, identification_report_section
    from retrofit_control.workflows.reproduce.identification import run_identification_study

    study = run_identification_study(quick=True)
    assert study["stress"]["all_retrofit_stable"]
    assert all(r["retrofit_stable"] for r in study["record_length"]["rows"])
    names = identification_figures(study, tmp_path)
    assert all((tmp_path / n).stat().st_size > 1000 for n in names)
    md = identification_report_section(study, names)
    assert md.startswith("## Environment models from data") and "Stress cases" in md
