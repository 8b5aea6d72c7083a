"""Random networks of 2–4 operators for the multi-operator tests, and independent frequency-domain references.

:func:`make_network` draws subsystems G_1 … G_N (A_k may be unstable), a rest of the network R with a stable
pre-existing network (by shifting every state matrix together, or R a dynamic stabilizer of the stacked
subsystems) and, for every operator independently, an approximate model Ḡ_apx,k (zero, static, stable,
unstable, or near its true environment) and an observer-based module controller K̂_k that stabilizes G⁺_k
(built by hand here, :func:`strategies.observer_controller`).

The ``fr_*`` helpers compute the maps the claims are about from frequency responses of the blocks
(``numpy.linalg.solve`` at s = jω), without the package's interconnection code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from hypothesis import strategies as st

from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import ModuleController
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController, retrofit_controller, simple_controller
from strategies import MAX_GAIN, fr, fr_blocks, fr_env, loop_with_controller, observer_controller, plus_matrices

MODEL_KINDS = ("zero", "static", "stable", "unstable", "near")


@dataclass(frozen=True, eq=False)
class Draw:
    """One random multi-operator problem.

    Attributes
    ----------
    net : MultiNetwork
    models : list of Environment
        Ḡ_apx,k, one per operator (drawn independently).
    retrofit, simple : list
        Each operator's retrofit controller K̂_k XR_k and simple controller K̂_k(y_k, w_k).
    model_kinds : list of str
    rest_kind : str
    """

    net: MultiNetwork
    models: list
    retrofit: list[RetrofitController]
    simple: list[SimpleController]
    model_kinds: list
    rest_kind: str


def _subsystem(rng, k: int) -> Subsystem:
    n = int(rng.integers(2, 5))
    sizes = {"u": int(rng.integers(1, 3)), "v": int(rng.integers(1, 3)), "w": int(rng.integers(1, 3)),
             "d": int(rng.integers(1, 3)), "z": int(rng.integers(1, 3)), "y": int(rng.integers(0, 3))}
    return Subsystem(
        A=rng.standard_normal((n, n)), B=rng.standard_normal((n, sizes["u"])), L=rng.standard_normal((n, sizes["v"])),
        W=rng.standard_normal((n, sizes["d"])), Gamma=rng.standard_normal((sizes["w"], n)),
        S=rng.standard_normal((sizes["z"], n)), C=rng.standard_normal((sizes["y"], n)), name=f"G{k + 1}",
    )


def _shifted(G: Subsystem, c: float) -> Subsystem:
    return Subsystem(G.A - c * np.eye(G.n), G.B, G.L, G.W, G.Gamma, G.S, G.C, name=G.name)


def _model(rng, kind: str, env: Environment, nv: int, nw: int) -> Environment:
    if kind == "zero":
        return Environment.zero(nv, nw)
    if kind == "static":
        return Environment.static(rng.standard_normal((nv, nw)), name="random static model")
    if kind == "near":
        eps = 0.05
        return Environment(env.A + eps * rng.standard_normal(env.A.shape), env.B + eps * rng.standard_normal(env.B.shape),
                           env.C + eps * rng.standard_normal(env.C.shape), env.D + eps * rng.standard_normal(env.D.shape),
                           name="near model")
    na = int(rng.integers(1, 4))
    Aa = rng.standard_normal((na, na))
    target = -rng.uniform(0.2, 1.0) if kind == "stable" else rng.uniform(0.1, 1.0)
    Aa = Aa - (np.max(np.linalg.eigvals(Aa).real) - target) * np.eye(na)
    return Environment(Aa, rng.standard_normal((na, nw)), rng.standard_normal((nv, na)), rng.standard_normal((nv, nw)),
                       name=f"random {kind} model")


def make_network(rng: np.random.Generator, n_operators: int, *, rest_kind: str = "shift",
                 model_kinds: list[str] | None = None) -> Draw | None:
    """Draw one problem; ``None`` when a controller could not be built with moderate gains (rejected draw).

    ``rest_kind``: ``"shift"`` (a random rest of order 0 … 3; every state matrix shifted until the network
    without control has spectral abscissa −margin) or ``"stabilizer"`` (the subsystems are made unstable
    together and R is an observer-based stabilizer of the stacked subsystems, from w to v).
    """
    subs = [_subsystem(rng, k) for k in range(n_operators)]
    nw = sum(G.dims.w for G in subs)
    nv = sum(G.dims.v for G in subs)
    margin = float(rng.uniform(0.2, 1.0))
    if rest_kind == "stabilizer":
        probe = MultiNetwork(subs, Environment.zero(nv, nw)).stacked()
        c = float(np.max(np.linalg.eigvals(probe.A).real)) - rng.uniform(0.1, 1.0)  # stacked made unstable
        subs = [_shifted(G, c) for G in subs]
        st_ = MultiNetwork(subs, Environment.zero(nv, nw)).stacked()
        try:
            Ke = observer_controller(st_.A, st_.L, st_.Gamma)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if max(np.linalg.norm(M, 1) for M in (Ke.A, Ke.B, Ke.C)) > MAX_GAIN:
            return None
        rest = Environment(Ke.A, Ke.B, Ke.C, Ke.D, name="stabilizing rest")
    else:
        nr = int(rng.integers(0, 4))
        Ar = rng.standard_normal((nr, nr))
        rest0 = Environment(Ar, rng.standard_normal((nr, nw)), rng.standard_normal((nv, nr)),
                            rng.standard_normal((nv, nw)) * rng.choice([0.5, 1.0, 2.0]), name="random rest")
        A0 = _loop(subs, rest0)
        c = float(np.max(np.linalg.eigvals(A0).real)) + margin
        subs = [_shifted(G, c) for G in subs]
        rest = Environment(rest0.A - c * np.eye(nr), rest0.B, rest0.C, rest0.D, name="random rest")
    if np.max(np.linalg.eigvals(_loop(subs, rest)).real) >= -1e-3:
        return None
    net = MultiNetwork(tuple(subs), rest)
    kinds = model_kinds or [str(rng.choice(MODEL_KINDS)) for _ in subs]
    models, retro, simple = [], [], []
    for k, G in enumerate(subs):
        d = G.dims
        M = _model(rng, kinds[k], net.environment_of(k), d.v, d.w)
        Ap, Bp, Cm = plus_matrices(G, M)
        D0 = 0.5 * rng.standard_normal((d.u, Cm.shape[0])) if rng.random() < 0.5 else None
        try:
            K = observer_controller(Ap, Bp, Cm, D0)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if (np.max(np.linalg.eigvals(loop_with_controller(Ap, Bp, Cm, K)).real) >= -1e-6
                or max(np.linalg.norm(X, 1) for X in (K.A, K.B, K.C)) > MAX_GAIN):
            return None
        khat = ModuleController(lti=K, method="test")
        models.append(M)
        retro.append(retrofit_controller(G, khat, M))
        simple.append(simple_controller(G, khat))
    return Draw(net, models, retro, simple, kinds, rest_kind)


def _loop(subs: list[Subsystem], rest: Environment) -> np.ndarray:
    """State matrix of the network without control, by hand: (x_1 … x_N, x_R)."""
    n = [G.n for G in subs]
    N = sum(n)
    Gam = np.zeros((sum(G.dims.w for G in subs), N))
    Lb = np.zeros((N, sum(G.dims.v for G in subs)))
    r = cw = cv = 0
    for G in subs:
        Gam[cw : cw + G.dims.w, r : r + G.n] = G.Gamma
        Lb[r : r + G.n, cv : cv + G.dims.v] = G.L
        r, cw, cv = r + G.n, cw + G.dims.w, cv + G.dims.v
    Ad = np.zeros((N, N))
    r = 0
    for G in subs:
        Ad[r : r + G.n, r : r + G.n] = G.A
        r += G.n
    return np.block([[Ad + Lb @ rest.D @ Gam, Lb @ rest.C], [rest.B @ Gam, rest.A]])


@st.composite
def draws(draw, *, min_operators: int = 2, max_operators: int = 4) -> Draw | None:
    """Hypothesis strategy of :class:`Draw` (``None`` for a rejected draw; filter with ``assume``)."""
    seed = draw(st.integers(0, 2**32 - 1))
    n = draw(st.integers(min_operators, max_operators))
    rest_kind = draw(st.sampled_from(("shift", "stabilizer")))
    return make_network(np.random.default_rng(seed), n, rest_kind=rest_kind)


# --------------------------------------------------------------------------- frequency references
def fr_port_wv(G: Subsystem, K, w: float) -> tuple[np.ndarray, np.ndarray]:
    """(v → w, v → u) of G with the controller u = K(y, w, v) at jω, from the blocks of G and K(jω) (eq. intinv)."""
    g = fr_blocks(G, w)
    d = G.dims
    L = getattr(K, "lti", K)
    Kj = fr(L.A, L.B, L.C, L.D, w)
    Mv = np.vstack([g["yv"], g["wv"], np.eye(d.v)])
    Mu = np.vstack([g["yu"], g["wu"], np.zeros((d.v, d.u))])
    u = np.linalg.solve(np.eye(d.u) - Kj @ Mu, Kj @ Mv)
    return g["wv"] + g["wu"] @ u, u


def fr_environment(net: MultiNetwork, i: int, controllers: dict, w: float) -> np.ndarray:
    """Ḡ_i(jω) from R(jω) and each other subsystem's v_k → w_k map (with its controller, if any)."""
    E = fr_env(net.rest, w)
    ws, vs = net.slices("w"), net.slices("v")
    others = [k for k in range(net.n_operators) if k != i]
    P = []
    for k in others:
        G = net.subsystems[k]
        P.append(fr_port_wv(G, controllers[k], w)[0] if k in controllers else fr_blocks(G, w)["wv"])
    wo = np.concatenate([np.arange(ws[k].start, ws[k].stop) for k in others])
    vo = np.concatenate([np.arange(vs[k].start, vs[k].stop) for k in others])
    wi, vi = np.arange(ws[i].start, ws[i].stop), np.arange(vs[i].start, vs[i].stop)
    Po = np.zeros((len(wo), len(vo)), dtype=complex)
    r = c = 0
    for Pk in P:
        Po[r : r + Pk.shape[0], c : c + Pk.shape[1]] = Pk
        r, c = r + Pk.shape[0], c + Pk.shape[1]
    Eoo, Eoi, Eio, Eii = E[np.ix_(vo, wo)], E[np.ix_(vo, wi)], E[np.ix_(vi, wo)], E[np.ix_(vi, wi)]
    v_o = np.linalg.solve(np.eye(len(vo)) - Eoo @ Po, Eoi)
    return Eii + Eio @ Po @ v_o
