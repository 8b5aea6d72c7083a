"""Identification data: checks, preprocessing, and simulated experiments on the pre-existing network.

* :func:`as_experiments` validates measured records of w and v (Assumption 2.2) and returns them as a
  list of experiments ``[(w, v), …]`` with the sample time;
* :func:`preprocess_experiments` applies the ``preprocess`` option of
  :func:`~retrofit_control.envmodels.identification.identify_environment` to every experiment;
* :func:`generate_data` (alias :data:`simulate_experiment`) simulates an identification experiment and
  returns an :class:`ExperimentData`.

Drift
-----
The pre-existing network has a marginal mode, the common angle: under force noise w = θ drifts like a
random walk while v (forces, which depend on angle differences) does not.  The identification is linear
and uses the data as they are (``preprocess="none"``, default): the drift is common-mode excitation at
low frequency and pins down Ḡ(0)·1 ≈ 0.  ``preprocess="difference"`` identifies from increments
(Δw, Δv), which removes the drift exactly (differencing commutes with the LTI map) at the price of
amplifying high-frequency noise; ``"detrend"`` removes a linear trend from each channel.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.defaults import RANGES
from retrofit_control.errors import DataError, ParameterError, RetrofitError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.interconnect import loop_matrices

#: Fewest samples per experiment accepted by :func:`~retrofit_control.envmodels.identification.identify_environment`.
MIN_SAMPLES = 20

#: Experiments as returned by :func:`as_experiments`: ``[(w, v), …]`` with w (N, dim w) and v (N, dim v).
Experiments = list[tuple[np.ndarray, np.ndarray]]


# ----------------------------------------------------------------------------------- data checks
def _one_array(x, name: str, index: int | None) -> np.ndarray:
    where = name if index is None else f"{name}[{index}]"
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError) as exc:  # ragged lists
        raise DataError(f"{where} is not a numeric array ({str(exc).split(' after ')[0]})") from exc
    if raw.dtype.kind not in "iuf":  # the rule of linalg.checks.real_array: no bool, complex, text, objects
        raise DataError(f"{where} is not a numeric array of real numbers (dtype {raw.dtype}); record real numbers")
    with np.errstate(over="ignore"):
        a = raw.astype(float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise DataError(f"{where} has {a.ndim} dimensions; give an array of shape (samples, channels)")
    if a.shape[1] == 0:
        raise DataError(f"{where} has no channels (shape {a.shape})")
    if not np.all(np.isfinite(a)):
        k = int(np.argwhere(~np.isfinite(a))[0][0])
        raise DataError(f"{where} contains NaN or inf (first at sample {k}); remove or interpolate those samples")
    return a


def as_experiments(w, v, dt, *, min_samples: int = MIN_SAMPLES) -> tuple[Experiments, float]:
    """Validate records and return them as a list of experiments ``[(w, v), …]`` and the sample time.

    Parameters
    ----------
    w, v : array_like or sequence of array_like
        One experiment as arrays of shape (N, dim w) and (N, dim v) (1-D arrays are one channel), or
        several experiments as lists of such arrays (lengths may differ between experiments).
    dt : float
        Sample time, > 0.
    min_samples : int
        Fewest samples per experiment.

    Returns
    -------
    (experiments, dt) : list of (w, v) float arrays of shape (N, channels), and the sample time as a float.

    Raises
    ------
    ParameterError
        ``dt`` is not a number (a string, a list, a boolean).
    DataError
        NaN or inf, too few samples, mismatched lengths or channel counts, dt ≤ 0.
    """
    numeric = isinstance(dt, numbers.Real) or (isinstance(dt, np.ndarray) and dt.size == 1 and dt.dtype.kind in "iuf")
    if not numeric or isinstance(dt, bool | np.bool_):
        raise ParameterError(
            f"dt must be a number, the sample time in seconds (e.g. dt=0.1), got {type(dt).__name__} {dt!r:.60}"
        )
    try:
        dt = float(np.asarray(dt, dtype=float).reshape(-1)[0])
    except (TypeError, ValueError):
        dt = None
    lo, hi = RANGES["dt"]
    if dt is None or not np.isfinite(dt) or dt <= 0:
        raise DataError("the sample time dt must be one positive finite number")
    if not lo <= dt <= hi:
        raise DataError(f"the sample time dt must be a positive finite number from {lo:g} to {hi:g} (seconds), got {dt!r}")
    # several experiments: a list or tuple of NumPy arrays (a list of plain numbers/lists is one record)
    multi = isinstance(w, list | tuple) and len(w) > 0 and all(isinstance(x, np.ndarray) for x in w)
    ws = list(w) if multi else [w]
    vs = list(v) if multi else [v]
    if len(ws) != len(vs):
        raise DataError(f"{len(ws)} w records but {len(vs)} v records; give one v record per w record")
    if not ws:
        raise DataError("no experiments given")
    exps = []
    for i, (wi, vi) in enumerate(zip(ws, vs)):
        idx = i if multi else None
        a, b = _one_array(wi, "w", idx), _one_array(vi, "v", idx)
        if a.shape[0] != b.shape[0]:
            raise DataError(
                f"w{'' if idx is None else f'[{i}]'} has {a.shape[0]} samples but v has {b.shape[0]}; "
                "both records need one row per sample time"
            )
        if a.shape[0] < min_samples:
            raise DataError(f"record too short: {a.shape[0]} samples, at least {min_samples} are needed")
        if exps and (a.shape[1] != exps[0][0].shape[1] or b.shape[1] != exps[0][1].shape[1]):
            raise DataError("all experiments must have the same numbers of w and v channels")
        exps.append((a, b))
    _check_excitation(exps)
    return exps, dt


def without_feedthrough(exps: Experiments, feedthrough) -> tuple[Experiments, np.ndarray | None]:
    """``(exps with v − D₀w, D₀)`` for a known feedthrough D₀ (checked: finite, dim v × dim w), ``(exps, None)``
    without one.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments.
    feedthrough : array_like or None
        D₀.

    Raises
    ------
    DataError
        D₀ not finite or not of shape (dim v, dim w).
    """
    if feedthrough is None:
        return exps, None
    D0 = known_feedthrough(exps, feedthrough)
    return [(a, b - a @ D0.T) for a, b in exps], D0


def known_feedthrough(exps: Experiments, feedthrough) -> np.ndarray:
    """The known feedthrough D₀ of the environment, checked against the records: zero when not given.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments (:func:`as_experiments`), which fix dim w and dim v.
    feedthrough : array_like or None
        D₀ (any shape with dim v · dim w entries, read row by row), or None for D₀ = 0.

    Returns
    -------
    numpy.ndarray
        D₀, shape (dim v, dim w), a new array.

    Raises
    ------
    DataError
        D₀ not finite or without dim v · dim w entries.
    """
    q, m = exps[0][1].shape[1], exps[0][0].shape[1]
    if feedthrough is None:
        return np.zeros((q, m))
    try:
        D0 = np.array(feedthrough, dtype=float)
    except (TypeError, ValueError) as exc:
        raise DataError(f"feedthrough must be a finite array of shape ({q}, {m}) (dim v × dim w): {exc}") from exc
    if D0.size != q * m or not np.all(np.isfinite(D0)):
        raise DataError(f"feedthrough must be a finite array of shape ({q}, {m}) (dim v × dim w), got {D0.shape}"
                        + ("" if D0.size == q * m else "; give the environment's D₀ from v to w of these records"))
    return D0.reshape(q, m)


#: A channel whose peak-to-peak range is at most this fraction of its largest magnitude is constant.
CONSTANT_RTOL = 1e-12


def _constant_channels(arrays: list[np.ndarray]) -> np.ndarray:
    """Channels (columns) that are constant in every record (up to :data:`CONSTANT_RTOL`)."""
    flags = None
    for a in arrays:
        ptp = np.max(a, axis=0) - np.min(a, axis=0)
        const = ptp <= CONSTANT_RTOL * np.max(np.abs(a), axis=0)
        flags = const if flags is None else flags & const
    return np.flatnonzero(flags)


def _check_excitation(exps: Experiments) -> None:
    """Refuse data that cannot identify anything: a constant w channel, or v constant in every channel."""
    cw = _constant_channels([a for a, _ in exps])
    if cw.size:
        raise DataError(
            f"the data do not excite the environment: w channel(s) {cw.tolist()} are constant over every record, "
            "so the response to them cannot be identified; excite every w channel (e.g. drive u or d with noise) "
            "and record again"
        )
    cv = _constant_channels([b for _, b in exps])
    if cv.size == exps[0][1].shape[1]:
        raise DataError(
            "the data show no response of the environment: every v channel is constant over every record; "
            "check the recording of v (sign, units, the channel's sensor)"
        )


def preprocess_experiments(exps: Experiments, how: str) -> Experiments:
    """Apply the same preprocessing to w and v of every experiment (see "Drift" above).

    Parameters
    ----------
    exps : list of (w, v)
        Experiments as returned by :func:`as_experiments`.
    how : {"none", "difference", "detrend"}
        ``"none"``: the data as they are (the same list is returned); ``"difference"``: increments
        (Δw, Δv), one sample fewer; ``"detrend"``: a linear trend removed from each channel.

    Returns
    -------
    list of (w, v)
    """
    if how == "none":
        return exps
    if how == "difference":
        return [(np.diff(a, axis=0), np.diff(b, axis=0)) for a, b in exps]
    if how == "detrend":
        from scipy.signal import detrend

        return [(detrend(a, axis=0), detrend(b, axis=0)) for a, b in exps]
    raise RetrofitError(f"unknown preprocess {how!r}; use 'none', 'difference' or 'detrend'")


#: The signals :func:`generate_data`'s SNR can refer to (:func:`noise_scale`).
SNR_REFERENCES = ("detrended", "windowed")

#: Seconds of the windows of ``snr_reference="windowed"``.
SNR_WINDOW = 200.0


def check_snr_reference(snr_reference) -> None:
    """Raise :class:`~retrofit_control.errors.ParameterError` unless ``snr_reference`` is one of :data:`SNR_REFERENCES`.

    Parameters
    ----------
    snr_reference : object
        The value given (``generate_data``'s, ``operator_experiment``'s or the identification table's option).
    """
    if snr_reference not in SNR_REFERENCES:
        raise ParameterError(f"snr_reference {snr_reference!r}: use one of {', '.join(map(repr, SNR_REFERENCES))}")


def noise_scale(y: np.ndarray, dt: float, snr_reference: str = "detrended") -> np.ndarray:
    """The rms of every recorded channel that the measurement noise of :func:`generate_data` is scaled by.

    ``"detrended"``: the rms of each channel after removing its linear trend over the whole record.
    ``"windowed"``: the same over consecutive windows of :data:`SNR_WINDOW` seconds, each detrended on its
    own (a shorter remainder joins the last window), the root of the mean square over all of them: a record
    no longer than one window gets the same noise as ``"detrended"``, and a longer one a noise that does not
    grow with the record.  With a null mode (a grid's common angle, a network's momentum) an angle is a random
    walk, whose detrended rms over the whole record grows like its square root: a fixed SNR would then
    mean a sensor noise that grows with the record.

    Parameters
    ----------
    y : numpy.ndarray
        The clean records (N, channels).
    dt : float
        Sample time (s).
    snr_reference : {"detrended", "windowed"}

    Returns
    -------
    numpy.ndarray
        The rms per channel.
    """
    check_snr_reference(snr_reference)
    from scipy.signal import detrend

    n = y.shape[0]
    k = max(1, int(round(SNR_WINDOW / dt))) if snr_reference == "windowed" else n
    edges = list(range(0, n, k))[: max(1, n // k)] + [n]
    ss = sum(np.sum(detrend(y[a:b], axis=0) ** 2, axis=0) for a, b in zip(edges, edges[1:]))
    return np.sqrt(ss / n)


def add_measurement_noise(records, rng: np.random.Generator, dt: float, snr_db: float | None,
                          snr_reference: str = "detrended") -> None:
    """Add white Gaussian noise to each clean record in place, in the order given, with standard deviation
    :func:`noise_scale` · 10^(−snr_db/20) per channel (``snr_db=None``: none); the measurement noise of
    :func:`generate_data` and :func:`~retrofit_control.analysis.multi.operator_experiment`.

    Parameters
    ----------
    records : sequence of numpy.ndarray
        Clean records (N, channels), changed in place.
    rng : numpy.random.Generator
        The source of the noise (drawn record after record).
    dt : float
        Sample time (s).
    snr_db : float or None
        The SNR.
    snr_reference : {"detrended", "windowed"}
        What the SNR refers to (:func:`noise_scale`).
    """
    if snr_db is None:
        return
    for arr in records:
        arr += rng.standard_normal(arr.shape) * noise_scale(arr, dt, snr_reference) * 10 ** (-snr_db / 20)


# ------------------------------------------------------------------------- experiments
@dataclass(frozen=True, eq=False)
class ExperimentData:
    """A simulated identification experiment on the pre-existing network.

    Attributes
    ----------
    w, v : numpy.ndarray
        Measured records (N, dim w), (N, dim v), with measurement noise.
    dt : float
    t : numpy.ndarray
        Sample times.
    excitation : numpy.ndarray
        The applied input (N, dim u + dim d), held constant between samples (u's columns first);
        :attr:`u` and :attr:`d` split it.
    w_clean, v_clean : numpy.ndarray
        Noise-free records.
    info : dict
        Settings (seed, SNR, signal, excited ports).
    z, z_clean : numpy.ndarray or None
        The subsystem's performance output z = S x (N, dim z) as measured (with the same measurement noise
        model as w and v) and noise-free; None where the experiment did not record it.  With the known
        excitation it is a record of the no-control response d → z itself (without control, the loop whose
        ‖T_zd‖∞ a model choice compares against).
    """

    w: np.ndarray
    v: np.ndarray
    dt: float
    t: np.ndarray
    excitation: np.ndarray
    w_clean: np.ndarray
    v_clean: np.ndarray
    info: dict
    z: np.ndarray | None = None
    z_clean: np.ndarray | None = None

    def _port(self, port: str) -> np.ndarray | None:
        if port not in self.info.get("excite", ()) or "n_u" not in self.info:
            return None
        n_u = int(self.info["n_u"]) if "u" in self.info["excite"] else 0
        return self.excitation[:, :n_u] if port == "u" else self.excitation[:, n_u:]

    @property
    def u(self) -> np.ndarray | None:
        """The excitation applied to u, (N, dim u), or None if u was not excited (instruments of ``method="iv"``)."""
        return self._port("u")

    @property
    def d(self) -> np.ndarray | None:
        """The excitation applied to d, (N, dim d), or None if d was not excited (instruments of ``method="iv"``)."""
        return self._port("d")


def _excitation(kind: str, N: int, k: int, dt: float, rng: np.random.Generator, amplitude: float) -> np.ndarray:
    if kind == "white":
        return amplitude * rng.standard_normal((N, k))
    if kind == "multisine":
        t = np.arange(N) * dt
        f_nyq = 0.5 / dt
        freqs = np.linspace(0.005, 0.5 * f_nyq, 60)
        out = np.zeros((N, k))
        for j in range(k):
            ph = rng.uniform(0, 2 * np.pi, freqs.size)
            out[:, j] = np.sin(2 * np.pi * np.outer(t, freqs) + ph).sum(axis=1)
        return amplitude * out / np.sqrt(freqs.size / 2)
    raise RetrofitError(f"unknown excitation signal {kind!r}; use 'white' or 'multisine'")


@blas_pinned
def generate_data(
    network,
    duration: float,
    dt: float = 0.1,
    *,
    excite: Sequence[str] = ("u", "d"),
    signal: str = "white",
    amplitude: float = 1.0,
    snr_db: float | None = None,
    seed: int = 0,
    warmup: float = 20.0,
    snr_reference: str = "detrended",
) -> ExperimentData:
    """Simulate an identification experiment on the pre-existing network (no controller).

    The network (``network.subsystem`` closed with ``network.environment``) is driven through the
    operator's own inputs ``excite`` (u and/or d) by a white-noise or multisine signal held constant
    over each sample interval (exact ZOH discretization), after ``warmup`` seconds of the same
    excitation, so the record starts from a running network.  w, v and the subsystem's performance output
    z = S x are recorded every ``dt`` and independent Gaussian measurement noise is added to every channel,
    with standard deviation rms(channel)·10^(−snr_db/20) (``snr_db=None``: no noise); what the rms is of
    is ``snr_reference`` (:func:`noise_scale`).  z's noise is drawn after w's and v's, so w and v are those
    of a record without z.

    Parameters
    ----------
    network : OscillatorNetwork or object with ``subsystem`` and ``environment``
    duration : float
        Record length in seconds.
    dt : float
        Sample time.
    excite : sequence of {"u", "d"}
    signal : {"white", "multisine"}
    amplitude : float
        Standard deviation of the white noise (or rms of each multisine).
    snr_db : float, optional
    seed : int
        Seed of ``numpy.random.default_rng``; the same seed gives the same data.
    warmup : float
        Seconds simulated before recording starts.
    snr_reference : {"detrended", "windowed"}
        The signal the SNR refers to (:func:`noise_scale`): each channel after removing a linear trend over
        the whole record (default, as before), or over windows of :data:`SNR_WINDOW` s.  With a null mode (a
        grid's common angle, a network's momentum) the detrended rms of an angle grows with the record (a
        random walk), and with it the noise; the windowed one does not, as a sensor's noise does not.

    Returns
    -------
    ExperimentData
    """
    G, E = network.subsystem, network.environment
    check_snr_reference(snr_reference)
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and dt > 0):
        raise DataError("duration and dt must be positive finite numbers")
    excite = tuple(excite)
    if not excite or set(excite) - {"u", "d"}:
        raise RetrofitError(f"excite must name 'u' and/or 'd', got {excite!r}")
    A = loop_matrices(G, E)
    ne = E.n_states
    Bu = np.vstack([G.B, np.zeros((ne, G.B.shape[1]))])
    Bd_ = np.vstack([G.W, np.zeros((ne, G.W.shape[1]))])
    B = np.hstack([Bu if "u" in excite else Bu[:, :0], Bd_ if "d" in excite else Bd_[:, :0]])
    n, k = A.shape[0], B.shape[1]
    Mx = sla.expm(np.block([[A, B], [np.zeros((k, n + k))]]) * dt)
    Ad, Bdk = Mx[:n, :n], Mx[:n, n:]
    N = int(round(duration / dt))
    Nw = int(round(warmup / dt))
    rng = np.random.default_rng(seed)
    exc = _excitation(signal, N + Nw, k, dt, rng, amplitude)
    X = np.empty((N + Nw, n))
    x = np.zeros(n)
    for i in range(N + Nw):
        X[i] = x
        x = Ad @ x + Bdk @ exc[i]
    X = X[Nw:]
    Cw = np.hstack([G.Gamma, np.zeros((G.Gamma.shape[0], ne))])
    Cv = np.hstack([E.D @ G.Gamma, E.C])
    Cz = np.hstack([G.S, np.zeros((G.S.shape[0], ne))])
    w0, v0, z0 = X @ Cw.T, X @ Cv.T, X @ Cz.T
    w, v, z = w0.copy(), v0.copy(), z0.copy()
    add_measurement_noise((w, v, z), rng, dt, snr_db, snr_reference)
    info = {"seed": seed, "snr_db": snr_db, "signal": signal, "excite": list(excite), "duration": duration,
            "warmup": warmup, "amplitude": amplitude, "n_u": G.B.shape[1], "snr_reference": snr_reference}
    return ExperimentData(w=w, v=v, dt=float(dt), t=np.arange(N) * dt, excitation=exc[Nw:], w_clean=w0,
                          v_clean=v0, info=info, z=z, z_clean=z0)


#: Another name of :func:`generate_data`.
simulate_experiment = generate_data
