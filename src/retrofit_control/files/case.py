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

Every refusal raises a :class:`~retrofit_control.errors.RetrofitError` subclass whose message names the
case file, the key or the matrix, and what is wrong.

Model kinds are looked up in :data:`MODEL_KINDS`; :func:`register_model_kind` adds one without
touching the parser (``kind = "identified"`` below is registered this way)::

    def build_mine(ctx: ModelContext) -> BuiltModel:
        data = ctx.path("data")                 # [model] data = "measurements.npz", checked to exist
        order = ctx.integer("order", 4)
        model = ...                             # an Environment w -> v with ctx.subsystem's ports
        return BuiltModel(model, model.n_states, file=str(data), info={"mine": {"order": order}})

    register_model_kind(ModelKind("mine", ("data", "order"), build_mine, "my model from data"))
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from retrofit_control.envmodels.reduction import balanced_truncation, static_model
from retrofit_control.errors import ConfigError, DataError, InputFileError, NonFiniteError, RetrofitError, ShapeError
from retrofit_control.linalg.norms import spectral_abscissa
from retrofit_control.model.systems import Environment, Subsystem, check_admissible
from retrofit_control.synthesis.module_controller import DEFAULT_EPS_N, DEFAULT_EPS_X, DEFAULT_GAP

SUBSYSTEM_ARRAYS = ("A", "B", "L", "W", "Gamma", "S", "C")
ENVIRONMENT_ARRAYS = ("A", "B", "C", "D")
MATRIX_SUFFIXES = (".npz", ".mat")

#: Defaults of the ``[module_controller]`` table.
DEFAULT_ALPHA = 0.2

TABLES = ("subsystem", "environment", "model", "module_controller")
SUBSYSTEM_KEYS = ("file",)
ENVIRONMENT_KEYS = ("file",)
#: Keys allowed in ``[module_controller]`` for each method (besides ``method``).
METHOD_KEYS: dict[str, tuple[str, ...]] = {
    "hinf": ("alpha", "eps_n", "eps_x", "gap"),
    "h2": ("alpha", "eps_n", "eps_x"),
    "file": ("file",),
}


# ------------------------------------------------------------------------------ reading matrices
def _display(path: Path) -> str:
    try:
        return os.path.relpath(path)
    except ValueError:  # pragma: no cover - other drive on Windows
        return str(path)


def load_matrices(path: str | os.PathLike, names: tuple[str, ...], *, optional: tuple[str, ...] = ()) -> dict:
    """Read named real matrices from a ``.npz`` or MATLAB ``.mat`` file.

    Parameters
    ----------
    path : path-like
        The file.
    names : tuple of str
        Arrays that must be present.
    optional : tuple of str
        Arrays read when present.

    Returns
    -------
    dict
        ``name -> numpy.ndarray`` (float, 2-D).  Other arrays in the file are ignored.

    Raises
    ------
    InputFileError
        Missing, unreadable or wrongly typed file, or a required array is absent.
    ShapeError, NonFiniteError
        An array is not a real 2-D matrix, or contains NaN/inf (the message names file and matrix).
    """
    path = Path(path)
    shown = _display(path)
    if path.suffix.lower() not in MATRIX_SUFFIXES:
        raise InputFileError(f"{shown}: unsupported file type {path.suffix!r}; use a NumPy .npz or MATLAB .mat file")
    if not path.is_file():
        raise InputFileError(f"{shown}: file not found")
    raw: Mapping[str, Any]
    try:
        if path.suffix.lower() == ".npz":
            with np.load(path, allow_pickle=False) as data:
                raw = {k: data[k] for k in data.files}
        else:
            import scipy.io

            raw = {k: v for k, v in scipy.io.loadmat(path, squeeze_me=False).items() if not k.startswith("__")}
    except Exception as exc:  # numpy/scipy raise many types on corrupt files
        raise InputFileError(f"{shown}: cannot read the file ({type(exc).__name__}: {exc})") from exc
    missing = [n for n in names if n not in raw]
    if missing:
        raise InputFileError(
            f"{shown}: missing array(s) {', '.join(missing)}; the file has {sorted(raw) or 'no arrays'} "
            f"and needs {', '.join(names)}"
        )
    out = {}
    for n in (*names, *(o for o in optional if o in raw)):
        out[n] = _real_matrix(raw[n], n, shown)
    return out


def _real_matrix(value: Any, name: str, shown: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        if arr.dtype.kind == "c":
            raise ShapeError(f"{shown}: matrix {name} is complex; give a real matrix")
        raise ShapeError(f"{shown}: matrix {name} is not numeric (dtype {arr.dtype}); give a real 2-D array")
    arr = arr.astype(float)
    if arr.ndim > 2:
        raise ShapeError(f"{shown}: matrix {name} has {arr.ndim} dimensions {arr.shape}; give a 2-D array")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(np.atleast_1d(arr)))[0]
        raise NonFiniteError(
            f"{shown}: matrix {name} contains NaN or inf (first at index {tuple(int(i) for i in bad)}); "
            "replace it with finite numbers"
        )
    return arr


# ---------------------------------------------------------------------------- model registry
@dataclass(frozen=True)
class ModelContext:
    """What a model builder may use: the ``[model]`` table, the case's systems and file helpers.

    Attributes
    ----------
    table : dict
        The ``[model]`` table as read (``kind`` included).
    case_file : pathlib.Path
        The case file (paths in the table are relative to its folder).
    subsystem : Subsystem
        G.
    environment : Environment or None
        Ḡ from ``[environment]``, when given.
    """

    table: dict
    case_file: Path
    subsystem: Subsystem
    environment: Environment | None

    def where(self, key: str) -> str:
        """``"case.toml: [model] key"`` for messages."""
        return f"{_display(self.case_file)}: [model] {key}"

    def path(self, key: str) -> Path:
        """The file named by ``key``, resolved relative to the case file."""
        return _path_value(self.table, key, self.case_file, "model")

    def integer(self, key: str, default: int | None = None) -> int | None:
        """A non-negative integer value."""
        return _int_value(self.table, key, self.case_file, "model", default)

    def positive(self, key: str, default: float | None = None) -> float | None:
        """A positive finite number."""
        if key not in self.table:
            return default
        return _positive(self.table, key, self.case_file, "model", 1.0)

    def require_environment(self) -> Environment:
        """Ḡ, or a :class:`ConfigError` saying that this kind needs ``[environment]``."""
        if self.environment is None:
            raise ConfigError(
                f"{self.where('kind')} = {self.table.get('kind')!r} is computed from the true environment, "
                'but the case has no [environment] table; add one or use kind = "file" or "none"'
            )
        return self.environment


@dataclass(frozen=True, eq=False)
class BuiltModel:
    """An approximate environment model built from a case.

    Attributes
    ----------
    model : Environment
        Ḡ_apx (may be unstable).
    order : int
        Its state dimension n̄_apx.
    file : str or None
        The file it was read from, for ``kind = "file"``.
    warnings : list of str
    info : dict
        Kind-specific details merged into ``report.json``'s ``"model"`` (JSON-safe), e.g.
        ``{"identification": {...}}`` for ``kind = "identified"``.
    """

    model: Environment
    order: int
    file: str | None = None
    warnings: list[str] = field(default_factory=list)
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class ModelKind:
    """A registered kind of approximate environment model (``[model] kind = name``).

    Attributes
    ----------
    name : str
        The value of ``kind``.
    keys : tuple of str
        Keys allowed in ``[model]`` besides ``kind``.
    build : callable
        ``build(ctx: ModelContext) -> BuiltModel``; raise a RetrofitError naming the key on bad input.
    description : str
        One line, used in error messages and docs.
    """

    name: str
    keys: tuple[str, ...]
    build: Callable[[ModelContext], BuiltModel]
    description: str = ""


#: Registry of model kinds; add one with :func:`register_model_kind`.
MODEL_KINDS: dict[str, ModelKind] = {}


def register_model_kind(kind: ModelKind) -> None:
    """Add (or replace) a model kind in :data:`MODEL_KINDS`, e.g. an identified model."""
    MODEL_KINDS[kind.name] = kind


def _build_none(ctx: ModelContext) -> BuiltModel:
    order = ctx.integer("order", 0)
    if order != 0:
        raise ConfigError(f'{ctx.where("order")} = {order}: kind = "none" has order 0 (Ḡ_apx = 0); remove the key')
    d = ctx.subsystem.dims
    return BuiltModel(Environment.zero(d.v, d.w, name="no model (Ḡ_apx = 0)"), 0)


def _build_static(ctx: ModelContext) -> BuiltModel:
    env = ctx.require_environment()
    order = ctx.integer("order", 0)
    if order != 0:
        raise ConfigError(
            f'{ctx.where("order")} = {order}: a static model has order 0; use kind = "balanced_truncation" '
            "for a dynamic model"
        )
    return BuiltModel(static_model(env).model, 0)


def _build_balanced_truncation(ctx: ModelContext) -> BuiltModel:
    env = ctx.require_environment()
    if "order" not in ctx.table:
        raise ConfigError(
            f'{ctx.where("order")} is missing: kind = "balanced_truncation" needs an order from 0 to '
            f"{env.n_states} (the environment's state count)"
        )
    order = ctx.integer("order")
    if order > env.n_states:
        raise ConfigError(
            f"{ctx.where('order')} = {order} exceeds the environment's {env.n_states} states; "
            f"choose an order from 0 to {env.n_states}"
        )
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rm = balanced_truncation(env, order)
    return BuiltModel(rm.model, rm.order, warnings=list(rm.warnings))


def _build_file(ctx: ModelContext) -> BuiltModel:
    if "file" not in ctx.table:
        raise ConfigError(f'{ctx.where("file")} is missing: kind = "file" needs a file with arrays A, B, C, D')
    path = ctx.path("file")
    mats = load_matrices(path, ENVIRONMENT_ARRAYS)
    model = _environment_from(mats, _display(path))
    _ports(model, ctx.subsystem, _display(path))
    if "order" in ctx.table and ctx.integer("order") != model.n_states:
        raise ConfigError(
            f"{ctx.where('order')} = {ctx.table['order']} but {_display(path)} has {model.n_states} states; "
            "remove the key or fix it"
        )
    return BuiltModel(model, model.n_states, file=_display(path))


#: ``[model] method`` values of ``kind = "identified"`` and the keys each accepts (besides file, order, method).
IDENTIFIED_METHOD_KEYS: dict[str, tuple[str, ...]] = {
    "era": ("dc_constraint", "hold", "rcond"),
    "n4sid": ("dc_constraint", "hold"),
}
IDENTIFIED_KEYS = ("file", "order", "method", "dc_constraint", "hold", "rcond")
#: Leading singular values written to ``report.json``.
REPORTED_SINGULAR_VALUES = 12


def _finite(x) -> float | None:
    """A float for JSON, ``None`` for ``None``, NaN or inf (JSON has neither)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _choice(ctx: ModelContext, key: str, allowed: tuple[str, ...], default: str | None) -> str | None:
    if key not in ctx.table:
        return default
    v = ctx.table[key]
    if not isinstance(v, str) or v not in allowed:
        raise ConfigError(f"{ctx.where(key)} = {v!r} is unknown; use one of {', '.join(map(repr, allowed))}")
    return v


def _build_identified(ctx: ModelContext) -> BuiltModel:
    """``kind = "identified"``: Ḡ_apx identified from measured (w, v) in ``file`` (issue 6).

    Keys: ``file`` (``.npz`` with arrays w, v, dt and optionally feedthrough), ``order`` (≥ 1; absent:
    chosen from the singular values), ``method`` (``"era"`` default, ``"n4sid"``), ``dc_constraint``
    (``"momentum"``), ``hold`` (``"foh"`` default, ``"zoh"``) and, for ``era``, ``rcond``.  An unstable
    identified model is allowed (Theorem 3.3) and reported with a warning.
    """
    import warnings

    from retrofit_control.envmodels.identification import HOLDS
    from retrofit_control.errors import IdentificationError
    from retrofit_control.files.identification import identify_from_file

    if "file" not in ctx.table:
        raise ConfigError(
            f'{ctx.where("file")} is missing: kind = "identified" needs a data file (.npz with arrays w, v, dt)'
        )
    path = ctx.path("file")
    shown = _display(path)
    if path.suffix.lower() != ".npz":
        raise ConfigError(
            f"{ctx.where('file')} = {ctx.table['file']!r}: identification data must be a NumPy .npz file "
            "with arrays w, v, dt"
        )
    method = _choice(ctx, "method", tuple(IDENTIFIED_METHOD_KEYS), "era")
    for key in ctx.table:
        if key in IDENTIFIED_KEYS and key not in ("file", "order", "method", *IDENTIFIED_METHOD_KEYS[method]):
            raise ConfigError(
                f"{ctx.where(key)} is not used by method = {method!r}; remove it "
                f"(allowed with {method!r}: {', '.join(('file', 'order', 'method', *IDENTIFIED_METHOD_KEYS[method]))})"
            )
    order = ctx.integer("order")
    if order == 0:
        raise ConfigError(
            f"{ctx.where('order')} = 0: an identified model needs order ≥ 1; remove the key for automatic selection"
        )
    options: dict[str, Any] = {}
    dcc = _choice(ctx, "dc_constraint", ("momentum",), None)
    if dcc is not None:
        options["dc_constraint"] = dcc
    options["hold"] = _choice(ctx, "hold", HOLDS, "foh")
    rcond = ctx.positive("rcond")
    if rcond is not None:
        options["rcond"] = rcond
    d = ctx.subsystem.dims
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # recorded in ident.warnings and reported
        try:
            ident = identify_from_file(path, order=order, method=method, **options)
        except (InputFileError, DataError) as exc:
            msg = str(exc).replace(str(path), shown)
            raise type(exc)(msg if shown in msg else f"{shown}: {msg}") from exc
        except IdentificationError as exc:
            raise type(exc)(f"{ctx.where('kind')} = 'identified' ({shown}): {exc}") from exc
        except RetrofitError as exc:  # settings the data cannot support, e.g. an order above the Hankel rank
            raise ConfigError(f"{ctx.where('order' if 'order' in str(exc) else 'kind')} ({shown}): {exc}") from exc
    model = ident.model
    if (model.n_v, model.n_w) != (d.v, d.w):
        raise ShapeError(
            f"{shown}: w has {model.n_w} and v has {model.n_v} channel(s), but the subsystem has dim w = {d.w} "
            f"(rows of Gamma) and dim v = {d.v} (columns of L); record one column per signal"
        )
    max_real = spectral_abscissa(model.A) if model.n_states else None
    sv = np.asarray(ident.singular_values, dtype=float)
    info = {
        "identification": {
            "method": ident.method,
            "order_rule": ident.order_rule,
            "chosen_order": int(ident.chosen_order),
            "singular_values": [_finite(x) for x in sv[:REPORTED_SINGULAR_VALUES]],
            "stable": bool(ident.stable),
            "max_real": _finite(max_real),
            "fit": [_finite(x) for x in np.atleast_1d(ident.fit)],
            "fit_mean": _finite(np.mean(ident.fit)),
            "dt": float(ident.dt),
            "hold": ident.hold,
            "dc_constraint": ident.dc_constraint,
            "rcond": options.get("rcond"),
            "feedthrough_from_file": _has_feedthrough(path),
            "dropped_modes": int(ident.dropped_modes),
            "warnings": list(ident.warnings),
        }
    }
    return BuiltModel(model, model.n_states, file=shown, warnings=list(ident.warnings), info=info)


def _has_feedthrough(path: Path) -> bool:
    with np.load(path, allow_pickle=False) as f:
        return "feedthrough" in f.files


register_model_kind(ModelKind("none", ("order",), _build_none, "Ḡ_apx = 0, the output rectifier of Prop. 2.2"))
register_model_kind(ModelKind("static", ("order",), _build_static, "the feedthrough D of [environment]"))
register_model_kind(
    ModelKind("balanced_truncation", ("order",), _build_balanced_truncation, "balanced truncation of [environment]")
)
register_model_kind(ModelKind("file", ("file", "order"), _build_file, "arrays A, B, C, D from a file"))
register_model_kind(ModelKind("identified", IDENTIFIED_KEYS, _build_identified, "identified from measured w, v (issue 6)"))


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
    file : pathlib.Path or None
        For ``method = "file"``: arrays A, B, C, D of K̂, inputs ordered (ŷ, ŵ).
    """

    method: str
    alpha: float | None = None
    eps_n: float | None = None
    eps_x: float | None = None
    gap: float | None = None
    file: Path | None = None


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
    """

    path: Path
    subsystem: Subsystem
    environment: Environment | None
    model_kind: str
    model: BuiltModel
    module_controller: ModuleControllerSpec
    files: dict

    def where(self, table: str, key: str | None = None) -> str:
        """``"case.toml: [table] key"`` for messages."""
        return f"{_display(self.path)}: [{table}]" + (f" {key}" if key else "")


def _table(doc: dict, name: str, case_file: Path, *, required: bool) -> dict | None:
    if name not in doc:
        if required:
            raise ConfigError(f"{_display(case_file)}: the [{name}] table is missing")
        return None
    t = doc[name]
    if not isinstance(t, dict):
        raise ConfigError(f"{_display(case_file)}: {name} must be a table [{name}], got a {type(t).__name__}")
    return t


def _unknown(table: dict, allowed: tuple[str, ...], case_file: Path, name: str, context: str = "") -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(
                f"{_display(case_file)}: unknown key [{name}] {key}{context}; allowed keys are {', '.join(allowed)}"
            )


def _path_value(table: dict, key: str, case_file: Path, name: str) -> Path:
    if key not in table:
        raise ConfigError(f"{_display(case_file)}: [{name}] {key} is missing")
    v = table[key]
    if not isinstance(v, str) or not v:
        raise ConfigError(f"{_display(case_file)}: [{name}] {key} must be a file name (a string), got {v!r}")
    p = Path(v).expanduser()
    if not p.is_absolute():
        p = case_file.parent / p
    if p.suffix.lower() not in MATRIX_SUFFIXES:
        raise ConfigError(
            f"{_display(case_file)}: [{name}] {key} = {v!r}: unsupported file type; use a .npz or MATLAB .mat file"
        )
    if not p.is_file():
        raise InputFileError(f"{_display(case_file)}: [{name}] {key} = {v!r}: file not found ({_display(p)})")
    return p


def _int_value(table: dict, key: str, case_file: Path, name: str, default: int | None) -> int | None:
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ConfigError(f"{_display(case_file)}: [{name}] {key} must be a non-negative integer, got {v!r}")
    return v


def _positive(table: dict, key: str, case_file: Path, name: str, default: float, *, below: float | None = None) -> float:
    if key not in table:
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise ConfigError(f"{_display(case_file)}: [{name}] {key} must be a positive finite number, got {v!r}")
    if below is not None and v >= below:
        raise ConfigError(f"{_display(case_file)}: [{name}] {key} must be below {below}, got {v!r}")
    return float(v)


def _prefixed(prefix: str, exc: RetrofitError) -> RetrofitError:
    """``exc`` again (same type), its message prefixed with ``prefix`` unless it already starts with it."""
    msg = str(exc)
    return type(exc)(msg if msg.startswith(prefix) else f"{prefix}: {msg}")


def _subsystem_from(mats: dict, shown: str) -> Subsystem:
    return Subsystem(**{k: mats[k] for k in SUBSYSTEM_ARRAYS}, name=shown)


def _environment_from(mats: dict, shown: str) -> Environment:
    return Environment(mats["A"], mats["B"], mats["C"], mats["D"], name=shown)


def _ports(env: Environment, subsystem: Subsystem, shown: str) -> None:
    d = subsystem.dims
    if (env.n_v, env.n_w) != (d.v, d.w):
        raise ShapeError(
            f"{shown}: matrix D has shape {env.D.shape}, expected ({d.v}, {d.w}) = (dim v, dim w) of the "
            f"subsystem (columns of L, rows of Gamma)"
        )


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
    case_file = Path(path)
    shown = _display(case_file)
    if not case_file.is_file():
        raise InputFileError(f"{shown}: case file not found")
    try:
        with open(case_file, "rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{shown}: TOML syntax error: {exc}") from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{shown}: cannot read the case file ({exc})") from exc
    for key in doc:
        if key not in TABLES:
            raise ConfigError(f"{shown}: unknown table or key {key!r}; allowed tables are {', '.join(TABLES)}")

    # [subsystem]
    t_sub = _table(doc, "subsystem", case_file, required=True)
    _unknown(t_sub, SUBSYSTEM_KEYS, case_file, "subsystem")
    p_sub = _path_value(t_sub, "file", case_file, "subsystem")
    sub_shown = _display(p_sub)
    subsystem = _subsystem_from(load_matrices(p_sub, SUBSYSTEM_ARRAYS), sub_shown)

    # [environment]
    t_env = _table(doc, "environment", case_file, required=False)
    environment = None
    env_shown = None
    if t_env is not None:
        _unknown(t_env, ENVIRONMENT_KEYS, case_file, "environment")
        p_env = _path_value(t_env, "file", case_file, "environment")
        env_shown = _display(p_env)
        environment = _environment_from(load_matrices(p_env, ENVIRONMENT_ARRAYS), env_shown)
        _ports(environment, subsystem, env_shown)
        try:
            check_admissible(subsystem, environment)
        except RetrofitError as exc:
            raise _prefixed(f"{shown}: [environment] file", exc) from exc

    # [model]
    t_model = _table(doc, "model", case_file, required=True)
    kind = t_model.get("kind")
    if kind is None:
        raise ConfigError(f"{shown}: [model] kind is missing; use one of {', '.join(map(repr, MODEL_KINDS))}")
    if not isinstance(kind, str) or kind not in MODEL_KINDS:
        raise ConfigError(f"{shown}: [model] kind = {kind!r} is unknown; use one of {', '.join(map(repr, MODEL_KINDS))}")
    mk = MODEL_KINDS[kind]
    _unknown(t_model, ("kind", *mk.keys), case_file, "model", f" for kind = {kind!r}")
    built = mk.build(ModelContext(dict(t_model), case_file, subsystem, environment))

    # [module_controller]
    t_mc = _table(doc, "module_controller", case_file, required=False) or {}
    method = t_mc.get("method", "hinf")
    if not isinstance(method, str) or method not in METHOD_KEYS:
        raise ConfigError(
            f"{shown}: [module_controller] method = {method!r} is unknown; use one of {', '.join(map(repr, METHOD_KEYS))}"
        )
    _unknown(t_mc, ("method", *METHOD_KEYS[method]), case_file, "module_controller", f" for method = {method!r}")
    if method == "file":
        spec = ModuleControllerSpec(method, file=_path_value(t_mc, "file", case_file, "module_controller"))
    else:
        mc = "module_controller"
        spec = ModuleControllerSpec(
            method,
            alpha=_positive(t_mc, "alpha", case_file, mc, DEFAULT_ALPHA),
            eps_n=_positive(t_mc, "eps_n", case_file, mc, DEFAULT_EPS_N),
            eps_x=_positive(t_mc, "eps_x", case_file, mc, DEFAULT_EPS_X),
            gap=_positive(t_mc, "gap", case_file, mc, DEFAULT_GAP, below=1.0) if method == "hinf" else None,
        )
    return Case(
        path=case_file,
        subsystem=subsystem,
        environment=environment,
        model_kind=kind,
        model=built,
        module_controller=spec,
        files={"subsystem": sub_shown, "environment": env_shown},
    )


__all__ = [
    "MODEL_KINDS",
    "BuiltModel",
    "Case",
    "ModelContext",
    "ModelKind",
    "ModuleControllerSpec",
    "load_case",
    "load_matrices",
    "register_model_kind",
]
