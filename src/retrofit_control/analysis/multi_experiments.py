"""Identification experiments of one operator in a network of several operators (claim B with data).

:func:`operator_experiment` records (w_i, v_i) of operator i while the others' controllers are in place,
with the excitation of :func:`~retrofit_control.envmodels.identification.generate_data` on the pair
(G_i, Ḡ_i), so that a record before and after the others install their controllers can be compared.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.linalg as sla

from retrofit_control.envmodels.identification import ExperimentData
from retrofit_control.envmodels.identification.data import add_measurement_noise, check_snr_reference
from retrofit_control.errors import DataError
from retrofit_control.linalg.blas import blas_pinned
from retrofit_control.model.multi import MultiNetwork, network_lti


@blas_pinned
def operator_experiment(
    net: MultiNetwork,
    operator: int | str,
    controllers: Mapping | None,
    duration: float,
    dt: float = 0.1,
    *,
    seed: int = 0,
    snr_db: float | None = None,
    ambient: float = 0.0,
    warmup: float = 20.0,
    snr_reference: str = "detrended",
) -> ExperimentData:
    """An identification experiment of operator i in the network with the other operators' controllers.

    Operator i (no controller of its own: it identifies before designing) excites its u_i and d_i with
    white noise of unit variance exactly as
    :func:`~retrofit_control.envmodels.identification.generate_data` does on the pair (G_i, Ḡ_i) (same
    seed, same samples); with ``ambient > 0`` the other operators' disturbances d_k are white noise of
    that standard deviation too (drawn from the seed + 1 stream), unmeasured.  w_i, v_i and operator i's
    performance output z_i are recorded every ``dt`` with measurement noise at ``snr_db`` (z_i's noise drawn
    last, so w_i and v_i are those of a record without it).

    Parameters
    ----------
    net : MultiNetwork
    operator : int or str
        i.
    controllers : mapping or None
        The other operators' controllers (i's own entry must be absent).
    duration, dt : float
        Record length and sample time (s).
    seed : int
    snr_db : float, optional
    ambient : float
        Standard deviation of the other operators' disturbances.
    warmup : float
        Seconds simulated before recording.
    snr_reference : {"detrended", "windowed"}
        What the SNR refers to, as in :func:`~retrofit_control.envmodels.identification.generate_data`
        (:func:`~retrofit_control.envmodels.identification.data.noise_scale`).

    Returns
    -------
    ExperimentData

    Raises
    ------
    DataError
        Non-positive duration or dt, negative ambient level.
    """
    i = net.index(operator)
    if not (np.isfinite(duration) and duration > 0 and np.isfinite(dt) and dt > 0):
        raise DataError(f"duration and dt must be positive finite numbers, got {duration!r} and {dt!r}")
    if not (np.isfinite(ambient) and ambient >= 0):
        raise DataError(f"ambient must be a non-negative finite standard deviation, got {ambient!r}")
    check_snr_reference(snr_reference)
    others = [k for k in range(net.n_operators) if k != i]
    inputs = [("u", i), ("d", i)] + [("d", k) for k in others]
    sys = network_lti(net, controllers, inputs=inputs, outputs=(("w", i), ("v", i), ("z", i)))
    G = net.subsystems[i]
    own = G.dims.u + G.dims.d
    n, m = sys.n_states, sys.n_inputs
    Mx = sla.expm(np.block([[sys.A, sys.B], [np.zeros((m, n + m))]]) * dt)
    Ad, Bd = Mx[:n, :n], Mx[:n, n:]
    N, Nw = int(round(duration / dt)), int(round(warmup / dt))
    rng = np.random.default_rng(seed)
    exc = np.zeros((N + Nw, m))
    exc[:, :own] = rng.standard_normal((N + Nw, own))
    if ambient > 0 and m > own:
        exc[:, own:] = ambient * np.random.default_rng(seed + 1).standard_normal((N + Nw, m - own))
    X = np.empty((N + Nw, n))
    x = np.zeros(n)
    for k in range(N + Nw):
        X[k] = x
        x = Ad @ x + Bd @ exc[k]
    Y = X[Nw:] @ sys.C.T + exc[Nw:] @ sys.D.T
    nwv = G.dims.w + G.dims.v
    w0, v0, z0 = Y[:, : G.dims.w], Y[:, G.dims.w : nwv], Y[:, nwv:]
    w, v, z = w0.copy(), v0.copy(), z0.copy()
    add_measurement_noise((w, v, z), rng, dt, snr_db, snr_reference)
    info = {"seed": seed, "snr_db": snr_db, "signal": "white", "excite": ["u", "d"], "duration": duration,
            "warmup": warmup, "amplitude": 1.0, "ambient": ambient, "operator": net.names[i],
            "others_controlled": [net.names[net.index(k)] for k in (controllers or {})],
            "snr_reference": snr_reference}
    return ExperimentData(w=w, v=v, dt=float(dt), t=np.arange(N) * dt, excitation=exc[Nw:, :own], w_clean=w0,
                          v_clean=v0, info=info, z=z, z_clean=z0)


__all__ = ["operator_experiment"]
