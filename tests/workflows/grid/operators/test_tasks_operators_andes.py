"""``retrofit grid operators`` on a case read by ANDES (Kundur's two-area system): the owners' keys (bus numbers and
``idx:NAME``), the plan's portable task, each owner's own map against its single split, and the command line."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from retrofit_control.errors import ConfigError
from retrofit_control.workflows.grid.operators import OperatorsConfig, parse_generators


def test_generators_may_name_andes_machines_by_idx():
    assert parse_generators("1, idx:GENROU_2") == (1, "idx:GENROU_2")
    assert parse_generators([3, "idx:G 4"]) == (3, "idx:G 4")
    for bad in ("idx:,1", "1,idx:", "1,GENROU_2", "idx:A,idx:A"):
        with pytest.raises(ConfigError, match="--generators"):
            parse_generators(bad)
    with pytest.raises(ConfigError, match="needs a case read by ANDES"):
        OperatorsConfig("ieee68", "13,idx:GENROU_2")
    assert OperatorsConfig("case.xlsx", "1,idx:3").generators == (1, "idx:3")


andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

from retrofit_control.analysis.closed_loop import closed_loop, t_zd  # noqa: E402
from retrofit_control.cli import main  # noqa: E402
from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.linalg.norms import hinf_norm  # noqa: E402
from retrofit_control.model.power.andes_case import AndesCase, load_andes_grid, split_andes_generator  # noqa: E402
from retrofit_control.model.power.andes_owners import AndesOwners  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller  # noqa: E402
from retrofit_control.workflows.grid.operators import grid_operators  # noqa: E402
from retrofit_control.workflows.grid.operators.tasks import tasks  # noqa: E402


def _kundur() -> str:
    return andes.get_case("kundur/kundur_full.xlsx")


@pytest.fixture(scope="module")
def grid():
    return load_andes_grid(AndesCase(_kundur()))


def test_the_plan_splits_the_case_and_its_task_pickles(grid):
    (task,) = next(tasks(OperatorsConfig(grid, "1,idx:3")))
    again = pickle.loads(pickle.dumps(task))
    assert isinstance(again.system, AndesOwners) and again.system.grid.system is None
    assert again.config.source == AndesCase(_kundur()) and again.config.generators == (1, "idx:3")
    assert again.system.network.names == ("generator 1", "generator 3")


@pytest.mark.slow
def test_two_owners_each_own_map_is_that_of_its_single_split(grid):
    """Claims B and C on the ANDES grid, and owner i's ‖T_{z_i d_i}‖∞ without control and with their own controller
    alone against the single split's loop (an independent computation: G_i, Ḡ_i of the single split, the same
    default design)."""
    res = grid_operators(grid, (1, 3))
    assert res["closure"] < 1e-12 and res["grid"] == "kundur_full" and res["buses"] == [1, 3]
    assert all(c["stable"] for c in res["retrofit"]) and len(res["retrofit"]) == 4
    assert res["claim_b"]["retrofit_env_change"] < 1e-9 and res["claim_c"]["own_change"] < 1e-9
    assert res["preexisting_kept"]["retrofit"] < 1e-7
    for gain, bus in zip(res["gain"], (1, 3), strict=True):
        split = split_andes_generator(grid, bus)
        G, E = split.subsystem, split.environment
        model = balanced_truncation(E, 8).model
        K = retrofit_controller(G, design_hinf(G, model, alpha=0.05), model)
        none, alone = (hinf_norm(t_zd(closed_loop(G, E, k), G)) for k in (None, K))
        assert gain["no_control"] == pytest.approx(none, rel=1e-6) and gain["alone"] == pytest.approx(alone, rel=1e-6)
        assert gain["together"] == pytest.approx(alone, rel=1e-8)


@pytest.mark.slow
def test_cli_end_to_end_with_jobs_and_cache(tmp_path, capsys):
    base = ["grid", "operators", _kundur(), "--generators", "1,idx:2", "--no-n1"]  # the N−1 stage: test_andes_n1_kundur
    out = tmp_path / "op"
    assert main([*base, "--out", str(out)]) == 0
    assert (out / "results.json").is_file() and "generator 2" in (out / "report.md").read_text()
    data = json.loads((out / "results.json").read_text())
    assert data["buses"] == [1, "idx:2"] and all(c["stable"] for c in data["retrofit"])
    # the owners as a case: `retrofit check` certifies every subset again, the same loops as the study
    ctrl = sorted(str(p) for p in (out / "owners").glob("controller_*.npz"))
    assert len(ctrl) == 2
    assert main(["check", str(out / "owners" / "case.toml"), "--controllers", *ctrl, "--subsets", "--environments",
                 "0", "--json", str(tmp_path / "check.json")]) == 0  # fmt: skip
    rows = json.loads((tmp_path / "check.json").read_text())["rows"]
    study = sorted(c["hinf"] for c in data["retrofit"] if c["members"])
    assert np.allclose(sorted(r["hinf"] for r in rows), study, rtol=1e-9) and all(r["stable"] for r in rows)
    for k in (1, 2):
        assert main([*base, "--jobs", "2", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / f"j{k}")]) == 0
        again = json.loads((tmp_path / f"j{k}" / "results.json").read_text())
        assert np.allclose([g["gain"] for g in again["gain"]], [g["gain"] for g in data["gain"]], rtol=1e-9)
        assert again["timing"]["cached_tasks"] == (k == 2)
    capsys.readouterr()
    assert main(["grid", "operators", _kundur(), "--generators", "1,idx:1", "--out", str(tmp_path / "x")]) == 2
    assert "twice" in capsys.readouterr().err
