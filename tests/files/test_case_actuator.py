"""``[actuator]`` and ``[interface]`` in case files: parsed, refused with the key named, designed, written.

The controller file's arrays must rebuild the saturated controller exactly (synthesis.antiwindup).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from retrofit_control.errors import ConfigError, ParameterError
from retrofit_control.files.case import load_case
from retrofit_control.reporting.design_report import write_design
from retrofit_control.workflows.design import design_case

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "oscillator"
BASE = """[subsystem]
file = "subsystem.npz"
[environment]
file = "environment.npz"
[model]
kind = "{kind}"
{order}
[module_controller]
method = "hinf"
alpha = 0.2
"""


def _case(tmp_path: Path, extra: str, kind: str = "static", order: str = "") -> Path:
    for f in ("subsystem.npz", "environment.npz"):
        shutil.copy(EXAMPLE / f, tmp_path / f)
    p = tmp_path / "case.toml"
    p.write_text(BASE.format(kind=kind, order=order) + extra)
    return p


def test_actuator_table_designs_a_certified_saturated_controller_and_writes_it(tmp_path):
    p = _case(tmp_path, '[actuator]\nlimit = [0.05, 0.1, 0.02]\n')
    case = load_case(p)
    assert np.allclose(case.actuator.limit, [0.05, 0.1, 0.02]) and case.actuator.anti_windup == "model_recovery"
    result = design_case(case)
    out = write_design(result, tmp_path / "out", figures=False)
    rep = json.loads((out / "report.json").read_text())
    assert rep["actuator"]["certificate"]["kind"] == "global"
    assert rep["actuator"]["limit"] == [0.05, 0.1, 0.02]
    assert "saturated loop certificate | **global**" in (out / "report.md").read_text()
    z = np.load(out / "controller.npz")
    sat = result.saturated
    assert str(z["anti_windup"]) == "model_recovery" and str(z["certificate"]) == "global"
    # the arrays rebuild the controller exactly: the same derivative and command at random points, saturated or not
    rng = np.random.default_rng(1)
    for scale in (1e-3, 1.0, 100.0):
        xc = scale * rng.standard_normal(sat.n_states)
        m = scale * rng.standard_normal(sat.n_inputs)
        u_c = z["saturated_C"] @ xc + z["saturated_D"] @ m
        u = np.clip(u_c, -z["limit"], z["limit"])
        dx = z["saturated_A"] @ xc + z["saturated_B"] @ m + z["saturated_E"] @ (u - u_c)
        ref_dx, ref_u, ref_uc = sat.step(xc, m)
        assert np.allclose(u_c, ref_uc) and np.allclose(u, ref_u) and np.allclose(dx, ref_dx)
    # and A, B, C, D are still the linear K
    assert np.array_equal(z["A"], result.controller.lti.A)
    nr, nk, naw = z["state_sizes"]
    assert nr + nk + naw == sat.n_states and nr + nk == result.controller.n_states and naw > 0


def test_model_recovery_with_an_unstable_gplus_is_refused_naming_the_key(tmp_path):
    p = _case(tmp_path, '[actuator]\nlimit = 0.05\n', kind="balanced_truncation", order="order = 2")
    with pytest.raises(ParameterError, match=r"\[actuator\]: anti_windup = 'model_recovery' needs a Hurwitz G⁺.*grounded"):
        design_case(load_case(p))
    p.write_text(p.read_text().replace("limit = 0.05", 'limit = 0.05\nanti_windup = "none"'))
    result = design_case(load_case(p))
    assert result.saturated.certificate.kind == "regional"
    assert any("certificate is 'regional'" in w for w in result.warnings)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ("[actuator]\nanti_windup = 'none'\n", r"\[actuator\] limit is missing"),
        ("[actuator]\nlimit = -1\n", r"\[actuator\] limit must be a positive number or 3"),
        ("[actuator]\nlimit = [0.1, 0.2]\n", r"\[actuator\] limit must be a positive number or 3"),
        ("[actuator]\nlimit = true\n", r"\[actuator\] limit"),
        ("[actuator]\nlimit = 0.1\nanti_windup = 'clamp'\n", r"anti_windup = 'clamp' is unknown"),
        ("[actuator]\nlimit = 0.1\nspeed = 3\n", r"unknown"),
        ("[actuator]\nlimit = 0.1\nride_through_voltage = 0.8\n", r"needs \[interface\] v0"),
        ("[interface]\nv = 'spherical'\n", r"\[interface\] v = 'spherical' is unknown"),
        ("[interface]\nv = 'polar'\n", r"needs v0"),
        ("[interface]\nv = 'polar'\nv0 = [1.0, 0.0]\n", r"v0 must be 3 finite numbers"),
    ],
)
def test_bad_actuator_and_interface_tables_are_refused(tmp_path, extra, match):
    with pytest.raises(ConfigError, match=match):
        load_case(_case(tmp_path, extra))


def test_polar_map_is_the_first_order_map_of_the_phasor():
    from retrofit_control.files.case import InterfaceSpec

    V0 = 1.03 * np.exp(0.4j)
    M = InterfaceSpec("polar", np.array([V0.real, V0.imag])).polar_map()
    for dmag, dth in ((1e-6, 0.0), (0.0, 1e-6), (3e-7, -2e-7)):
        V = (abs(V0) + dmag) * np.exp(1j * (np.angle(V0) + dth))
        exact = np.array([(V - V0).real, (V - V0).imag])
        assert np.allclose(M @ [dmag, dth], exact, rtol=1e-5, atol=1e-15)
