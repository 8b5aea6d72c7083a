"""WECC 179's held N−1 at generator 3 (slow: about 40 s): the held retrofit loop of outage Line_14 (15-18) has one real
eigenvalue within 1e-5 of the axis (the held pairing's common-angle mode) at 544 states, where the eigenvalue disks are
infinite, the Lyapunov certificate cannot prove P ≻ 0 and Arb is not tried (BALL_LIMIT); the isolated-mode certificate
decides it stable (linalg.isolated_mode), as Theorem 3.3 predicts for an admissible held pairing."""

from __future__ import annotations

import pytest

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.linalg import verdicts as V  # noqa: E402
from retrofit_control.model.power import andes_case as ac  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller, simple_controller  # noqa: E402
from retrofit_control.workflows.grid.andes import andes_split  # noqa: E402
from retrofit_control.workflows.grid.contingencies import andes_contingency_tasks, judge_contingency  # noqa: E402
from retrofit_control.workflows.grid.export import GRID_ALPHA  # noqa: E402


@pytest.mark.slow
def test_held_line_14_loop_is_decided_by_the_isolated_mode_certificate():
    case = ac.AndesCase(andes.get_case("wecc/wecc.raw"), andes.get_case("wecc/wecc_full.dyr"))
    split, _ = andes_split(case, 3)
    G, E = split.subsystem, split.environment
    model = balanced_truncation(E, 8).model
    Kh = design_hinf(G, model, alpha=GRID_ALPHA)
    K, S = retrofit_controller(G, Kh, model), simple_controller(G, Kh)
    tasks = andes_contingency_tasks(split, case, (K.lti, S.lti), load_step=0.0)
    task = next(t for t in tasks if t.branch is not None and t.branch[0] == "Line_14")
    before = V.certified_statistics()["isolated"]
    row = judge_contingency(task)
    assert row.admissible, row.reason
    assert row.retrofit.status == "stable", row.retrofit
    assert -1e-5 < row.retrofit.max_real < 0  # the slow mode near the axis
    assert row.retrofit.hinf < row.none.hinf
    assert V.certified_statistics()["isolated"] > before  # decided by the isolated-mode certificate
    assert row.standard.retrofit.status == "stable"
