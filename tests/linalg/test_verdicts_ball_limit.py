"""certified_verdict (linalg/verdicts.py) above BALL_LIMIT states: "undecided" at once, with the reason, whatever the
matrix (a size rule, not a clock); at the limit and below the enclosure is still tried and decides."""

import time

import numpy as np
import pytest

from retrofit_control.linalg import verdicts
from retrofit_control.linalg.verdicts import BALL_LIMIT, certified_verdict, judge


def test_above_the_limit_is_undecided_at_once_with_the_reason():
    A = -np.eye(BALL_LIMIT + 1)  # trivially stable: the rule is the size, not the difficulty
    t0 = time.process_time()
    v = certified_verdict(A)
    assert time.process_time() - t0 < 1.0
    assert v.status == "undecided" and v.certified
    assert f"{BALL_LIMIT + 1} states" in v.reason and f"up to {BALL_LIMIT}" in v.reason


def test_at_the_limit_the_enclosure_is_tried(monkeypatch):
    monkeypatch.setattr(verdicts, "BALL_LIMIT", 3)
    A = np.diag([-1.0, -2.0, -3.0])
    assert certified_verdict(A).status == "stable"
    assert certified_verdict(np.diag([-1.0, -2.0, -3.0, -4.0])).status == "undecided"


def test_judge_reaches_the_rule_only_where_the_other_proofs_fail(monkeypatch):
    """A matrix the double-precision disks decide is judged as before, however large the limit's side."""
    monkeypatch.setattr(verdicts, "BALL_LIMIT", 1)
    rng = np.random.default_rng(0)
    Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    A = Q @ np.diag([-1.0, -2.0, -3.0, -4.0, -5.0, -6.0]) @ Q.T
    assert judge(A).status == "stable"


@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_below_the_limit_small_cases_still_decide(sign):
    A = np.array([[sign * 1e-3, 1.0], [0.0, -1.0]])
    assert certified_verdict(A).status == ("stable" if sign < 0 else "unstable")
