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

The ``[model]`` kinds live in :mod:`retrofit_control.files.model_kinds` (:data:`MODEL_KINDS`,
extensible with :func:`~retrofit_control.files.model_kinds.register_model_kind`); the matrix files are
read by :mod:`retrofit_control.files.matrices` and the TOML values checked by
:mod:`retrofit_control.files.toml_values`.
"""

from __future__ import annotations

import os
import tomllib
from dataclasses import dataclass
from pathlib import Path

from retrofit_control.defaults import ALPHA, EPS_N, EPS_X, GAP
from retrofit_control.errors import ConfigError, InputFileError, RetrofitError, prefixed
from retrofit_control.files.matrices import load_environment, load_subsystem
from retrofit_control.files.model_kinds import MODEL_KINDS, BuiltModel, ModelContext
from retrofit_control.files.paths import display_path
from retrofit_control.files.toml_values import path_value, positive_value, reject_unknown_keys, table_value
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.systems import Environment, Subsystem

TABLES = ("subsystem", "environment", "model", "module_controller")
SUBSYSTEM_KEYS = ("file",)
ENVIRONMENT_KEYS = ("file",)
#: Keys allowed in ``[module_controller]`` for each method (besides ``method``).
METHOD_KEYS: dict[str, tuple[str, ...]] = {
    "hinf": ("alpha", "eps_n", "eps_x", "gap"),
    "h2": ("alpha", "eps_n", "eps_x"),
    "file": ("file",),
}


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
    case_file = Path(path)
    shown = display_path(case_file)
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
    t_sub = table_value(doc, "subsystem", case_file, required=True)
    reject_unknown_keys(t_sub, SUBSYSTEM_KEYS, case_file, "subsystem")
    p_sub = path_value(t_sub, "file", case_file, "subsystem")
    sub_shown = display_path(p_sub)
    subsystem = load_subsystem(p_sub)

    # [environment]
    t_env = table_value(doc, "environment", case_file, required=False)
    environment = None
    env_shown = None
    if t_env is not None:
        reject_unknown_keys(t_env, ENVIRONMENT_KEYS, case_file, "environment")
        p_env = path_value(t_env, "file", case_file, "environment")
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
    if method == "file":
        spec = ModuleControllerSpec(method, file=path_value(t_mc, "file", case_file, "module_controller"))
    else:
        mc = "module_controller"
        spec = ModuleControllerSpec(
            method,
            alpha=positive_value(t_mc, "alpha", case_file, mc, ALPHA),
            eps_n=positive_value(t_mc, "eps_n", case_file, mc, EPS_N),
            eps_x=positive_value(t_mc, "eps_x", case_file, mc, EPS_X),
            gap=positive_value(t_mc, "gap", case_file, mc, GAP, below=1.0) if method == "hinf" else None,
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
    "Case",
    "ModuleControllerSpec",
    "load_case",
]
