"""N−1 on a case read by ANDES (workflows.grid.contingencies.judge_andes_contingency): the tasks pickle without ANDES
objects, the held variant's retrofit loops stable on every admissible outage of Kundur (Theorem 3.3), a held row
against an independent split, an islanding outage set aside with its reason, the command line end to end."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys

import numpy as np
import pytest

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip
from retrofit_control.analysis.evaluation import evaluate_loop  # noqa: E402
from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.files.matrices import save_controller  # noqa: E402
from retrofit_control.model.power import andes_case as ac  # noqa: E402
from retrofit_control.model.power import andes_contingency as acn  # noqa: E402
from retrofit_control.model.power.andes_split import installed_controller  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller  # noqa: E402
from retrofit_control.workflows.grid.andes import andes_split  # noqa: E402
from retrofit_control.workflows.grid.contingencies import (  # noqa: E402
    STUDY,
    ContingenciesConfig,
    ContingencyRow,
    andes_contingency_tasks,
    format_table,
    judge_contingency,
    physical_subsystem,
)
from retrofit_control.workflows.grid.export import GRID_ALPHA  # noqa: E402
from retrofit_control.workflows.study import run_study  # noqa: E402

KUNDUR = "kundur/kundur_full.xlsx"


@pytest.fixture(scope="module")
def base():
    case = ac.AndesCase(andes.get_case(KUNDUR))
    split, _ = andes_split(case, 1)
    G, E = split.subsystem, split.environment
    model = balanced_truncation(E, 8).model
    Kh = design_hinf(G, model, alpha=GRID_ALPHA)
    K, S = retrofit_controller(G, Kh, model), simple_controller(G, Kh)
    return case, split, (K.lti, S.lti)


@pytest.fixture(scope="module")
def tasks(base):
    case, split, controllers = base
    return andes_contingency_tasks(split, case, controllers, load_step=0.1)


def test_tasks_carry_the_case_and_the_branch_not_andes_objects(base, tasks):
    _, split, _ = base
    assert [t.kind for t in tasks].count("outage") == len(acn.andes_lines(split.grid)) and tasks[-1].kind == "load step"
    for t in tasks:
        blob = pickle.dumps(t)
        assert b"andes.system" not in blob and b"kvxopt" not in blob
        assert pickle.loads(blob).branch == t.branch
    # the signals the controller reads are physical in the split's balanced realization (and a wrong scaling says so)
    G, t = split.subsystem, split.scaling[: split.subsystem.n]
    assert physical_subsystem(G, t)["physical"] and not physical_subsystem(G, 3.0 * t)["physical"]


@pytest.mark.slow
def test_held_row_against_an_independent_split(tasks):
    task = next(t for t in tasks if t.branch is not None and t.branch[0] == "Line_2")
    row = judge_contingency(task)
    grid = acn.load_andes_contingency(task.case, outage="Line_2")
    split = ac.split_andes_generator(grid, 1)
    K, S = task.controllers
    held = evaluate_loop(task.G_ref, split.environment, K)  # nominal G, post-outage Ḡ
    # the grid as it is, with the controller as installed (w formed from y with the nominal Γ)
    std = evaluate_loop(split.subsystem, split.environment, installed_controller(K, task.G_ref))
    assert row.admissible and row.retrofit.status == held.status == "stable"
    assert row.retrofit.hinf == pytest.approx(held.hinf, rel=1e-9)
    assert row.standard.retrofit.status == std.status == "stable"
    assert row.standard.retrofit.hinf == pytest.approx(std.hinf, rel=1e-9)
    # fed the new split's Γx instead (a signal no device has), the loop drives the common-angle mode unstable
    assert evaluate_loop(split.subsystem, split.environment, K, norm=False).status == "unstable"
    assert row.closure < 1e-9 and row.standard.g_change > 1e-5  # G changes in the standard variant
    p0, p1 = task.point_ref, acn.machine_operating_point(grid, split.machine)
    assert row.point_change["dP"] == pytest.approx(p1["P"] - p0["P"], abs=1e-12)
    assert row.compensation == pytest.approx(np.hypot(p1["P"] - p0["P"], p1["Q"] - p0["Q"]), abs=1e-12)


@pytest.mark.slow
def test_islanding_outage_set_aside_with_its_reason(tasks):
    task = next(t for t in tasks if t.branch is not None and t.branch[1] == 1)  # generator 1's own transformer
    row = judge_contingency(task)
    assert not row.admissible and row.reason == "islands bus(es) 1" and row.retrofit is None
    assert not row.standard.solved and row.standard.reason == row.reason
    assert row.as_json()["branch"] == [str(b) for b in task.branch]


@pytest.mark.slow
def test_held_retrofit_loops_stable_on_every_admissible_kundur_outage(base):
    """Theorem 3.3: the nominal G with every admissible post-contingency Ḡ, the retrofit loop proven stable."""
    case, split, (K, S) = base
    config = ContingenciesConfig(source=case, generator=1, controller=K, simple=S, load_step=0.1)
    sweep = run_study(STUDY, config, jobs=2)["_sweep"]
    adm = [r for r in sweep.rows if r.admissible]
    assert len(adm) >= 5 and all(r.retrofit.status == "stable" for r in adm)
    assert all(r.closure < 1e-9 for r in sweep.rows if r.closure is not None)
    # the rows keep the GUILDA sweep's keys and add the ANDES ones
    keys = set(sweep.rows[1].as_json())
    assert set(ContingencyRow("x", "outage", False).as_json()) <= keys and {"point_change", "closure", "branch"} <= keys
    s = sweep.summary()
    assert s["retrofit_stable"] == s["admissible"] and set(s["point_change_range"]) >= {"dP", "dQ", "dV", "ddelta"}
    assert "std: reported, not a failure" in format_table(sweep)


@pytest.mark.slow
def test_command_line_end_to_end_on_kundur(base, tmp_path):
    """``retrofit grid contingencies CASE.xlsx`` with the controller files of the nominal design (saved as
    ``retrofit design`` saves them), ``--jobs 2``, ``--json`` and ``--cache`` (the second run reads every task back)."""
    kundur = andes.get_case(KUNDUR)
    _, _, (K, S) = base
    save_controller(tmp_path / "controller.npz", K)
    save_controller(tmp_path / "simple_controller.npz", S)
    run = [sys.executable, "-m", "retrofit_control.cli"]
    controller = str(tmp_path / "controller.npz")
    args = [*run, "grid", "contingencies", kundur, "--generator", "1", "--controller", controller, "--load-step", "0",
            "--json", str(tmp_path / "n1.json"), "--cache", str(tmp_path / "cache"), "--jobs", "2"]  # fmt: skip
    out = subprocess.run(args, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert "standard N-1 (reported, not a failure)" in out.stdout
    d = json.loads((tmp_path / "n1.json").read_text())
    assert d["info"]["engine"] == "andes" and d["summary"]["retrofit_stable"] == d["summary"]["admissible"]
    assert {r["reason"] for r in d["rows"] if not r["admissible"]} >= {"islands bus(es) 1"}
    assert d["simple_controller"] is not None and all(r["simple"] is not None for r in d["rows"] if r["admissible"])
    again = subprocess.run(args, capture_output=True, text=True)  # every contingency read back from the cache
    assert again.returncode == 0 and f"{len(d['rows'])} contingencies read back, 0 computed" in again.stdout
    assert json.loads((tmp_path / "n1.json").read_text())["rows"] == d["rows"]


@pytest.mark.slow
def test_nominal_task_judged_once_and_equal_to_an_independent_evaluation(base, tasks):
    """The nominal task's held and standard loops are the same loops (its G is the nominal G bit for bit): judged
    once, and equal to the nominal split's loops evaluated here."""
    _, split, (K, S) = base
    row = judge_contingency(tasks[0])
    assert tasks[0].kind == "nominal" and row.admissible and row.standard.g_change == 0
    assert row.retrofit is row.standard.retrofit and row.none is row.standard.none
    for got, ctrl in ((row.retrofit, K), (row.simple, S), (row.none, None)):
        ref = evaluate_loop(split.subsystem, split.environment, ctrl)
        assert got.status == ref.status and got.hinf == pytest.approx(ref.hinf, rel=1e-9)


@pytest.mark.slow
def test_andes_tasks_on_a_dask_cluster_give_the_serial_rows(tasks):
    """The N−1 tasks of a case read by ANDES run on a local Dask cluster of worker processes (each loads the case
    itself: the tasks carry its path, not ANDES objects): the rows are those of the serial run, bit for bit."""
    distributed = pytest.importorskip("distributed")
    from retrofit_control.workflows.parallel import run_tasks

    some = [tasks[0], *[t for t in tasks if t.kind == "outage"][:2], tasks[-1]]  # nominal, two outages, the load step
    serial = [judge_contingency(t).as_json() for t in some]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        rows = run_tasks(judge_contingency, some, scheduler=cl.scheduler_address)
    got = [r.as_json() for r in rows]
    assert json.dumps(got, sort_keys=True, default=str) == json.dumps(serial, sort_keys=True, default=str)
