"""``retrofit grid export`` writes the rotation-invariant ``[interface]`` and, with ``--limit``, ``[actuator]``;
the design of the exported case carries both into the controller file (synthesis.antiwindup)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from retrofit_control.files.case import load_case
from retrofit_control.reporting.design_report import write_design
from retrofit_control.synthesis.antiwindup import RideThrough
from retrofit_control.workflows.design import design_case
from retrofit_control.workflows.grid.export import export_case, nominal_system


def test_grounded_export_with_limit_designs_a_globally_certified_controller(tmp_path):
    ex = export_case("ieee68", 9, tmp_path / "case", model="grounded", limit=0.1, ride_through=RideThrough(0.8, 2.0))
    case = load_case(ex.folder / "case.toml")
    ps = ex.split.system
    V0 = ps.V0[int(ps.generators.bus[ex.split.generator])]
    assert case.interface.v == "polar" and np.allclose(case.interface.v0, [V0.real, V0.imag], rtol=0, atol=1e-15)
    assert case.actuator.anti_windup == "model_recovery" and case.actuator.ride_through == RideThrough(0.8, 2.0)
    result = design_case(case)
    assert result.saturated.certificate.kind == "global"
    out = write_design(result, tmp_path / "design", figures=False)
    z = np.load(out / "controller.npz")
    assert str(z["interface"]) == "polar" and float(z["ride_through_hold"]) == 2.0 and str(z["certificate"]) == "global"
    M = z["interface_map"]  # v = M (Δabs(V), Δθ): a small rotation φ reads as j V₀ φ
    assert np.allclose(M @ [0.0, 1e-3], [-V0.imag * 1e-3, V0.real * 1e-3])


def test_bt8_export_with_limit_asks_for_no_anti_windup_and_default_export_has_only_the_interface(tmp_path):
    ps = nominal_system("ieee68")
    ex = export_case(ps, 9, tmp_path / "bt", limit=0.05)
    case = load_case(ex.folder / "case.toml")
    assert case.actuator.anti_windup == "none" and case.actuator.ride_through is None
    ex = export_case(ps, 9, tmp_path / "plain")
    case = load_case(ex.folder / "case.toml")
    assert case.actuator is None and case.interface.v == "polar"


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--ride-through", "0.8,2"], "need --limit"),
        (["--limit", "0.1", "--ride-through", "0.8"], "give V,HOLD"),
        (["--limit", "-1"], "positive number"),
        (["--limit", "0.1", "--ride-through", "0,2"], "give V,HOLD"),
    ],
)
def test_export_actuator_options_are_checked_before_the_grid_is_read(tmp_path, args, match):
    r = subprocess.run([sys.executable, "-m", "retrofit_control.cli", "grid", "export", "ieee68", "--generator", "9",
                        "--out", str(tmp_path / "o"), *args], capture_output=True, text=True)  # fmt: skip
    assert r.returncode == 2 and match in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()
