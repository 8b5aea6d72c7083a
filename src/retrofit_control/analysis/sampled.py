"""The sampled-data loop: continuous G and Ḡ, y, w, v sampled every Ts, a discrete controller, u held.

With the controller u[k] = K_d(m[k]), m = (y, w, v) = M (x, x_e) sampled at t = kTs and u held constant over
[kTs, (k+1)Ts) (zero-order hold), the plant's state at the samples obeys, exactly,

    x_p[k+1] = Φ x_p[k] + Γ u[k],   Φ = e^{A₀Ts},   Γ = Ψ B_u,   Ψ = ∫₀^Ts e^{A₀s} ds,

(A₀ the pre-existing network G ∘ Ḡ, eq. timepre; x_p = (x, x_e)), so the loop at the samples is

    [x_p; x_K][k+1] = Φ_cl [x_p; x_K][k],   Φ_cl = [[Φ + Γ D_K M, Γ C_K], [B_K M, A_K]].

The sampled-data loop is internally stable exactly when Φ_cl is Schur (Chen & Francis 1995, Theorem 8.2.1:
with the hold and the sampler in the loop and no signal between samples left unobserved by the state, the
inter-sample behaviour is bounded by the samples').  Φ and Ψ come from one exponential of
``[[A₀, I], [0, 0]] Ts``, computed with a proven entrywise error bound
(:func:`~retrofit_control.linalg.expm_enclosure.zoh_exponential`: ``Φ − I`` carried through the squarings
without cancellation); the increment ``Φ_cl − I`` and the bound of its error (:func:`loop_increment`) are
judged by :func:`retrofit_control.linalg.schur.schur_judge`: a proven disk test in double precision, the
ball-arithmetic exponential (``arb_mat.exp``) and Arb's eigenvalue enclosures where it cannot decide.  The
null mode of a momentum-conserving network (θ = 1, μ = 1) is set aside as in continuous time, once proven on
the sampled loop.

Sampling breaks Theorem 3.3's exact rectification, so a sampled retrofit controller is checked, not
guaranteed: :func:`sampled_verdict` at one Ts, :func:`stable_sample_time` for the largest Ts found stable.

References
----------
T. Chen and B. A. Francis, *Optimal Sampled-Data Control Systems*, Springer, 1995 (Chapters 3 and 8).
G. F. Franklin, J. D. Powell and M. L. Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998 (Section
4.3.3: the ZOH equivalent of the plant; Section 6.3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import SystemTypeError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.expm_enclosure import bounded_product, bounded_sum, zoh_exponential
from retrofit_control.linalg.null_modes import NullMode, extended_null_modes, verify_null_mode
from retrofit_control.linalg.schur import schur_judge, zoh_loop_ball
from retrofit_control.linalg.verdicts import StabilityVerdict
from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
from retrofit_control.model.interconnect import loop_matrices, preexisting_verdict
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.sampled import (
    DEFAULT_METHOD,
    SampledController,
    as_sampled_controller,
    check_method,
    check_sample_time,
    discretize_controller,
)


@dataclass(frozen=True, eq=False)
class SampledLoop:
    """The sampled-data loop at the samples (:func:`sampled_loop`), state (x, x_e, x_K).

    Attributes
    ----------
    increment : numpy.ndarray
        ``Φ_cl − I``, formed without cancellation.
    Cz : numpy.ndarray
        The performance output z = S x at the samples (zeros on x_e and x_K).
    n_plant : int
        States of the plant G ∘ Ḡ (the first ones).
    sample_time : float
        Ts (s).
    parts : dict
        The matrices it was built from (A₀, B_u, M and the controller's), for the ball-arithmetic exponential.
    error : numpy.ndarray or None
        A proven entrywise bound of ``abs(increment − (Φ_cl − I))``, Φ_cl the exact transition matrix of the
        data (:func:`~retrofit_control.linalg.expm_enclosure.zoh_exponential` carried through the loop's
        products); ``None``: not known.
    """

    increment: np.ndarray
    Cz: np.ndarray
    n_plant: int
    sample_time: float
    parts: dict
    error: np.ndarray | None = None

    @property
    def transition(self) -> np.ndarray:
        """Φ_cl = I + increment (the loop's state matrix at the samples)."""
        return np.eye(self.increment.shape[0]) + self.increment

    def exact(self, prec: int):
        """``Φ_cl − I`` enclosed in ball arithmetic at ``prec`` bits (``arb_mat.exp`` of the exact data).

        Parameters
        ----------
        prec : int
            Working precision (bits; the caller sets ``flint.ctx.prec``).

        Returns
        -------
        flint.arb_mat
        """
        p = self.parts
        K = p["K"]
        return zoh_loop_ball(p["A0"], p["Bu"], p["M"], (K.A, K.B, K.C, K.D), self.sample_time)


def _discrete(controller, argument: str = "controller") -> SampledController:
    Kd = as_sampled_controller(controller, argument=argument)
    if Kd is None:
        raise SystemTypeError(
            f"{argument}: the sampled-data loop needs a discrete-time controller (a SampledController of "
            "discretize_controller, or a control.StateSpace with dt > 0), got a continuous-time "
            f"{type(controller).__name__}; discretize it with discretize_controller(K, Ts, method)"
        )
    return Kd


def _plant_parts(G: Subsystem, E: Environment):
    d = G.dims
    ne = E.n_states
    A0 = loop_matrices(G, E)
    M = np.hstack([np.vstack([G.C, G.Gamma, E.D @ G.Gamma]), np.vstack([np.zeros((d.y + d.w, ne)), E.C])])
    Bu = np.vstack([G.B, np.zeros((ne, d.u))])
    Cz = np.hstack([G.S, np.zeros((d.z, ne))])
    return A0, Bu, M, Cz


def zoh_plant(A0: np.ndarray, Bu: np.ndarray, sample_time: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Φ − I, Γ)`` of ``x' = A₀ x + B_u u`` under a zero-order hold (:func:`zoh_plant_bounds` without its bounds).

    Parameters
    ----------
    A0 : numpy.ndarray
        Continuous state matrix (n × n).
    Bu : numpy.ndarray
        Input matrix (n × m).
    sample_time : float
        Ts.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``Φ − I`` and ``Γ = Ψ B_u``, ``Ψ = ∫₀^Ts e^{A₀ s} ds`` (Franklin, Powell & Workman, eq. 4.58).
    """
    N0, _, Gam, _ = zoh_plant_bounds(A0, Bu, sample_time)
    return N0, Gam


def zoh_plant_bounds(A0: np.ndarray, Bu: np.ndarray, sample_time: float):
    """``Φ − I`` and ``Γ = Ψ B_u`` of a zero-order hold with proven entrywise bounds of their errors.

    ``Φ − I`` and ``Ψ`` are the blocks of the exponential of ``[[A₀, I], [0, 0]] Ts``, computed by
    :func:`~retrofit_control.linalg.expm_enclosure.zoh_exponential` (scaling and squaring of ``Φ − I`` itself,
    without the cancellation of ``Φ − I``), ``Γ = Ψ B_u`` carried through the same squarings.

    Parameters
    ----------
    A0 : numpy.ndarray
        Continuous state matrix (n × n), taken as exact.
    Bu : numpy.ndarray
        Input matrix (n × m), taken as exact.
    sample_time : float
        Ts.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray)
        ``Φ − I``, its error bound, ``Γ``, its error bound.
    """
    n = A0.shape[0]
    if n == 0:
        return np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, Bu.shape[1])), np.zeros((0, Bu.shape[1]))
    z = zoh_exponential(A0, sample_time, Bu)
    return z.increment, z.increment_error, z.integral, z.integral_error


def loop_increment(A0: np.ndarray, Bu: np.ndarray, M: np.ndarray, controller: tuple, sample_time: float):
    """``Φ_cl − I = [[Φ − I + Γ D_K M, Γ C_K], [B_K M, A_K − I]]`` in double precision and a proven entrywise
    bound of its error, the data (``A₀, B_u, M`` and the controller's matrices, Ts) taken as exact.

    ``Φ − I`` and ``Γ`` from :func:`zoh_plant_bounds`; every product and sum through
    :func:`~retrofit_control.linalg.expm_enclosure.bounded_product` and
    :func:`~retrofit_control.linalg.expm_enclosure.bounded_sum` (the same assembly as
    :func:`~retrofit_control.linalg.schur.zoh_loop_ball` in ball arithmetic).

    Parameters
    ----------
    A0 : numpy.ndarray
        The continuous plant's state matrix (n₀ × n₀).
    Bu : numpy.ndarray
        Its input matrix (u).
    M : numpy.ndarray
        The sampled measurement (y, w, v) as a function of the plant's state.
    controller : tuple of numpy.ndarray
        The discrete controller's ``(A_K, B_K, C_K, D_K)``.
    sample_time : float
        Ts.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The increment and the bound ``E ≥ abs(increment − (Φ_cl − I))``, entrywise.
    """
    Ak, Bk, Ck, Dk = (np.asarray(X, dtype=float) for X in controller)
    nk = Ak.shape[0]
    N0, E0, Gam, EGam = zoh_plant_bounds(A0, Bu, sample_time)
    GD, EGD = bounded_product(Gam, EGam, Dk)
    GDM, EGDM = bounded_product(GD, EGD, M)
    TL, ETL = bounded_sum(N0, E0, GDM, EGDM)
    TR, ETR = bounded_product(Gam, EGam, Ck)
    BL, EBL = bounded_product(Bk, None, M)
    BR, EBR = bounded_sum(Ak, None, -np.eye(nk))
    return np.block([[TL, TR], [BL, BR]]), np.block([[ETL, ETR], [EBL, EBR]])


@blas_pinned
def sampled_loop(subsystem: Subsystem, environment: Environment, controller) -> SampledLoop:
    """The sampled-data loop of G, Ḡ and a discrete controller at its sample time (module docstring).

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G (continuous time).
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v (continuous time).
    controller : SampledController or control.StateSpace
        u[k] = +K_d(y[k], w[k], v[k]), discrete time (``dt`` = Ts), inputs (y, w, v).

    Returns
    -------
    SampledLoop

    Raises
    ------
    SystemTypeError
        A continuous-time controller (discretize it first), or a discrete-time G or Ḡ.
    ShapeError
        A controller that does not map (y, w, v) to u.
    """
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    Kd = _discrete(controller)
    K = as_controller(Kd.lti, subsystem=G)
    G.check_controller(K)
    G, E, K = G.balanced(), E.balanced(), K.balanced()
    T = Kd.sample_time
    A0, Bu, M, Cz0 = _plant_parts(G, E)
    N, err = loop_increment(A0, Bu, M, (K.A, K.B, K.C, K.D), T)
    nk = K.n_states
    Cz = np.hstack([Cz0, np.zeros((Cz0.shape[0], nk))])
    return SampledLoop(N, Cz, A0.shape[0], T, {"A0": A0, "Bu": Bu, "M": M, "K": K, "G": G, "E": E}, err)


def _verify(N: np.ndarray, Cz: np.ndarray, v: np.ndarray, index: int) -> NullMode | None:
    """``v`` (``v[index] = 1``) as a null mode of ``Φ = I + N`` (:func:`verify_null_mode`) with ``|N v|`` measured,
    row by row, against the row of ``|Φ|`` (the data's rounding: the stored Φ's entries near 1 are only known
    to an ulp of 1, however small ``N`` is) and ``|C_z v|`` against the row of ``|C_z|``."""
    return verify_null_mode(N, Cz, v, 0j, index, row_scale=np.abs(N + np.eye(N.shape[0])).sum(axis=1))


def sampled_null_modes(N: np.ndarray, Cz: np.ndarray, head) -> tuple:
    """The pre-existing network's proven null modes (θ = 1, θ̇ = 0: μ = 1), extended to the controller's states
    and proven on the sampled loop ``Φ = I + N``.

    As :func:`~retrofit_control.linalg.null_modes.extended_null_modes` (candidates: the network's vector with
    zeros, then with the least-squares controller part, snapped to integers at each of
    :data:`~retrofit_control.linalg.null_modes.SNAP_TOLS`), the residual measured against the rows of ``|Φ|``
    (:func:`_verify`).

    Parameters
    ----------
    N : numpy.ndarray
        ``Φ_cl − I``; its first states are the network's.
    Cz : numpy.ndarray
        z at the samples.
    head : tuple of NullMode
        The continuous network's proven null modes (:func:`~retrofit_control.model.interconnect.preexisting_verdict`).

    Returns
    -------
    tuple of NullMode
        Each in the coordinates left by the previous ones (stops at the first that fails).
    """
    return extended_null_modes(N, Cz, head, verify=lambda A, C, v, h: _verify(A, C, v, h.index))


@dataclass(frozen=True)
class SampledVerdict:
    """Stability of a sampled-data loop at its sample time (:func:`sampled_verdict`).

    Attributes
    ----------
    status : str
        ``"stable"``, ``"unstable"`` or ``"undecided"`` (:func:`~retrofit_control.linalg.schur.schur_judge`).
    sample_time : float
        Ts (s).
    spectral_radius : float
        ρ(Φ_cl) of the modes judged (the proven null mode μ = 1 set aside; nan when unknown).
    growth_rate : float
        ``ln ρ / Ts`` (1/s): the continuous-time equivalent of the largest real part (negative exactly when
        stable; → the continuous loop's as Ts → 0).
    worst : complex
        An eigenvalue μ of Φ_cl of modulus ρ.
    verdict : StabilityVerdict
        With the reason (``max_real`` = ln ρ).
    """

    status: str
    sample_time: float
    spectral_radius: float
    growth_rate: float
    worst: complex
    verdict: StabilityVerdict

    @property
    def stable(self) -> bool:
        """Proven Schur stable."""
        return self.status == "stable"

    @property
    def reason(self) -> str:
        """How the verdict was reached."""
        return self.verdict.reason

    @property
    def equivalent_eigenvalue(self) -> complex:
        """``ln(μ) / Ts`` of :attr:`worst` (principal logarithm; nan when unknown)."""
        w = self.worst
        if not (np.isfinite(w.real) and w != 0):
            return complex("nan")
        return complex(np.log(w) / self.sample_time)

    def as_json(self) -> dict:
        """JSON-safe: verdict, reason, certified, sample_time, spectral_radius, growth_rate."""
        fin = (lambda x: float(x) if math.isfinite(x) else None)  # noqa: E731
        return {"verdict": self.status, "reason": self.reason, "certified": bool(self.verdict.certified),
                "sample_time": self.sample_time, "spectral_radius": fin(self.spectral_radius),
                "growth_rate": fin(self.growth_rate)}


@blas_pinned
def sampled_verdict(subsystem: Subsystem, environment: Environment, controller) -> SampledVerdict:
    """Three-valued internal stability of the sampled-data loop, exactly at the controller's sample time.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G (continuous time).
    environment : Environment, LTI or control.StateSpace
        Ḡ : w → v (continuous time): the true environment or any admissible one.
    controller : SampledController or control.StateSpace
        u[k] = +K_d(y[k], w[k], v[k]) with ``dt`` = Ts (e.g.
        :func:`~retrofit_control.synthesis.sampled.discretize_controller`).

    Returns
    -------
    SampledVerdict

    Examples
    --------
    >>> import retrofit_control as rc
    >>> from retrofit_control.synthesis.sampled import discretize_controller
    >>> net = rc.oscillator_network(k_c=4.0)
    >>> G, E = net.subsystem, net.environment
    >>> K = rc.retrofit_controller(G, rc.design_hinf(G, rc.balanced_truncation(E, 8).model, alpha=0.05),
    ...                            rc.balanced_truncation(E, 8).model)
    >>> sampled_verdict(G, E, discretize_controller(K, 0.01)).status
    'stable'
    """
    loop = sampled_loop(subsystem, environment, controller)
    p = loop.parts
    _, head = preexisting_verdict(p["G"], p["E"])
    modes = sampled_null_modes(loop.increment, loop.Cz, head) if head else ()
    v = schur_judge(loop.increment, null_mode=modes, exact=loop.exact, error=loop.error)
    rho = math.exp(v.max_real) if np.isfinite(v.max_real) else (0.0 if v.max_real == -np.inf else math.nan)
    rate = v.max_real / loop.sample_time if np.isfinite(v.max_real) else float(v.max_real)
    return SampledVerdict(v.status, loop.sample_time, rho, rate, v.worst, v)


@dataclass(frozen=True)
class StableSampleTime:
    """The largest sample time found stable for one discretization method (:func:`stable_sample_time`).

    Attributes
    ----------
    method : str
        The discretization method.
    sample_time : float or None
        The largest Ts found with every Ts scanned up to it proven stable (``None``: not even the smallest).
    limit : float or None
        The smallest Ts above it found not stable (``None``: none up to the end of the scan, ``bounded`` false).
    limit_status : str
        That Ts's verdict (``"unstable"`` or ``"undecided"``; ``"beyond_nyquist"`` for ``method = "prewarp"``
        once ``prewarp·Ts ≥ π``; empty when none).
    bounded : bool
        A Ts not stable was found.
    evaluations : int
        Sampled loops judged.
    """

    method: str
    sample_time: float | None
    limit: float | None
    limit_status: str
    bounded: bool
    evaluations: int

    def as_json(self) -> dict:
        """JSON-safe."""
        return {"method": self.method, "largest_stable": self.sample_time, "first_not_stable": self.limit,
                "first_not_stable_verdict": self.limit_status or None, "bounded": self.bounded,
                "evaluations": self.evaluations}


def scan_start(subsystem: Subsystem, environment: Environment, controller) -> float:
    """The first sample time of a scan: ``0.1 / max |λ|`` over the continuous loop's eigenvalues.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment
        Ḡ.
    controller : RetrofitController, LTI or control.StateSpace
        The continuous-time controller.

    Returns
    -------
    float
    """
    from retrofit_control.analysis.closed_loop import closed_loop

    A = closed_loop(subsystem, environment, controller).A
    r = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 1.0
    return 0.1 / max(r, 1e-12)


def stable_sample_time(
    subsystem: Subsystem,
    environment: Environment,
    controller,
    method: str = DEFAULT_METHOD,
    *,
    prewarp: float | None = None,
    start: float | None = None,
    decades: float = 8.0,
    steps_per_octave: int = 8,
    bisections: int = 10,
) -> StableSampleTime:
    """The largest sample time found stable: a log-spaced scan from ``start`` up, then bisection at the first
    Ts not proven stable.

    The scan walks Ts = start·2^(k/steps_per_octave) upward and stops at the first Ts whose sampled-data loop
    (:func:`sampled_verdict`, K discretized by ``method`` at that Ts) is not proven stable; bisection (in log Ts)
    between it and the last stable one narrows the edge.  The result is the end of the first stable interval
    found, not a proof that no larger stable Ts exists (stability need not be monotone in Ts).

    Parameters
    ----------
    subsystem : Subsystem
        G.
    environment : Environment, LTI or control.StateSpace
        Ḡ (the true environment or any admissible one).
    controller : RetrofitController, LTI or control.StateSpace
        The continuous-time controller K.
    method : str
        Discretization method (:data:`~retrofit_control.synthesis.sampled.METHODS`).
    prewarp : float, optional
        For ``"prewarp"``: the frequency matched (rad/s); the scan ends at ``prewarp·Ts ≥ π`` (``"beyond_nyquist"``).
    start : float, optional
        The first Ts (default :func:`scan_start`: ``Ts·max |λ| = 0.1`` on the continuous loop).
    decades : float
        Length of the scan (Ts up to ``start·10^decades``).
    steps_per_octave : int
        Scan points per doubling of Ts.
    bisections : int
        Bisection steps at the edge.

    Returns
    -------
    StableSampleTime
    """
    method = check_method(method)
    G = as_subsystem(subsystem)
    E = as_environment(environment, subsystem=G)
    start = check_sample_time(start if start is not None else scan_start(G, E, controller), name="start")
    count = 0

    def status(T: float) -> str:
        nonlocal count
        if method == "prewarp" and (prewarp is None or prewarp * T >= np.pi):
            return "beyond_nyquist"  # the prewarp frequency is not below π/Ts: no such discretization
        count += 1
        return sampled_verdict(G, E, discretize_controller(controller, T, method, prewarp=prewarp)).status

    n = int(math.ceil(decades * math.log2(10) * steps_per_octave))
    last, bad, bad_status = None, None, ""
    for k in range(n + 1):
        T = start * 2.0 ** (k / steps_per_octave)
        s = status(T)
        if s == "stable":
            last = T
            continue
        bad, bad_status = T, s
        break
    if last is None or bad is None:
        return StableSampleTime(method, last, bad, bad_status, bad is not None, count)
    lo, hi = last, bad
    for _ in range(bisections):
        mid = math.sqrt(lo * hi)
        s = status(mid)
        if s == "stable":
            lo = mid
        else:
            hi, bad_status = mid, s
    return StableSampleTime(method, lo, hi, bad_status, True, count)


__all__ = ["SampledLoop", "SampledVerdict", "StableSampleTime", "loop_increment", "sampled_loop", "sampled_null_modes",
           "sampled_verdict", "scan_start", "stable_sample_time", "zoh_plant", "zoh_plant_bounds"]
