"""``[module_controller] z_file`` / ``u_file``: frequency weights read from state-space files (files/installable.py)."""

import json

import numpy as np
import pytest

from case_files import GOOD_METHOD, GOOD_MODEL, environment_arrays, small_case, subsystem_arrays
from retrofit_control.errors import ConfigError, InputFileError, ParameterError, ShapeError
from retrofit_control.files.case import load_case
from retrofit_control.model.oscillators import paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.weights import FrequencyWeight, StateSpaceWeight
from retrofit_control.workflows.installable import installable_report


def _paper_case(tmp, weight_lines: str):
    net = paper_network(4.0)
    np.savez(tmp / "subsystem.npz", **subsystem_arrays(net.subsystem))
    np.savez(tmp / "environment.npz", **environment_arrays(net.environment))
    (tmp / "case.toml").write_text(
        '[subsystem]\nfile = "subsystem.npz"\n[environment]\nfile = "environment.npz"\n'
        '[model]\nkind = "balanced_truncation"\norder = 8\n'
        f'[module_controller]\nmethod = "hinf"\nalpha = 0.05\n{weight_lines}\n')
    return tmp / "case.toml"


def test_a_first_order_filter_from_a_file_designs_what_z_filter_designs(tmp_path):
    """The filter (10s + 2)/(s + 2) on every z channel: as z_filter, and as a file (another realization, in a
    folder next to the case file: the path is relative to it) give the same γ and the same weighted J_α."""
    f = FrequencyWeight(corner=2.0, hf_gain=10.0)
    (tmp_path / "weights").mkdir()
    c = f.corner  # the state scaled by 1/c against FrequencyWeight.realization
    np.savez(tmp_path / "weights" / "wz.npz", A=[[-c]], B=[[1.0]], C=[[c * (f.dc_gain - f.hf_gain)]], D=[[f.hf_gain]])
    a_dir = tmp_path / "a"
    a_dir.mkdir()
    case_a = load_case(_paper_case(a_dir, "z_filter = { corner = 2.0, hf_gain = 10.0 }"))
    case_b = load_case(_paper_case(tmp_path, 'z_file = "weights/wz.npz"'))
    wa = case_a.module_controller.installable.weights
    wb = case_b.module_controller.installable.weights
    assert isinstance(wb.z_filter, StateSpaceWeight) and "wz.npz" in wb.z_filter.source
    assert "z_file" in wb.z_filter.source and wa.z_filter == f
    a, b = (design_hinf(k.subsystem, k.model.model, alpha=0.05, weights=w) for k, w in ((case_a, wa), (case_b, wb)))
    assert b.gamma == pytest.approx(a.gamma, rel=1e-5)
    assert b.j_alpha == pytest.approx(a.j_alpha, rel=1e-4)
    rep = installable_report(b, case_b)["weights"]
    wb = wb.z_filter
    assert json.loads(json.dumps(rep))["z_filter"] == {"source": wb.source, "states": 1, "channels": 1}


@pytest.mark.parametrize("arrays, key, error, words", [
    ({"A": [[0.2]], "B": [[1.0]], "C": [[1.0]], "D": [[1.0]]}, "z_file", ParameterError,
     ("bad.npz", "z_file", "not stable", "left half-plane")),
    ({"A": [[-1.0]], "B": [[1.0, 0.0]], "C": [[1.0]], "D": [[1.0, 0.0]]}, "z_file", ShapeError,
     ("bad.npz", "D is 1 × 2", "square")),
    ({"A": -np.eye(2), "B": np.eye(2), "C": np.eye(2), "D": np.eye(2)}, "u_file", ShapeError,
     ("bad.npz", "2 channels", "group of 1", "1 × 1")),
    ({"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]], "D": [[0.0]]}, "u_file", ParameterError,
     ("bad.npz", "singular feedthrough", "nonsingular")),
    ({"A": [[-1.0]], "B": [[1.0]], "C": [[1.0]]}, "z_file", InputFileError, ("bad.npz", "D")),
])
def test_bad_weight_files_are_refused_naming_the_file_and_the_fix(tmp_path, arrays, key, error, words):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD + f'\n{key} = "bad.npz"')
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(error) as err:
        load_case(case)
    for w in words:
        assert w in str(err.value), (w, str(err.value))


def test_file_and_filter_for_the_same_group_exclude_each_other(tmp_path):
    case = small_case(tmp_path, GOOD_MODEL, GOOD_METHOD + '\nz_file = "wz.npz"\nz_filter = { corner = 1.0 }')
    np.savez(tmp_path / "wz.npz", A=[[-1.0]], B=[[1.0]], C=[[1.0]], D=[[1.0]])
    with pytest.raises(ConfigError, match="z_file and z_filter exclude each other"):
        load_case(case)
    case = small_case(tmp_path, GOOD_MODEL, 'method = "file"\nfile = "k.npz"\nz_file = "wz.npz"')
    with pytest.raises(ConfigError, match="z_file"):  # weights enter a design only: not for a K̂ from a file
        load_case(case)
