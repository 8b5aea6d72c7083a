"""retrofit design --sample-time and retrofit check of controller_discrete.npz, end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from case_files import small_case
from retrofit_control import cli
from retrofit_control.analysis.sampled import sampled_verdict
from retrofit_control.errors import InputFileError
from retrofit_control.files.case import load_case
from retrofit_control.files.matrices import load_controller
from retrofit_control.synthesis.sampled import SampledController
from retrofit_control.workflows.check import check_controller


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sampled")
    case = small_case(tmp, 'kind = "static"', 'method = "hinf"\nalpha = 0.1')
    out = tmp / "out"
    assert cli.main(["design", str(case), "--out", str(out), "--no-figures", "--sample-time", "0.004"]) == 0
    return case, out


def test_design_writes_the_discrete_controller(designed):
    case, out = designed
    with np.load(out / "controller_discrete.npz") as z:
        assert float(z["dt"]) == 0.004 and str(z["method"]) == "tustin" and int(z["feedback_sign"]) == 1
        assert {"A", "B", "C", "D", "inputs", "outputs"} <= set(z.files)
    rep = json.loads((out / "report.json").read_text())
    sp = rep["sampled"]
    assert sp["dt"] == 0.004 and sp["method"] == "tustin" and sp["file"] == "controller_discrete.npz"
    assert sp["verdict"]["verdict"] == "stable"
    assert set(sp["largest_stable"]) == {"tustin", "zoh", "foh"}
    for m in sp["largest_stable"].values():
        assert m["largest_stable"] is None or m["largest_stable"] > 0
    assert "controller_discrete.npz" in (out / "report.md").read_text()
    # the file, read back, is the loop the report judged
    c = load_case(case)
    Kd = load_controller(out / "controller_discrete.npz", c, sampled=True)
    assert isinstance(Kd, SampledController) and Kd.dt == 0.004
    assert sampled_verdict(c.subsystem, c.environment, Kd).status == "stable"
    with pytest.raises(InputFileError, match="discrete-time controller"):
        load_controller(out / "controller_discrete.npz", c)  # a continuous-time reader refuses it


def test_check_judges_the_sampled_loop(designed, capsys):
    case, out = designed
    rc = cli.main(["check", str(case), "--controller", str(out / "controller_discrete.npz"), "--environments", "5",
                   "--json", str(out.parent / "check.json")])
    text = capsys.readouterr().out
    assert "sampled-data loop at Ts = 0.004 s (tustin)" in text
    s = json.loads((out.parent / "check.json").read_text())
    assert s["sampled"] == {"dt": 0.004, "method": "tustin"} and s["environments"] == 6
    assert rc == (0 if s["passed"] else 1)
    res = check_controller(load_case(case), out / "controller_discrete.npz", n_environments=2)
    assert res.sample_time == 0.004 and all(r.status in ("stable", "unstable", "undecided") for r in res.rows)


@pytest.mark.parametrize("bad", ["0", "-1", "abc", "nan", "inf"])
def test_bad_sample_time_exit_2_one_line(tmp_path, capsys, bad):
    case = small_case(tmp_path, 'kind = "static"', 'method = "hinf"')
    rc = cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--sample-time", bad])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--sample-time" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_bad_sample_method_exit_2(tmp_path, capsys):
    case = small_case(tmp_path, 'kind = "static"', 'method = "hinf"')
    rc = cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--sample-time", "0.1", "--sample-method", "x"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--sample-method" in err and len(err.splitlines()) == 1


def test_sample_method_without_sample_time_refused(tmp_path, capsys):
    case = small_case(tmp_path, 'kind = "static"', 'method = "hinf"')
    rc = cli.main(["design", str(case), "--out", str(tmp_path / "o"), "--sample-method", "zoh"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "--sample-method needs --sample-time" in err and len(err.splitlines()) == 1
