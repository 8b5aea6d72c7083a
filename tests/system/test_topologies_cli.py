"""End to end: ``retrofit topologies`` and ``retrofit reproduce --subsystem-edges`` (the missing Fig. 3)."""

from __future__ import annotations

import csv
import json

import pytest

from retrofit_control import cli
from retrofit_control.workflows import reproduce
from retrofit_control.workflows.topologies import STUDY_CLAIMS, TOPOLOGY_A


def run(argv, capsys):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize(
    ("edges", "fragment"),
    [("1-2,2-9", "2-9"), ("1-2,2-2", "2-2"), ("1-2,2-3", "not connected"), ("1-2;2-3", "i-j")],
)
def test_reproduce_refuses_bad_subsystem_edges(edges, fragment, tmp_path, capsys):
    rc, _, err = run(["reproduce", "--quick", "--out", tmp_path / "r", "--subsystem-edges", edges], capsys)
    assert rc == 2 and fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "r").exists()


def test_reproduce_runs_on_the_given_graph(tmp_path, capsys, monkeypatch):
    seen = {}

    class Stop(Exception):
        pass

    def fake(cfg, **kw):
        seen["cfg"] = cfg
        raise Stop

    monkeypatch.setattr(reproduce, "run_experiments", fake)
    rc = cli.main(["reproduce", "--quick", "--out", str(tmp_path / "r"), "--subsystem-edges", "2-1, 3-2,3-4,4-5,5-6",
                   "--environment", "geometric-3"])  # fmt: skip
    assert rc == 3  # the stand-in stopped the run after it was configured
    assert seen["cfg"].subsystem_edges == ((1, 2), (2, 3), (3, 4), (4, 5), (5, 6))
    assert seen["cfg"].environment == "geometric-3" and seen["cfg"].kcs == (1.0, 4.0, 10.0)


@pytest.mark.parametrize("argv", [["--environments", "grid,moon"], ["--sample", "0"], ["--jobs", "0"]])
def test_topologies_refuses_bad_options(argv, tmp_path, capsys):
    rc, _, err = run(["topologies", "--quick", "--out", tmp_path / "t", *argv], capsys)
    assert rc == 2 and err.startswith("retrofit: error:") and err.count("\n") == 1
    assert not (tmp_path / "t").exists()


@pytest.mark.slow
def test_topologies_quick_end_to_end(tmp_path, capsys):
    out = tmp_path / "t"
    rc, text, _ = run(["topologies", "--quick", "--sample", "2", "--environments", "grid", "--out", out], capsys)
    assert rc == 0 and "candidate" in text
    study = json.loads((out / "topologies.json").read_text(encoding="utf-8"))
    rows = list(csv.DictReader((out / "topologies.csv").open(encoding="utf-8")))
    assert len(rows) == study["n_graphs"] == len(study["graphs"]) >= 2
    assert TOPOLOGY_A in {r["edges"] for r in rows}
    for sub in ("candidate", "topology_a"):
        assert (out / sub / "report.md").is_file() and (out / sub / "fig4a.png").is_file()
    # topology A's verdicts in the study are those of its reproduction on the same (quick) grid
    a = next(g for g in study["graphs"] if g["edges"] == TOPOLOGY_A)["full"]["grid"]["main"]
    repro = json.loads((out / "topology_a" / "results.json").read_text(encoding="utf-8"))
    assert {c: a[c] for c in STUDY_CLAIMS} == {c["id"]: c["holds"] for c in repro["claims"] if c["id"] in STUDY_CLAIMS}
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Answer" in report and "topologies_shares.png" in report and study["candidate"] in report
