"""Closed loops with several operators' controllers (issue 15): claims A, B, C on random networks of 2–4
operators with independent designs (random, possibly wrong or unstable models), and the contrast with simple
controllers."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from multi_strategies import draws, fr_environment, fr_port_wv, make_network
from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.multi import (
    block,
    combination_loop,
    evaluate_combination,
    evaluate_subsets,
    loop_verdict,
    operator_performance,
    port_map,
    subsets,
)
from retrofit_control.model.multi import network_lti, stacked_controller
from retrofit_control.model.random_environments import random_environments
from strategies import fr_blocks

OMEGA = (0.11, 0.8, 2.9, 7.3)
SETTINGS = settings(max_examples=20, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b, 2) / max(1.0, np.linalg.norm(b, 2)))


@SETTINGS
@given(draws())
def test_every_subset_of_retrofit_controllers_is_stable_for_random_rests(d):
    """Claim A: each K̂_i stabilizes its own G⁺_i (designed alone, from a random model) ⇒ every subset of the
    retrofit controllers keeps the network stable, for the drawn rest and random admissible rests of it."""
    assume(d is not None)
    net = d.net
    ctrl = dict(enumerate(d.retrofit))
    rests = [net.rest] + [r.environment for r in random_environments(net.stacked(), 3, seed=1, reference=net.rest,
                                                                     max_order=3)]
    for R in rests:
        for c in evaluate_subsets(net.with_rest(R), ctrl, blocks=False, norm=False):
            assert c.stable, (c.members, c.max_real, R.name)


@SETTINGS
@given(draws())
def test_port_maps_are_unchanged(d):
    """eq. (intinv): with its retrofit controller, v_i → w_i of each subsystem is G_i,wv to 1e-9, computed from
    frequency responses of G_i's blocks and K_i(jω); u_i does not respond to v_i; the package's port map agrees."""
    assume(d is not None)
    for G, K in zip(d.net.subsystems, d.retrofit):
        dm = G.dims
        pm = port_map(G, K)
        for w in OMEGA:
            wv, vu = fr_port_wv(G, K, w)
            g = fr_blocks(G, w)["wv"]
            assert _rel(wv, g) <= 1e-9
            kscale = max(1.0, np.linalg.norm(K.lti.evaluate(1j * w), 2))
            assert np.linalg.norm(vu, 2) <= 1e-9 * kscale * max(1.0, np.linalg.norm(g, 2))
            P = pm.evaluate(1j * w)
            assert _rel(P[: dm.w], g) <= 1e-9
            assert np.linalg.norm(P[-dm.u :], 2) <= 1e-9 * kscale * max(1.0, np.linalg.norm(g, 2))


@SETTINGS
@given(draws())
def test_claim_b_environment_unchanged_by_other_retrofit_controllers(d):
    """Claim B: Ḡ_i with any set of the others' retrofit controllers is Ḡ_i without them, to 1e-9 (state space
    against state space and against the independent frequency-domain Ḡ_i)."""
    assume(d is not None)
    net = d.net
    N = net.n_operators
    for i in range(N):
        others = [k for k in range(N) if k != i]
        base = [net.environment_of(i).as_lti().evaluate(1j * w) for w in OMEGA]
        for r in range(1, len(others) + 1):
            for sub in itertools.combinations(others, r):
                E = net.environment_of(i, {k: d.retrofit[k] for k in sub}).as_lti()
                for w, b in zip(OMEGA, base):
                    assert _rel(E.evaluate(1j * w), b) <= 1e-9
                    assert _rel(fr_environment(net, i, {k: d.retrofit[k] for k in sub}, w), b) <= 1e-9


@SETTINGS
@given(draws())
def test_claim_c_columns_depend_on_their_own_controller_only(d):
    """Claim C: T_{z_j d_i} with any subset S of retrofit controllers equals T_{z_j d_i} with {i} ∩ S, to 1e-9,
    for every j (the own term j = i included)."""
    assume(d is not None)
    net = d.net
    N = net.n_operators
    ctrl = dict(enumerate(d.retrofit))
    resp = {s: [combination_loop(net, {k: ctrl[k] for k in s}).evaluate(1j * w) for w in OMEGA] for s in subsets(range(N))}
    zs, ds = net.slices("z"), net.slices("d")
    for s, R in resp.items():
        for i in range(N):
            ref = resp[(i,) if i in s else ()]
            for j in range(N):
                for a, b in zip(R, ref):
                    assert _rel(a[zs[j], ds[i]], b[zs[j], ds[i]]) <= 1e-9


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(draws(max_operators=3))
def test_loop_assembly_and_cascade(d):
    """combination_loop (closed_loop of the stacked subsystem and the block-diagonal controller) equals the
    network assembled by network_lti; operator i's cascade with its environment including the others'
    controllers gives the loop's T_{z_i d_i} (Theorem 3.3, eq. sstzd) and the bounds of Theorem 3.2 hold."""
    assume(d is not None)
    net = d.net
    ctrl = dict(enumerate(d.retrofit))
    loop = combination_loop(net, ctrl)
    direct = network_lti(net, ctrl, outputs=[("z", k) for k in range(net.n_operators)])
    nz = net.slices("z")[-1].stop
    for w in OMEGA:
        assert _rel(loop.evaluate(1j * w)[:nz], direct.evaluate(1j * w)) <= 1e-9
    K = stacked_controller(net, ctrl)
    assert K.n_states == sum(c.n_states for c in d.retrofit)
    c = evaluate_combination(net, ctrl)
    assume(c.stable and np.all(np.isfinite(c.norms)))
    for i in range(net.n_operators):
        perf = operator_performance(net, i, ctrl)
        assert perf.stable and perf.bounds_hold
        assert perf.hinf == pytest.approx(c.norms[i, i], rel=1e-6, abs=1e-9)


def test_simple_controllers_fail_together_seeded():
    """The contrast (seeded draw): four simple controllers u_i = K̂_i(y_i, w_i), each stable alone with the
    network, destabilize it in combination; the retrofit controllers of the same K̂_i do not, and adding
    them to any set of simple controllers never changes that set's verdict."""
    d = make_network(np.random.default_rng(8), 4, rest_kind="shift")
    net = d.net
    simple = evaluate_subsets(net, dict(enumerate(d.simple)), blocks=False, norm=False)
    alone = {c.members[0]: c.stable for c in simple if len(c.members) == 1}
    assert all(alone.values())
    failing = [c.members for c in simple if len(c.members) >= 2 and not c.stable]
    assert (2, 3) in failing
    for i in range(4):  # the simple controllers do change what each operator sees
        others = {k: d.simple[k] for k in range(4) if k != i}
        a, b = net.environment_of(i, others).as_lti(), net.environment_of(i).as_lti()
        assert max(_rel(a.evaluate(1j * w), b.evaluate(1j * w)) for w in OMEGA) > 1e-2
    assert all(c.stable for c in evaluate_subsets(net, dict(enumerate(d.retrofit)), blocks=False, norm=False))
    for assign in itertools.product((None, "retrofit", "simple"), repeat=4):
        ctrl = {k: (d.retrofit[k] if a == "retrofit" else d.simple[k]) for k, a in enumerate(assign) if a}
        only_simple = {k: d.simple[k] for k, a in enumerate(assign) if a == "simple"}
        v = loop_verdict(*_verdict_inputs(net, ctrl)).stable
        assert v == loop_verdict(*_verdict_inputs(net, only_simple)).stable, assign


def _verdict_inputs(net, ctrl):
    loop = combination_loop(net, ctrl)
    return loop.A, loop.C[: net.slices("z")[-1].stop]


@pytest.mark.slow
def test_simple_controllers_fail_together_count():
    """How often simple controllers each stable alone fail together, over 60 seeded draws (the retrofit ones
    never do): at least one failure must be found."""
    found, eligible = 0, 0
    for seed in range(60):
        d = make_network(np.random.default_rng(seed), 2 + seed % 3, rest_kind=("shift", "stabilizer")[seed % 2])
        if d is None:
            continue
        simple = evaluate_subsets(d.net, dict(enumerate(d.simple)), blocks=False, norm=False)
        alone = {c.members[0]: c.stable for c in simple if len(c.members) == 1}
        elig = [c for c in simple if len(c.members) >= 2 and all(alone[k] for k in c.members)]
        eligible += len(elig)
        found += sum(not c.stable for c in elig)
        assert all(c.stable for c in evaluate_subsets(d.net, dict(enumerate(d.retrofit)), blocks=False, norm=False))
    assert found >= 1 and eligible > found


def test_closed_loop_of_stacked_subsystem_is_the_network():
    """Without controllers, the combination loop is the pre-existing network of the stacked subsystem."""
    d = make_network(np.random.default_rng(3), 3)
    net = d.net
    a = combination_loop(net, {})
    b = closed_loop(net.stacked(), net.rest, None)
    np.testing.assert_allclose(a.A, b.A)
    blk = block(a, net, 1, 2)
    assert blk.n_outputs == net.subsystems[1].dims.z and blk.n_inputs == net.subsystems[2].dims.d


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4, 5, 6, 7, 8, 10, 11])  # seed 9 is a rejected draw
def test_spectrum_is_the_union_of_the_upstream_loops_and_the_network(seed):
    """The cascade of Theorem 3.3 applied per operator: the closed-loop eigenvalues with every retrofit controller
    are those of each G⁺_i closed with K̂_i (eq. localstab) plus those of the network without control
    (seeded draws; eigenvalues matched one to one, to 1e-6 relative)."""
    from scipy.optimize import linear_sum_assignment

    from retrofit_control.synthesis.module_controller import design_loop, design_model

    d = make_network(np.random.default_rng(seed), 2 + seed % 3, rest_kind=("shift", "stabilizer")[seed % 2])
    if d is None:
        pytest.skip("rejected draw")
    net = d.net
    lam = np.linalg.eigvals(combination_loop(net, dict(enumerate(d.retrofit))).A)
    parts = [np.linalg.eigvals(combination_loop(net, {}).A)]
    for G, K in zip(net.subsystems, d.retrofit):
        parts.append(np.linalg.eigvals(design_loop(design_model(G, K.model), K.module_controller.lti).A))
    ref = np.concatenate(parts)
    assert lam.size == ref.size
    cost = np.abs(lam[:, None] - ref[None, :])
    r, c = linear_sum_assignment(cost)
    assert cost[r, c].max() <= 1e-6 * max(1.0, np.abs(lam).max())


def test_stiff_retrofit_controllers_of_three_operators_are_proven_stable_together():
    """Three operators' α = 0.01 designs without a model (stiff K̂): every subset is proven stable, the common
    angle set aside as the network's null mode extended to the controllers' copies of the state (the whole
    loop's own eigenvector misses those entries by ~1e-9 and cannot be proven; the exact test then sees the
    mode on the imaginary axis and calls the loop unstable)."""
    from retrofit_control.analysis.multi import combination_loop, evaluate_combination, loop_verdict
    from retrofit_control.model.multi_oscillators import operators_network
    from retrofit_control.workflows.operators import design_operators

    net = operators_network(4.0, 3, rows=3, cols=3)
    designs = {d.name: d.retrofit for d in design_operators(net, "none", alpha=0.01)}
    nz = net.slices("z")[-1].stop
    pre = combination_loop(net, None)
    for r in range(1, 4):
        for names in itertools.combinations(sorted(designs), r):
            c = evaluate_combination(net, {k: designs[k] for k in names}, blocks=False, norm=False)
            assert c.stable, names
    # the same verdict from the loop's matrices, and the spectrum it is about (computed independently)
    loop = combination_loop(net, designs)
    assert loop_verdict(loop.A, loop.C[:nz], (pre.A, pre.C[:nz])).stable
    lam = np.linalg.eigvals(loop.A)
    assert np.sum(np.abs(lam) < 1e-8) == 1  # exactly one mode at the origin (the common angle), the rest stable
    assert np.max(np.sort(lam.real)[:-1]) < 0
    # each operator's cascade under the environment that holds the others' stiff controllers: its pre-existing
    # block's null mode runs through those controllers' states, proven from its own eigenvector snapped at 1e-6
    from retrofit_control.analysis.multi import operator_performance

    for name in designs:
        p = operator_performance(net, name, designs)
        assert p.stable and p.bounds_hold, name
