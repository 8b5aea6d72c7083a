"""The saturated retrofit controller in discrete time: the limit, the model-recovery anti-windup channel and the
ride-through hold at the samples of a co-simulation (:func:`~.andes_cosim.cosimulate_form`).

The controller of :mod:`retrofit_control.synthesis.antiwindup` as it runs,

    x_c' = F x_c + G_m m + G_δ (u − u_c),   u_c = H x_c + J m,   u = hold ? 0 : clip(u_c, ±ū),

is discretized by Tustin at h as the linear path is (:func:`~retrofit_control.synthesis.sampled.discretize_controller`:
scipy's ``cont2discrete``, bilinear), of the LTI with inputs (m, δ = u − u_c) (:func:`tustin_form`).  That is the
trapezoid rule on x_c with the dead-zone δ taken at both ends of each step (Tustin's state x̃ = (I − hF/2) x_c −
(h/2)(G_m m + G_δ δ)), so δ[k] reaches u_c[k] through Tustin's feedthrough d_δ = (h/2) H (I − hF/2)⁻¹ G_δ and the
sample's equation u_c = a + d_δ (u − u_c), a = C x̃ + D_m m (the command with δ = 0), is implicit.  For one channel
it is solved exactly (:meth:`DiscreteForm.sample`): u = clip(a, ±ū) (0 while held) and u_c = (a + d_δ u)/(1 + d_δ),
unique when 1 + d_δ > 0 (checked).  With nothing at its limit and no hold, u = u_c = a and δ = 0, so x_aw stays 0
and the form is the Tustin discretization of the linear retrofit controller K (to rounding; tested).  Without
anti-windup G_δ = 0: the state runs on unclipped, as before.

**Ride-through** (:class:`~retrofit_control.synthesis.antiwindup.RideThrough` at the samples): at each sample abs(V_k)
of the controlled machine is compared with ``voltage``; below it u is held at 0, and the hold lasts ``hold`` seconds
after the first sample above it (the GUILDA runs find the crossing time by an event; here it is the sample's).

Numpy and scipy only (no ANDES, no synthesis): the workflows build the form from a
:class:`~retrofit_control.synthesis.antiwindup.SaturatedRetrofitController`'s matrices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ParameterError, ShapeError


@dataclass(frozen=True, eq=False)
class DiscreteForm:
    """A discrete controller with one input channel behind a limit, with an anti-windup channel and a hold
    (module docstring): x̃[k+1] = A x̃ + B_m m + B_δ (u − u_c), a = C x̃ + D_m m, u_c = (a + d_δ u) / (1 + d_δ),
    u = 0 while held, else clip(a, ±limit).

    Attributes
    ----------
    A, B_m, B_delta, C, D_m : numpy.ndarray
        (n, n), (n, n_m), (n, 1), (1, n), (1, n_m).
    D_delta : float
        Tustin's feedthrough of δ to u_c (0 without anti-windup).
    limit : float
        ū (p.u.; ``inf``: none).
    voltage, hold : float or None
        Ride-through: u = 0 while abs(V_k) < ``voltage`` and ``hold`` s after it recovers (``None``: none).
    """

    A: np.ndarray
    B_m: np.ndarray
    B_delta: np.ndarray
    C: np.ndarray
    D_m: np.ndarray
    D_delta: float = 0.0
    limit: float = float("inf")
    voltage: float | None = None
    hold: float | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.A)[0] if np.size(self.A) else 0
        for name, shape in (("B_delta", (n, 1)), ("C", (1, n))):
            if np.shape(getattr(self, name)) != shape:
                raise ShapeError(f"DiscreteForm: {name} has shape {np.shape(getattr(self, name))}, expected {shape} "
                                 "(one u channel)")  # fmt: skip
        if not 1.0 + float(self.D_delta) > 0:
            raise ParameterError(f"DiscreteForm: 1 + d_δ = {1 + float(self.D_delta):.3g} ≤ 0, so the sample's equation "
                                 "u_c = a + d_δ (u − u_c) has no unique solution; use a shorter sample time")  # fmt: skip
        if not float(self.limit) > 0:
            raise ParameterError(f"DiscreteForm: limit = {self.limit!r} must be > 0 (inf: none)")

    @classmethod
    def linear(cls, Ad, Bd, Cd, Dd, *, limit: float = float("inf"), voltage: float | None = None,
               hold: float | None = None) -> DiscreteForm:  # fmt: skip
        """A linear discrete controller, its state running on unclipped (no anti-windup: B_δ = 0, d_δ = 0).

        Parameters
        ----------
        Ad, Bd, Cd, Dd : array_like
            x_K[k+1] = A_d x_K + B_d m, u = C_d x_K + D_d m.
        limit : float
            ū (p.u.).
        voltage, hold : float, optional
            Ride-through (both or neither).
        """
        Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (Ad, Bd, Cd, Dd))
        n = Ad.shape[0] if Ad.size else 0
        A = Ad if n else np.zeros((0, 0))
        B = Bd if n else np.zeros((0, Dd.shape[1]))
        C = Cd if n else np.zeros((1, 0))
        return cls(A, B, np.zeros((n, 1)), C, Dd, 0.0, float(limit), voltage, hold)

    @property
    def n_states(self) -> int:
        """Controller states."""
        return int(self.A.shape[0])

    def sample(self, x: np.ndarray, m: np.ndarray, held: bool) -> tuple[float, float]:
        """(u_c, u) at one sample: the implicit equation of the module docstring solved exactly.

        Parameters
        ----------
        x : numpy.ndarray
            The state x̃[k].
        m : numpy.ndarray
            The measurement m[k].
        held : bool
            The ride-through hold is active.
        """
        a = float((self.C @ x + self.D_m @ m)[0]) if self.C.size or self.D_m.size else 0.0
        dd = float(self.D_delta)
        if held:
            return a / (1.0 + dd), 0.0
        if abs(a) <= self.limit:
            return a, a
        u = math.copysign(self.limit, a)
        return (a + dd * u) / (1.0 + dd), u

    def update(self, x: np.ndarray, m: np.ndarray, u: float, u_c: float) -> np.ndarray:
        """x̃[k+1].

        Parameters
        ----------
        x : numpy.ndarray
            x̃[k].
        m : numpy.ndarray
            m[k].
        u, u_c : float
            The applied input and the raw command at the sample.
        """
        if not self.n_states:
            return x
        nxt = self.A @ x + self.B_m @ m
        if u != u_c and np.any(self.B_delta):
            nxt = nxt + self.B_delta[:, 0] * (u - u_c)
        return nxt


def tustin_form(F, G_m, G_delta, H, J, h: float, *, limit: float, voltage: float | None = None,
                hold: float | None = None) -> DiscreteForm:  # fmt: skip
    """Tustin at ``h`` of x_c' = F x_c + G_m m + G_δ (u − u_c), u_c = H x_c + J m (module docstring), as the linear
    path discretizes (scipy's ``cont2discrete``, bilinear, of the LTI with inputs (m, δ)).

    Parameters
    ----------
    F, G_m, G_delta, H, J : array_like
        The saturated form (``SaturatedRetrofitController``'s matrices; one u channel).
    h : float
        Sample time (s).
    limit : float
        ū (p.u.).
    voltage, hold : float, optional
        Ride-through.

    Returns
    -------
    DiscreteForm

    Raises
    ------
    ShapeError
        More than one u channel.
    """
    from scipy.signal import cont2discrete

    F, G_m, G_delta, H, J = (np.atleast_2d(np.asarray(X, dtype=float)) for X in (F, G_m, G_delta, H, J))
    if H.shape[0] != 1 or G_delta.shape[1] != 1:
        raise ShapeError(f"tustin_form: the controller has {H.shape[0]} outputs; the co-simulation drives one setpoint")
    n_m = G_m.shape[1]
    if F.shape[0] == 0:
        return DiscreteForm(np.zeros((0, 0)), np.zeros((0, n_m)), np.zeros((0, 1)), np.zeros((1, 0)), J, 0.0,
                            float(limit), voltage, hold)  # fmt: skip
    Ad, Bd, Cd, Dd, _ = cont2discrete((F, np.hstack([G_m, G_delta]), H, np.hstack([J, np.zeros((1, 1))])), float(h),
                                      method="bilinear")  # fmt: skip
    return DiscreteForm(Ad, Bd[:, :n_m], Bd[:, n_m:], Cd, Dd[:, :n_m], float(Dd[0, n_m]), float(limit), voltage, hold)


def running_form(saturated, linear, h: float) -> DiscreteForm:
    """A saturated retrofit controller as it runs at sample time ``h``: without anti-windup (G_δ = 0) the linear
    discrete controller ``linear``, its state running on unclipped; with it :func:`tustin_form` of its saturated
    form; either behind its limit with its ride-through latch.

    Parameters
    ----------
    saturated : SaturatedRetrofitController
        From :func:`~retrofit_control.synthesis.antiwindup.saturated_controller` (one u channel): its ``limit``,
        ``anti_windup``, ``ride_through`` and matrices ``F, G_m, G_delta, H, J``.
    linear : tuple of array_like
        ``(A_d, B_d, C_d, D_d)``: the unlimited controller discretized at ``h`` (used without anti-windup).
    h : float
        Sample time (s).

    Returns
    -------
    DiscreteForm
    """
    S, rt = saturated, saturated.ride_through
    kw = {"limit": float(np.asarray(S.limit).ravel()[0]), "voltage": rt.voltage if rt is not None else None,
          "hold": rt.hold if rt is not None else None}  # fmt: skip
    if S.anti_windup == "none":
        return DiscreteForm.linear(*linear, **kw)
    return tustin_form(S.F, S.G_m, S.G_delta, S.H, S.J, h, **kw)


__all__ = ["DiscreteForm", "running_form", "tustin_form"]
