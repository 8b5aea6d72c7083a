"""Experiment design and data advice for the identification of Ḡ_apx (Assumption 2.2: w and v are measured).

* :func:`design_experiment`: the excitation a record needs — amplitude within the actuator limit, record
  length from the slowest mode one wants to see, sample time from the fastest dynamics and the Nyquist
  limit, white noise or a multisine — as keyword arguments of :func:`~.data.generate_data`.
* :func:`advise`: from a record (and, optionally, the model identified from it), one sentence with the number
  and what to do for each problem found: the record is too short (against the slowest identified time
  constant, or the impulse-response decay of a kernel method), too noisy (an SNR estimate), w does not excite
  enough directions (persistent excitation), or a drift dominates the fit.  A good record gets no advice.

Rules (numbers in :data:`TIME_CONSTANTS`, :data:`NYQUIST_FACTOR`, :data:`CREST_FACTOR`, :data:`MIN_SNR_DB`,
:data:`PE_NOISE_FACTOR`, :data:`DRIFT_RATIO`):

* **Length.**  At least :data:`TIME_CONSTANTS` (20) time constants 1/abs(Re λ) of the slowest stable mode: the
  slowest mode's response then decays by e⁻²⁰ within the record and its frequency 1/τ lies a decade and a
  half above the lowest frequency 2π/T the record resolves.  Marginal modes (the common angle of an
  oscillator network, Re λ = 0) never settle and set no length.
* **Sample time.**  The Nyquist frequency π/Δt at least :data:`NYQUIST_FACTOR` (5) times the fastest natural
  frequency abs(λ); Δt rounded down to 1, 2 or 5 × 10^k s (the paper network: 6.07 rad/s, Δt = 0.1 s).
* **Amplitude.**  The standard deviation (white) or rms (multisine) :data:`CREST_FACTOR` (3) times below the
  actuator limit ū (``[actuator] limit``): a Gaussian sample exceeds 3σ with probability 0.27 %.
* **SNR.**  Per channel, the high-frequency floor of the Welch spectrum (the median over the top fifth of the
  band up to π/Δt, white measurement noise) against the variance; a spectrum without a floor
  (a broadband signal: its peak less than 10× the top) gives no estimate, and a broadband w leaves none for
  v either (v's response to it, e.g. D·w, is broadband too).  For v the residual of the model (when given)
  gives a second lower bound var(v)/var(v − v̂); the larger bound is used.  Noise on a white w cannot be
  told from the data.  Advice below :data:`MIN_SNR_DB` (20 dB).
* **Persistent excitation.**  An order-n model needs w persistently exciting of order 2n (Ljung, *System
  Identification*, 2nd ed., Sec. 13.2; Söderström & Stoica, Sec. 5.4): the covariance of 2n lags of the
  normalized w must have at least 2n eigenvalues above :data:`PE_NOISE_FACTOR` (2) times the noise floor
  (the noise adds its relative variance to every eigenvalue).
* **Drift.**  A channel whose linear trend spans more than :data:`DRIFT_RATIO` (3) times its detrended rms,
  reported when no model is given or the model's mean fit is below 0.5 (a model that follows the drift,
  as on the grid, needs no advice).

What ``retrofit grid export --model identified`` assumes: the network driven through u and d by white
noise of standard deviation 1 (no actuator limit), 200 s sampled every 0.05 s
(``IDENT_DURATION``, ``IDENT_DT`` of :mod:`retrofit_control.workflows.grid.export`), measurement noise at 40 dB
SNR on every channel of w and v (``IDENT_SNR_DB``), 20 s of warm-up; ``retrofit identify`` assumes the
record is one experiment from a running, stationary network, w sampled under the hold given (FOH: piecewise
linear), and white measurement noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.envmodels.identification.data import as_experiments
from retrofit_control.errors import ParameterError
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.model.convert import as_environment, as_subsystem
from retrofit_control.model.interconnect import loop_matrices

#: Record length in time constants of the slowest stable mode.
TIME_CONSTANTS = 20.0
#: The Nyquist frequency π/Δt over the fastest natural frequency.
NYQUIST_FACTOR = 5.0
#: Actuator limit over the excitation's standard deviation (white) or rms (multisine).
CREST_FACTOR = 3.0
#: Advice below this estimated SNR (dB).
MIN_SNR_DB = 20.0
#: Excited directions of the lagged-w covariance: eigenvalues above this multiple of the noise floor.
PE_NOISE_FACTOR = 2.0
#: A linear trend spanning more than this many detrended rms is a drift.
DRIFT_RATIO = 3.0
#: The model's mean fit below which a drift is advised on.
DRIFT_FIT = 0.5
#: A spectrum whose peak is less than this many times its high-frequency floor has no usable floor.
FLAT_RATIO = 10.0
#: The lagged-w matrix of the persistent-excitation check has at most this many columns.
MAX_PE_COLUMNS = 240
#: Marginal modes (abs(Re λ) at most this times abs(λ), or below 1e-9) set no record length.
MARGINAL_RTOL = 1e-6


# --------------------------------------------------------------------------------------- design
@dataclass(frozen=True, eq=False)
class ExperimentDesign:
    """The experiment :func:`design_experiment` proposes.

    Attributes
    ----------
    dt : float
        Sample time in seconds.
    duration : float
        Record length in seconds.
    amplitude : float
        Standard deviation (white) or rms (multisine) of the excitation of each channel of u and d.
    signal : str
        ``"white"`` or ``"multisine"``.
    excite : tuple of str
        The inputs driven (``"u"``, ``"d"``).
    samples : int
        duration / dt.
    slowest_time_constant : float or None
        1/abs(Re λ) of the slowest stable mode used for the length (None when none was known).
    fastest_frequency : float or None
        The fastest natural frequency abs(λ) used for the sample time (rad/s).
    reasons : list of str
        One sentence per choice.
    """

    dt: float
    duration: float
    amplitude: float
    signal: str
    excite: tuple[str, ...]
    samples: int
    slowest_time_constant: float | None
    fastest_frequency: float | None
    reasons: list[str] = field(default_factory=list)

    def generate_kwargs(self) -> dict:
        """Keyword arguments of :func:`~.data.generate_data` (``generate_data(network, **kwargs)``).

        Returns
        -------
        dict
            ``duration``, ``dt``, ``signal``, ``amplitude``, ``excite``.
        """
        return {"duration": self.duration, "dt": self.dt, "signal": self.signal, "amplitude": self.amplitude,
                "excite": self.excite}  # fmt: skip

    def as_json(self) -> dict:
        """The design as plain JSON-ready data.

        Returns
        -------
        dict
        """
        return {"dt": self.dt, "duration": self.duration, "amplitude": self.amplitude, "signal": self.signal,
                "excite": list(self.excite), "samples": self.samples,
                "slowest_time_constant": self.slowest_time_constant, "fastest_frequency": self.fastest_frequency,
                "reasons": list(self.reasons)}  # fmt: skip


def _nice_down(x: float) -> float:
    """The largest 1, 2 or 5 × 10^k not above ``x``."""
    k = math.floor(math.log10(x))
    for m in (5.0, 2.0, 1.0):
        if m * 10.0**k <= x * (1 + 1e-12):
            return float(m * 10.0**k)
    return float(10.0 ** (k - 1) * 5)  # pragma: no cover - m = 1 always fits


def _nice_up(x: float) -> float:
    """``x`` rounded up to two significant digits."""
    k = math.floor(math.log10(x)) - 1
    return float(math.ceil(x / 10.0**k - 1e-9) * 10.0**k)


def _modes(A: np.ndarray) -> tuple[float | None, float | None, complex | None]:
    """Slowest stable time constant, fastest natural frequency and the slowest stable eigenvalue of ``A``."""
    lam = np.linalg.eigvals(A) if A.size else np.zeros(0)
    if lam.size == 0:
        return None, None, None
    mag = np.abs(lam)
    marginal = np.abs(lam.real) <= np.maximum(MARGINAL_RTOL * mag, 1e-9)
    stable = (lam.real < 0) & ~marginal
    fast = float(np.max(mag)) if np.any(mag > 0) else None
    if not np.any(stable):
        return None, fast, None
    i = np.flatnonzero(stable)[int(np.argmin(-lam.real[stable]))]
    return float(-1.0 / lam[i].real), fast, complex(lam[i])


def design_experiment(
    *,
    model=None,
    subsystem=None,
    limit=None,
    dt: float | None = None,
    slowest_time_constant: float | None = None,
    bandwidth: float | None = None,
    signal: str = "white",
    excite: Sequence[str] = ("u", "d"),
    time_constants: float = TIME_CONSTANTS,
) -> ExperimentDesign:
    """The excitation, record length and sample time an identification experiment needs.

    The dynamics come from what is known, in this order: ``slowest_time_constant`` / ``bandwidth`` given;
    the pre-existing network (``subsystem`` closed with ``model``,
    :func:`~retrofit_control.model.interconnect.loop_matrices`: the modes a record of w and v shows);
    ``model`` (Ḡ or a previous Ḡ_apx); ``subsystem`` G alone.  The rules are in the module docstring.

    Parameters
    ----------
    model : Environment, LTI or control.StateSpace, optional
        Ḡ or a previous Ḡ_apx : w → v.
    subsystem : Subsystem or control.StateSpace, optional
        The operator's subsystem G (eq. timesys).
    limit : float or array_like, optional
        The actuator limit ū (``[actuator] limit``: abs(u) ≤ ū, one number or one per u channel); the smallest
        sets the amplitude.  Without it the amplitude is 1 (the default of :func:`~.data.generate_data`).
    dt : float, optional
        A sample time fixed by the sensors (s); checked against the Nyquist rule instead of chosen.
    slowest_time_constant : float, optional
        The slowest time constant (s) one wants to see, overriding the models.
    bandwidth : float, optional
        The fastest dynamics of interest (rad/s), overriding the models.
    signal : {"white", "multisine"}
        The excitation (both are supported by :func:`~.data.generate_data`).
    excite : sequence of {"u", "d"}
        The inputs driven.
    time_constants : float
        Record length in slowest time constants (default :data:`TIME_CONSTANTS`).

    Returns
    -------
    ExperimentDesign

    Raises
    ------
    ParameterError
        Unknown signal, no dynamics known and no ``dt`` or length given, or a non-positive number.
    """
    if signal not in ("white", "multisine"):
        raise ParameterError(f"signal must be 'white' or 'multisine', got {signal!r}")
    excite = tuple(excite)
    if not excite or set(excite) - {"u", "d"}:
        raise ParameterError(f"excite must name 'u' and/or 'd', got {excite!r}")
    time_constants = float(number_in_range(time_constants, "time_constants", (1.0, 1e6)))
    G = as_subsystem(subsystem, argument="subsystem") if subsystem is not None else None
    E = as_environment(model, argument="model", allow_none=True, subsystem=G)
    if G is not None and E is not None:
        A, source = loop_matrices(G, E), "the pre-existing network (G with the environment model)"
    elif E is not None:
        A, source = E.A, "the environment model"
    elif G is not None:
        A, source = G.A, "the subsystem G"
    else:
        A, source = np.zeros((0, 0)), ""
    tau, fast, lam = _modes(A)
    reasons: list[str] = []
    if slowest_time_constant is not None:
        tau = float(number_in_range(slowest_time_constant, "slowest_time_constant", (1e-12, 1e12)))
        lam, source_tau = None, "the given slowest time constant"
    else:
        source_tau = f"the slowest stable mode of {source} (λ = {lam.real:.3g}{lam.imag:+.3g}j)" if lam is not None else ""
    if bandwidth is not None:
        fast = float(number_in_range(bandwidth, "bandwidth", (1e-12, 1e12)))
        source_fast = "the given bandwidth"
    else:
        source_fast = f"the fastest mode of {source}"
    if dt is None:
        if fast is None:
            raise ParameterError("no dynamics known to choose dt: give model, subsystem, bandwidth or dt")
        dt = _nice_down(np.pi / (NYQUIST_FACTOR * fast))
        reasons.append(f"dt = {dt:g} s: the Nyquist frequency π/dt = {np.pi / dt:.3g} rad/s is at least "
                       f"{NYQUIST_FACTOR:g}× the fastest natural frequency {fast:.3g} rad/s ({source_fast})")  # fmt: skip
    else:
        dt = float(number_in_range(dt, "dt", (1e-12, 1e12)))
        if fast is not None and np.pi / dt < NYQUIST_FACTOR * fast:
            reasons.append(f"dt = {dt:g} s is slow: the Nyquist frequency π/dt = {np.pi / dt:.3g} rad/s is only "
                           f"{np.pi / dt / fast:.2g}× the fastest natural frequency {fast:.3g} rad/s; sample at "
                           f"dt ≤ {_nice_down(np.pi / (NYQUIST_FACTOR * fast)):g} s if the sensors allow")  # fmt: skip
        else:
            reasons.append(f"dt = {dt:g} s (given)")
    if tau is None:
        raise ParameterError("no stable mode known to choose the record length: give model, subsystem or "
                             "slowest_time_constant")  # fmt: skip
    duration = _nice_up(max(time_constants * tau, 100 * dt))
    reasons.append(f"duration = {duration:g} s: {time_constants:g} time constants of {source_tau} (τ = {tau:.3g} s)")
    if signal == "multisine" and duration < 200.0:
        reasons.append("the multisine of generate_data starts at 0.005 Hz: its lowest line needs 200 s; "
                       "duration raised to 200 s")  # fmt: skip
        duration = 200.0
    if limit is not None:
        lim = np.asarray(limit, dtype=float).reshape(-1)
        if lim.size == 0 or np.any(~(lim > 0)):
            raise ParameterError(f"limit must be positive numbers (abs(u) ≤ limit; inf: unlimited), got {limit!r}")
        finite = lim[np.isfinite(lim)]
        amplitude = float(np.min(finite)) / CREST_FACTOR if finite.size else 1.0
        reasons.append(f"amplitude = {amplitude:.3g}: the actuator limit {np.min(lim):g} over {CREST_FACTOR:g} "
                       "(a Gaussian sample exceeds 3σ with probability 0.27 %)" if finite.size else
                       "amplitude = 1: the actuator is unlimited")  # fmt: skip
    else:
        amplitude = 1.0
        reasons.append("amplitude = 1 (no actuator limit given; give [actuator] limit to keep abs(u) below it)")
    return ExperimentDesign(dt=float(dt), duration=float(duration), amplitude=amplitude, signal=signal, excite=excite,
                            samples=int(round(duration / dt)), slowest_time_constant=tau, fastest_frequency=fast,
                            reasons=reasons)  # fmt: skip


# --------------------------------------------------------------------------------------- advice
@dataclass(frozen=True)
class Advice:
    """One piece of advice on a record.

    Attributes
    ----------
    kind : str
        ``"too_short"``, ``"too_noisy"``, ``"not_persistently_exciting"`` or ``"drift"``.
    message : str
        One sentence with the number and what to do.
    value : float
        The number the advice is about (record length in time constants, SNR in dB, excited directions,
        drift ratio).
    """

    kind: str
    message: str
    value: float

    def as_json(self) -> dict:
        """``{"kind", "message", "value"}``.

        Returns
        -------
        dict
        """
        return {"kind": self.kind, "message": self.message, "value": float(self.value)}


def spectral_snr_db(x, dt: float) -> np.ndarray:
    """Per-channel SNR estimate (dB) from the high-frequency floor of the spectrum; NaN without a floor.

    The noise variance is the median of the Welch power spectral density over the top fifth of the band
    (up to the Nyquist frequency) times the band π/Δt (white measurement noise); the signal is the rest of
    the detrended variance.  A channel whose low band is less than :data:`FLAT_RATIO` times that floor is
    broadband (a white w; its spectrum's peak below that): noise and signal cannot be told apart and the
    estimate is NaN.

    Parameters
    ----------
    x : numpy.ndarray
        Record (N, channels).
    dt : float
        Sample time.

    Returns
    -------
    numpy.ndarray
        One SNR per channel in dB (NaN: no estimate).
    """
    snr, _ = _noise_floor(np.asarray(x, dtype=float).reshape(len(x), -1), dt)
    return snr


def _noise_floor(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """SNR in dB per channel and the noise variance over the variance (NaN where the spectrum is flat)."""
    from scipy.signal import detrend, welch

    x = detrend(x, axis=0)
    snr = np.full(x.shape[1], np.nan)
    rel = np.full(x.shape[1], np.nan)
    nper = int(min(x.shape[0], 256))
    for j in range(x.shape[1]):
        var = float(np.var(x[:, j]))
        if var <= 0:
            continue
        _, P = welch(x[:, j], fs=1.0 / dt, nperseg=nper)
        n = P.size
        floor = float(np.median(P[int(0.8 * n):]))
        low = float(np.max(P[1:]))
        if floor <= 0:
            snr[j], rel[j] = np.inf, 0.0
            continue
        if low < FLAT_RATIO * floor:
            continue
        noise = floor * 0.5 / dt
        rel[j] = min(noise / var, 1.0)
        snr[j] = 10 * np.log10(max(var - noise, 1e-300 * var) / noise)
    return snr, rel


def _excited_directions(w: np.ndarray, lags: int, noise_rel: np.ndarray) -> tuple[int, int]:
    """Eigenvalues of the covariance of ``lags`` lags of the normalized w above the noise floor, and their number."""
    w = w - w.mean(axis=0)
    sd = w.std(axis=0)
    w = w / np.where(sd > 0, sd, 1.0)
    N, m = w.shape
    L = max(1, min(lags, MAX_PE_COLUMNS // m, N // 2))
    H = np.hstack([w[k : N - L + k + 1] for k in range(L)])
    ev = np.linalg.eigvalsh(H.T @ H / H.shape[0])
    floor = np.nanmax(noise_rel) if np.any(np.isfinite(noise_rel)) else 0.0
    tol = max(PE_NOISE_FACTOR * floor, 1e-10 * float(ev[-1]))
    return int(np.sum(ev > tol)), m * L


def _kernel_time_constant(ident, dt: float) -> float | None:
    """The impulse-response decay time of a kernel method, or None.

    ``ident.hyperparameters["lambda"]`` (kernel.py: the prior variance of h_k decays as λ^k, so its standard
    deviation as λ^(k/2), a time constant of −2Δt/ln λ); the slowest over the kernels that did not collapse
    (c > 0).
    """
    hp = getattr(ident, "hyperparameters", None)
    if not isinstance(hp, dict) or "lambda" not in hp:
        return None
    try:
        lam = np.asarray(hp["lambda"], dtype=float).reshape(-1)
        c = np.asarray(hp.get("c", np.ones_like(lam)), dtype=float).reshape(-1)
        lam = lam[(c > 0) & (lam > 0) & (lam < 1)] if c.size == lam.size else lam[(lam > 0) & (lam < 1)]
    except (TypeError, ValueError):
        return None
    return float(-2.0 * dt / np.log(np.max(lam))) if lam.size else None


def advise(
    w,
    v,
    dt,
    ident=None,
    *,
    order: int | None = None,
    min_snr_db: float = MIN_SNR_DB,
    time_constants: float = TIME_CONSTANTS,
) -> list[Advice]:
    """Advice on a record: too short, too noisy, not persistently exciting, drifting (empty for a good record).

    Parameters
    ----------
    w, v : array_like or list of array_like
        The record(s), as for :func:`~.data.as_experiments`.
    dt : float
        Sample time in seconds.
    ident : IdentifiedModel, optional
        The model identified from the record: its slowest time constant (or a kernel method's
        impulse-response decay) sets the length needed, its residual gives a second SNR bound for v, its order
        the excitation needed, its fit whether a drift matters.
    order : int, optional
        The model order the excitation must support (default ``ident.order``, else 12, the default
        ``max_order``).
    min_snr_db : float
        Advice below this SNR (dB).
    time_constants : float
        Record length needed, in slowest time constants.

    Returns
    -------
    list of Advice
    """
    exps, dt = as_experiments(w, v, dt)
    out: list[Advice] = []
    T = max(a.shape[0] for a, _ in exps) * dt
    # --- length
    if ident is not None:
        tau, _, lam = _modes(ident.model.A)
        what = f"the slowest identified mode (λ = {lam.real:.3g}{lam.imag:+.3g}j)" if lam is not None else ""
        k_tau = _kernel_time_constant(ident, dt)
        if k_tau is not None and (tau is None or k_tau > tau):
            tau, what = k_tau, "the kernel's impulse-response decay (hyperparameter λ)"
        if tau is not None and T < time_constants * tau:
            out.append(Advice("too_short", (
                f"the record is {T:.3g} s, only {T / tau:.3g} time constants of {what}, τ = {tau:.3g} s; record at "
                f"least {time_constants:g}·τ = {time_constants * tau:.3g} s (design_experiment gives the settings)"),
                T / tau))  # fmt: skip
    # --- noise
    w_all = np.vstack([a for a, _ in exps])
    v_all = np.vstack([b for _, b in exps])
    snr_w, rel_w = _noise_floor(w_all, dt)
    snr_v, _ = _noise_floor(v_all, dt)
    if np.any(np.isnan(snr_w)):  # a broadband w: v's response to it has no floor to tell noise by
        snr_v[:] = np.nan
    how_v = ["spectral floor"] * snr_v.size
    if ident is not None:
        from retrofit_control.envmodels.identification.validation import simulate_environment

        res = []
        for a, b in exps:
            vh = simulate_environment(ident.model, a, dt, hold=ident.hold, v=b)
            res.append(b - vh)
        r = np.vstack(res)
        with np.errstate(divide="ignore", invalid="ignore"):
            snr_r = 10 * np.log10(np.var(v_all, axis=0) / np.var(r, axis=0))
        for j in range(snr_v.size):
            if np.isfinite(snr_r[j]) and not (snr_v[j] >= snr_r[j]):
                snr_v[j], how_v[j] = snr_r[j], "residual of the model"
    worst = None
    for name, snr, how in (("w", snr_w, ["spectral floor"] * snr_w.size), ("v", snr_v, how_v)):
        for j, s in enumerate(snr):
            if np.isfinite(s) and s < min_snr_db and (worst is None or s < worst[0]):
                worst = (float(s), f"{name} channel {j}", how[j])
    if worst is not None:
        s, ch, how = worst
        factor = 10 ** ((min_snr_db - s) / 10)
        out.append(Advice("too_noisy", (
            f"{ch} has an estimated SNR of {s:.1f} dB ({how}), below {min_snr_db:g} dB: the model fits noise; "
            f"filter or average the sensor, raise the excitation (within the actuator limit), or record about "
            f"{factor:.2g}× longer (the estimate's variance falls as 1/N)"), s))  # fmt: skip
    # --- persistent excitation
    n = int(order if order is not None else (ident.order if ident is not None else 12))
    if n >= 1:
        k, cols = _excited_directions(w_all, 2 * n, rel_w)
        need = min(2 * n, cols)
        if k < need:
            out.append(Advice("not_persistently_exciting", (
                f"w excites {k} of the {cols} directions of its lagged covariance above the noise floor, fewer than "
                f"the 2n = {2 * n} an order-{n} model needs (persistent excitation of order 2n); excite every w "
                f"channel with a broadband signal (white noise or a multisine through u and d) or lower the order "
                f"to {max(k // 2, 1)}"), k))  # fmt: skip
    # --- drift
    fit_mean = float(np.mean(ident.fit)) if ident is not None and np.size(ident.fit) else None
    if fit_mean is None or fit_mean < DRIFT_FIT:
        from scipy.signal import detrend

        best = None
        for name, x in (("w", w_all), ("v", v_all)):
            rest = detrend(x, axis=0)
            trend = x - rest
            span = np.ptp(trend, axis=0)
            sd = rest.std(axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(sd > 0, span / sd, 0.0)
            j = int(np.argmax(ratio))
            if ratio[j] > DRIFT_RATIO and (best is None or ratio[j] > best[0]):
                best = (float(ratio[j]), f"{name} channel {j}")
        if best is not None:
            ratio, ch = best
            fit_txt = f", and the model's mean fit is {fit_mean:.2f}" if fit_mean is not None else ""
            out.append(Advice("drift", (
                f"{ch} drifts: its linear trend spans {ratio:.3g} times its detrended rms{fit_txt}; a drift of w "
                "makes the fit measure the model's DC gain along it: remove the drift at the source, identify with "
                "preprocess='detrend' or 'difference', or impose dc_constraint='momentum' (--dc-constraint) if the "
                "environment conserves momentum"), ratio))  # fmt: skip
    return out


__all__ = [
    "CREST_FACTOR",
    "DRIFT_RATIO",
    "MIN_SNR_DB",
    "NYQUIST_FACTOR",
    "PE_NOISE_FACTOR",
    "TIME_CONSTANTS",
    "Advice",
    "ExperimentDesign",
    "advise",
    "design_experiment",
    "spectral_snr_db",
]
