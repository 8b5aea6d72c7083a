"""The impulse figure's window and axis labels (reporting.design_figures)."""

from __future__ import annotations

import numpy as np
import pytest

from retrofit_control.linalg.lti import LTI
from retrofit_control.reporting import design_figures


@pytest.mark.parametrize("rate", [0.05, 1.0, 7.0])
def test_window_ends_at_one_and_a_half_settling_times(rate):
    # y(t) = e^{−rate·t}: below 2 % of its peak from t = ln 50 / rate on
    sys = LTI(np.array([[-rate]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1)))
    expected = np.clip(1.5 * np.log(1 / design_figures.SETTLED) / rate, 1.0, design_figures._horizon([sys]))
    assert design_figures._window([sys], 0) == pytest.approx(expected, rel=2e-3)


def test_window_is_set_by_the_slowest_response():
    fast = LTI(np.array([[-10.0]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1)))
    slow = LTI(np.array([[-0.5]]), np.array([[1.0]]), np.array([[1.0]]), np.zeros((1, 1)))
    assert design_figures._window([fast, slow], 0) == pytest.approx(design_figures._window([slow], 0))
    assert design_figures._window([fast], 0) < 1.01  # clipped to 1 s


def test_impulse_axis_names_the_signal(tmp_path, monkeypatch):
    from retrofit_control.cli import main
    from retrofit_control.files.case import load_case
    from retrofit_control.workflows.design import design_case

    assert main(["grid", "export", "ieee68", "--generator", "13", "--out", str(tmp_path / "case")]) == 0
    result = design_case(load_case(tmp_path / "case" / "case.toml"))
    captured = {}
    real = design_figures.save_figure

    def keep(fig, folder, name, **kw):
        captured["labels"] = [ax.get_ylabel() for ax in fig.axes]
        return real(fig, folder, name, **kw)

    monkeypatch.setattr(design_figures, "save_figure", keep)
    design_figures.impulse_figure(result, tmp_path / "impulse.png")
    assert all(label.endswith("Δω13 [pu]") for label in captured["labels"]) and len(captured["labels"]) == 3
