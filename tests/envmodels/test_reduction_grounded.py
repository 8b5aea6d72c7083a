"""The grounded reduction (envmodels/reduction.py): the DC-matched model with a rank-one correction of D that
makes G⁺ (eq. defGpls) Hurwitz with spectral abscissa −σ, and its refusals."""

from __future__ import annotations

import re

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import retrofit_control as rc
from retrofit_control.envmodels.reduction import (
    GROUNDED_MARGIN,
    GROUNDED_RTOL,
    balanced_truncation,
    dc_matched_reduction,
    grounded_reduction,
)
from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.linalg.verdicts import judge
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.oscillators import oscillator_network, paper_network
from retrofit_control.model.systems import Environment, Subsystem
from strategies import make_case

# low orders of small networks cut between nearly equal Hankel singular values (warned; not the point here)
pytestmark = pytest.mark.filterwarnings("ignore::retrofit_control.errors.TruncationWarning")


def dc_gain(E: Environment) -> np.ndarray:
    return E.D - (E.C @ np.linalg.solve(E.A, E.B) if E.n_states else 0.0)


def abscissa(G: Subsystem, model: Environment) -> float:
    return float(np.max(np.linalg.eigvals(plus_subsystem(G, model).A).real))


def random_oscillators(seed: int, n: int, ns: int):
    """A connected random oscillator network of n nodes (random inertia, damping, stiffness); G = nodes 0..ns−1."""
    rng = np.random.default_rng(seed)
    g = nx.Graph()
    for i in range(n):
        g.add_node(i, M=float(rng.uniform(0.5, 2.0)), D=float(rng.uniform(0.1, 0.5)))
    for i in range(1, n):  # a random tree grown from node 0: nodes 0..ns-1 are connected, so is every prefix
        g.add_edge(i, int(rng.integers(0, i)), K=float(rng.uniform(1.0, 5.0)))
    for _ in range(int(rng.integers(0, n))):
        a, b = (int(x) for x in rng.choice(n, 2, replace=False))
        g.add_edge(a, b, K=float(rng.uniform(1.0, 5.0)))
    sub = list(range(ns))
    return oscillator_network(g, sub, u_nodes=[0], d_nodes=[0], y_nodes=sub)


def check_grounded(G: Subsystem, E: Environment, order: int, sigma: float):
    """Every promise of grounded_reduction on one problem; returns the result."""
    dc = dc_matched_reduction(E, order)
    rm = grounded_reduction(E, order, G, margin=sigma)
    assert rm.kind == "grounded" and rm.order == dc.order and rm.margin == sigma
    # only D changes, by a rank-one ΔD; so Ḡ_apx(0) = Ḡ(0) + ΔD
    for k in ("A", "B", "C"):
        np.testing.assert_array_equal(getattr(rm.model, k), getattr(dc.model, k))
    dD = rm.correction
    np.testing.assert_allclose(rm.model.D, dc.model.D + dD, rtol=0, atol=0)
    scale = max(1.0, np.linalg.norm(dc_gain(E)))
    np.testing.assert_allclose(dc_gain(rm.model) - dc_gain(E), dD, rtol=0, atol=1e-8 * scale)
    sv = np.linalg.svd(dD, compute_uv=False)
    assert sv[1:].sum() <= 1e-12 * max(sv[0], 1e-300) if sv.size > 1 else True
    # G⁺ is proven Hurwitz, with its spectral abscissa at −σ
    v = judge(plus_subsystem(G, rm.model).A)
    assert v.stable and v.upper < 0, v.reason
    assert rm.plus_verdict is not None and rm.plus_verdict.stable
    assert -sigma * (1 + GROUNDED_RTOL) <= v.max_real <= -sigma, v.max_real
    # the correction is no larger than needed: 99 % of it leaves G⁺'s abscissa above −σ
    if sv[0] > 0:
        assert abscissa(G, Environment(dc.model.A, dc.model.B, dc.model.C, dc.model.D + 0.99 * dD)) > -sigma
    return rm


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(3, 8),
    data=st.data(),
    sigma=st.floats(0.002, 0.02),
)
def test_grounded_model_makes_g_plus_hurwitz_on_momentum_conserving_networks(seed, n, data, sigma):
    """Random oscillator networks conserve momentum: the DC-matched G⁺ keeps a mode at 0, the grounded one has
    abscissa −σ, proven, with a rank-one ΔD the only change of the DC gain.  A refusal names the mode and a
    margin, and happens only when another mode of G⁺ is near −σ or beyond (then ΔD may not reach it)."""
    ns = data.draw(st.integers(1, n - 2), label="subsystem nodes")
    net = random_oscillators(seed, n, ns)
    G, E = net.subsystem, net.environment
    order = data.draw(st.integers(0, E.n_states), label="order")
    # the premise: DC matching keeps the network's common-angle mode at 0 (det A⁺ = det A_a · det(A + L Ḡ(0) Γ))
    lam = np.linalg.eigvals(plus_subsystem(G, dc_matched_reduction(E, order).model).A)
    i0 = int(np.argmin(np.abs(lam)))
    assert abs(lam[i0]) < 1e-7 * max(1.0, np.max(np.abs(lam)))
    others = np.delete(lam, i0).real.max(initial=-np.inf)
    try:
        rm = check_grounded(G, E, order, sigma)
    except ParameterError as exc:
        msg = str(exc)
        assert "of G⁺ (eq. defGpls)" in msg and "margin" in msg, msg
        assert others > -3 * sigma, f"refused although the other modes of G⁺ are left of −3σ: {msg}"
        return
    assert rm.moved.size >= 1 and np.min(np.abs(rm.moved)) < 1e-7 * max(1.0, np.max(np.abs(lam)))


@pytest.mark.parametrize("kc,order", [(1.0, 4), (4.0, 8), (4.0, 0), (10.0, 4)])
def test_paper_network(kc, order):
    net = rc.paper_network(kc=kc)
    rm = check_grounded(net.subsystem, net.environment, order, GROUNDED_MARGIN)
    # at k_c = 4 balanced truncation un-grounds the common angle: its G⁺ is unstable (+0.21..+0.24)
    if kc == 4.0 and order:
        assert abscissa(net.subsystem, balanced_truncation(net.environment, order).model) > 0
    assert rm.moved.size == 1


def test_unstable_complex_mode_of_the_dc_matched_g_plus_is_refused():
    """At k_c = 10, order 2, G⁺ with the DC-matched model is unstable through a complex pair: no margin helps."""
    net = paper_network(10.0)
    with pytest.raises(ParameterError, match=r"λ = 0\.02318 ± 5\.485j .*complex.*unstable through it; choose another"):
        grounded_reduction(net.environment, 2, net.subsystem)


def test_default_margin_and_top_level_api():
    net = paper_network(4.0)
    rm = rc.grounded_reduction(net.environment, 4, net.subsystem)
    assert rm.margin == GROUNDED_MARGIN
    assert rc.dc_matched_reduction(net.environment, 4).kind == "dc_matched"


def test_no_correction_when_g_plus_is_already_fast_enough():
    c = make_case(np.random.default_rng(3), env_kind="static", model_kind="zero")
    assert c is not None and abscissa(c.G, c.env) < -0.1  # the exact static model: G⁺ is the pre-existing system
    rm = grounded_reduction(c.env, 0, c.G, margin=0.05)
    assert not np.any(rm.correction) and rm.moved.size == 0
    np.testing.assert_array_equal(rm.model.D, c.env.D)


def test_unreachable_margin_names_the_best_one_which_works():
    net = paper_network(4.0)
    with pytest.raises(ParameterError, match=r"cannot be moved to −5 .*choose margin ≤") as exc:
        grounded_reduction(net.environment, 4, net.subsystem, margin=5.0)
    best = float(re.search(r"choose margin ≤ ([0-9.e-]+)", str(exc.value)).group(1))
    assert 0 < best < 5
    check_grounded(net.subsystem, net.environment, 4, best)


def _two_state(A, L, Gam) -> Subsystem:
    A = np.asarray(A, float)
    return Subsystem(A, np.array([[0.0], [1.0]]), np.asarray(L, float), np.array([[0.0], [1.0]]),
                     np.asarray(Gam, float), np.array([[0.0, 1.0]]), np.eye(2))  # fmt: skip


def test_complex_mode_is_refused():
    G = _two_state([[0.0, 1.0], [-1.0, -0.02]], [[0.0], [1.0]], [[1.0, 0.0]])  # λ = −0.01 ± 1j
    with pytest.raises(ParameterError, match=r"λ = -0\.01 ± 0\.9999j .*complex.*choose margin < 0\.01"):
        grounded_reduction(Environment.static([[0.0]]), 0, G, margin=0.05)
    assert not np.any(grounded_reduction(Environment.static([[0.0]]), 0, G, margin=0.005).correction)


def test_mode_not_excited_through_v_is_refused():
    G = _two_state([[-0.001, 0.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 1.0]])
    with pytest.raises(ParameterError, match=r"λ = -0\.001 .*not excited through v \(ℓᵀL ≈ 0\).*margin < 0\.001"):
        grounded_reduction(Environment.static([[0.0]]), 0, G, margin=0.01)


def test_mode_not_seen_by_w_is_refused():
    G = _two_state([[0.002, 0.0], [0.0, -1.0]], [[1.0], [1.0]], [[0.0, 1.0]])  # an unstable mode w cannot see
    with pytest.raises(ParameterError, match=r"λ = 0\.002 .*not seen by w \(Γ r ≈ 0\).*detectable"):
        grounded_reduction(Environment.static([[0.0]]), 0, G, margin=0.01)


@pytest.mark.parametrize("margin", [0.0, -0.1, float("nan"), float("inf"), True, "0.1"])
def test_bad_margin(margin):
    net = paper_network(4.0)
    with pytest.raises(ParameterError, match="margin must be a positive finite number"):
        grounded_reduction(net.environment, 2, net.subsystem, margin=margin)


def test_unstable_environment_and_wrong_ports():
    G = _two_state([[0.0, 1.0], [-1.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]])
    with pytest.raises(ParameterError, match="stable environment"):
        grounded_reduction(Environment([[0.5]], [[1.0]], [[1.0]], [[0.0]]), 1, G)
    with pytest.raises(ShapeError):
        grounded_reduction(Environment.static(np.zeros((2, 1))), 0, G)
    net = paper_network(4.0)
    with pytest.raises(ParameterError, match="order"):
        grounded_reduction(net.environment, net.environment.n_states + 1, net.subsystem)


# ------------------------------------------------------------------------------------ the IEEE 68-bus grid
@pytest.fixture(scope="module")
def grid9():
    from retrofit_control.workflows.grid.export import grid_split

    sp = grid_split("ieee68", 9)
    return sp.subsystem, sp.environment


def test_grid_generator_9(grid9):
    """BT 8 un-grounds the rotation mode (G⁺ unstable), DC 8 keeps it at 0, the grounded model puts it at −σ
    with a ΔD that grounds the angle δ only (the column of E is zero)."""
    G, E = grid9
    assert abscissa(G, balanced_truncation(E, 8).model) > 1e-3
    assert abs(abscissa(G, dc_matched_reduction(E, 8).model)) < 1e-9
    rm = check_grounded(G, E, 8, GROUNDED_MARGIN)
    assert np.linalg.norm(rm.correction[:, 1]) <= 1e-9 * np.linalg.norm(rm.correction)
    # σ = 0.3 is out of reach (G⁺ has modes near −0.1 that a static correction hardly moves)
    with pytest.raises(ParameterError, match=r"cannot be moved to −0\.3.*choose margin ≤ 0\.09"):
        grounded_reduction(E, 8, G, margin=0.3)


@pytest.mark.slow
@pytest.mark.parametrize("bus", [9, 13, 15, 1, 11])
def test_grid_generators_margins(bus):
    from retrofit_control.workflows.grid.export import grid_split

    sp = grid_split("ieee68", bus)
    for sigma in (0.003, 0.01, 0.05, 0.1):
        check_grounded(sp.subsystem, sp.environment, 8, sigma)
