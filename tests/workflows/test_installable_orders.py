"""workflows.installable.order_study on the 10-mass chain (examples/chain): K̂ at every order from full to 0.

Every accepted K̂ᵣ is checked against an independent computation (the design loop G⁺ with K̂ᵣ stacked by hand
from the state-space matrices, its numpy eigenvalues and a dense frequency sweep), and the retrofit loop of
every accepted order is stable for hypothesis-drawn admissible environments (Theorem 3.3).
"""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.evaluation import evaluate_loop
from retrofit_control.errors import ParameterError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.random_environments import random_environments
from retrofit_control.synthesis.reduction import reduce_realization
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.installable import format_order_table, order_study
from strategies import hand_closed_loop, loop_with_controller, plus_matrices, sweep_peak

CHAIN = Path(__file__).resolve().parents[2] / "examples" / "chain" / "case.toml"


@pytest.fixture(scope="module")
def study():
    return order_study(CHAIN, n_environments=4, seed=1)


def _design_loop(case, K: LTI) -> np.ndarray:
    Ap, Bp, Cm = plus_matrices(case.subsystem, case.model.model)
    return Ap, Bp, Cm, loop_with_controller(Ap, Bp, Cm, K)


def test_every_accepted_order_stabilizes_g_plus_by_numpy_eigenvalues(study):
    """Accepted: every eigenvalue of the hand-built design loop in the open left half-plane, and γ̂⁺ the peak
    of its d → z response on a dense grid.  Refused: the same reduction has an eigenvalue at or right of the
    axis (to rounding), so no stabilizing order was thrown away."""
    from retrofit_control.files.case import load_case

    case = load_case(CHAIN)
    G = case.subsystem
    rows = study.rows
    assert [r.order for r in rows] == list(range(study.full_order, -1, -1))
    assert study.accepted_orders and study.auto_order in study.accepted_orders
    khat = rows[0].module_controller.lti
    for r in rows:
        if r.accepted:
            K = r.module_controller.lti
            assert K.n_states == r.order
            Ap, Bp, Cm, Acl = _design_loop(case, K)
            assert np.max(np.linalg.eigvals(Acl).real) < -1e-6, r.order
            nk, npl = K.n_states, Ap.shape[0]
            Wp = np.vstack([G.W, np.zeros((npl - G.n, G.W.shape[1]))])
            Sp = np.hstack([G.S, np.zeros((G.S.shape[0], npl - G.n))])
            loop = LTI(Acl, np.vstack([Wp, np.zeros((nk, Wp.shape[1]))]), np.hstack([Sp, np.zeros((Sp.shape[0], nk))]),
                       np.zeros((Sp.shape[0], Wp.shape[1])))
            assert sweep_peak(loop, num=500, refine=3) == pytest.approx(r.gamma_hat, rel=1e-3)
        else:
            A, B, C, D = reduce_realization(khat, r.order, study.method, None if study.method != "weighted" else
                                            _plus(case))
            Acl = _design_loop(case, LTI(A, B, C, D))[3]
            assert np.max(np.linalg.eigvals(Acl).real) > -1e-6, r.order
            assert r.module_controller is None and r.check is None and "does not stabilize" in r.reason


def _plus(case):
    from retrofit_control.synthesis.module_controller import balanced_design_model, design_model

    G, M = case.subsystem, case.model.model
    return balanced_design_model(design_model(G.balanced(), M.balanced()))


def test_the_checks_are_those_of_retrofit_check(study):
    """At every accepted order: the case's environment first, then the random ones, all proven stable; ‖T_zd‖∞
    the given row's norm."""
    for r in study.rows:
        if r.accepted:
            assert r.check.rows[0].family == "given" and r.check.n_environments == 1 + study.n_environments
            assert r.random_counts() == {"stable": study.n_environments, "unstable": 0, "undecided": 0}
            assert r.hinf == r.check.rows[0].hinf and np.isfinite(r.hinf)
            assert r.contingencies is None
    table = format_order_table(study)
    assert table.count("\n") == len(study.rows) + 1 and f"| {study.auto_order} (auto) | proven |" in table
    js = study.as_json()
    assert js["accepted_orders"] == study.accepted_orders and js["smallest_order"] == min(study.accepted_orders)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                  HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), k=st.integers(0, 4))
def test_the_retrofit_loop_is_stable_at_every_accepted_order(study, seed, k):
    """Theorem 3.3: a random admissible environment (of any family: the k-th of a seeded draw) keeps the
    retrofit loop of every accepted order proven stable, and no numpy eigenvalue of the loop stacked by hand
    lies right of the axis."""
    from retrofit_control.files.case import load_case

    case = load_case(CHAIN)
    G, E, M = case.subsystem, case.environment, case.model.model
    env = random_environments(G, k + 1, seed=seed, reference=E)[k].environment
    for r in study.rows:
        if r.accepted:
            K = retrofit_controller(G, r.module_controller, M)
            assert evaluate_loop(G, env, K).status == "stable", (r.order, env.name)
            A = hand_closed_loop(G, env, K.lti).A
            assert np.max(np.linalg.eigvals(A).real) < 1e-7 * max(1.0, np.linalg.norm(A, 1)), (r.order, env.name)


@pytest.mark.parametrize("bad", ["some", [], [1.5], [-1], True])
def test_bad_contingency_orders_are_refused_before_any_work(bad):
    with pytest.raises(ParameterError, match="contingency_orders"):
        order_study(CHAIN, contingency_orders=bad)


@pytest.mark.slow
def test_the_grid_contingencies_are_those_of_retrofit_grid_contingencies(tmp_path):
    """Generator 9 of the 68-bus grid at the full order: the same admissible/inadmissible split and the same
    stable retrofit loops as judge_contingencies (the sweep of ``retrofit grid contingencies``) with the same
    K; every contingency judged has a three-valued verdict."""
    from retrofit_control.files.case import load_case
    from retrofit_control.workflows.grid.contingencies import judge_contingencies
    from retrofit_control.workflows.grid.export import export_case

    exported = export_case("ieee68", 9, tmp_path / "case")
    case = load_case(exported.folder / "case.toml")
    study = order_study(case, n_environments=0, contingencies=exported.split, contingency_orders=[15])
    full = study.rows[0]
    assert full.order == 15 and study.info["contingency_orders"] == [15] and study.info["generator_bus"] == 9
    assert all(r.contingencies is None for r in study.rows[1:])
    K = retrofit_controller(case.subsystem, full.module_controller, case.model.model)
    rows = judge_contingencies(exported.split, K.lti)
    adm = [r for r in rows if r.admissible]
    c = full.contingencies
    assert c["cases"] == len(rows) and c["inadmissible"] == len(rows) - len(adm)
    assert c["stable"] + c["unstable"] + c["undecided"] == len(adm)
    assert c["stable"] == sum(r.retrofit.stable for r in adm)
    assert set(c["not_stable"]) == {r.name for r in adm if not r.retrofit.stable}
