"""The ``"iv"`` path: instrumental-variable ARX Markov parameters, with the operator's excitation as instruments.

Why
---
The direct estimates (:mod:`.era`'s least-squares ARX, :mod:`.moesp`) regress the measured v on the
measured w.  When w is measured with noise (errors in variables) the regressors are correlated with the
equation error and every direct estimate is biased, by an amount that does not shrink with the record
length (Söderström 2007, "Errors-in-variables methods in system identification", Automatica 43).  The
same holds for data recorded with controllers running, or with disturbances of the environment: the
network itself is a feedback loop G–Ḡ, so w is correlated with whatever drives v besides w (Forssell &
Ljung 1999, "Closed-loop identification revisited", Automatica 35; Van den Hof 1998, "Closed-loop issues
in system identification", Annual Reviews in Control 22).  The operator knows its own excitation
r = (u, d) exactly: it is uncorrelated with the measurement noise and with the environment's own
disturbances, and it drives w.  It is therefore an instrument (Söderström & Stoica 1983, "Instrumental
variable methods for system identification", Springer LNCIS 57; Ljung 1999, "System Identification", §7.6).

Formulation (chosen by measurement, see below)
----------------------------------------------
The model is the ARX structure of the ERA path, v_k = Σ_{i=1..p} α_i v_{k−i} + Σ_{i=0..p} β_i w_{k−i} + ε_k,
with regressor row φ_k = [w_k, w_{k−1}, v_{k−1}, …, w_{k−p}, v_{k−p}].  The instruments are the lagged
excitation ζ_k = [r_k, r_{k−1}, …, r_{k−L+1}] (L lags, L·dim r ≥ 2·dim φ: an over-determined, "extended"
IV).  The estimate is the two-stage least-squares (projection) solution

    θ̂ = argmin ‖P_Z (Y − Φ θ)‖,   P_Z = Z (ZᵀZ)⁻¹ Zᵀ,

i.e. the extended IV estimate with weighting (ZᵀZ)⁻¹ (Söderström & Stoica 1983, ch. 3: the weighting
that is optimal for white equation errors; it is also the "project w on the instrument space, then
regress" method, so candidates (a) and (c) of the design are one estimator).  The noise terms of ε_k (the
measurement noise of v and w at lags 0…p, the environment's disturbances) are uncorrelated with r, so
E ζ_k ε_kᵀ = 0 and θ̂ is consistent whatever the noise colour, open or closed loop, provided the rank
condition below holds.  It is computed without forming P_Z: a QR factorization of [Z, Φ, Y] (accumulated
over row blocks, as :func:`~.era.arx_markov` does: the memory does not grow with the record) gives
P_Z Φ = Q₁R₁₂ and P_Z Y = Q₁R₁₃, and θ̂ = R₁₂⁺R₁₃ with the same truncated SVD (``rcond``) as the ERA path,
on column-scaled regressors.  The Markov parameters are the ARX model's impulse response
(:func:`~.era.arx_impulse_response`) and the realization is the ERA step of the ERA path
(:func:`~.era.markov_realization`); the known feedthrough D₀ and the continuous-time conversion are
those of :func:`~.identify.identify_environment`.

Not chosen: the two-stage indirect estimate (r → w and r → v separately, then Ḡ = T_vr T_wr⁺ per
frequency) needs long FIR models of the lightly damped closed network and an inversion per frequency; the
projected ARX keeps the ERA path's short ARX structure and its regularization.  The instruments' count
(:data:`INSTRUMENT_RATIO` = 2 times the regressors) was chosen on the 68-bus case at 1800 s: ratios 1, 2, 3
gave ‖Ḡ − Ḡ_apx‖∞ 0.43, 0.38, 0.38 at 20 dB and 0.28, 0.42, 0.44 at 40 dB (1 is unstable from 200 s at
20 dB).  Accuracy against ``"era"``: ``python benchmarks/bench_instrumental.py`` and the user guide.

Identifiability
---------------
Ḡ(e^{jω}) is determined only along the directions in which the instruments move w: T_wr(e^{jω}) (dim w ×
dim r) must have rank dim w.  With dim r < dim w that is impossible at every frequency, and the model is
refused (:class:`~retrofit_control.errors.DataError`, naming dim r and dim w: excite more of u and d, or
record more experiments with different excitation directions and join them).  Instruments that do not
move w at all (the wrong array, an unused input) are refused by a first-stage test: every canonical
direction of the increments Δw_k must have a first-stage F statistic (its explained over its unexplained
variance, per instrument and per residual degree of freedom) of at least :data:`MIN_FIRST_STAGE_F`; F ≈ 1
means no information at all.  Between 2 and 10 the instruments are weak (Staiger & Stock 1997,
Econometrica 65: F ≥ 10 for a small bias) and the estimate leans toward least squares; record longer.
On the package's networks dim r ≥ dim w: the paper network has dim u = dim d = 3 = dim w (dim r = 6),
the IEEE 68-bus split at a generator has dim u = dim d = 1 and dim w = 2 (dim r = 2), an operator of a
several-operator network has the dims of its own subsystem.
"""

from __future__ import annotations

import numpy as np

from retrofit_control.envmodels.identification.data import ExperimentData, Experiments, preprocess_experiments
from retrofit_control.envmodels.identification.era import (
    CHUNK_ENTRIES,
    DEFAULT_ARX_ORDER,
    DEFAULT_ERA_HORIZON,
    Realization,
    arx_impulse_response,
    markov_realization,
)
from retrofit_control.errors import DataError

#: The instruments ζ_k span at least this many times the number of ARX regressors (an extended IV).
INSTRUMENT_RATIO = 2
#: Smallest first-stage F statistic accepted for a canonical direction of Δw: about 1 means the instruments
#: carry no information on that direction (the F ≥ 10 rule of thumb marks instruments strong enough for a
#: small bias, see the module docstring).
MIN_FIRST_STAGE_F = 2.0


# ----------------------------------------------------------------------------------- instruments
def instrument_records(exps: Experiments, instruments) -> list[np.ndarray]:
    """Check the instruments against the experiments and return one (N, dim r) float array per experiment.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments as returned by :func:`~retrofit_control.envmodels.identification.as_experiments`.
    instruments : array_like or list of array_like
        The recorded excitation r = (u, d), shape (N, dim r) with the rows of w and v; a list with one such
        array per experiment when there are several.

    Returns
    -------
    list of numpy.ndarray

    Raises
    ------
    DataError
        Missing, non-numeric, NaN/inf, constant or of the wrong length; fewer instrument channels than
        w channels (the model cannot be determined).
    """
    if instruments is None:
        raise DataError(
            "method 'iv' needs instruments: the recorded excitation r = (u, d) of the experiment, an array "
            "(samples × channels) with the rows of w (instruments=np.hstack([u, d]); in a data file arrays u and d)"
        )
    multi = isinstance(instruments, list | tuple) and len(instruments) > 0 and all(
        isinstance(x, np.ndarray) for x in instruments)
    recs = list(instruments) if multi else [instruments]
    if len(recs) != len(exps):
        raise DataError(f"{len(recs)} instrument record(s) for {len(exps)} experiment(s); give one per experiment")
    out = []
    for i, (r, (a, _)) in enumerate(zip(recs, exps)):
        where = "instruments" if len(exps) == 1 else f"instruments[{i}]"
        raw = np.asarray(r)
        if raw.dtype.kind not in "iuf":
            raise DataError(f"{where} is not an array of real numbers (dtype {raw.dtype}); give the recorded u and d")
        z = raw.astype(float)
        if z.ndim == 1:
            z = z[:, None]
        if z.ndim != 2 or z.shape[1] == 0:
            raise DataError(f"{where} must have shape (samples, channels), got {raw.shape}")
        if z.shape[0] != a.shape[0]:
            raise DataError(f"{where} has {z.shape[0]} samples but w has {a.shape[0]}; record r = (u, d) at the "
                            "sample times of w and v")
        if not np.all(np.isfinite(z)):
            raise DataError(f"{where} contains NaN or inf; remove or interpolate those samples")
        if out and z.shape[1] != out[0].shape[1]:
            raise DataError("all instrument records must have the same number of channels")
        out.append(z)
    ptp = np.max([np.ptp(z, axis=0) for z in out], axis=0)
    const = np.flatnonzero(ptp <= 1e-12 * np.max([np.max(np.abs(z), axis=0) for z in out], axis=0))
    if const.size:
        raise DataError(f"instrument channel(s) {const.tolist()} are constant over every record; an input that was "
                        "not excited is no instrument: leave it out")
    k, m = out[0].shape[1], exps[0][0].shape[1]
    if k < m:
        raise DataError(
            f"the instruments cannot determine the model: dim r = {k} instrument channel(s) for dim w = {m} "
            f"w channels, so Ḡ(jω) is seen along at most {k} direction(s) of w at each frequency; excite at least "
            f"{m} independent channels of u and d (or join experiments excited in different directions)"
        )
    return out


def preprocess_instruments(records: list[np.ndarray], how: str) -> list[np.ndarray]:
    """Apply the ``preprocess`` option of the data to the instruments too (differencing, detrending commute with LTI maps).

    Parameters
    ----------
    records : list of numpy.ndarray
        From :func:`instrument_records`.
    how : {"none", "difference", "detrend"}
        As for :func:`~retrofit_control.envmodels.identification.preprocess_experiments`.

    Returns
    -------
    list of numpy.ndarray
    """
    return [a for a, _ in preprocess_experiments([(z, z) for z in records], how)]


def default_instrument_lags(m: int, q: int, k: int, p: int) -> int:
    """Lags L of the instruments: L·dim r ≥ :data:`INSTRUMENT_RATIO` × the ARX regressors, and L > p.

    Parameters
    ----------
    m, q, k : int
        dim w, dim v and dim r.
    p : int
        ARX order.

    Returns
    -------
    int
    """
    n_cols = m + p * (m + q)
    return max(p + 1, -(-INSTRUMENT_RATIO * n_cols // k))


def _iv_blocks(exps: Experiments, recs: list[np.ndarray], p: int, lags: int, rows_per_block: int | None):
    """(Z, Φ, Y) row blocks: ζ_k = [r_k, …, r_{k−L+1}], φ_k = [w_k, w_{k−1}, v_{k−1}, …], y_k = v_k."""
    s0 = max(p, lags - 1)
    for (a, b), z in zip(exps, recs):
        N = a.shape[0]
        if N <= s0 + 1:
            continue
        step = N - s0 if rows_per_block is None else rows_per_block
        for start in range(s0, N, step):
            stop = min(N, start + step)
            Z = np.hstack([z[start - j : stop - j] for j in range(lags)])
            cols = [a[start:stop]]
            for i in range(1, p + 1):
                cols.append(a[start - i : stop - i])
                cols.append(b[start - i : stop - i])
            yield Z, np.hstack(cols), b[start:stop]


def iv_regression(exps: Experiments, recs: list[np.ndarray], arx_order: int, instrument_lags: int):
    """The whole IV regression (Z, Φ, Y) of :func:`iv_arx_coefficients`, for small problems and checks.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments.
    recs : list of numpy.ndarray
        Instruments per experiment (:func:`instrument_records`).
    arx_order : int
        The ARX order p.
    instrument_lags : int
        The lags L of the instruments.

    Returns
    -------
    (Z, Phi, Y) : numpy.ndarray
        Rows k ≥ max(p, L − 1) of every experiment.
    """
    blocks = list(_iv_blocks(exps, recs, int(arx_order), int(instrument_lags), None))
    if not blocks:
        raise DataError(f"every record is shorter than max(arx_order, instrument lags) + 2 = "
                        f"{max(arx_order, instrument_lags - 1) + 2} samples; record longer or lower arx_order")
    return tuple(np.vstack([blk[i] for blk in blocks]) for i in range(3))


def iv_arx_coefficients(
    exps: Experiments,
    recs: list[np.ndarray],
    arx_order: int,
    instrument_lags: int | None = None,
    rcond: float = 1e-3,
) -> tuple[np.ndarray, np.ndarray]:
    """ARX coefficients θ̂ = (P_Z Φ)⁺ P_Z Y by two-stage least squares, and the first-stage F statistics.

    θ̂ has the layout of the ERA path (rows β_0, then (β_i, α_i) for i = 1 … p; columns the v channels)
    and solves the IV normal equations Φᵀ Z (ZᵀZ)⁻¹ Zᵀ Φ θ = Φᵀ Z (ZᵀZ)⁻¹ Zᵀ Y (Söderström & Stoica 1983)
    in the directions kept by the truncated SVD (singular values of the column-scaled P_Z Φ above
    ``rcond``·σ₁).  The QR factor of [Z, Φ, Y] is accumulated over row blocks of about
    :data:`~.era.CHUNK_ENTRIES` entries.

    Parameters
    ----------
    exps : list of (w, v)
        Experiments (preprocessed, feedthrough removed).
    recs : list of numpy.ndarray
        Instruments per experiment (:func:`instrument_records`).
    arx_order : int
        The ARX order p.
    instrument_lags : int, optional
        Lags L of the instruments; default :func:`default_instrument_lags`.
    rcond : float
        Relative truncation of the projected regressors' singular values.

    Returns
    -------
    (theta, first_stage_f) : numpy.ndarray
        θ̂ of shape (dim w + p·(dim w + dim v), dim v) and the first-stage F statistic of each canonical
        direction of Δw_k = w_k − w_{k−1} on the instruments, increasing.

    Raises
    ------
    DataError
        Too few samples for the regression and its instruments.
    """
    p = int(arx_order)
    m, q, k = exps[0][0].shape[1], exps[0][1].shape[1], recs[0].shape[1]
    lags = int(instrument_lags) if instrument_lags is not None else default_instrument_lags(m, q, k, p)
    n_phi, n_z = m + p * (m + q), lags * k
    s0 = max(p, lags - 1)
    n_rows = sum(max(a.shape[0] - s0, 0) for a, _ in exps if a.shape[0] > s0 + 1)
    if n_rows < 2 * (n_z + n_phi):
        raise DataError(
            f"too few samples ({n_rows}) for {n_phi} ARX parameters and {n_z} instruments ({lags} lags of {k} "
            "channels); record longer or lower arx_order ([model] arx_order, --arx-order)"
        )
    n_all = n_z + n_phi + q
    block = max(n_all, CHUNK_ENTRIES // n_all)
    sz, sp = np.zeros(n_z), np.zeros(n_phi)
    for Z, F, _ in _iv_blocks(exps, recs, p, lags, block):
        sz += np.sum(Z**2, axis=0)
        sp += np.sum(F**2, axis=0)
    sz, sp = np.sqrt(sz / n_rows) + 1e-300, np.sqrt(sp / n_rows) + 1e-300
    R = np.zeros((0, n_all))
    for Z, F, Yb in _iv_blocks(exps, recs, p, lags, block):
        R = np.linalg.qr(np.vstack([R, np.hstack([Z / sz, F / sp, Yb])]), mode="r")
    R12, R13 = R[:n_z, n_z : n_z + n_phi], R[:n_z, n_z + n_phi :]
    U, S, Vt = np.linalg.svd(R12, full_matrices=False)
    keep = int(np.sum(S > rcond * S[0])) if S[0] > 0 else 0
    theta = (Vt[:keep].T @ ((U[:, :keep].T @ R13) / S[:keep, None])) / sp[:, None]
    # first stage of the increments Δw_k = w_k − w_{k−1} (regressor columns 0…m−1 and m…2m−1): canonical
    # correlations with the instruments.  Increments, not w_k: the slow drift of an angle w is a random
    # walk that a few seconds of lagged r cannot explain, whatever the instruments' quality.
    cur, prev = np.arange(m), m + np.arange(m) if p >= 1 else None
    Rw = R[:, n_z + cur] * sp[cur] - (R[:, n_z + prev] * sp[prev] if prev is not None else 0.0)
    total, explained = Rw.T @ Rw, Rw[:n_z].T @ Rw[:n_z]
    import scipy.linalg as sla

    rho2 = np.clip(sla.eigh(explained, total, eigvals_only=True), 0.0, 1.0 - 1e-15)
    f_stat = (rho2 / n_z) / ((1.0 - rho2) / max(n_rows - n_z, 1))
    return theta, np.sort(f_stat)


def check_instrument_strength(first_stage_f: np.ndarray, k: int, m: int) -> None:
    """Refuse instruments that leave a direction of w unexcited (first-stage F below :data:`MIN_FIRST_STAGE_F`).

    Parameters
    ----------
    first_stage_f : numpy.ndarray
        F statistics of the canonical directions of Δw (:func:`iv_arx_coefficients`).
    k, m : int
        dim r and dim w, named in the message.

    Raises
    ------
    DataError
        Some direction is (nearly) uncorrelated with the instruments.
    """
    weak = int(np.sum(first_stage_f < MIN_FIRST_STAGE_F))
    if weak:
        raise DataError(
            f"the instruments (dim r = {k}) do not excite {weak} of the dim w = {m} directions of w (first-stage F "
            f"{float(first_stage_f[0]):.3g} < {MIN_FIRST_STAGE_F:g}); give the recorded excitation of u and d of the "
            "same experiment, excite more channels, or record longer"
        )


def iv_markov(
    exps: Experiments,
    recs: list[np.ndarray],
    arx_order: int,
    n_markov: int,
    rcond: float = 1e-3,
    instrument_lags: int | None = None,
) -> np.ndarray:
    """Markov parameters [D, CB, CAB, …] of the IV ARX model (:func:`iv_arx_coefficients`).

    Parameters
    ----------
    exps : list of (w, v)
        Experiments.
    recs : list of numpy.ndarray
        Instruments per experiment.
    arx_order : int
        The ARX order p.
    n_markov : int
        Number of Markov parameters returned.
    rcond : float
        Truncation of the projected regression.
    instrument_lags : int, optional
        Lags of the instruments (default :func:`default_instrument_lags`).

    Returns
    -------
    numpy.ndarray
        Shape (dim v, dim w, n_markov).

    Raises
    ------
    DataError
        Too few samples, or instruments too weak (:func:`check_instrument_strength`).
    """
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    theta, f_stat = iv_arx_coefficients(exps, recs, arx_order, instrument_lags, rcond)
    check_instrument_strength(f_stat, recs[0].shape[1], m)
    return arx_impulse_response(theta, m, q, int(arx_order), n_markov)


def iv_realization(
    exps: Experiments,
    recs: list[np.ndarray],
    max_order: int,
    order: int | None,
    sv_rtol: float,
    arx_order: int | None,
    horizon: int | None,
    rcond: float,
    instrument_lags: int | None = None,
) -> Realization:
    """Discrete model by IV ARX Markov parameters (:func:`iv_markov`) and the ERA step (:func:`~.era.markov_realization`).

    Parameters
    ----------
    exps : list of (w, v)
        Experiments (already preprocessed, feedthrough removed).
    recs : list of numpy.ndarray
        Instruments per experiment, preprocessed alike.
    max_order, order, sv_rtol
        The order rule (:func:`~retrofit_control.envmodels.identification.order.choose_order`).
    arx_order : int, optional
        ARX order; default :data:`~.era.DEFAULT_ARX_ORDER`, lowered for short records so that there are at
        least three equations per ARX parameter and instrument.
    horizon : int, optional
        Block rows of the Hankel matrix; default :data:`~.era.DEFAULT_ERA_HORIZON`.
    rcond : float
        Truncation of the projected regression.
    instrument_lags : int, optional
        Lags of the instruments (default :func:`default_instrument_lags`).

    Returns
    -------
    ((Ad, Bd, C, Dd), S, r) : the discrete model, the Hankel singular values and the order.
    """
    m, q, k = exps[0][0].shape[1], exps[0][1].shape[1], recs[0].shape[1]

    def rows(p: int) -> int:
        s0 = max(p, (instrument_lags or default_instrument_lags(m, q, k, p)) - 1)
        return sum(max(a.shape[0] - s0, 0) for a, _ in exps)

    def params(p: int) -> int:
        lags = instrument_lags or default_instrument_lags(m, q, k, p)
        return m + p * (m + q) + lags * k

    p = arx_order if arx_order is not None else DEFAULT_ARX_ORDER
    if arx_order is None:
        while p > 2 and 3 * params(p) > rows(p):
            p -= 1
    h_rows = horizon if horizon is not None else DEFAULT_ERA_HORIZON
    H = iv_markov(exps, recs, p, 2 * h_rows + 2, rcond=rcond, instrument_lags=instrument_lags)
    return markov_realization(H, max_order, order, sv_rtol, h_rows)


# ---------------------------------------------------------------------- closed-loop experiments
def generate_closed_loop_data(
    network,
    controller,
    duration: float,
    dt: float = 0.1,
    *,
    amplitude: float = 1.0,
    snr_db: float | None = None,
    disturbance: float = 0.0,
    seed: int = 0,
    warmup: float = 20.0,
) -> ExperimentData:
    """Simulate an identification experiment with the operator's controller running (closed loop).

    The network (G with Ḡ) runs with u = K(y + n_y, w + n_w, v + n_v) + r_u: the controller reads the
    same noisy measurements that are recorded, and the operator adds white excitation r_u to u and drives d
    with white noise (both held over each sample interval; exact ZOH discretization, eq. contime).  The
    environment has its own disturbance: white noise of standard deviation ``disturbance`` added to its
    input (v = Ḡ(w + n_e)), unknown to the operator.  The measurement noise has standard deviation
    rms(channel)·10^(−snr_db/20), the rms taken from the noise-free response.  ``excitation`` holds
    r = (r_u, d), the instruments of ``method="iv"``; a direct estimate of v on w is biased by the noise
    fed back through K and by n_e, the IV estimate is not (module docstring).

    Parameters
    ----------
    network : object with ``subsystem`` and ``environment``
        E.g. :func:`~retrofit_control.model.oscillators.paper_network` or an operator's view of a several
        operator network.
    controller : controller, LTI, control.StateSpace or None
        u = +K(y, w, v) on the operator's own subsystem (a retrofit controller, any LTI); None: open loop.
    duration : float
        Record length in seconds.
    dt : float
        Sample time.
    amplitude : float
        Standard deviation of r_u and d.
    snr_db : float, optional
        Measurement noise on y, w and v (None: none).
    disturbance : float
        Standard deviation of the environment's input disturbance n_e.
    seed : int
        Seed of ``numpy.random.default_rng``.
    warmup : float
        Seconds simulated before recording starts.

    Returns
    -------
    ExperimentData
        ``w_clean``, ``v_clean``: w and v without measurement noise (v includes the response to n_e).
    """
    import scipy.linalg as sla

    from retrofit_control.model.convert import as_controller, as_environment, as_subsystem
    from retrofit_control.model.interconnect import loop_matrices

    G = as_subsystem(network.subsystem)
    E = as_environment(network.environment, subsystem=G)
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and dt > 0):
        raise DataError("duration and dt must be positive finite numbers")
    K = as_controller(controller, subsystem=G)
    dims, ne = G.dims, E.n_states
    n0 = G.n + ne
    A0 = loop_matrices(G, E)
    M = np.hstack([np.vstack([G.C, G.Gamma, E.D @ G.Gamma]), np.vstack([np.zeros((dims.y + dims.w, ne)), E.C])])
    Jn = np.vstack([np.zeros((dims.y + dims.w, dims.w)), E.D])  # n_e in the measurements (through v)
    Bu = np.vstack([G.B, np.zeros((ne, dims.u))])
    Bd = np.vstack([G.W, np.zeros((ne, dims.d))])
    Fn = np.vstack([G.L @ E.D, E.B])
    nm = dims.y + dims.w + dims.v
    if K is None:
        A, Br, Bdd, Bn, Bm = A0, Bu, Bd, Fn, np.zeros((n0, nm))
    else:
        G.check_controller(K)
        nk = K.n_states
        A = np.block([[A0 + Bu @ K.D @ M, Bu @ K.C], [K.B @ M, K.A]])
        Br, Bdd = np.vstack([Bu, np.zeros((nk, dims.u))]), np.vstack([Bd, np.zeros((nk, dims.d))])
        Bn = np.vstack([Fn + Bu @ K.D @ Jn, K.B @ Jn])
        Bm = np.vstack([Bu @ K.D, K.B])
    n = A.shape[0]
    B = np.hstack([Br, Bdd, Bn, Bm])
    nb = B.shape[1]
    Mx = sla.expm(np.block([[A, B], [np.zeros((nb, n + nb))]]) * dt)
    Ad, Bdk = Mx[:n, :n], Mx[:n, n:]
    Cw = np.hstack([G.Gamma, np.zeros((dims.w, n - G.n))])
    Cv = np.hstack([E.D @ G.Gamma, E.C, np.zeros((dims.v, n - n0))])
    N, Nw = int(round(duration / dt)), int(round(warmup / dt))
    rng = np.random.default_rng(seed)
    r = amplitude * rng.standard_normal((N + Nw, dims.u + dims.d))
    ne_ = disturbance * rng.standard_normal((N + Nw, dims.w))

    def run(meas_noise: np.ndarray) -> np.ndarray:
        U = np.hstack([r, ne_, meas_noise])
        X = np.empty((N + Nw, n))
        x = np.zeros(n)
        for i in range(N + Nw):
            X[i] = x
            x = Ad @ x + Bdk @ U[i]
        return X

    Cy = np.hstack([G.C, np.zeros((dims.y, n - G.n))])
    X = run(np.zeros((N + Nw, nm)))
    noise = np.zeros((N + Nw, nm))
    if snr_db is not None:
        from scipy.signal import detrend

        clean = np.hstack([X @ Cy.T, X @ Cw.T, X @ Cv.T + ne_ @ E.D.T])
        rms = np.sqrt(np.mean(detrend(clean[Nw:], axis=0) ** 2, axis=0))
        noise = rng.standard_normal((N + Nw, nm)) * rms * 10 ** (-snr_db / 20)
        X = run(noise)
    w0, v0 = X @ Cw.T, X @ Cv.T + ne_ @ E.D.T
    w = w0 + noise[:, dims.y : dims.y + dims.w]
    v = v0 + noise[:, dims.y + dims.w :]
    info = {"seed": seed, "snr_db": snr_db, "signal": "white", "excite": ["u", "d"], "duration": duration,
            "warmup": warmup, "amplitude": amplitude, "disturbance": disturbance, "closed_loop": K is not None,
            "n_u": dims.u}
    return ExperimentData(w=w[Nw:], v=v[Nw:], dt=float(dt), t=np.arange(N) * dt, excitation=r[Nw:],
                          w_clean=w0[Nw:], v_clean=v0[Nw:], info=info)


__all__ = [
    "INSTRUMENT_RATIO",
    "MIN_FIRST_STAGE_F",
    "check_instrument_strength",
    "default_instrument_lags",
    "generate_closed_loop_data",
    "instrument_records",
    "iv_arx_coefficients",
    "iv_markov",
    "iv_realization",
    "iv_regression",
    "preprocess_instruments",
]
