"""Performance weights of the module-controller design: per channel, and first-order in frequency.

J_α of eq. (Jalp) weighs every z channel by 1 and every u channel by the one scalar α.  Here the
performance output of the generalized plant becomes (W_z(s) z, ε_x x⁺, W_u(s) u) with

    W_z(s) = w_z(s) · diag(z_weights),      W_u(s) = w_u(s) · diag(α) · diag(u_weights),

α a scalar or one per u channel, and w(s) = (g_∞ s + g_0 ω_c)/(s + ω_c) an optional first-order filter
(DC gain g_0, high-frequency gain g_∞, corner ω_c in rad/s) applied to every channel of its group (Zhou,
Doyle & Glover 1996, §14.x, weighted mixed sensitivity), or any stable, square weight given by its
realization (:class:`StateSpaceWeight`: one channel repeated on every channel, or the whole group).
The weights are stable and sit outside the loop: they change which K̂ the synthesis returns, never the
retrofit structure (K̂ still maps (ŷ, ŵ) → u and stabilizes G⁺, Theorem 3.3 unchanged); the filters add
their states to K̂ (n_z per first-order z filter, n_u per u filter, the realization's states for a
state-space weight).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.linalg.lti import LTI


def _positive(x: object, what: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float | np.floating | np.integer) or not math.isfinite(x) or x <= 0:
        raise ParameterError(f"{what} must be a positive finite number, got {x!r}")
    return float(x)


@dataclass(frozen=True)
class FrequencyWeight:
    """A first-order weight w(s) = (hf_gain·s + dc_gain·corner)/(s + corner), the same on every channel.

    ``hf_gain > dc_gain`` penalizes the band above the corner (a roll-off weight on u, or z at high
    frequency), ``hf_gain < dc_gain`` the band below it.

    Attributes
    ----------
    corner : float
        Corner frequency ω_c, rad/s.
    dc_gain : float
        The gain at ω = 0, w(0).
    hf_gain : float
        The gain at ω → ∞ (> 0: the u weight's feedthrough must not vanish).
    """

    corner: float
    dc_gain: float = 1.0
    hf_gain: float = 1.0

    def __post_init__(self) -> None:
        for k in ("corner", "dc_gain", "hf_gain"):
            object.__setattr__(self, k, _positive(getattr(self, k), f"frequency weight {k}"))

    def realization(self, n: int) -> LTI:
        """w(s)·I_n: x' = −ω_c x + ω_c e, out = (g_0 − g_∞) x + g_∞ e.

        Parameters
        ----------
        n : int
            Channels.

        Returns
        -------
        LTI
        """
        c = self.corner
        eye = np.eye(n)
        return LTI(-c * eye, c * eye, (self.dc_gain - self.hf_gain) * eye, self.hf_gain * eye)

    def gain(self, omega: np.ndarray | float) -> np.ndarray:
        """The gain abs(w(jω)).

        Parameters
        ----------
        omega : float or numpy.ndarray
            rad/s.

        Returns
        -------
        numpy.ndarray
        """
        s = 1j * np.asarray(omega, dtype=float)
        return np.abs((self.hf_gain * s + self.dc_gain * self.corner) / (s + self.corner))


@dataclass(frozen=True, eq=False)
class StateSpaceWeight:
    """A stable, square weight W(s) = C(sI − A)⁻¹B + D given by its realization.

    One channel (``D`` 1 × 1) is applied to every channel of its group, W(s)·I_n, like a
    :class:`FrequencyWeight`; an n × n weight acts on the group's whole channel vector (a diagonal one weighs
    each channel by its own filter).  Stability is proven (:func:`~retrofit_control.linalg.verdicts.judge`):
    an unstable weight cannot be stabilized by K̂ and would make the synthesis infeasible.

    Attributes
    ----------
    A, B, C, D : numpy.ndarray
        The realization (``A`` may have 0 states: a static matrix weight).
    source : str or None
        Where it came from (a file), named in messages.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    source: str | None = None

    def __post_init__(self) -> None:
        from retrofit_control.linalg.checks import real_array
        from retrofit_control.linalg.verdicts import judge

        where = f"state-space weight {self.source}" if self.source else "state-space weight"
        A, B, C, D = (np.atleast_2d(real_array(getattr(self, k), k, owner=where)) for k in ("A", "B", "C", "D"))
        p, m = D.shape
        n = A.shape[0] if A.size else 0
        if n == 0:  # a static weight: empty A, B, C in whatever shape they were saved
            A, B, C = np.zeros((0, 0)), np.zeros((0, m)), np.zeros((p, 0))
        fix = "give a stable square weight: A (n × n), B (n × k), C (k × n), D (k × k) with k channels"
        if p != m:
            raise ShapeError(f"{where}: D is {p} × {m}; a weight maps its channels to as many: it must be square "
                             f"(k × k, k = 1 or the group's channel count); {fix}")
        if A.shape != (n, n) or B.shape != (n, m) or C.shape != (p, n):
            raise ShapeError(f"{where}: A is {A.shape[0]} × {A.shape[1]}, B "
                             f"{B.shape[0]} × {B.shape[1]}, C {C.shape[0]} × {C.shape[1]}, D {p} × {m}; expected A "
                             f"(n × n), B (n × {m}), C ({p} × n) for n states; {fix}")
        if n:
            v = judge(A)
            if v.status != "stable":
                lam = np.linalg.eigvals(A)
                raise ParameterError(
                    f"{where}: the weight is not stable (proven {v.status}: its largest real part of an eigenvalue of "
                    f"A is {float(np.max(lam.real)):.4g}); an unstable weight cannot be stabilized by the controller: "
                    "move its poles into the left half-plane (Re λ < 0), e.g. a pure integrator 1/s as 1/(s + ε)"
                )
        for k, v in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, k, v)

    @property
    def channels(self) -> int:
        """k: the channels the realization maps (1: applied to every channel of its group)."""
        return self.D.shape[0]

    @property
    def n_states(self) -> int:
        """States of the realization (times the group's channels for a one-channel weight)."""
        return self.A.shape[0]

    def realization(self, n: int) -> LTI:
        """The weight on a group of n channels: W(s)·I_n for one channel, W(s) itself for n.

        Parameters
        ----------
        n : int
            Channels of the group.

        Returns
        -------
        LTI

        Raises
        ------
        ShapeError
            The weight has neither 1 nor n channels.
        """
        k = self.channels
        if k == n:
            return LTI(self.A, self.B, self.C, self.D)
        if k != 1:
            where = f"state-space weight {self.source}" if self.source else "state-space weight"
            raise ShapeError(f"{where}: has {k} channels (D is {k} × {k}) for a group of {n} channels; give a "
                             f"1 × 1 weight (applied to every channel) or a {n} × {n} one")
        eye = np.eye(n)
        return LTI(np.kron(eye, self.A), np.kron(eye, self.B), np.kron(eye, self.C), np.kron(eye, self.D))

    def gain(self, omega: np.ndarray | float) -> np.ndarray:
        """The largest singular value of W(jω).

        Parameters
        ----------
        omega : float or numpy.ndarray
            rad/s.

        Returns
        -------
        numpy.ndarray
        """
        w = np.atleast_1d(np.asarray(omega, dtype=float))
        n = self.n_states
        out = np.empty(w.shape)
        for i, x in enumerate(w.flat):
            H = self.D + (self.C @ np.linalg.solve(1j * x * np.eye(n) - self.A, self.B) if n else 0)
            out.flat[i] = np.linalg.svd(np.atleast_2d(H), compute_uv=False)[0]
        return out.reshape(np.shape(omega))

    def as_json(self) -> dict:
        """JSON-ready dict: the source, the states and channels."""
        return {"source": self.source, "states": self.n_states, "channels": self.channels}


#: What ``Weights.z_filter`` and ``u_filter`` accept.
FILTER_TYPES = (FrequencyWeight, StateSpaceWeight)


@dataclass(frozen=True)
class Weights:
    """Per-channel and frequency weights of the performance output (module docstring).

    Attributes
    ----------
    z : tuple of float or None
        One static weight per z channel (``None``: all 1).
    u : tuple of float or None
        One static weight per u channel, multiplying α (``None``: all 1).
    z_filter, u_filter : FrequencyWeight, StateSpaceWeight or None
        First-order filters on every z (u) channel, or a stable square state-space weight on the group.
    """

    z: tuple | None = None
    u: tuple | None = None
    z_filter: FrequencyWeight | None = None
    u_filter: FrequencyWeight | None = None

    def __post_init__(self) -> None:
        for k in ("z", "u"):
            v = getattr(self, k)
            if v is not None:
                object.__setattr__(self, k, tuple(_positive(x, f"{k}_weights entry") for x in v))
        for k in ("z_filter", "u_filter"):
            v = getattr(self, k)
            if v is not None and not isinstance(v, FILTER_TYPES):
                raise ParameterError(f"weights {k} must be a FrequencyWeight or a StateSpaceWeight, got "
                                     f"{type(v).__name__}")

    @property
    def trivial(self) -> bool:
        """No weight at all (the plain J_α)."""
        return self.z is None and self.u is None and self.z_filter is None and self.u_filter is None

    def as_json(self) -> dict:
        """JSON-ready dict."""
        def f(w):
            if isinstance(w, StateSpaceWeight):
                return w.as_json()
            return None if w is None else {"corner": w.corner, "dc_gain": w.dc_gain, "hf_gain": w.hf_gain}
        return {"z_weights": list(self.z) if self.z else None, "u_weights": list(self.u) if self.u else None,
                "z_filter": f(self.z_filter), "u_filter": f(self.u_filter)}


def alpha_vector(alpha: float | Sequence[float], nu: int) -> np.ndarray:
    """α per u channel: a scalar repeated, or one value per channel.

    Parameters
    ----------
    alpha : float or sequence of float
        The control weight(s) of eq. (Jalp).
    nu : int
        dim u.

    Returns
    -------
    numpy.ndarray

    Raises
    ------
    ShapeError
        A sequence of the wrong length.
    """
    a = np.atleast_1d(np.asarray(alpha, dtype=float))
    if a.ndim != 1 or a.size not in (1, nu):
        raise ShapeError(f"alpha must be one number or {nu} (one per u channel), got {a.size}")
    return np.full(nu, float(a[0])) if a.size == 1 else a


def channel_vector(w: tuple | None, n: int, what: str) -> np.ndarray:
    """Static weights of a group as a vector (ones for ``None``), its length checked.

    Parameters
    ----------
    w : tuple or None
        The weights.
    n : int
        Channels.
    what : str
        ``"z_weights"`` or ``"u_weights"``, for messages.

    Returns
    -------
    numpy.ndarray
    """
    if w is None:
        return np.ones(n)
    if len(w) != n:
        raise ShapeError(f"{what} must have {n} entries (one per channel), got {len(w)}")
    return np.asarray(w, dtype=float)


def weighted_performance(S: np.ndarray, nu: int, alpha: float | Sequence[float], weights: Weights | None):
    """The weighted performance output's realization, from (x⁺, u) to (W_z z, W_u u), state (x_z, x_u).

    Parameters
    ----------
    S : numpy.ndarray
        z = S x⁺ (G⁺'s performance matrix).
    nu : int
        dim u.
    alpha : float or sequence of float
        α (scalar or per u channel).
    weights : Weights or None

    Returns
    -------
    (Aw, Bx, Bu, Cx, Cw, Du) : tuple of numpy.ndarray
        x_w' = Aw x_w + Bx x⁺ + Bu u;  (W_z z, W_u u) = Cx x⁺ + Cw x_w + Du u.
    """
    w = weights or Weights()
    nz, n = S.shape
    zw = channel_vector(w.z, nz, "z_weights")
    uw = channel_vector(w.u, nu, "u_weights") * alpha_vector(alpha, nu)
    Sz = zw[:, None] * S
    Fz = w.z_filter.realization(nz) if w.z_filter is not None else None
    Fu = w.u_filter.realization(nu) if w.u_filter is not None else None
    nwz = Fz.n_states if Fz is not None else 0
    nwu = Fu.n_states if Fu is not None else 0
    nw = nwz + nwu
    Aw = np.zeros((nw, nw))
    Bx = np.zeros((nw, n))
    Bu = np.zeros((nw, nu))
    Cx = np.vstack([Sz, np.zeros((nu, n))])
    Cw = np.zeros((nz + nu, nw))
    Du = np.vstack([np.zeros((nz, nu)), np.diag(uw)])
    if Fz is not None:
        F = Fz
        Aw[:nwz, :nwz], Bx[:nwz] = F.A, F.B @ Sz
        Cx[:nz], Cw[:nz, :nwz] = F.D @ Sz, F.C
    if Fu is not None:
        F = Fu
        i = slice(nwz, nw)
        Aw[i, i], Bu[i] = F.A, F.B @ np.diag(uw)
        Cw[nz:, i], Du[nz:] = F.C, F.D @ np.diag(uw)
    return Aw, Bx, Bu, Cx, Cw, Du


def check_filter(f, n: int, group: str, owner: str) -> None:
    """A state-space weight checked against its group: 1 or n channels; for u, an invertible feedthrough.

    Parameters
    ----------
    f : FrequencyWeight, StateSpaceWeight or None
        The filter (only a :class:`StateSpaceWeight` is checked).
    n : int
        Channels of the group (dim z or dim u).
    group : str
        ``"z"`` or ``"u"``.
    owner : str
        The function or the case file, for messages.

    Raises
    ------
    ShapeError
        Neither 1 nor n channels.
    ParameterError
        A u weight whose D is singular: the H∞ and H2 syntheses need D12 of full column rank.
    """
    if not isinstance(f, StateSpaceWeight):
        return
    try:
        F = f.realization(n)
    except ShapeError as exc:
        raise ShapeError(f"{owner}: {group}_filter: {exc}") from exc
    if group == "u" and np.linalg.svd(F.D, compute_uv=False).min() <= 1e-12 * max(1.0, float(np.abs(F.D).max())):
        where = f"state-space weight {f.source}" if f.source else "the state-space u weight"
        raise ParameterError(f"{owner}: u_filter: {where} has a singular feedthrough D; the synthesis needs the u "
                             "weight invertible at high frequency (D12 of full column rank): give D nonsingular "
                             "(e.g. a small high-frequency gain on every channel)")


def check_weights(subsystem, alpha, weights: Weights | None, owner: str) -> tuple[float | tuple, Weights | None]:
    """α (each entry in its range, one or dim u of them) and the weights checked against G's sizes.

    Parameters
    ----------
    subsystem : Subsystem
        G.
    alpha : float or sequence of float
        α of eq. (Jalp), or one per u channel.
    weights : Weights or None
        The weights.
    owner : str
        The function, for messages.

    Returns
    -------
    (float or tuple of float, Weights or None)
        α as a float, or a tuple for a per-channel α; ``None`` for trivial weights.

    Raises
    ------
    ParameterError
        An α outside its range; a state-space u weight with a singular feedthrough.
    ShapeError
        Lengths that do not fit dim u or dim z (a state-space weight with neither 1 nor that many channels).
    ArgumentError
        ``weights`` is not a :class:`Weights`.
    """
    from retrofit_control.linalg.checks import expect_type
    from retrofit_control.synthesis.module_controller import check_alpha

    d = subsystem.dims
    if isinstance(alpha, Sequence | np.ndarray) and not isinstance(alpha, str):
        vals = [check_alpha(a) for a in np.asarray(alpha, dtype=object).ravel()]
        if len(vals) not in (1, d.u):
            raise ShapeError(f"{owner}: alpha must be one number or {d.u} (one per u channel), got {len(vals)}")
        alpha = vals[0] if len(vals) == 1 else tuple(vals)
    else:
        alpha = check_alpha(alpha)
    if weights is not None:
        expect_type(weights, Weights, "weights", owner=owner)
        channel_vector(weights.z, d.z, f"{owner}: z_weights")
        channel_vector(weights.u, d.u, f"{owner}: u_weights")
        check_filter(weights.z_filter, d.z, "z", owner)
        check_filter(weights.u_filter, d.u, "u", owner)
        if weights.trivial:
            weights = None
    return alpha, weights


def performance_j(plus, K: LTI, alpha, weights: Weights | None) -> float:
    """J_α of eq. (Jalp) (scalar α, no weights) or its weighted form
    (:func:`~retrofit_control.synthesis.module_controller.weighted_j`), without regularization.

    Parameters
    ----------
    plus : Subsystem
        G⁺.
    K : LTI
        K̂.
    alpha : float or tuple of float
        α.
    weights : Weights or None

    Returns
    -------
    float
    """
    from retrofit_control.synthesis.module_controller import j_alpha, weighted_j

    if weights is None and isinstance(alpha, float):
        return j_alpha(plus, K, alpha)
    return weighted_j(plus, K, alpha, weights)


__all__ = ["FILTER_TYPES", "FrequencyWeight", "StateSpaceWeight", "Weights", "alpha_vector", "channel_vector",
           "check_filter", "check_weights", "performance_j", "weighted_performance"]
