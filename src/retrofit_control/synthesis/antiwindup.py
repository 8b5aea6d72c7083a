"""Actuator limits, fault ride-through and a certified model-recovery anti-windup for retrofit controllers.

Theorem 3.3 is about a linear, unlimited controller.  A real exciter has a limit ``abs(u) ≤ ū`` and a grid
code may ask for ``u = 0`` while the terminal voltage is depressed (fault ride-through).  What survives,
and why (the proof of Theorem 3.3 read with a saturated u):

* In the rectifier coordinates ξ = x − x̂ (eq. coord) the controller's own copy (x̂, x_a) never uses u, so
  the **upstream** block (ξ, x_a, x_K) is G⁺ driven by the *applied* input and closed with K̂ — with
  ``u = sat(u_c)`` a Lur'e system, but one in which the environment does not appear.  The **downstream**
  block is still the pre-existing network driven by the upstream (eq. sstzd).  So if the saturated upstream
  is asymptotically stable, the whole network is, for every admissible environment.
* **Model-recovery anti-windup** (Zaccarian & Teel, *Modern Anti-windup Synthesis*, 2011, Ch. 5; Teel &
  Kapoor 1997) on G⁺: a copy x_aw of G⁺ driven by ``u − u_c`` (what the limit or the hold took away), and
  K̂ fed the corrected measurement ``(ŷ, ŵ) − C⁺ x_aw``.  Then e = x⁺ − x_aw obeys the *linear* loop of G⁺
  and K̂ whatever the limit does (so u_c → 0 exponentially), and x_aw obeys ``x_aw' = A⁺ x_aw + B⁺ (u − u_c)``
  with ``abs(u − u_c) ≤ abs(u_c)`` for saturation and for a hold alike.  With A⁺ Hurwitz that is a stable linear
  system driven by a vanishing input: **global** exponential stability of the upstream, for every limit and
  every hold pattern, certified from two proven verdicts (A⁺ and the linear loop of eq. localstab); the
  downstream is then the pre-existing network driven by a vanishing input, stable as it is (a common-angle
  null mode that z cannot see stays where the pre-existing network leaves it).  A⁺ is
  not Hurwitz when the model leaves G⁺'s rotation mode unstable (balanced truncation on a grid): then no
  bounded input can make the upstream globally stable, and model recovery is refused.
* **Without anti-windup** the saturated loop is certified **regionally**: a Lyapunov function V = zᵀPz of
  the linear upstream loop (proven: P ≻ 0, A_clᵀP + PA_cl ≺ 0) and its largest level set on which no
  channel saturates; there the loop is linear and V decreases, so the set is a region of attraction.  A
  ride-through hold opens the loop, so without anti-windup a controller with a hold gets ``none``.

The nonlinear controller as it runs (state x_c = (x̂, x_a, x_K, x_aw), measurement m = (y, w, v)):

    x_c' = F x_c + G_m m + G_δ (u − u_c),   u_c = H x_c + J m,   u = hold ? 0 : clip(u_c, −ū, ū)

With ``u = u_c`` (no channel at its limit, no hold) and x_aw(0) = 0 it is exactly the linear retrofit
controller K (x_aw stays 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ParameterError, ShapeError, SystemTypeError
from retrofit_control.linalg.lti import LTI, describe_ports
from retrofit_control.linalg.verdicts import StabilityVerdict, judge
from retrofit_control.model.convert import as_subsystem
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.module_controller import design_loop, design_model, stabilization_verdict
from retrofit_control.synthesis.retrofit import RetrofitController, as_retrofit_controller, extended_rectifier

#: The anti-windup schemes.
ANTI_WINDUP = ("model_recovery", "none")
#: The certificate kinds, strongest first.
CERTIFICATE_KINDS = ("global", "regional", "none")
_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class RideThrough:
    """Fault ride-through: u held at 0 while the terminal voltage is low, and for a while after.

    Attributes
    ----------
    voltage : float
        Threshold on abs(V_k) (per unit): below it the command is held at 0.
    hold : float
        Seconds the hold lasts after abs(V_k) has recovered above ``voltage``.
    """

    voltage: float
    hold: float

    def __post_init__(self) -> None:
        for name in ("voltage", "hold"):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer)):
                raise SystemTypeError(f"RideThrough: {name} must be a number, got {type(val).__name__}")
            if not np.isfinite(val) or val < 0 or (name == "voltage" and val <= 0):
                raise ParameterError(
                    f"RideThrough: {name} = {val!r} is out of range; the voltage threshold must be > 0 p.u. "
                    "(e.g. 0.8) and the hold time ≥ 0 s (e.g. 0.3)"
                )
        object.__setattr__(self, "voltage", float(self.voltage))
        object.__setattr__(self, "hold", float(self.hold))


@dataclass(frozen=True)
class AntiWindupCertificate:
    """What is proven about the saturated upstream block, hence (Theorem 3.3's cascade) the whole network.

    Attributes
    ----------
    kind : str
        ``"global"`` (every initial state, every limit and hold pattern), ``"regional"`` (the ellipsoid
        ``region``) or ``"none"``.
    reason : str
        How it was reached, or why nothing stronger holds.
    verdict : str
        The three-valued verdict of the upstream's asymptotic stability under the limit: ``"stable"`` for
        a global certificate, ``"undecided"`` otherwise (a regional one proves stability only inside the
        region).
    design_model_verdict : StabilityVerdict or None
        The verdict on A⁺ (G⁺'s state matrix).
    loop_verdict : StabilityVerdict or None
        The verdict on the linear upstream loop (eq. localstab).
    region : dict or None
        For ``"regional"``: ``P`` (upstream state (x⁺, x_K) coordinates), ``level`` c of the set
        {zᵀPz ≤ c}, and ``radius``, the largest ball ‖z‖₂ ≤ radius inside it.
    slowest_mode : complex
        G⁺'s eigenvalue of largest real part (double precision).
    """

    kind: str
    reason: str
    verdict: str
    design_model_verdict: StabilityVerdict | None = None
    loop_verdict: StabilityVerdict | None = None
    region: dict | None = None
    slowest_mode: complex = complex("nan")

    def as_json(self) -> dict:
        """JSON-safe summary (the region's matrix P left out; its level and radius kept)."""
        out = {"kind": self.kind, "verdict": self.verdict, "reason": self.reason,
               "design_model_slowest_mode": [float(self.slowest_mode.real), float(self.slowest_mode.imag)]}  # fmt: skip
        if self.region is not None:
            out["region"] = {"level": float(self.region["level"]), "radius": float(self.region["radius"])}
        return out


@dataclass(frozen=True, eq=False)
class SaturatedRetrofitController:
    """A retrofit controller behind an actuator limit, with optional ride-through and anti-windup.

    Built by :func:`saturated_controller`.  The matrices give the controller as it runs (module
    docstring): ``x_c' = F x_c + G_m m + G_δ (u − u_c)``, ``u_c = H x_c + J m``.

    Attributes
    ----------
    linear : RetrofitController
        The unlimited retrofit controller K (Theorem 3.3), what runs while nothing saturates.
    limit : numpy.ndarray, (dim u,)
        ū per u channel (``inf``: unlimited).
    anti_windup : str
        ``"model_recovery"`` or ``"none"``.
    ride_through : RideThrough or None
    F, G_m, G_delta, H, J : numpy.ndarray
        The saturated form; state (x̂, x_a, x_K, x_aw), x_aw empty without anti-windup.
    certificate : AntiWindupCertificate
    sizes : dict
        State sizes ``rectifier`` (x̂, x_a), ``module_controller`` (x_K), ``anti_windup`` (x_aw).
    """

    linear: RetrofitController
    limit: np.ndarray
    anti_windup: str
    ride_through: RideThrough | None
    F: np.ndarray
    G_m: np.ndarray
    G_delta: np.ndarray
    H: np.ndarray
    J: np.ndarray
    certificate: AntiWindupCertificate
    sizes: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        """Sizes, signal names, the limit and the certificate, never the matrices (``F``, ``G_m``, … hold those)."""
        lim = ", ".join("inf" if not np.isfinite(x) else f"{x:g}" for x in np.atleast_1d(self.limit)[:4])
        lim += ", …" if np.size(self.limit) > 4 else ""
        hold = ", ride-through" if self.ride_through is not None else ""
        return (f"<SaturatedRetrofitController: {self.n_states} states, {describe_ports(self.linear.lti)}, "
                f"abs(u) ≤ ({lim}), anti-windup {self.anti_windup}{hold}; certificate {self.certificate.kind}>")

    @property
    def n_states(self) -> int:
        """Controller states (x̂, x_a, x_K, x_aw)."""
        return self.F.shape[0]

    @property
    def n_inputs(self) -> int:
        """Size of the measurement m = (y, w, v)."""
        return self.G_m.shape[1]

    @property
    def n_outputs(self) -> int:
        """Size of u."""
        return self.H.shape[0]

    def command(self, xc: np.ndarray, m: np.ndarray) -> np.ndarray:
        """The raw command u_c = H x_c + J m (before the limit).

        Parameters
        ----------
        xc : numpy.ndarray, (n_states,)
            Controller state.
        m : numpy.ndarray, (n_inputs,)
            Measurement (y, w, v) (deviations from the operating point).
        """
        return self.H @ xc + self.J @ m

    def applied(self, u_c: np.ndarray, hold: bool = False) -> np.ndarray:
        """The applied input: 0 while held, else u_c clipped to ±limit per channel.

        Parameters
        ----------
        u_c : numpy.ndarray
            Raw command.
        hold : bool
            The ride-through hold is active.
        """
        if hold:
            return np.zeros_like(u_c)
        return np.clip(u_c, -self.limit, self.limit)

    def derivative(self, xc: np.ndarray, m: np.ndarray, u: np.ndarray, u_c: np.ndarray | None = None) -> np.ndarray:
        """x_c' for the measurement ``m`` and the applied input ``u``.

        Parameters
        ----------
        xc : numpy.ndarray
            Controller state.
        m : numpy.ndarray
            Measurement (y, w, v).
        u : numpy.ndarray
            The applied input (from :meth:`applied`).
        u_c : numpy.ndarray, optional
            The raw command (computed when not given).
        """
        if u_c is None:
            u_c = self.command(xc, m)
        return self.F @ xc + self.G_m @ m + self.G_delta @ (u - u_c)

    def step(self, xc: np.ndarray, m: np.ndarray, hold: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One evaluation: ``(x_c', u, u_c)``.

        Parameters
        ----------
        xc : numpy.ndarray
            Controller state.
        m : numpy.ndarray
            Measurement (y, w, v).
        hold : bool
            The ride-through hold is active.
        """
        u_c = self.command(xc, m)
        u = self.applied(u_c, hold)
        return self.derivative(xc, m, u, u_c), u, u_c

    def saturated(self, u_c: np.ndarray) -> np.ndarray:
        """Per channel: is it at its limit (abs(u_c) > limit)?

        Parameters
        ----------
        u_c : numpy.ndarray
            Raw command.
        """
        return np.abs(u_c) > self.limit


# ------------------------------------------------------------------------------------------ construction
def _check_limit(limit, n_u: int) -> np.ndarray:
    if isinstance(limit, bool) or limit is None:
        raise SystemTypeError(f"limit must be a positive number or {n_u} of them (one per u channel), got {limit!r}")
    try:
        arr = np.asarray(limit, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        msg = f"limit must be a positive number or {n_u} of them (one per u channel), got {limit!r}"
        raise SystemTypeError(msg) from exc
    if arr.size == 1:
        arr = np.full(n_u, arr[0])
    if arr.size != n_u:
        raise ShapeError(f"limit has {arr.size} entries; u has {n_u} channels: give one number or one per channel")
    if np.any(np.isnan(arr)) or np.any(arr <= 0):
        raise ParameterError(f"limit = {arr.tolist()} must be > 0 per channel (inf: that channel is unlimited)")
    return arr


def saturated_controller(
    subsystem: Subsystem,
    controller: RetrofitController,
    *,
    limit: float | np.ndarray,
    anti_windup: str = "model_recovery",
    ride_through: RideThrough | None = None,
) -> SaturatedRetrofitController:
    """The retrofit controller K behind ``abs(u) ≤ limit``, with a certified anti-windup.

    Parameters
    ----------
    subsystem : Subsystem
        The subsystem G (eq. timesys).
    controller : RetrofitController
        K = K̂ XR of :func:`~retrofit_control.synthesis.retrofit.retrofit_controller` (Theorem 3.3).
    limit : float or array_like
        ū, one number for every channel or one per u channel (``inf``: unlimited).
    anti_windup : str
        ``"model_recovery"`` (Zaccarian–Teel model recovery on G⁺; needs a Hurwitz G⁺) or ``"none"``.
    ride_through : RideThrough, optional
        Hold u at 0 while abs(V_k) is low (applied by the grid simulations, which know abs(V_k)).

    Returns
    -------
    SaturatedRetrofitController
        With its :class:`AntiWindupCertificate` (module docstring).

    Raises
    ------
    SystemTypeError
        ``controller`` is not a RetrofitController, or a bad ``limit`` or ``ride_through``.
    ParameterError
        Unknown ``anti_windup``; ``"model_recovery"`` with a G⁺ that is not proven Hurwitz (use a model
        whose G⁺ is stable: ``[model] kind = "grounded"`` or ``"static"``, or ``anti_windup = "none"``).
    """
    G = as_subsystem(subsystem)
    K = as_retrofit_controller(controller, caller="saturated_controller")
    if not isinstance(anti_windup, str) or anti_windup not in ANTI_WINDUP:
        raise ParameterError(f"anti_windup = {anti_windup!r} is unknown; use one of {', '.join(map(repr, ANTI_WINDUP))}")
    if ride_through is not None and not isinstance(ride_through, RideThrough):
        got = type(ride_through).__name__
        raise SystemTypeError(f"ride_through must be a RideThrough(voltage, hold) or None, got {got}")
    d = G.dims
    ubar = _check_limit(limit, d.u)
    plus = design_model(G, K.model)
    khat = K.module_controller.lti
    XR = extended_rectifier(G, K.model)
    loop = design_loop(plus, khat)
    plus_verdict = judge(plus.A)
    loop_verdict = stabilization_verdict(G, K.module_controller, K.model)  # proven once, when K was built
    slowest = plus_verdict.worst  # G⁺'s rightmost eigenvalue, from judge's own eigendecomposition
    if np.isnan(slowest) and plus.A.size:  # judge's eigendecomposition failed: ask LAPACK directly
        eig = np.linalg.eigvals(plus.A)
        slowest = complex(eig[np.argmax(eig.real)])
    inert = bool(np.all(np.isinf(ubar))) and ride_through is None  # nothing ever saturates: no anti-windup state
    if anti_windup == "model_recovery" and not inert and not plus_verdict.stable:
        raise ParameterError(
            f"anti_windup = 'model_recovery' needs a Hurwitz G⁺ (the anti-windup state obeys G⁺'s dynamics), but G⁺ "
            f"with the model {K.model.name!r} is {plus_verdict.status}: slowest mode {slowest.real:+.3g}"
            f"{slowest.imag:+.3g}j ({plus_verdict.reason}); use a model that keeps G⁺ stable ([model] kind = "
            "'grounded' or 'static', rc.grounded_reduction) or anti_windup = 'none' (a regional certificate)"
        )
    n_r, n_k = XR.n_states, khat.n_states
    C_plus = np.vstack([plus.C, plus.Gamma])  # (ŷ, ŵ) read from x⁺
    n_aw = plus.n if anti_windup == "model_recovery" and not inert else 0
    Ak, Bk, Ck, Dk = khat.A, khat.B, khat.C, khat.D
    Caw = C_plus if n_aw else np.zeros((C_plus.shape[0], 0))
    Z = np.zeros
    F = np.block([
        [XR.A, Z((n_r, n_k)), Z((n_r, n_aw))],
        [Bk @ XR.C, Ak, -Bk @ Caw],
        [Z((n_aw, n_r)), Z((n_aw, n_k)), plus.A if n_aw else Z((0, 0))],
    ])  # fmt: skip
    G_m = np.vstack([XR.B, Bk @ XR.D, Z((n_aw, XR.n_inputs))])
    G_delta = np.vstack([Z((n_r + n_k, d.u)), plus.B if n_aw else Z((0, d.u))])
    H = np.hstack([Dk @ XR.C, Ck, -Dk @ Caw])
    J = Dk @ XR.D
    cert = _certificate(plus_verdict, loop_verdict, loop, plus, khat, ubar, anti_windup, ride_through, slowest)
    return SaturatedRetrofitController(
        linear=K, limit=ubar, anti_windup=anti_windup, ride_through=ride_through, F=F, G_m=G_m, G_delta=G_delta,
        H=H, J=J, certificate=cert, sizes={"rectifier": n_r, "module_controller": n_k, "anti_windup": n_aw},
    )  # fmt: skip


# ------------------------------------------------------------------------------------------ certificates
def _certificate(plus_verdict, loop_verdict, loop, plus, khat, ubar, anti_windup, ride_through, slowest):
    base = {"design_model_verdict": plus_verdict, "loop_verdict": loop_verdict, "slowest_mode": slowest}
    if not loop_verdict.stable:
        return AntiWindupCertificate(
            "none", f"K̂ is not proven to stabilize G⁺ (eq. localstab): {loop_verdict.status}, {loop_verdict.reason}",
            "unstable" if loop_verdict.status == "unstable" else "undecided", **base)  # fmt: skip
    if np.all(np.isinf(ubar)) and ride_through is None:
        return AntiWindupCertificate(
            "global", "no actuator limit and no hold: the loop is linear and Theorem 3.3 applies", "stable", **base)
    if anti_windup == "model_recovery":
        return AntiWindupCertificate(
            "global",
            "model-recovery anti-windup on G⁺: the linear loop of G⁺ and K̂ is proven stable and A⁺ is proven Hurwitz "
            f"(slowest mode {slowest.real:.3g}), so the anti-windup state is a stable system driven by a vanishing "
            "input; global exponential stability of the upstream for every limit and hold, so for every admissible "
            "environment the network behaves as the pre-existing network driven by a vanishing input (Theorem 3.3's "
            "cascade): it converges as the pre-existing network does, up to its proven null modes",
            "stable", **base)  # fmt: skip
    if ride_through is not None:
        return AntiWindupCertificate(
            "none", "no anti-windup and a ride-through hold: the hold opens the loop and nothing bounds the state "
            "meanwhile (use anti_windup = 'model_recovery' with a Hurwitz G⁺ for a global certificate)", "undecided",
            **base)  # fmt: skip
    region = linear_region(loop.A, np.hstack([khat.D @ np.vstack([plus.C, plus.Gamma]), khat.C]), ubar)
    if region is None:
        return AntiWindupCertificate(
            "none", "no anti-windup, and no Lyapunov function of the linear loop could be proven", "undecided", **base)
    return AntiWindupCertificate(
        "regional",
        "no anti-windup: proven only inside the ellipsoid {zᵀPz ≤ level} of the upstream state (x⁺, x_K) on which no "
        f"channel saturates (a Lyapunov function of the linear loop, proven); it holds every ball of radius "
        f"{region['radius']:.3g}",
        "undecided", region=region, **base)  # fmt: skip


def _gamma(k: int) -> float:
    return k * _EPS / (1 - k * _EPS)


def linear_region(A_cl: np.ndarray, C_u: np.ndarray, limit: np.ndarray) -> dict | None:
    """A proven region of attraction of a saturated loop: the largest Lyapunov level set where nothing saturates.

    For x' = A_cl x while abs(C_u x) ≤ limit (the loop is linear there): P solves A_clᵀP + PA_cl = −I in the
    balanced coordinates, both P ≻ 0 and A_clᵀP + PA_cl ≺ 0 are proven (Weyl's inequality with the rounding
    of the products bounded a priori, Higham, *Accuracy and Stability of Numerical Algorithms*, §3.5), and
    the level is ``min_i limit_i² / (c_iᵀ P⁻¹ c_i)``, reduced by a relative margin that covers its rounding.

    Parameters
    ----------
    A_cl : numpy.ndarray
        The linear loop's state matrix (eq. localstab).
    C_u : numpy.ndarray
        The raw command u_c = C_u x.
    limit : numpy.ndarray
        ū per channel (``inf`` channels impose nothing).

    Returns
    -------
    dict or None
        ``P``, ``level``, ``radius`` (the largest ball in the set), or ``None`` when the proof fails.
    """
    A = np.asarray(A_cl, dtype=float)
    n = A.shape[0]
    try:
        P = sla.solve_continuous_lyapunov(A.T, -np.eye(n))
    except (ValueError, np.linalg.LinAlgError, sla.LinAlgError):
        return None
    P = 0.5 * (P + P.T)
    if not np.all(np.isfinite(P)):
        return None
    M = A.T @ P + P @ A
    M = 0.5 * (M + M.T)
    absA, absP = np.abs(A), np.abs(P)
    err = _gamma(n + 2) * (absA.T @ absP + absP @ absA)
    slack_M = np.linalg.norm(err, "fro") + 4 * n * _EPS * np.linalg.norm(M, "fro")
    lam_M = np.linalg.eigvalsh(M)
    lam_P = np.linalg.eigvalsh(P)
    slack_P = 4 * n * _EPS * np.linalg.norm(P, "fro")
    if not (lam_M[-1] + slack_M < 0 and lam_P[0] - slack_P > 0):
        return None
    finite = np.isfinite(limit)
    if not np.any(finite):
        return {"P": P, "level": float("inf"), "radius": float("inf")}
    Pinv_c = np.linalg.solve(P, C_u[finite].T)
    q = np.einsum("ij,ji->i", C_u[finite], Pinv_c)
    if np.any(q <= 0):
        return None
    cond = float(lam_P[-1] / lam_P[0])
    margin = 1e3 * n * cond * _EPS
    if margin >= 0.5:
        return None
    level = float(np.min(limit[finite] ** 2 / q)) * (1 - margin)
    radius = float(np.sqrt(level / (lam_P[-1] + slack_P)))
    return {"P": P, "level": level, "radius": radius}


def upstream_state(
    subsystem: Subsystem, controller: SaturatedRetrofitController, x: np.ndarray, xc: np.ndarray
) -> np.ndarray:
    """The upstream state (ξ, x_a, x_K) = (x − x̂, x_a, x_K) of the cascade (eq. coord) from the plant and controller states.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    controller : SaturatedRetrofitController
        The controller whose state is ``xc``.
    x : numpy.ndarray, (..., n)
        G's state (one or many samples, last axis).
    xc : numpy.ndarray, (..., controller.n_states)
        The controller's state.
    """
    n = as_subsystem(subsystem).n
    nr, nk = controller.sizes["rectifier"], controller.sizes["module_controller"]
    xi = x - xc[..., :n]
    return np.concatenate([xi, xc[..., n:nr], xc[..., nr:nr + nk]], axis=-1)


def as_lti_with_deadzone(controller: SaturatedRetrofitController) -> LTI:
    """The saturated form as one LTI (x_c; inputs (m, u − u_c); output u_c), e.g. for a block diagram tool.

    Parameters
    ----------
    controller : SaturatedRetrofitController
    """
    c = controller
    return LTI(c.F, np.hstack([c.G_m, c.G_delta]), c.H, np.hstack([c.J, np.zeros((c.n_outputs, c.n_outputs))]))


__all__ = [
    "ANTI_WINDUP",
    "CERTIFICATE_KINDS",
    "AntiWindupCertificate",
    "RideThrough",
    "SaturatedRetrofitController",
    "as_lti_with_deadzone",
    "linear_region",
    "saturated_controller",
    "upstream_state",
]
