"""Case files: a TOML description of one retrofit-control design problem (``retrofit design``/``check``).

A case names the subsystem G (eq. timesys), optionally the true environment Ḡ (eq. envsys, used only
to evaluate), the approximate environment model Ḡ_apx (Section 3) and how the module controller K̂ is
obtained (eq. Jalp).  Paths are relative to the case file; matrices are read from NumPy ``.npz`` or
MATLAB ``.mat`` files.

.. code-block:: toml

    [subsystem]
    file = "subsystem.npz"        # arrays A, B, L, W, Gamma, S, C

    [environment]                 # optional: the true environment, used only to evaluate
    file = "environment.npz"      # arrays A, B, C, D of w -> v

    [model]                       # the approximate environment model
    kind = "balanced_truncation"  # "none" | "static" | "balanced_truncation" | "file" | "identified"
    order = 2
    # kind = "identified": file = "data.npz" (arrays w, v, dt; optional feedthrough), order (absent:
    # chosen from the singular values), method = "era" | "n4sid", dc_constraint = "momentum",
    # hold = "foh" | "zoh", rcond (era only)

    [module_controller]
    method = "hinf"               # "hinf" | "h2" | "file"
    alpha = 0.2                   # control weight (hinf, h2), default 0.2
    eps_n = 1e-3                  # measurement-noise regularization (hinf, h2), default 1e-3
    eps_x = 1e-3                  # state-penalty regularization (hinf, h2), default 1e-3
    gap = 1e-3                    # relative stopping gap of the γ bisection (hinf), default 1e-3
    gamma_margin = 1e-2           # design γ this much (relative) above the optimum (hinf), default 1e-2; 0: at it
    # order = 6 | reduce = "auto", reduce_method, reduce_tol, bandwidth = 125.7 (rad/s), z_weights, u_weights,
    # z_filter, u_filter, z_file, u_file, alpha = [...] per u channel: see retrofit_control.files.installable

    [actuator]                    # optional: the limit the controller runs behind (synthesis.antiwindup)
    limit = 0.1                   # abs(u) ≤ limit, one number or one per u channel
    anti_windup = "model_recovery"  # "model_recovery" (needs a Hurwitz G⁺) | "none"; default "model_recovery"
    ride_through_voltage = 0.8    # optional: hold u = 0 while abs(V) < 0.8 p.u. (needs [interface] v0) ...
    ride_through_hold = 0.3       # ... and for 0.3 s after it recovers

    [interface]                   # optional: how the controller reads v on a grid (written by `grid export`)
    v = "polar"                   # "polar" (rotation-invariant, first-order identical) | "rectangular"
    v0 = [1.02, -0.11]            # (Re, Im) of each bus voltage v measures, at the operating point

    [grid]                        # optional: the grid the case was split from (written by `grid export`)
    source = "ieee68"             # a built-in grid, a folder of grid CSV files or a case read by ANDES
    generator = 13                # the bus number of the machine G is
    # y = ["delta", "omega", ...]  the machine states y measures (default all); dyr = "CASE.dyr" (a .raw case)

Every refusal raises a :class:`~retrofit_control.errors.RetrofitError` subclass whose message names the
case file, the key or the matrix, and what is wrong.

The ``[model]`` kinds live in :mod:`retrofit_control.files.model_kinds` (:data:`MODEL_KINDS`,
extensible with :func:`~retrofit_control.files.model_kinds.register_model_kind`); the matrix files are
read by :mod:`retrofit_control.files.matrices` and the TOML values checked by
:mod:`retrofit_control.files.toml_values`.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from retrofit_control.defaults import ALPHA, EPS_N, EPS_X, GAMMA_MARGIN, GAP, RANGES
from retrofit_control.errors import ConfigError, InputFileError, RetrofitError, prefixed
from retrofit_control.files.arrays import array_shapes
from retrofit_control.files.grid_table import GridSpec, grid_spec
from retrofit_control.files.installable import REDUCTION_KEYS, WEIGHT_KEYS, InstallableSpec, installable_spec
from retrofit_control.files.matrices import load_environment, load_subsystem
from retrofit_control.files.model_kinds import MODEL_KINDS, BuiltModel, ModelContext
from retrofit_control.files.paths import check_input_file, display_path
from retrofit_control.files.toml_values import path_value, positive_value, reject_unknown_keys, table_value
from retrofit_control.linalg.checks import expect_type
from retrofit_control.linalg.resources import DESIGN_FACTOR, require_dense
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.antiwindup import ANTI_WINDUP, RideThrough

TABLES = ("subsystem", "environment", "model", "module_controller", "actuator", "interface", "grid")
ACTUATOR_KEYS = ("limit", "anti_windup", "ride_through_voltage", "ride_through_hold")
INTERFACE_KEYS = ("v", "v0")
#: How a controller may read v (``[interface] v``).
INTERFACES = ("polar", "rectangular")
SUBSYSTEM_KEYS = ("file",)
ENVIRONMENT_KEYS = ("file",)
#: Keys allowed in ``[module_controller]`` for each method (besides ``method``).
METHOD_KEYS: dict[str, tuple[str, ...]] = {
    "hinf": ("alpha", "eps_n", "eps_x", "gap", "gamma_margin", *WEIGHT_KEYS, *REDUCTION_KEYS),
    "h2": ("alpha", "eps_n", "eps_x", *WEIGHT_KEYS, *REDUCTION_KEYS),
    "file": ("file", *REDUCTION_KEYS),
}  # order, bandwidth and weights: files.installable


#: A case file is a few lines; anything larger than this is refused before it is read.
MAX_CASE_BYTES = 1_000_000


def read_case_toml(case_file: Path) -> dict:
    """Parse a case file, refusing (with its name) one that is too large, not UTF-8 text, or not TOML.

    Parameters
    ----------
    case_file : pathlib.Path
        A regular file.

    Returns
    -------
    dict
        The parsed TOML document.

    Raises
    ------
    InputFileError
        Too large, unreadable, not UTF-8, or binary.
    ConfigError
        Not TOML (or nested too deeply).
    """
    shown = display_path(case_file)
    size = case_file.stat().st_size
    if size > MAX_CASE_BYTES:
        raise InputFileError(
            f"{shown}: is {size} bytes, far more than a case file ({MAX_CASE_BYTES} at most); give the TOML case file"
        )
    try:
        data = case_file.read_bytes()
    except OSError as exc:
        raise InputFileError(f"{shown}: cannot read the case file ({exc.strerror or exc})") from exc
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"), (b"\xff\xfe", "UTF-16"),
                      (b"\xfe\xff", "UTF-16")):
        if data.startswith(bom):
            raise InputFileError(f"{shown}: is {name} text; TOML case files must be UTF-8: save it as UTF-8")
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]  # a UTF-8 byte-order mark is harmless
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise InputFileError(
            f"{shown}: is not UTF-8 text (byte 0x{data[exc.start]:02x} on line {line}); TOML case files must be "
            "UTF-8: save it as UTF-8"
        ) from exc
    if "\x00" in text:
        raise InputFileError(f"{shown}: holds NUL bytes (a binary file?); give the TOML case file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{shown}: TOML syntax error: {exc}") from exc
    except RecursionError as exc:
        raise ConfigError(f"{shown}: TOML syntax error: nested too deeply") from exc


def _require_design_memory(shown: str, n: int, n_env: int) -> None:
    """Refuse a case whose dense design and evaluation would not fit in memory (before reading its matrices)."""
    largest = 3 * n + n_env  # the retrofit loop: G, Ḡ, the controller's copy of G and K̂ (≈ G⁺)
    require_dense(
        largest,
        f"{shown}: the design and evaluation of a {n}-state subsystem"
        + (f" with a {n_env}-state environment" if n_env else ""),
        factor=DESIGN_FACTOR,
        hint="the design is dense: reduce the subsystem (or the environment) to fewer states",
    )


# ---------------------------------------------------------------------------------- the case
@dataclass(frozen=True)
class ModuleControllerSpec:
    """The ``[module_controller]`` table, validated, with defaults filled in.

    Attributes
    ----------
    method : str
        ``"hinf"``, ``"h2"`` or ``"file"``.
    alpha, eps_n, eps_x, gap : float or None
        Control weight α of eq. (Jalp), regularization ε_n, ε_x and the γ bisection gap (``None`` when
        the method does not use them).
    gamma_margin : float or None
        H∞: relative back-off of the designed γ from the optimum (0: design at the optimum).
    installable : InstallableSpec or None
        Order, bandwidth, weights and a per-channel α (:mod:`retrofit_control.files.installable`; ``alpha`` is
        then ``None``).
    file : pathlib.Path or None
        For ``method = "file"``: arrays A, B, C, D of K̂, inputs ordered (ŷ, ŵ).
    """

    method: str
    alpha: float | None = None
    eps_n: float | None = None
    eps_x: float | None = None
    gap: float | None = None
    file: Path | None = None
    gamma_margin: float | None = None
    installable: InstallableSpec | None = None


@dataclass(frozen=True, eq=False)
class ActuatorSpec:
    """The ``[actuator]`` table: the limit, the anti-windup and the ride-through rule (synthesis.antiwindup).

    Attributes
    ----------
    limit : numpy.ndarray
        ū per u channel (``inf``: unlimited).
    anti_windup : str
        ``"model_recovery"`` or ``"none"``.
    ride_through : RideThrough or None
    """

    limit: np.ndarray
    anti_windup: str
    ride_through: RideThrough | None = None


@dataclass(frozen=True, eq=False)
class InterfaceSpec:
    """The ``[interface]`` table: how the controller reads v on a grid.

    Attributes
    ----------
    v : str
        ``"polar"``: v = Δabs(V)·e^{jθ₀} + jV₀·Δθ per bus (rotation-invariant, identical to first order to the
        rectangular deviation, so the linear design is untouched); ``"rectangular"``: v = V − V₀.
    v0 : numpy.ndarray or None
        (Re, Im) of each bus voltage at the operating point, interleaved like v.
    """

    v: str
    v0: np.ndarray | None = None

    def polar_map(self) -> np.ndarray | None:
        """The block-diagonal matrix M with v = M (Δabs(V), Δθ) per bus (``None`` without ``v0``)."""
        if self.v0 is None:
            return None
        k = self.v0.size // 2
        M = np.zeros((2 * k, 2 * k))
        for i in range(k):
            V0 = complex(self.v0[2 * i], self.v0[2 * i + 1])
            th, mag = np.angle(V0), abs(V0)
            M[2 * i:2 * i + 2, 2 * i:2 * i + 2] = [[np.cos(th), -mag * np.sin(th)], [np.sin(th), mag * np.cos(th)]]
        return M


@dataclass(frozen=True, eq=False)
class Case:
    """A validated case file.

    Attributes
    ----------
    path : pathlib.Path
        The case file.
    subsystem : Subsystem
        G (eq. timesys).
    environment : Environment or None
        Ḡ, checked admissible (Definition 2.1), or ``None``.
    model_kind : str
        ``[model] kind``.
    model : BuiltModel
        Ḡ_apx and how it was obtained.
    module_controller : ModuleControllerSpec
    files : dict
        ``"subsystem"``, ``"environment"`` (or None): the matrix files as shown in messages.
    actuator : ActuatorSpec or None
        ``[actuator]``, when given.
    interface : InterfaceSpec or None
        ``[interface]``, when given.
    grid : GridSpec or None
        ``[grid]``, when given.
    """

    path: Path
    subsystem: Subsystem
    environment: Environment | None
    model_kind: str
    model: BuiltModel
    module_controller: ModuleControllerSpec
    files: dict
    actuator: ActuatorSpec | None = None
    interface: InterfaceSpec | None = None
    grid: GridSpec | None = None

    def where(self, table: str, key: str | None = None) -> str:
        """``"case.toml: [table] key"`` for messages.

        Parameters
        ----------
        table : str
            The table, e.g. ``"model"``.
        key : str, optional
            A key of the table.
        """
        return f"{display_path(self.path)}: [{table}]" + (f" {key}" if key else "")


def load_case(path: str | os.PathLike) -> Case:
    """Read and validate a case file (see the module docstring for the keys).

    The true environment, when given, must be admissible: the pre-existing network must be stable
    (Definition 2.1); otherwise no retrofit controller exists for it.

    Parameters
    ----------
    path : path-like
        The TOML case file.

    Returns
    -------
    Case

    Raises
    ------
    InputFileError
        The case file or a file it names is missing or unreadable.
    ConfigError
        TOML syntax error, unknown table or key, a value of the wrong type or range, an unknown model
        kind or method, a model order above the environment's.
    ShapeError, NonFiniteError
        A matrix has the wrong shape or contains NaN/inf.
    InadmissibleEnvironmentError
        The environment makes the pre-existing network unstable (Definition 2.1).
    """
    expect_type(path, (str, os.PathLike), "path", owner="load_case")
    case_file = check_input_file(path, "case file")
    shown = display_path(case_file)
    doc = read_case_toml(case_file)
    for key in doc:
        if key not in TABLES:
            raise ConfigError(f"{shown}: unknown table or key {key!r}; allowed tables are {', '.join(TABLES)}")

    # [subsystem]
    t_sub = table_value(doc, "subsystem", case_file, required=True)
    reject_unknown_keys(t_sub, SUBSYSTEM_KEYS, case_file, "subsystem")
    p_sub = path_value(t_sub, "file", case_file, "subsystem")
    sub_shown = display_path(p_sub)
    t_env = table_value(doc, "environment", case_file, required=False)
    p_env = None
    if t_env is not None:
        reject_unknown_keys(t_env, ENVIRONMENT_KEYS, case_file, "environment")
        p_env = path_value(t_env, "file", case_file, "environment")
    # sizes from the files' headers, before any matrix is read: refuse a job that cannot fit
    n_sub = _states(p_sub, sub_shown)
    n_env = _states(p_env, display_path(p_env)) if p_env is not None else 0
    _require_design_memory(sub_shown, n_sub, n_env)
    subsystem = load_subsystem(p_sub)

    # [environment]
    environment = None
    env_shown = None
    if p_env is not None:
        env_shown = display_path(p_env)
        environment = load_environment(p_env, subsystem)
        try:
            check_admissible(subsystem, environment)
        except RetrofitError as exc:
            raise prefixed(f"{shown}: [environment] file", exc) from exc

    # [model]
    t_model = table_value(doc, "model", case_file, required=True)
    kind = t_model.get("kind")
    if kind is None:
        raise ConfigError(f"{shown}: [model] kind is missing; use one of {', '.join(map(repr, MODEL_KINDS))}")
    if not isinstance(kind, str) or kind not in MODEL_KINDS:
        raise ConfigError(f"{shown}: [model] kind = {kind!r} is unknown; use one of {', '.join(map(repr, MODEL_KINDS))}")
    mk = MODEL_KINDS[kind]
    reject_unknown_keys(t_model, ("kind", *mk.keys), case_file, "model", f" for kind = {kind!r}")
    built = mk.build(ModelContext(dict(t_model), case_file, subsystem, environment))

    # [module_controller]
    t_mc = table_value(doc, "module_controller", case_file, required=False) or {}
    method = t_mc.get("method", "hinf")
    if not isinstance(method, str) or method not in METHOD_KEYS:
        raise ConfigError(
            f"{shown}: [module_controller] method = {method!r} is unknown; use one of {', '.join(map(repr, METHOD_KEYS))}"
        )
    reject_unknown_keys(t_mc, ("method", *METHOD_KEYS[method]), case_file, "module_controller", f" for method = {method!r}")
    inst = installable_spec(t_mc, case_file, subsystem, method)
    if method == "file":
        spec = ModuleControllerSpec(method, file=path_value(t_mc, "file", case_file, "module_controller"),
                                    installable=inst)
    else:
        mc = "module_controller"
        spec = ModuleControllerSpec(
            method,
            installable=inst,
            alpha=(None if inst is not None and inst.alpha is not None else
                   positive_value(t_mc, "alpha", case_file, mc, ALPHA, bounds=RANGES["alpha"])),
            eps_n=positive_value(t_mc, "eps_n", case_file, mc, EPS_N, bounds=RANGES["eps_n"]),
            eps_x=positive_value(t_mc, "eps_x", case_file, mc, EPS_X, bounds=RANGES["eps_x"]),
            gap=positive_value(t_mc, "gap", case_file, mc, GAP, bounds=RANGES["gap"]) if method == "hinf" else None,
            gamma_margin=(
                (0.0 if t_mc.get("gamma_margin") == 0 and not isinstance(t_mc.get("gamma_margin"), bool) else
                 positive_value(t_mc, "gamma_margin", case_file, mc, GAMMA_MARGIN, bounds=RANGES["gamma_margin"]))
                if method == "hinf" else None
            ),
        )
    interface = _interface(doc, case_file, subsystem)
    grid = grid_spec(table_value(doc, "grid", case_file, required=False), case_file, subsystem)
    actuator = _actuator(doc, case_file, subsystem, interface, grid)
    return Case(
        path=case_file,
        subsystem=subsystem,
        environment=environment,
        model_kind=kind,
        model=built,
        module_controller=spec,
        files={"subsystem": sub_shown, "environment": env_shown},
        actuator=actuator,
        interface=interface,
        grid=grid,
    )


def _interface(doc: dict, case_file: Path, subsystem: Subsystem) -> InterfaceSpec | None:
    t = table_value(doc, "interface", case_file, required=False)
    if t is None:
        return None
    shown = display_path(case_file)
    reject_unknown_keys(t, INTERFACE_KEYS, case_file, "interface")
    v = t.get("v", "rectangular")
    if not isinstance(v, str) or v not in INTERFACES:
        raise ConfigError(f"{shown}: [interface] v = {v!r} is unknown; use one of {', '.join(map(repr, INTERFACES))}")
    v0 = None
    if "v0" in t:
        raw = t["v0"]
        nv = subsystem.dims.v
        ok = isinstance(raw, list) and all(isinstance(x, int | float) and not isinstance(x, bool) for x in raw)
        if not ok or len(raw) != nv or nv % 2 or not all(math.isfinite(x) for x in raw):
            raise ConfigError(
                f"{shown}: [interface] v0 must be {nv} finite numbers, (Re, Im) of each bus voltage that v measures, "
                f"got {raw!r}"
            )
        v0 = np.array(raw, dtype=float)
        if np.any(np.hypot(v0[0::2], v0[1::2]) == 0):
            raise ConfigError(f"{shown}: [interface] v0 has a zero voltage phasor; give the operating point's voltages")
    if v == "polar" and v0 is None:
        raise ConfigError(f"{shown}: [interface] v = 'polar' needs v0, the (Re, Im) of the bus voltage at the operating "
                          "point")  # fmt: skip
    return InterfaceSpec(v, v0)


def _actuator(doc: dict, case_file: Path, subsystem: Subsystem, interface: InterfaceSpec | None,
              grid=None) -> ActuatorSpec | None:  # fmt: skip
    t = table_value(doc, "actuator", case_file, required=False)
    if t is None:
        return None
    shown = display_path(case_file)
    reject_unknown_keys(t, ACTUATOR_KEYS, case_file, "actuator")
    nu = subsystem.dims.u
    if "limit" not in t:
        raise ConfigError(f"{shown}: [actuator] limit is missing; give abs(u) ≤ limit, one number or {nu} (one per u "
                          "channel)")  # fmt: skip
    raw = t["limit"]
    vals = raw if isinstance(raw, list) else [raw]
    if (not vals or any(isinstance(x, bool) or not isinstance(x, int | float) for x in vals)
            or any(not (x > 0) for x in vals) or len(vals) not in (1, nu)):  # fmt: skip
        raise ConfigError(f"{shown}: [actuator] limit must be a positive number or {nu} of them (one per u channel; "
                          f"inf: unlimited), got {raw!r}")  # fmt: skip
    limit = np.full(nu, float(vals[0])) if len(vals) == 1 else np.array(vals, dtype=float)
    aw = t.get("anti_windup", "model_recovery")
    if not isinstance(aw, str) or aw not in ANTI_WINDUP:
        raise ConfigError(f"{shown}: [actuator] anti_windup = {aw!r} is unknown; use one of "
                          f"{', '.join(map(repr, ANTI_WINDUP))}")  # fmt: skip
    rt = None
    if "ride_through_voltage" in t or "ride_through_hold" in t:
        # a case read by ANDES measures abs(V) itself (v is (Δθ, ΔV) of the terminal bus): no v0 needed
        if (grid is None or grid.kind != "andes") and (interface is None or interface.v0 is None):
            raise ConfigError(f"{shown}: [actuator] ride_through_voltage needs [interface] v0, the operating point's bus "
                              "voltage that abs(V) is measured from (grid export writes it)")  # fmt: skip
        volt = positive_value(t, "ride_through_voltage", case_file, "actuator", 0.8, bounds=(1e-3, 10.0))
        hold = t.get("ride_through_hold", 0.3)
        if isinstance(hold, bool) or not isinstance(hold, int | float) or not (0 <= hold < 1e4):
            raise ConfigError(f"{shown}: [actuator] ride_through_hold must be a number of seconds ≥ 0, got {hold!r}")
        rt = RideThrough(voltage=volt, hold=float(hold))
    return ActuatorSpec(limit=limit, anti_windup=aw, ride_through=rt)


def _states(path: Path, shown: str) -> int:
    """The state count of a matrix file: the rows of its array A, from the file's header (0 when absent)."""
    shape = array_shapes(path).get("A", (0,))
    return int(shape[0]) if len(shape) else 1


__all__ = [
    "ActuatorSpec",
    "Case",
    "GridSpec",
    "InterfaceSpec",
    "ModuleControllerSpec",
    "load_case",
]
