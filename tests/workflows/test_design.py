"""design_case (workflows/design.py) on small cases: other models and methods; no matplotlib import."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io

from case_files import small_case
from retrofit_control.files.case import load_case
from retrofit_control.workflows.design import design_case


def test_h2_static_model_gamma_is_null(tmp_path):
    case = load_case(small_case(tmp_path, 'kind = "static"', 'method = "h2"'))
    rep = design_case(case).report()
    assert rep["module_controller"]["method"] == "h2" and rep["module_controller"]["gamma"] is None
    assert rep["evaluation"]["retrofit"]["stable"] is True


def test_file_method_and_file_model_reproduce_the_design(tmp_path):
    """K̂ and Ḡ_apx written to files and read back (method = "file", kind = "file") give the same K."""
    first = design_case(load_case(small_case(tmp_path, 'kind = "balanced_truncation"\norder = 2', 'method = "hinf"')))
    Khat, M = first.module_controller.lti, first.case.model.model
    np.savez(tmp_path / "khat.npz", A=Khat.A, B=Khat.B, C=Khat.C, D=Khat.D)
    scipy.io.savemat(tmp_path / "model.mat", {"A": M.A, "B": M.B, "C": M.C, "D": M.D})
    again = design_case(
        load_case(small_case(tmp_path, 'kind = "file"\nfile = "model.mat"', 'method = "file"\nfile = "khat.npz"'))
    )
    np.testing.assert_allclose(again.controller.lti.A, first.controller.lti.A, atol=1e-12)
    assert again.report()["model"]["order"] == 2
    assert again.evaluation.retrofit.hinf == pytest.approx(first.evaluation.retrofit.hinf, rel=1e-9)


def test_design_module_does_not_import_matplotlib():
    import subprocess
    import sys

    code = "import sys, retrofit_control.workflows.design, retrofit_control.files.case; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
