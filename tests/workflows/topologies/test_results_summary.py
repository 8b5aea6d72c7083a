"""The topology study's results (workflows.topologies.results): each study claim flips on hand-built rows, the
summary counts shares, the joint set and conflicts, the candidate rule."""

from __future__ import annotations

import copy

import pytest

from retrofit_control.workflows.reproduce.claims import PAPER_CLAIM_IDS, judge_claim
from retrofit_control.workflows.reproduce.config import QUICK_KC
from retrofit_control.workflows.topologies import STUDY_CLAIMS, candidate_key, summarize


# ----------------------------------------------------------------------------- hand-built claims
def _row(kc, alpha, model, *, simple_stable, ret, simple, ghat, gcheck=1.0, no_control=10.0):
    return {"kc": kc, "alpha": alpha, "model": model, "no_control_hinf": no_control,
            "retrofit": {"stable": True, "hinf": ret, "gamma_hat": ghat, "gamma_check": gcheck, "bounds_hold": True},
            "simple": {"stable": simple_stable, "hinf": simple if simple_stable else None}}  # fmt: skip


def _all_hold() -> dict:
    """Performance rows (the quick grid) on which every study claim holds."""
    rows = []
    for a in (0.2, 0.01):
        for m in ("none", "static", "bt2", "bt8"):
            for kc in QUICK_KC:
                if m in ("none", "static"):
                    rows.append(_row(kc, a, m, simple_stable=False, ret=1.0, simple=None, ghat=0.9, gcheck=kc))
                else:
                    rows.append(_row(kc, a, m, simple_stable=True, ret=0.95, simple=0.95, ghat=0.9))
    return {"performance": rows, "modeling_error": []}


def _edit(res: dict, pred, **changes) -> dict:
    out = copy.deepcopy(res)
    for r in out["performance"]:
        if pred(r):
            for path, value in changes.items():
                head, _, tail = path.partition("__")
                if tail:
                    r[head][tail] = value
                else:
                    r[head] = value
    return out


FLIPS = {
    "simple_unstable_fig4": lambda res: _edit(
        res, lambda r: r["model"] == "none" and r["alpha"] == 0.2 and r["kc"] == 4.0, simple__stable=True, simple__hinf=1.0
    ),
    "simple_unstable_most": lambda res: _edit(
        res, lambda r: r["model"] in ("none", "static") and r["alpha"] == 0.01, simple__stable=True, simple__hinf=1.0
    ),
    "bt2_comparable_below_4": lambda res: _edit(res, lambda r: r["model"] == "bt2" and r["kc"] == 1.0, retrofit__hinf=1.5),
    "bt8_comparable_all": lambda res: _edit(
        res, lambda r: r["model"] == "bt8" and r["kc"] == 10.0, simple__stable=False, simple__hinf=None
    ),
    "retrofit_better_than_none": lambda res: _edit(res, lambda r: r["alpha"] == 0.01, no_control_hinf=0.5),
    "zcheck_grows_with_kc": lambda res: _edit(
        res, lambda r: r["model"] == "none" and r["alpha"] == 0.2 and r["kc"] == 10.0, retrofit__gamma_check=0.5
    ),
}


def test_hand_built_study_claims_hold():
    res = _all_hold()
    assert all(judge_claim(c, res)["holds"] is True for c in STUDY_CLAIMS)


@pytest.mark.parametrize("claim", STUDY_CLAIMS)
def test_each_hand_built_claim_flips(claim):
    res = FLIPS[claim](_all_hold())
    assert judge_claim(claim, res)["holds"] is False


# ----------------------------------------------------------------------------- the summary
def _entry(edges, fp, claims=None, sampled=False):
    full = {"grid": {"main": {c: (c in claims) for c in PAPER_CLAIM_IDS}}} if claims is not None else {}
    return {"edges": edges, "n_edges": edges.count(",") + 1, "design_gamma": 1.0, "design_error": None,
            "first_pass": {"main": {"grid": {"holds": fp, "stable": [], "max_real": [0.1, 0.2, 0.3]}}},
            "full": full, "sampled_failure": {"grid": sampled}}  # fmt: skip


def test_summary_counts_shares_joint_and_conflicts():
    every = set(PAPER_CLAIM_IDS)
    graphs = [
        _entry("1-2,2-3,3-4,4-5,5-6", True, every),  # all eleven
        _entry("1-2,1-3,1-4,1-5,1-6", True, every - {"bt8_comparable_all"}),
        _entry("1-2,2-3,3-4,4-5,1-6", False, {"bt8_comparable_all", "zcheck_grows_with_kc"}, sampled=True),
        _entry("1-3,2-3,3-4,4-5,5-6", False),  # not judged
    ]
    env = {"grid": {"claims": {"bt8_error_30pct": True, "error_decreases_with_order": True,
                               "error_increases_with_kc": True}}}  # fmt: skip
    study = {"config": {"environments": ["grid"], "robust_eps": []}, "graphs": graphs, "environments": env}
    s = summarize(study)
    sh = s["shares"]["grid"]
    assert sh["simple_unstable_fig4"]["first_pass"] == {"holds": 2, "of": 4, "share": 0.5}
    assert sh["bt8_comparable_all"]["survivors"] == {"holds": 1, "of": 2, "share": 0.5}
    # estimate: 1/2 of the 2 survivors + 1/1 of the 2 failures, over 4 graphs
    assert sh["bt8_comparable_all"]["estimated_share"] == pytest.approx((0.5 * 2 + 1.0 * 2) / 4)
    assert s["joint"]["grid"]["graphs"] == ["1-2,2-3,3-4,4-5,5-6"] and s["joint"]["grid"]["exact"]
    assert s["all_eleven"]["grid"]["graphs"] == ["1-2,2-3,3-4,4-5,5-6"]
    assert s["conflicts"]["grid"]["max_study_claims_held"] == 6
    # the environment's claims decide "all eleven" for every graph at once
    env["grid"]["claims"]["bt8_error_30pct"] = False
    assert summarize(study)["all_eleven"]["grid"]["graphs"] == []


def test_candidate_rule_prefers_more_claims_then_fewer_edges():
    many = _entry("1-2,2-3,3-4,4-5,5-6,1-6", True, set(STUDY_CLAIMS))
    few = _entry("1-2,2-3,3-4,4-5,5-6", True, set(STUDY_CLAIMS))
    worse = _entry("1-2,1-3,1-4,1-5,1-6", True, set(STUDY_CLAIMS[:3]))
    unjudged = _entry("1-3,2-3,3-4,4-5,5-6", True)
    ranked = sorted([many, worse, unjudged, few], key=lambda e: candidate_key(e, ["grid"]))
    assert [e["edges"] for e in ranked] == [few["edges"], many["edges"], worse["edges"], unjudged["edges"]]
