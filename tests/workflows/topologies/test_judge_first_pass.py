"""The topology study's judge (workflows.topologies.judge): the first pass's verdicts are reproduce's, and its
shortcuts (no J_α, no norm, the structural null mode) change nothing against the path they replace."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.bench.topologies import first_pass_reference
from retrofit_control.model.interconnect import preexisting_verdict
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.topologies import parse_subsystem_edges, random_subsystem_sample
from retrofit_control.workflows.reproduce import run_experiments
from retrofit_control.workflows.reproduce.claims import PAPER_CLAIM_IDS, judge_claim, judge_claims
from retrofit_control.workflows.reproduce.config import FIG4_KC, RESPONSE_ALPHA, SweepConfig
from retrofit_control.workflows.topologies import (
    TOPOLOGY_A,
    environment_claims,
    first_pass,
    full_claims,
    structural_null_modes,
)
from retrofit_control.workflows.topologies.judge import _environment, _reference_null_modes

#: A subsystem graph whose simple loop is unstable at every k_c of Fig. 4 (found by the quick study).
UNSTABLE_SIMPLE = "1-4,1-6,2-3,2-4,2-6,4-5"


def _fig4_by_reproduce(edges: str, environment: str = "grid") -> bool | None:
    cfg = SweepConfig(kcs=FIG4_KC, alphas=(RESPONSE_ALPHA,), models=("none",), error_models=(), sensitivity_eps=(),
                      dc_models=(), responses=False, identification=None, subsystem_edges=edges,
                      environment=environment)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return judge_claim("simple_unstable_fig4", run_experiments(cfg))["holds"]


def test_claim_ids_are_the_judges_order():
    rows = judge_claims({"performance": [], "modeling_error": []})
    assert tuple(r["id"] for r in rows) == PAPER_CLAIM_IDS
    with pytest.raises(KeyError, match="unknown claim"):
        judge_claim("nope", {})


@pytest.mark.parametrize("edges", [TOPOLOGY_A, UNSTABLE_SIMPLE])
def test_first_pass_is_reproduces_claim_3(edges):
    """The first pass (Ḡ cached, one design per graph) judges claim 3 as a reproduce run on that network does."""
    row = first_pass(parse_subsystem_edges(edges), ["grid", "geometric-0"])
    for env in ("grid", "geometric-0"):
        assert row["environments"][env]["holds"] == _fig4_by_reproduce(edges, env)
        assert row["environments"][env]["holds"] == (not any(row["environments"][env]["stable"]))


def test_claim_3_flips_between_the_two_graphs():
    a = first_pass(parse_subsystem_edges(TOPOLOGY_A), ["grid"])["environments"]["grid"]
    b = first_pass(parse_subsystem_edges(UNSTABLE_SIMPLE), ["grid"])["environments"]["grid"]
    assert a["holds"] is False and all(a["stable"])
    assert b["holds"] is True and not any(b["stable"])


@pytest.mark.slow
def test_topology_a_verdicts_equal_reproduce_quick():
    """The study's full claims for topology A are those of ``retrofit reproduce --quick`` (same grid)."""
    env = environment_claims("grid")
    study = full_claims(parse_subsystem_edges(TOPOLOGY_A), "grid", modeling_error=env["modeling_error"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = run_experiments(SweepConfig.quick(identification=None))
    assert study["claims"] == {c["id"]: c["holds"] for c in ref["claims"]}


@pytest.mark.slow
@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000))
def test_first_pass_equals_the_path_it_replaces(seed):
    """Random graphs: the first pass (no J_α, no norm, the structural null mode) gives the same design_gamma,
    verdicts and max_real as the design with J_α and evaluate_controller (the pre-existing network judged)."""
    g = random_subsystem_sample(1, seed)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours, ref = first_pass(g, ["grid", "geometric-0"]), first_pass_reference(g, ["grid", "geometric-0"])
    assert ours == ref


@settings(max_examples=6, deadline=None)
@given(seed=st.integers(0, 10_000), kc=st.sampled_from(FIG4_KC), env=st.sampled_from(["grid", "geometric-1"]))
def test_structural_null_mode_is_the_one_the_eigendecomposition_proves(seed, kc, env):
    """Topology A's null mode, proven again on another graph's pre-existing network, is the mode that network's
    own eigendecomposition finds and proves (vector and index)."""
    G = paper_network(1.0, subsystem_edges=random_subsystem_sample(1, seed)[0]).subsystem.balanced()
    E = _environment(float(kc), env).balanced()
    ours = structural_null_modes(G, E, _reference_null_modes(float(kc), env))
    _, theirs = preexisting_verdict(G, E)
    assert ours is not None and len(ours) == len(theirs) == 1
    assert ours[0].index == theirs[0].index and np.array_equal(ours[0].vector, theirs[0].vector)


def test_structural_null_mode_refuses_a_wrong_vector():
    """The proof can fail: a vector that is not the common angle, or a reference of two modes, gives None."""
    G = paper_network(1.0).subsystem.balanced()
    E = _environment(1.0, "grid").balanced()
    (m,) = _reference_null_modes(1.0, "grid")
    bad = type(m)(vector=np.where(np.arange(m.vector.size) == 3, 0.5, m.vector), index=m.index,
                  eigenvalue=m.eigenvalue, residual=m.residual)  # fmt: skip
    assert structural_null_modes(G, E, (bad,)) is None
    assert structural_null_modes(G, E, (m, m)) is None
    assert structural_null_modes(G, E, (m,)) is not None

