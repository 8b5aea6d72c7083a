"""``retrofit grid operators``: two owners on the 68-bus grid, every subset certified, own maps unchanged."""

from __future__ import annotations

import json

import pytest

from retrofit_control.cli import main
from retrofit_control.errors import ConfigError
from retrofit_control.workflows.grid.operators import grid_operators, parse_generators


@pytest.fixture(scope="module")
def results():
    return grid_operators("ieee68", (13, 16), outages=("30-61",))  # the N−1 stage on one outage (and the load step)


def test_every_subset_is_stable_and_each_owner_keeps_their_map(results):
    assert [c["verdict"] for c in results["retrofit"]] == ["stable"] * 4
    assert results["closure"] <= 1e-12
    assert results["claim_b"]["retrofit_env_change"] < 1e-9 and results["claim_c"]["own_change"] < 1e-9
    for g in results["gain"]:
        assert g["together"] == pytest.approx(g["alone"], rel=1e-9) and g["gain"] > 1
    assert results["preexisting_kept"]["retrofit"] < 1e-8


def test_n1_stage_judges_the_set_with_every_controller(results):
    s = results["n1_summary"]
    assert [r["name"] for r in results["n1"]] == ["nominal", "outage 30-61", "load 17 +10%"]
    assert s["cases"] == 3 and s["admissible"] == 3 and s["held"]["stable"] == 3
    nominal = results["n1"][0]["held"]  # the nominal case is the first stage's loop with every controller
    assert nominal["own"] == pytest.approx([g["together"] for g in results["gain"]], rel=1e-6)


def test_parse_generators():
    assert parse_generators("13, 14,15") == (13, 14, 15)
    for bad in ("13", "13,13", "a,b", "0,3"):
        with pytest.raises(ConfigError, match="--generators"):
            parse_generators(bad)


def test_cli(tmp_path, capsys):
    out = tmp_path / "op"
    assert main(["grid", "operators", "ieee68", "--generators", "13,16", "--no-n1", "--out", str(out)]) == 0
    data = json.loads((out / "results.json").read_text())
    assert data["buses"] == [13, 16] and "Every subset" in (out / "report.md").read_text()
    assert "n1" not in data and "Not run (`--no-n1`" in (out / "report.md").read_text()
    # the owners as a case for `retrofit check`: every subset certified again there, the same loops (‖T_zd‖∞ to 1e-9)
    owners = out / "owners"
    ctrl = [str(owners / f"controller_generator_{b}.npz") for b in (13, 16)]
    assert main(["check", str(owners / "case.toml"), "--controllers", *ctrl, "--subsets", "--environments", "0",
                 "--json", str(tmp_path / "check.json")]) == 0  # fmt: skip
    check = json.loads((tmp_path / "check.json").read_text())
    assert check["passed"] and check["operators"] == ["generator_13", "generator_16"]
    study = {tuple(c["members"]): c for c in data["retrofit"] if c["members"]}
    for row in check["rows"]:
        members = tuple(n.replace("_", " ") for n in row["controllers"])
        assert row["stable"] and study[members]["stable"]
        assert row["hinf"] == pytest.approx(study[members]["hinf"], rel=1e-9)
    assert len(check["rows"]) == len(study) == 3
    for argv in (["--generators", "13"], ["--generators", "13,99"], ["--generators", "13,16", "--model", "bt0"]):
        assert main(["grid", "operators", "ieee68", *argv, "--out", str(tmp_path / "x")]) == 2
        assert not (tmp_path / "x").exists()


def test_the_null_mode_is_set_aside_whatever_the_owners_state_order():
    # generators 15 and 16 as the only owners: the network's null-mode proof pivots on a state of the rest, whose
    # extension to the controllers misses its proof; the loop's own proof must set it aside (it once gave a
    # structural-zero "unstable" for a loop that is stable with 13 as a third owner without controller)
    from retrofit_control.analysis.multi import evaluate_combination
    from retrofit_control.model.power.owners import split_at_generators
    from retrofit_control.workflows.grid.export import generator_index, nominal_system
    from retrofit_control.workflows.operators import design_operators

    ps = nominal_system("ieee68")
    statuses = []
    for buses in ((15, 16), (13, 15, 16)):
        net = split_at_generators(ps, [generator_index(ps.grid, b) for b in buses]).network
        designs = design_operators(net, "bt8", alpha=0.05)
        Ks = {k: d.retrofit for k, d in enumerate(designs) if net.names[k] in ("generator 15", "generator 16")}
        statuses.append(evaluate_combination(net, Ks, blocks=False, norm=False).status)
    assert statuses == ["stable", "stable"]
