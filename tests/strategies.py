"""Random admissible retrofit-control problems for the property tests, and independent references.

Everything here is built from raw NumPy matrices, without the package's interconnection code, so that
the tests compare the package against an independent computation:

* :func:`make_case` draws a subsystem G (eq. timesys; A may be unstable), an environment Ḡ with a
  stable pre-existing system (eq. timepre, Definition 3.1), an approximate model Ḡ_apx (stable or
  not, static or dynamic, possibly far from Ḡ) and an observer-based module controller K̂ that
  stabilizes G⁺ (eq. defGpls, eq. localstab);
* :func:`cases` is the same as a hypothesis strategy;
* the ``fr_*`` helpers evaluate transfer matrices at s = jω by ``numpy.linalg.solve`` and the
  frequency-domain formulas of the paper (eq. defGpls, defX, recout, casTzd);
* :func:`hand_closed_loop` and :func:`regularized_loop` stack the retrofit loop and the regularized
  generalized plant (eq. Jalp) by hand; :func:`match_eigenvalues` and :func:`resolvent_condition` are
  spectral references for the norm tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.module_controller import ModuleController, Regularization
from retrofit_control.synthesis.retrofit import retrofit_controller

ENV_KINDS = ("static", "dynamic", "stabilizer")
MODEL_KINDS = ("zero", "static", "stable", "unstable", "near")
#: Draws whose controllers (K̂, or the stabilizing environment) have larger gains are rejected: their
#: loops are so non-normal (eigenvector condition ~1e13) that computed eigenvalues are meaningless.
MAX_GAIN = 1e3


@dataclass(frozen=True, eq=False)
class Case:
    """One random retrofit problem.

    Attributes
    ----------
    G : Subsystem
    env : Environment
        Ḡ; G closed with Ḡ is stable with spectral abscissa ``-margin``.
    model : Environment
        Ḡ_apx.
    khat : LTI
        K̂ : (ŷ, ŵ) → u, stabilizing G⁺ (checked here on a hand-built loop matrix).
    plus_A : numpy.ndarray
        The hand-built state matrix of G⁺ closed with K̂ (eq. localstab, dynamic form).
    env_kind, model_kind : str
    """

    G: Subsystem
    env: Environment
    model: Environment
    khat: LTI
    plus_A: np.ndarray
    env_kind: str
    model_kind: str

    @property
    def module_controller(self) -> ModuleController:
        """K̂ wrapped as a :class:`ModuleController`."""
        return ModuleController(lti=self.khat, method="test")

    @property
    def g_unstable(self) -> bool:
        """G alone has an eigenvalue with Re λ ≥ 0."""
        return bool(np.max(np.linalg.eigvals(self.G.A).real) >= 0)


# ------------------------------------------------------------------------------- builders
def _lqr_gain(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """State-feedback gain F with A − B F stable (LQR, Q = I, R = I)."""
    P = sla.solve_continuous_are(A, B, np.eye(A.shape[0]), np.eye(B.shape[1]))
    return B.T @ P


def observer_controller(A: np.ndarray, B: np.ndarray, Cm: np.ndarray, D0: np.ndarray | None = None) -> LTI:
    """Observer-based controller u = −F x̂ + D0 (m − Cm x̂) for x' = A x + B u, m = Cm x.

    The closed loop is the cascade of A − B F and the observer error A − H Cm, so it is stable for
    any feedthrough D0.
    """
    F = _lqr_gain(A, B)
    H = _lqr_gain(A.T, Cm.T).T
    D0 = np.zeros((B.shape[1], Cm.shape[0])) if D0 is None else D0
    Bk = B @ D0 + H
    return LTI(A - B @ F - Bk @ Cm, Bk, -F - D0 @ Cm, D0)


def plus_matrices(G: Subsystem, M: Environment) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A⁺, B⁺, [C; Γ]⁺) of G closed with Ḡ_apx (eq. defGpls, eq. upsys), state (x, x_a), by hand."""
    na = M.A.shape[0]
    Ap = np.block([[G.A + G.L @ M.D @ G.Gamma, G.L @ M.C], [M.B @ G.Gamma, M.A]])
    Bp = np.vstack([G.B, np.zeros((na, G.B.shape[1]))])
    Cm = np.hstack([np.vstack([G.C, G.Gamma]), np.zeros((G.C.shape[0] + G.Gamma.shape[0], na))])
    return Ap, Bp, Cm


def loop_with_controller(Ap: np.ndarray, Bp: np.ndarray, Cm: np.ndarray, K: LTI) -> np.ndarray:
    """State matrix of x' = Ap x + Bp u, m = Cm x, u = K(m) (positive feedback), state (x, x_K)."""
    return np.block([[Ap + Bp @ K.D @ Cm, Bp @ K.C], [K.B @ Cm, K.A]])


def _random_stable_shifted(rng, A_raw: np.ndarray, margin: float) -> np.ndarray:
    return A_raw - (np.max(np.linalg.eigvals(A_raw).real) + margin) * np.eye(A_raw.shape[0])


def make_case(
    rng: np.random.Generator,
    *,
    n: int = 3,
    nu: int = 1,
    nv: int = 1,
    nw: int = 1,
    nd: int = 1,
    nz: int = 1,
    ny: int = 1,
    ne: int = 2,
    na: int = 1,
    env_kind: str = "dynamic",
    model_kind: str = "unstable",
    feedthrough: bool = False,
) -> Case | None:
    """Draw one random problem; ``None`` when the drawn K̂ could not be built (rare, rejected).

    ``env_kind``: ``"static"`` (ne ignored), ``"dynamic"`` (order ne), both obtained by shifting
    A and A_e together until G closed with Ḡ has spectral abscissa −margin; or ``"stabilizer"``: A is
    made unstable (spectral abscissa in [0.1, 1]) and Ḡ is an observer-based stabilizing controller of (A, L, Γ) of order n.
    ``model_kind``: ``"zero"``, ``"static"`` (random D), ``"stable"`` / ``"unstable"`` (random
    dynamic model of order na), ``"near"`` (Ḡ plus a small perturbation).
    """
    A_r = rng.standard_normal((n, n))
    B = rng.standard_normal((n, nu))
    L = rng.standard_normal((n, nv))
    W = rng.standard_normal((n, nd))
    Gam = rng.standard_normal((nw, n))
    S = rng.standard_normal((nz, n))
    C = rng.standard_normal((ny, n))
    margin = float(rng.uniform(0.2, 1.0))
    if env_kind == "stabilizer":
        A = A_r - (np.max(np.linalg.eigvals(A_r).real) - rng.uniform(0.1, 1.0)) * np.eye(n)  # unstable
        try:
            Ke = observer_controller(A, L, Gam)
        except (np.linalg.LinAlgError, ValueError):
            return None
        if max(np.linalg.norm(M, 1) for M in (Ke.A, Ke.B, Ke.C)) > MAX_GAIN:
            return None
        env = Environment(Ke.A, Ke.B, Ke.C, Ke.D, name="stabilizing environment")
    else:
        ne_ = 0 if env_kind == "static" else ne
        Ae = rng.standard_normal((ne_, ne_))
        Be = rng.standard_normal((ne_, nw))
        Ce = rng.standard_normal((nv, ne_))
        De = rng.standard_normal((nv, nw)) * rng.choice([0.0, 1.0, 2.0])
        M = np.block([[A_r + L @ De @ Gam, L @ Ce], [Be @ Gam, Ae]])
        c = np.max(np.linalg.eigvals(M).real) + margin
        A = A_r - c * np.eye(n)
        env = Environment(Ae - c * np.eye(ne_), Be, Ce, De)
    G = Subsystem(A, B, L, W, Gam, S, C, name="random subsystem")
    pre = np.block([[G.A + G.L @ env.D @ G.Gamma, G.L @ env.C], [env.B @ G.Gamma, env.A]])
    if np.max(np.linalg.eigvals(pre).real) >= -1e-3:
        return None
    model = _model(rng, model_kind, env, nv, nw, na)
    Ap, Bp, Cm = plus_matrices(G, model)
    D0 = 0.5 * rng.standard_normal((nu, Cm.shape[0])) if feedthrough else None
    try:
        K = observer_controller(Ap, Bp, Cm, D0)
    except (np.linalg.LinAlgError, ValueError):
        return None
    Acl = loop_with_controller(Ap, Bp, Cm, K)
    if np.max(np.linalg.eigvals(Acl).real) >= -1e-6 or max(np.linalg.norm(M, 1) for M in (K.A, K.B, K.C)) > MAX_GAIN:
        return None
    return Case(G, env, model, K, Acl, env_kind, model_kind)


def _model(rng, kind: str, env: Environment, nv: int, nw: int, na: int) -> Environment:
    if kind == "zero":
        return Environment.zero(nv, nw)
    if kind == "static":
        return Environment.static(rng.standard_normal((nv, nw)), name="random static model")
    if kind == "near":
        eps = 0.05
        return Environment(
            env.A + eps * rng.standard_normal(env.A.shape),
            env.B + eps * rng.standard_normal(env.B.shape),
            env.C + eps * rng.standard_normal(env.C.shape),
            env.D + eps * rng.standard_normal(env.D.shape),
            name="near model",
        )
    Aa = rng.standard_normal((na, na))
    target = -rng.uniform(0.2, 1.0) if kind == "stable" else rng.uniform(0.1, 1.0)
    Aa = Aa - (np.max(np.linalg.eigvals(Aa).real) - target) * np.eye(na)
    return Environment(
        Aa, rng.standard_normal((na, nw)), rng.standard_normal((nv, na)), rng.standard_normal((nv, nw)), name=kind
    )


def _size_ranges(max_n: int) -> dict[str, tuple[int, int]]:
    """Inclusive ranges of the sizes of a random :class:`Case` (n states; u, v, w, d, z, y; Ḡ and Ḡ_apx orders)."""
    return {"n": (2, max_n), "nu": (1, 2), "nv": (1, 2), "nw": (1, 2), "nd": (1, 2), "nz": (1, 2), "ny": (0, 2),
            "ne": (1, 4), "na": (1, 3)}


@st.composite
def cases(draw, *, max_n: int = 6) -> Case | None:
    """Hypothesis strategy of :class:`Case` (``None`` for a rejected draw; filter it with ``assume``)."""
    seed = draw(st.integers(0, 2**32 - 1))
    kw = {k: draw(st.integers(lo, hi)) for k, (lo, hi) in _size_ranges(max_n).items()}
    kw.update(env_kind=draw(st.sampled_from(ENV_KINDS)), model_kind=draw(st.sampled_from(MODEL_KINDS)),
              feedthrough=draw(st.booleans()))
    return make_case(np.random.default_rng(seed), **kw)


def random_case_kwargs(rng: np.random.Generator, max_n: int = 6) -> dict:
    """The keyword arguments of :func:`make_case` drawn with NumPy (for seeded, deterministic loops)."""
    kw = {k: int(rng.integers(lo, hi + 1)) for k, (lo, hi) in _size_ranges(max_n).items()}
    kw.update(env_kind=str(rng.choice(ENV_KINDS)), model_kind=str(rng.choice(MODEL_KINDS)),
              feedthrough=bool(rng.integers(0, 2)))
    return kw


# ------------------------------------------------------------------- frequency references
def fr(A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None, w: float) -> np.ndarray:
    """C (jωI − A)⁻¹ B + D by a dense solve."""
    n = A.shape[0]
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else D
    if n == 0:
        return D.astype(complex)
    return C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D


def fr_env(E: Environment, w: float) -> np.ndarray:
    """Ḡ(jω) (or Ḡ_apx(jω))."""
    return fr(E.A, E.B, E.C, E.D, w)


def fr_blocks(G: Subsystem, w: float) -> dict[str, np.ndarray]:
    """All blocks G_ab(jω), a ∈ {w, z, y}, b ∈ {v, d, u} (eq. locsys), keyed e.g. ``"wv"``."""
    rows = {"w": G.Gamma, "z": G.S, "y": G.C}
    cols = {"v": G.L, "d": G.W, "u": G.B}
    X = np.linalg.solve(1j * w * np.eye(G.A.shape[0]) - G.A, np.hstack(list(cols.values())))
    out = {}
    c0 = 0
    for b, M in cols.items():
        for a, R in rows.items():
            out[a + b] = R @ X[:, c0 : c0 + M.shape[1]]
        c0 += M.shape[1]
    return out


def fr_plus(G: Subsystem, model: Environment, w: float) -> dict[str, np.ndarray]:
    """Blocks of G⁺ = G + G_(w,z,y)v Ḡ_apx (I − G_wv Ḡ_apx)⁻¹ G_w(v,d,u) at jω (eq. defGpls)."""
    g = fr_blocks(G, w)
    Ga = fr_env(model, w)
    nw = G.Gamma.shape[0]
    mid = Ga @ np.linalg.inv(np.eye(nw) - g["wv"] @ Ga)
    return {a + b: g[a + b] + g[a + "v"] @ mid @ g["w" + b] for a in "wzy" for b in "vdu"}


def fr_that(G: Subsystem, model: Environment, K: LTI, w: float) -> tuple[np.ndarray, np.ndarray]:
    """(T̂⁺_zd, T̂⁺_wd)(jω) of Theorem 3.1 from G⁺ and K̂ (positive feedback u = K̂(ŷ, ŵ))."""
    p = fr_plus(G, model, w)
    Kh = fr(K.A, K.B, K.C, K.D, w)
    Pmu = np.vstack([p["yu"], p["wu"]])
    Pmd = np.vstack([p["yd"], p["wd"]])
    inner = Kh @ np.linalg.solve(np.eye(Pmu.shape[0]) - Pmu @ Kh, Pmd)
    return p["zd"] + p["zu"] @ inner, p["wd"] + p["wu"] @ inner


def fr_tzd_formula(G: Subsystem, env: Environment, model: Environment, K: LTI, w: float) -> np.ndarray:
    """T_zd(jω) = T̂⁺_zd + G_zv (I − Ḡ G_wv)⁻¹ Δ T̂⁺_wd (eq. casTzd), Δ = Ḡ − Ḡ_apx."""
    g = fr_blocks(G, w)
    Tz, Tw = fr_that(G, model, K, w)
    Eb = fr_env(env, w)
    Delta = Eb - fr_env(model, w)
    nv = G.L.shape[1]
    return Tz + g["zv"] @ np.linalg.solve(np.eye(nv) - Eb @ g["wv"], Delta @ Tw)


def fr_xr_formula(G: Subsystem, model: Environment, w: float) -> np.ndarray:
    """XR(jω): (y, w, v) → (ŷ, ŵ), the 2 × 3 block matrix in the proof of Theorem 3.3."""
    g = fr_blocks(G, w)
    Ga = fr_env(model, w)
    ny, nw, nv = G.C.shape[0], G.Gamma.shape[0], G.L.shape[1]
    inv_v = np.linalg.inv(np.eye(nv) - Ga @ g["wv"])  # (I − Ḡ_apx G_wv)⁻¹
    inv_w = np.linalg.inv(np.eye(nw) - g["wv"] @ Ga)  # (I − G_wv Ḡ_apx)⁻¹
    top = np.hstack([np.eye(ny), g["yv"] @ inv_v @ Ga, -g["yv"] @ inv_v])
    bot = np.hstack([np.zeros((nw, ny)), inv_w, -inv_w @ g["wv"]])
    return np.vstack([top, bot])


def rel_err(a: np.ndarray, b: np.ndarray) -> float:
    """‖a − b‖₂ / max(‖b‖₂, 1e-300) (spectral norm)."""
    return float(np.linalg.norm(a - b, 2) / max(np.linalg.norm(b, 2), 1e-300))


def sweep_peak(lti: LTI, *, wmin: float = 1e-3, wmax: float = 1e3, num: int = 3000, refine: int = 5) -> float:
    """max σ̄(G(jω)) from a dense logarithmic sweep (with ω = 0 and ω = ∞) refined around the largest peaks.

    Always a lower bound of the H∞ norm of a stable system.
    """
    from scipy.optimize import minimize_scalar

    def sig(w: float) -> float:
        return float(np.linalg.norm(fr(lti.A, lti.B, lti.C, lti.D, w), 2))

    grid = np.concatenate([[0.0], np.logspace(np.log10(wmin), np.log10(wmax), num)])
    vals = np.array([sig(w) for w in grid])
    best = max(float(vals.max()), float(np.linalg.norm(lti.D, 2)) if lti.D.size else 0.0)
    for k in np.argsort(vals)[::-1][:refine]:
        lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, len(grid) - 1)]
        if hi <= lo:
            continue
        res = minimize_scalar(lambda w: -sig(w), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12 * hi})
        best = max(best, -float(res.fun))
    return best


def one_blas_thread():
    """Context manager limiting BLAS to one thread: OpenBLAS threading makes tiny solves ~40× slower here."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1)


def match_eigenvalues(a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance of an optimal one-to-one matching of the multisets a and b."""
    assert a.shape == b.shape
    dist = np.abs(a[:, None] - b[None, :])
    r, c = linear_sum_assignment(dist)
    return float(dist[r, c].max()) if a.size else 0.0


def resolvent_condition(A: np.ndarray) -> float:
    """‖A‖₂ · max_ω ‖(jωI − A)⁻¹‖₂ over ω = 0, the poles' |Im λ| and a log grid: the sensitivity of the
    frequency response to a relative backward error of A, meaningful for defective A too (numpy only)."""
    lam = np.linalg.eigvals(A)
    mag = np.abs(lam)
    w = np.concatenate([[0.0], np.abs(lam.imag), np.geomspace(1e-2 * mag.min(), 1e2 * mag.max(), 60)])
    M = 1j * w[:, None, None] * np.eye(A.shape[0])[None] - A[None]
    smin = np.linalg.svd(M, compute_uv=False)[:, -1]
    return float(np.linalg.norm(A, 2) / np.min(smin))


def random_subsystem(seed=0, n=4, nu=2, nv=2, nd=1, nw=2, nz=1, ny=3) -> Subsystem:
    """A subsystem with standard-normal matrices of the given sizes (A not necessarily stable)."""
    rng = np.random.default_rng(seed)
    r = rng.standard_normal
    return Subsystem(r((n, n)), r((n, nu)), r((n, nv)), r((n, nd)), r((nw, n)), r((nz, n)), r((ny, n)), name="G")


#: Frequencies at which the cascade tests compare transfer matrices.
OMEGA_CASCADE = np.logspace(-1.5, 1.5, 25)


def hand_closed_loop(G, E, K: LTI) -> LTI:
    """Network + controller u = K(y, w, v), stacked by hand in another way: first the open loop
    (d, u) → (z, y, w, v) with state (x, x_e), then a positive-feedback lower LFT with K."""
    n, ne = G.A.shape[0], E.A.shape[0]
    A = np.zeros((n + ne, n + ne))
    A[:n, :n] = G.A + G.L @ E.D @ G.Gamma
    A[:n, n:] = G.L @ E.C
    A[n:, :n] = E.B @ G.Gamma
    A[n:, n:] = E.A
    Bd = np.concatenate([G.W, np.zeros((ne, G.W.shape[1]))])
    Bu = np.concatenate([G.B, np.zeros((ne, G.B.shape[1]))])
    Cz = np.concatenate([G.S, np.zeros((G.S.shape[0], ne))], axis=1)
    Cm = np.concatenate(
        [
            np.concatenate([G.C, np.zeros((G.C.shape[0], ne))], axis=1),
            np.concatenate([G.Gamma, np.zeros((G.Gamma.shape[0], ne))], axis=1),
            np.concatenate([E.D @ G.Gamma, E.C], axis=1),
        ]
    )
    nk = K.A.shape[0]
    Acl = np.zeros((n + ne + nk, n + ne + nk))
    Acl[: n + ne, : n + ne] = A + Bu @ K.D @ Cm
    Acl[: n + ne, n + ne :] = Bu @ K.C
    Acl[n + ne :, : n + ne] = K.B @ Cm
    Acl[n + ne :, n + ne :] = K.A
    B = np.concatenate([Bd, np.zeros((nk, Bd.shape[1]))])
    C = np.concatenate(
        [
            np.concatenate([Cz, np.zeros((Cz.shape[0], nk))], axis=1),
            np.concatenate([K.D @ Cm, K.C], axis=1),
        ]
    )
    return LTI(Acl, B, C, np.zeros((C.shape[0], B.shape[1])))


def paper_models(net) -> dict:
    """The three environment models of the paper network used by the design tests: none, static, BT order 4."""
    return {
        "none": None,
        "static": net.static_model(),
        "bt4": balanced_truncation(net.environment, 4).model,
    }


def regularized_loop(G, model, K: LTI, alpha: float, reg: Regularization) -> LTI:
    """d, n → (z, ε_x x⁺, α u) of the regularized plant closed with u = K̂(ŷ + ε_n n_y, ŵ + ε_n n_w)."""
    M = model if model is not None else Environment.zero(G.dims.v, G.dims.w)
    Ap, Bp, Cm = plus_matrices(G, M)
    npl, nm, nk = Ap.shape[0], Cm.shape[0], K.A.shape[0]
    Wp = np.vstack([G.W, np.zeros((npl - G.n, G.W.shape[1]))])
    Sp = np.hstack([G.S, np.zeros((G.S.shape[0], npl - G.n))])
    Acl = loop_with_controller(Ap, Bp, Cm, K)
    # exogenous inputs (d, n): n enters the measurement with gain ε_n
    Bcl = np.block([[Wp, reg.eps_n * Bp @ K.D], [np.zeros((nk, Wp.shape[1])), reg.eps_n * K.B]])
    u_row = np.hstack([K.D @ Cm, K.C])
    Ccl = np.vstack(
        [
            np.hstack([Sp, np.zeros((Sp.shape[0], nk))]),
            np.hstack([reg.eps_x * np.eye(npl), np.zeros((npl, nk))]),
            alpha * u_row,
        ]
    )
    Dcl = np.vstack(
        [
            np.zeros((Sp.shape[0] + npl, Wp.shape[1] + nm)),
            np.hstack([np.zeros((K.D.shape[0], Wp.shape[1])), alpha * reg.eps_n * K.D]),
        ]
    )
    return LTI(Acl, Bcl, Ccl, Dcl)


class Problem:
    """G, Ḡ, Ḡ_apx, K̂ and the assembled retrofit controller."""

    def __init__(self, G, env, model, mc, label, *, require_stabilizing=True):
        self.G, self.env, self.model, self.mc, self.label = G, env, model, mc, label
        self.K = retrofit_controller(G, mc, model, require_stabilizing=require_stabilizing)
