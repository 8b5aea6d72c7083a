"""The ``[module_controller]`` keys of an installable controller: order, bandwidth and weights.

.. code-block:: toml

    [module_controller]
    method = "hinf"
    alpha = [0.05, 0.1, 0.2]      # one per u channel (or one number)
    z_weights = [1, 1, 2, 2, 1, 1]  # static weight per z channel (hinf, h2)
    u_weights = [1, 2, 1]           # static weight per u channel, times alpha (hinf, h2)
    z_filter = { corner = 2.0, dc_gain = 1.0, hf_gain = 10.0 }  # w(s) = (hf s + dc corner)/(s + corner) on z
    u_filter = { corner = 100.0, hf_gain = 30.0 }               # ... on u: a roll-off weight
    # z_file = "wz.npz"           # instead of z_filter: a stable square state-space weight (arrays A, B, C, D;
    # u_file = "wu.npz"           #   1 × 1: on every channel, or n_z × n_z / n_u × n_u), relative to the case file
    order = 6                     # reduce K̂ to 6 states (any method), or:
    reduce = "auto"               # the smallest order within reduce_tol of the full order's γ̂⁺
    reduce_method = "weighted"    # "weighted" | "balanced" | "spa" | "residualize" | "coprime" | "coprime_weighted"
    reduce_tol = 0.05
    bandwidth = 125.7             # rad/s: no pole of K̂ faster (fast modes residualized)

Every value is checked here; :func:`retrofit_control.workflows.installable.installable_module_controller`
applies them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from retrofit_control.errors import ConfigError
from retrofit_control.files.matrices import load_matrices
from retrofit_control.files.paths import display_path
from retrofit_control.files.toml_values import path_value
from retrofit_control.model.systems import Subsystem
from retrofit_control.synthesis.reduction import DEFAULT_METHOD, DEFAULT_TOL, METHODS
from retrofit_control.synthesis.weights import FrequencyWeight, StateSpaceWeight, Weights, check_filter

#: Keys every method accepts (the controller is reduced or band-limited after it is obtained).
REDUCTION_KEYS = ("order", "reduce", "reduce_method", "reduce_tol", "bandwidth")
#: Keys of the designs (hinf, h2): they enter the generalized plant.
WEIGHT_KEYS = ("z_weights", "u_weights", "z_filter", "u_filter", "z_file", "u_file")
FILTER_KEYS = ("corner", "dc_gain", "hf_gain")
#: Arrays of a state-space weight file (``z_file``, ``u_file``).
WEIGHT_ARRAYS = ("A", "B", "C", "D")


@dataclass(frozen=True)
class InstallableSpec:
    """The order, bandwidth and weight keys of ``[module_controller]``, checked.

    Attributes
    ----------
    order : int, "auto" or None
        ``order = r`` or ``reduce = "auto"`` (``None``: full order).
    reduce_method : str
        One of :data:`retrofit_control.synthesis.reduction.METHODS`.
    reduce_tol : float
        Relative tolerance on γ̂⁺ for ``"auto"``.
    bandwidth : float or None
        ω_max, rad/s.
    weights : Weights or None
    alpha : tuple of float or None
        α per u channel (``alpha = [...]``).
    """

    order: int | str | None = None
    reduce_method: str = DEFAULT_METHOD
    reduce_tol: float = DEFAULT_TOL
    bandwidth: float | None = None
    weights: Weights | None = None
    alpha: tuple | None = None

    @property
    def trivial(self) -> bool:
        """Nothing asked for."""
        return self.order is None and self.bandwidth is None and self.weights is None and self.alpha is None


def _number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _positive_list(t: dict, key: str, n: int, shown: str, what: str) -> tuple | None:
    if key not in t:
        return None
    raw = t[key]
    vals = raw if isinstance(raw, list) else [raw]
    if not vals or not all(_number(x) and x > 0 for x in vals) or len(vals) not in (1, n):
        raise ConfigError(f"{shown}: [module_controller] {key} must be one positive number or {n} (one per {what} "
                          f"channel), got {raw!r}")  # fmt: skip
    return tuple(float(x) for x in vals) * (n if len(vals) == 1 and n > 1 else 1)


def _filter(t: dict, key: str, shown: str) -> FrequencyWeight | None:
    if key not in t:
        return None
    raw = t[key]
    if not isinstance(raw, dict) or "corner" not in raw or any(k not in FILTER_KEYS for k in raw):
        raise ConfigError(f"{shown}: [module_controller] {key} must be a table {{ corner = rad/s, dc_gain = ..., "
                          f"hf_gain = ... }} (gains default 1), got {raw!r}")  # fmt: skip
    vals = {k: raw.get(k, 1.0) for k in FILTER_KEYS}
    for k, v in vals.items():
        if not (_number(v) and v > 0):
            raise ConfigError(f"{shown}: [module_controller] {key}.{k} must be a positive number, got {v!r}")
    return FrequencyWeight(**{k: float(v) for k, v in vals.items()})


def _weight_file(t: dict, key: str, case_file: Path, n: int, group: str) -> StateSpaceWeight | None:
    """``z_file`` / ``u_file``: a stable square state-space weight read from arrays A, B, C, D, checked against the
    group's n channels (ShapeError, ParameterError naming the file and the key)."""
    if key not in t:
        return None
    other = key.replace("_file", "_filter")
    if other in t:
        raise ConfigError(f"{display_path(case_file)}: [module_controller] {key} and {other} exclude each other: give "
                          f"the {group} weight once, as a first-order filter ({other}) or as a state-space file ({key})")
    p = path_value(t, key, case_file, "module_controller")
    w = StateSpaceWeight(**load_matrices(p, WEIGHT_ARRAYS), source=f"{display_path(p)} ([module_controller] {key})")
    check_filter(w, n, group, display_path(case_file))
    return w


def installable_spec(t: dict, case_file: Path, subsystem: Subsystem, method: str) -> InstallableSpec | None:
    """The keys of this module from the ``[module_controller]`` table (``None`` when none is given).

    Parameters
    ----------
    t : dict
        The table.
    case_file : pathlib.Path
        For messages.
    subsystem : Subsystem
        G: the number of z and u channels.
    method : str
        ``[module_controller] method``: weights and a per-channel α only for ``hinf`` and ``h2``.

    Returns
    -------
    InstallableSpec or None

    Raises
    ------
    ConfigError
        A value of the wrong type, length or range; ``order`` together with ``reduce``; ``z_file`` with
        ``z_filter`` (``u_file`` with ``u_filter``).
    InputFileError
        A weight file missing or unreadable, or without one of the arrays A, B, C, D.
    ShapeError
        A weight file that is not square or has neither 1 nor the group's number of channels.
    ParameterError
        A weight file that is not stable, or a u weight with a singular feedthrough D.
    """
    shown = display_path(case_file)
    mc = "[module_controller]"
    d = subsystem.dims
    order: int | str | None = None
    if "order" in t and "reduce" in t:
        raise ConfigError(f"{shown}: {mc} order and reduce exclude each other: give order = r or reduce = 'auto'")
    if "order" in t:
        o = t["order"]
        if isinstance(o, bool) or not isinstance(o, int) or o < 0:
            raise ConfigError(f"{shown}: {mc} order must be a number of states ≥ 0, got {o!r}")
        order = int(o)
    if "reduce" in t:
        if t["reduce"] != "auto":
            raise ConfigError(f"{shown}: {mc} reduce = {t['reduce']!r} is unknown; use reduce = 'auto' (or order = r)")
        order = "auto"
    meth = t.get("reduce_method", DEFAULT_METHOD)
    if not isinstance(meth, str) or meth not in METHODS:
        raise ConfigError(f"{shown}: {mc} reduce_method = {meth!r} is unknown; use one of {', '.join(map(repr, METHODS))}")
    tol = t.get("reduce_tol", DEFAULT_TOL)
    if not (_number(tol) and 0 < tol <= 10):
        raise ConfigError(f"{shown}: {mc} reduce_tol must be a relative tolerance in (0, 10], got {tol!r}")
    if ("reduce_method" in t or "reduce_tol" in t) and order is None:
        raise ConfigError(f"{shown}: {mc} reduce_method and reduce_tol need order = r or reduce = 'auto'")
    if "reduce_tol" in t and order != "auto":
        raise ConfigError(f"{shown}: {mc} reduce_tol applies to reduce = 'auto' only")
    bw = t.get("bandwidth")
    if bw is not None and not (_number(bw) and bw > 0):
        raise ConfigError(f"{shown}: {mc} bandwidth must be a positive number of rad/s (the fastest pole allowed), "
                          f"got {bw!r}")  # fmt: skip
    alpha = None
    weights = None
    if method in ("hinf", "h2"):
        if isinstance(t.get("alpha"), list):
            alpha = _positive_list(t, "alpha", d.u, shown, "u")
        z = _positive_list(t, "z_weights", d.z, shown, "z")
        u = _positive_list(t, "u_weights", d.u, shown, "u")
        zf = _weight_file(t, "z_file", case_file, d.z, "z") or _filter(t, "z_filter", shown)
        uf = _weight_file(t, "u_file", case_file, d.u, "u") or _filter(t, "u_filter", shown)
        w = Weights(z=z, u=u, z_filter=zf, u_filter=uf)
        weights = None if w.trivial else w
    spec = InstallableSpec(order, meth, float(tol), None if bw is None else float(bw), weights, alpha)
    return None if spec.trivial else spec


__all__ = ["FILTER_KEYS", "REDUCTION_KEYS", "WEIGHT_KEYS", "InstallableSpec", "installable_spec"]
