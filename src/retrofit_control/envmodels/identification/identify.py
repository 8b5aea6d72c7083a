"""The identification driver: :func:`identify_environment` and its result :class:`IdentifiedModel`.

:func:`identify_environment` checks the records (:mod:`.data`), runs one of :data:`METHODS`
(:mod:`.era`, :mod:`.moesp` or :mod:`.kernel`, order from :mod:`.order`), converts the discrete model to continuous time
(:mod:`.continuous`), optionally imposes a DC constraint (:mod:`.steady_state`) and reports stability and
fit (:mod:`.validation`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.defaults import RANGES
from retrofit_control.envmodels.identification.continuous import HOLDS, discrete_to_continuous
from retrofit_control.envmodels.identification.data import as_experiments, known_feedthrough, preprocess_experiments
from retrofit_control.envmodels.identification.era import (
    CHUNK_ENTRIES,
    DEFAULT_ARX_ORDER,
    DEFAULT_ERA_HORIZON,
    era_realization,
)
from retrofit_control.envmodels.identification.instrumental import (
    instrument_records,
    iv_realization,
    preprocess_instruments,
)
from retrofit_control.envmodels.identification.kernel import (
    KERNELS,
    MAX_LAGS,
    default_lags,
    kernel_markov,
    kernel_memory,
    kernel_realization,
)
from retrofit_control.envmodels.identification.moesp import moesp_realization
from retrofit_control.envmodels.identification.order import GAP_RATIO
from retrofit_control.envmodels.identification.steady_state import NullModeConstraint, impose_dc_constraint
from retrofit_control.envmodels.identification.validation import is_stable_model, mean_fit
from retrofit_control.errors import (
    IdentificationWarning,
    ParameterError,
    RetrofitError,
    UnstableModelWarning,
)
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.resources import FLOAT, require_memory
from retrofit_control.linalg.stability import spectral_abscissa
from retrofit_control.model.systems import Environment

#: The identification methods: ARX Markov parameters + ERA, PO-MOESP, instrumental-variable ARX + ERA, and the
#: kernel-regularized FIR estimate + ERA.
METHODS = ("era", "n4sid", "iv", "kernel")
#: Truncation of the ARX least squares of the ERA path (see :func:`identify_environment`).
DEFAULT_RCOND = 3e-3


@dataclass(frozen=True, eq=False)
class IdentifiedModel:
    """An identified environment model and how it was obtained.

    Attributes
    ----------
    model : Environment
        Ḡ_apx in continuous time, with feedthrough.
    method : str
        ``"era"``, ``"n4sid"``, ``"iv"`` or ``"kernel"``.
    order : int
        State dimension of ``model`` (after any removed modes).
    chosen_order : int
        The order chosen from (or given for) the singular values.
    singular_values : numpy.ndarray
        Hankel (ERA) or projected-data (MOESP) singular values, decreasing.
    order_rule : str
        How ``chosen_order`` was obtained.
    dt : float
    hold : str
    discrete : tuple
        The discrete model (Ad, Bd, C, Dd) before conversion.
    fit : numpy.ndarray
        Per-channel NRMSE fit on the identification data.
    stable : bool
        ``model`` is stable (an unstable model is allowed, with :class:`UnstableModelWarning`).
    dropped_modes : int
        Modes removed because A_d had eigenvalues on the negative real axis.
    dc_constraint : str or None
    warnings : list of str
    hyperparameters : dict or None
        ``method="kernel"``: the kernel's hyperparameters and noise variances (see
        :class:`~.kernel.KernelEstimate`); None for the other methods.
    posterior : KernelEstimate or None
        ``method="kernel"``: the impulse-response posterior (draws, plausible environments); else None.
    """

    model: Environment
    method: str
    order: int
    chosen_order: int
    singular_values: np.ndarray
    order_rule: str
    dt: float
    hold: str
    discrete: tuple
    fit: np.ndarray
    stable: bool
    dropped_modes: int = 0
    dc_constraint: str | None = None
    warnings: list[str] = field(default_factory=list)
    hyperparameters: dict | None = None
    posterior: object | None = None

    def summary(self) -> str:
        """One line describing the model."""
        st = "stable" if self.stable else "UNSTABLE"
        return (
            f"{self.method} order {self.order} ({self.order_rule}), {st}, fit {np.mean(self.fit):.3f}, "
            f"dt {self.dt:g} s, {self.hold}" + (f", DC constraint {self.dc_constraint}" if self.dc_constraint else "")
        )


#: Data whose largest magnitude is outside [2⁻¹⁰⁰, 2¹⁰⁰] are scaled by a power of two before the regressions.
_SAFE_MAGNITUDE = 2.0**100


def _power_of_two_scale(arrays: list[np.ndarray]) -> float:
    """1, or the power of two nearest the largest magnitude when that is outside the safe range."""
    peak = max(float(np.max(np.abs(a))) if a.size else 0.0 for a in arrays)
    if peak == 0.0 or 1.0 / _SAFE_MAGNITUDE <= peak <= _SAFE_MAGNITUDE:
        return 1.0
    return float(2.0 ** np.round(np.log2(peak)))


def identification_memory(exps: list, method: str, order: int, horizon: int | None, max_order: int,
                          n_lags: int | None = None) -> float:
    """Estimated peak memory in bytes of :func:`identify_environment` on these experiments.

    The data are copied a few times (preprocessing, feedthrough, scaling, fit); the ERA regression is
    processed in bounded blocks (:data:`~.era.CHUNK_ENTRIES`), while the n4sid path forms its block-Hankel
    data matrix (2s·(dim w + dim v) rows, one column per sample) and the B, D regression whole.

    Parameters
    ----------
    exps : list of (w, v)
        The experiments (validated records).
    method : {"era", "n4sid"}
        The identification method.
    order : int
        The model order (given, or ``max_order`` for the automatic choice).
    horizon : int or None
        Block rows of the Hankel matrices (None: the method's default).
    max_order : int
        Cap of the automatic order (sets n4sid's default horizon).
    n_lags : int, optional
        ``method="kernel"``: the FIR length (None: half the longest record, at most 600).

    Returns
    -------
    float
        Bytes.
    """
    N = sum(a.shape[0] for a, _ in exps)
    m, q = exps[0][0].shape[1], exps[0][1].shape[1]
    n = int(order)
    data = 6 * FLOAT * N * (m + q)
    fit = FLOAT * N * (n + 4 * q) + 4 * FLOAT * CHUNK_ENTRIES
    if method == "kernel":
        lags = n_lags if n_lags is not None else min(max(a.shape[0] for a, _ in exps) // 2, 600)
        work = kernel_memory(N, (m, q), lags)
    elif method in ("era", "iv"):
        h = horizon if horizon is not None else DEFAULT_ERA_HORIZON
        work = 4 * FLOAT * CHUNK_ENTRIES + 2 * FLOAT * (DEFAULT_ARX_ORDER * (m + q) + m) ** 2 + 4 * FLOAT * (h * q) * (h * m)
    else:
        s = horizon if horizon is not None else max(2 * max_order, 30)
        s = max(s, n + 1)
        hankel = 3 * FLOAT * (2 * s * (m + q)) * N
        bd = 3 * FLOAT * N * q * (n * m + q * m + n * len(exps)) + FLOAT * N * q * n * m
        work = hankel + bd
    return data + fit + work


def _require_memory(exps: list, method: str, order: int, horizon: int | None, max_order: int,
                    n_lags: int | None = None) -> None:
    N = sum(a.shape[0] for a, _ in exps)
    need = identification_memory(exps, method, order, horizon, max_order, n_lags)
    hint = ("use method 'era', which processes its regression in blocks, or a shorter record" if method == "n4sid"
            else "use a shorter record (or resample it)")
    require_memory(need, f"the identification ({method}) of {N} samples", hint)


@blas_pinned
def identify_environment(
    w,
    v,
    dt: float,
    order: int | None = None,
    method: str = "era",
    *,
    max_order: int = 12,
    sv_rtol: float = 1e-2,
    hold: str = "foh",
    preprocess: str = "none",
    dc_constraint: str | np.ndarray | None = None,
    arx_order: int | None = None,
    horizon: int | None = None,
    on_negative_real: str = "drop",
    feedthrough: np.ndarray | None = None,
    rcond: float = DEFAULT_RCOND,
    name: str | None = None,
    instruments=None,
    kernel: str = "tc",
    n_lags: int | None = None,
) -> IdentifiedModel:
    """Identify Ḡ_apx : w → v from sampled records (continuous time, with feedthrough).

    Parameters
    ----------
    w, v : array_like or list of array_like
        Records of shape (N, dim w) and (N, dim v) sampled every ``dt``; lists for several experiments.
    dt : float
        Sample time in seconds.
    order : int, optional
        Model order; default: chosen from the singular values (see :func:`~.order.select_order`).
    method : {"era", "n4sid", "iv", "kernel"}
        ARX Markov parameters + ERA, the PO-MOESP subspace method, instrumental-variable ARX Markov
        parameters + ERA (:mod:`.instrumental`: consistent with noisy w and closed-loop data; needs
        ``instruments``), or a kernel-regularized FIR estimate + ERA (:mod:`.kernel`; ``kernel``, ``n_lags``).
    max_order, sv_rtol : int, float
        The order rule (ignored when ``order`` is given).
    hold : {"foh", "zoh"}
        The intersample behaviour of w assumed by the continuous-time conversion.
    preprocess : {"none", "difference", "detrend"}
        Applied to w and v alike before the identification.
    dc_constraint : "momentum", NullModeConstraint, array or None
        Adjust D so that the DC gain conserves momentum, keeps the pre-existing network's null mode, or equals the
        given matrix.
    arx_order : int, optional
        ARX order for the Markov parameters (ERA; default 30, lowered for short records so that there are
        at least three equations per parameter).
    horizon : int, optional
        Block rows of the Hankel matrices (ERA: default 60; MOESP: default max(2·max_order, 30); kernel:
        n_lags/2).
    on_negative_real : {"drop", "error"}
        Eigenvalues of A_d on the negative real axis: remove those modes (warning) or refuse.
    feedthrough : array, optional
        A known feedthrough D₀ (dim v × dim w), e.g. the stiffness of the operator's own links
        (the paper's static model).  The dynamic part v − D₀w is then identified as strictly proper
        and the model's D is exactly D₀.  Without it, D is estimated from the data, which is poorly
        conditioned when w is smooth (little excitation above the network's band).
    rcond : float
        Truncation of the ARX least squares (ERA path; see :func:`~.era.arx_markov`).  The default 3e-3 suits
        smooth angle records of an oscillator network, whose lagged regressors are nearly collinear
        (without truncation the ARX model gets unstable spurious roots).  For exact recovery from
        noise-free data of a low-order system use a small value such as 1e-10.
    name : str, optional
        Name of the model.
    instruments : array_like or list of array_like, optional
        ``method="iv"`` only (required there): the operator's recorded excitation r = (u, d), shape
        (N, dim r) with the rows of w, one array per experiment; at least dim w channels
        (:mod:`.instrumental`).  Refused by the other methods, which have no use for it.
    kernel : {"tc", "dc", "ss"}
        ``method="kernel"``: the prior of the regularized FIR estimate (:mod:`.kernel`: Pillonetto & De
        Nicolao 2010; Chen, Ohlsson & Ljung 2012), hyperparameters by marginal likelihood; the model is
        the ERA realization of the posterior-mean impulse response (horizon default
        :func:`~.kernel.default_horizon`), its posterior in ``IdentifiedModel.posterior``.
    n_lags : int, optional
        ``method="kernel"``: the FIR length (default round(30 s / dt), capped by the records).

    Returns
    -------
    IdentifiedModel

    Raises
    ------
    ParameterError
        ``dt`` is not a number (e.g. the string ``"0.1"``).
    DataError
        Unusable data (NaN, too short, mismatched lengths, dt ≤ 0), or a feedthrough not finite or not of
        shape (dim v, dim w).
    IdentificationError
        No continuous-time model exists (e.g. ``on_negative_real="error"``).

    Warns
    -----
    UnstableModelWarning
        The identified model is unstable (allowed: the retrofit loop stays stable).
    IdentificationWarning
        Modes were removed in the continuous-time conversion.
    """
    if method not in METHODS:
        raise RetrofitError(f"unknown identification method {method!r}; use 'era', 'n4sid', 'iv' or 'kernel'")
    if method == "kernel" and kernel not in KERNELS:
        raise ParameterError(f"unknown kernel {kernel!r}; use one of {', '.join(KERNELS)}")
    if instruments is not None and method != "iv":
        raise RetrofitError(f"instruments are used by method 'iv' only; use method='iv' or drop instruments "
                            f"(method {method!r} regresses v on w directly)")
    if hold not in HOLDS:
        raise RetrofitError(f"unknown hold {hold!r}; use 'zoh' or 'foh'")
    if on_negative_real not in ("drop", "error"):
        raise ParameterError(f"on_negative_real must be 'drop' or 'error', got {on_negative_real!r}")
    if isinstance(max_order, bool) or not isinstance(max_order, int | np.integer) or max_order < 1:
        raise RetrofitError(f"max_order must be a positive integer, got {max_order!r}")
    number_in_range(int(max_order), "max_order", RANGES["max_order"], integer=True)
    valid_order = order is not None and not isinstance(order, bool) and isinstance(order, int | np.integer) and order >= 1
    if valid_order:  # other values are refused by the order rule with its own message
        number_in_range(int(order), "order", RANGES["order"], integer=True)
    for key, value in (("arx_order", arx_order), ("horizon", horizon)):
        if value is not None:
            number_in_range(value, key, RANGES[key], integer=True)
    rcond = number_in_range(rcond, "rcond", RANGES["rcond"])
    sv_rtol = number_in_range(sv_rtol, "sv_rtol", RANGES["sv_rtol"])
    exps_raw, dt = as_experiments(w, v, dt)
    if method == "kernel":
        if n_lags is not None:
            n_lags = number_in_range(n_lags, "n_lags", (1, MAX_LAGS), integer=True)
        lags = n_lags if n_lags is not None else default_lags(dt, max(a.shape[0] for a, _ in exps_raw))
    recs = instrument_records(exps_raw, instruments) if method == "iv" else None
    _require_memory(exps_raw, method, int(order) if valid_order else int(max_order), horizon, int(max_order),
                    lags if method == "kernel" else None)
    D0 = None if feedthrough is None else known_feedthrough(exps_raw, feedthrough)
    exps = preprocess_experiments(exps_raw, preprocess)
    if recs is not None:
        recs = preprocess_instruments(recs, preprocess)
    if D0 is not None:
        exps = [(a, b - a @ D0.T) for a, b in exps]
    # data scaled by powers of two when their magnitudes would overflow (or underflow) the regressions;
    # exact, and the model is scaled back (G = (s_v/s_w) G̃)
    s_w, s_v = _power_of_two_scale([a for a, _ in exps]), _power_of_two_scale([b for _, b in exps])
    if s_w != 1.0 or s_v != 1.0:
        exps = [(a / s_w, b / s_v) for a, b in exps]
    msgs: list[str] = []
    posterior = None
    if method == "kernel":
        posterior = kernel_markov(exps, dt, n_lags, kernel, strictly_proper=D0 is not None)
        (Ad, Bd, Cd, Dd), S, r = kernel_realization(posterior, max_order, order, sv_rtol, horizon)
        posterior = posterior.rescaled(s_w, s_v, feedthrough=D0)
        msgs.extend(posterior.flags)
    elif method == "era":
        (Ad, Bd, Cd, Dd), S, r = era_realization(exps, max_order, order, sv_rtol, arx_order, horizon, rcond)
    elif method == "iv":
        (Ad, Bd, Cd, Dd), S, r = iv_realization(exps, recs, max_order, order, sv_rtol, arx_order, horizon, rcond)
    else:
        (Ad, Bd, Cd, Dd), S, r = moesp_realization(exps, max_order, order, sv_rtol, horizon)
    if s_w != 1.0 or s_v != 1.0:
        Bd, Cd, Dd = Bd / s_w, Cd * s_v, Dd * (s_v / s_w)
        S = np.asarray(S) * (s_v / s_w if method in ("era", "iv", "kernel") else s_v)
    rule = "given" if order is not None else f"σ gap ≥ {GAP_RATIO:g} or σᵢ ≥ {sv_rtol:g}·σ₁, at most {max_order}"
    A, B, C, D, dropped = discrete_to_continuous(Ad, Bd, Cd, Dd, dt, hold=hold, on_negative_real=on_negative_real)
    if D0 is not None:
        D = D0.copy()  # the dynamic part is strictly proper; B comes from B_d alone
    if dropped:
        msg = (
            f"{dropped} mode(s) of the order-{r} discrete model lie on the negative real axis (no continuous-time "
            f"equivalent) and were removed; the model has {A.shape[0]} states"
        )
        warnings.warn(msg, IdentificationWarning, stacklevel=2)
        msgs.append(msg)
    label = name or f"identified ({method}, order {A.shape[0]})"
    env = Environment(A, B, C, D, name=label)
    if dc_constraint is not None:
        env = impose_dc_constraint(env, dc_constraint)
    stable = is_stable_model(env)
    if not stable:
        mr = spectral_abscissa(env.A)
        msg = (
            f"the identified model is unstable (largest Re λ = {mr:.3g}); allowed: a retrofit controller keeps "
            "the network stable with it (Theorem 3.3), but expect poor performance"
        )
        warnings.warn(msg, UnstableModelWarning, stacklevel=2)
        msgs.append(msg)
    fit = mean_fit(env, exps_raw, dt, hold)
    dc_label = None if dc_constraint is None else (
        str(dc_constraint) if isinstance(dc_constraint, (str, NullModeConstraint)) else "matrix")
    return IdentifiedModel(
        model=env,
        method=method,
        order=env.n_states,
        chosen_order=r,
        singular_values=np.asarray(S, dtype=float),
        order_rule=rule,
        dt=dt,
        hold=hold,
        discrete=(Ad, Bd, Cd, Dd),
        fit=fit,
        stable=stable,
        dropped_modes=dropped,
        dc_constraint=dc_label,
        warnings=msgs,
        hyperparameters=None if posterior is None else posterior.hyperparameters,
        posterior=posterior,
    )
