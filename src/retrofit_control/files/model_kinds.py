"""Model kinds of a case file: how ``[model] kind = ...`` builds the approximate environment model Ḡ_apx.

Kinds are looked up in :data:`MODEL_KINDS` by :func:`retrofit_control.files.case.load_case`;
:func:`register_model_kind` adds one without touching the parser (``kind = "identified"`` below is
registered this way)::

    def build_mine(ctx: ModelContext) -> BuiltModel:
        data = ctx.path("data")                 # [model] data = "measurements.npz", checked to exist
        order = ctx.integer("order", 4)
        model = ...                             # an Environment w -> v with ctx.subsystem's ports
        return BuiltModel(model, model.n_states, file=str(data), info={"mine": {"order": order}})

    register_model_kind(ModelKind("mine", ("data", "order"), build_mine, "my model from data"))

Built-in kinds: ``"none"`` (Ḡ_apx = 0), ``"static"``, ``"balanced_truncation"``, ``"dc_matched"`` and
``"grounded"`` (from ``[environment]``, Section 3), ``"file"`` (arrays A, B, C, D) and ``"identified"``
(from measured w, v).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from retrofit_control.defaults import RANGES
from retrofit_control.envmodels.reduction import (
    GROUNDED_MARGIN,
    balanced_truncation,
    dc_matched_reduction,
    grounded_reduction,
    static_model,
)
from retrofit_control.errors import ConfigError, DataError, InputFileError, ParameterError, RetrofitError, ShapeError
from retrofit_control.files.matrices import load_environment
from retrofit_control.files.paths import display_path
from retrofit_control.files.toml_values import int_value, path_value, positive_value
from retrofit_control.linalg.checks import finite_or_none, number_in_range
from retrofit_control.linalg.stability import is_hurwitz, spectral_abscissa
from retrofit_control.model.systems import Environment, Subsystem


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
        The subsystem G.
    environment : Environment or None
        Ḡ from ``[environment]``, when given.
    """

    table: dict
    case_file: Path
    subsystem: Subsystem
    environment: Environment | None

    def where(self, key: str) -> str:
        """``"case.toml: [model] key"`` for messages.

        Parameters
        ----------
        key : str
            The key of ``[model]``.
        """
        return f"{display_path(self.case_file)}: [model] {key}"

    def path(self, key: str) -> Path:
        """The file named by ``key``, resolved relative to the case file.

        Parameters
        ----------
        key : str
            The key of ``[model]`` that names a file.
        """
        return path_value(self.table, key, self.case_file, "model")

    def integer(self, key: str, default: int | None = None) -> int | None:
        """A non-negative integer value.

        Parameters
        ----------
        key : str
            The key of ``[model]``.
        default : int, optional
            Value when the key is absent.
        """
        return int_value(self.table, key, self.case_file, "model", default)

    def positive(self, key: str, default: float | None = None, bounds: tuple[float, float] | None = None) -> float | None:
        """A positive finite number (in ``bounds`` when given).

        Parameters
        ----------
        key : str
            The key of ``[model]``.
        default : float, optional
            Value when the key is absent.
        bounds : (lo, hi), optional
            The usable range (:data:`retrofit_control.defaults.RANGES`).
        """
        if key not in self.table:
            return default
        return positive_value(self.table, key, self.case_file, "model", 1.0, bounds=bounds)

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


#: The usable range of ``[model] margin`` of ``kind = "grounded"`` (σ in rad/s).
MARGIN_RANGE = (1e-6, 1e3)

#: Registry of model kinds; add one with :func:`register_model_kind`.
MODEL_KINDS: dict[str, ModelKind] = {}


def register_model_kind(kind: ModelKind) -> None:
    """Add (or replace) a model kind in :data:`MODEL_KINDS`, e.g. an identified model.

    Parameters
    ----------
    kind : ModelKind
        The kind: its name, keys and builder.
    """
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


def _reduction_order(ctx: ModelContext, env: Environment) -> int:
    """``[model] order`` of a reduction of ``[environment]``: required, from 0 to the environment's states."""
    kind = ctx.table.get("kind")
    if "order" not in ctx.table:
        raise ConfigError(
            f'{ctx.where("order")} is missing: kind = "{kind}" needs an order from 0 to '
            f"{env.n_states} (the environment's state count)"
        )
    order = ctx.integer("order")
    if order > env.n_states:
        raise ConfigError(
            f"{ctx.where('order')} = {order} exceeds the environment's {env.n_states} states; "
            f"choose an order from 0 to {env.n_states}"
        )
    return order


def _build_balanced_truncation(ctx: ModelContext) -> BuiltModel:
    env = ctx.require_environment()
    order = _reduction_order(ctx, env)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rm = balanced_truncation(env, order)
    return BuiltModel(rm.model, rm.order, warnings=list(rm.warnings))


def _unstable_environment(ctx: ModelContext) -> ConfigError:
    return ConfigError(
        f"{ctx.where('kind')} = {ctx.table.get('kind')!r} needs a stable [environment] (the singular-perturbation "
        'approximation matches Ḡ(0), which an unstable Ḡ does not have); use kind = "balanced_truncation"'
    )


def _build_dc_matched(ctx: ModelContext) -> BuiltModel:
    """``kind = "dc_matched"``: the singular-perturbation approximation of ``[environment]`` (Ḡ_apx(0) = Ḡ(0))."""
    env = ctx.require_environment()
    order = _reduction_order(ctx, env)
    if env.n_states and not is_hurwitz(env.A):
        raise _unstable_environment(ctx)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rm = dc_matched_reduction(env, order)
    return BuiltModel(rm.model, rm.order, warnings=list(rm.warnings))


def _build_grounded(ctx: ModelContext) -> BuiltModel:
    """``kind = "grounded"``: the DC-matched model with the rank-one ΔD that makes G⁺ Hurwitz with abscissa −σ.

    Keys: ``order`` (required) and ``margin`` (σ in rad/s, default
    :data:`~retrofit_control.envmodels.reduction.GROUNDED_MARGIN`).  ``report.json``'s ``"model"`` gains
    ``"grounded"``: the margin, ΔD, its norm, the modes moved and G⁺'s verified abscissa bound.
    """
    env = ctx.require_environment()
    order = _reduction_order(ctx, env)
    margin = ctx.positive("margin", GROUNDED_MARGIN, bounds=MARGIN_RANGE)
    if env.n_states and not is_hurwitz(env.A):
        raise _unstable_environment(ctx)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            rm = grounded_reduction(env, order, ctx.subsystem, margin=margin)
        except ParameterError as exc:
            key = "margin" if "margin" in ctx.table else "kind"
            raise ConfigError(f"{ctx.where(key)} = {ctx.table[key]!r}: {exc}") from exc
    dD = np.asarray(rm.correction, dtype=float)
    verdict = rm.plus_verdict
    info = {
        "grounded": {
            "margin": float(rm.margin),
            "correction": [[float(x) for x in row] for row in dD],
            "correction_norm": float(np.linalg.norm(dD)),
            "moved_modes": [[float(z.real), float(z.imag)] for z in rm.moved],
            "plus_abscissa_upper": finite_or_none(verdict.upper) if verdict is not None else None,
        }
    }
    return BuiltModel(rm.model, rm.order, warnings=list(rm.warnings), info=info)


def _build_file(ctx: ModelContext) -> BuiltModel:
    if "file" not in ctx.table:
        raise ConfigError(f'{ctx.where("file")} is missing: kind = "file" needs a file with arrays A, B, C, D')
    path = ctx.path("file")
    model = load_environment(path, ctx.subsystem)
    if "order" in ctx.table and ctx.integer("order") != model.n_states:
        raise ConfigError(
            f"{ctx.where('order')} = {ctx.table['order']} but {display_path(path)} has {model.n_states} states; "
            "remove the key or fix it"
        )
    return BuiltModel(model, model.n_states, file=display_path(path))


#: ``[model] method`` values of ``kind = "identified"`` and the keys each accepts (besides file, order, method).
IDENTIFIED_METHOD_KEYS: dict[str, tuple[str, ...]] = {
    "era": ("dc_constraint", "hold", "rcond", "arx_order", "horizon"),
    "n4sid": ("dc_constraint", "hold", "horizon"),
}
IDENTIFIED_KEYS = ("file", "order", "method", "dc_constraint", "hold", "rcond", "arx_order", "horizon")
#: ``[model] dc_constraint`` values of ``kind = "identified"`` (the identification can redo these from the data alone).
IDENTIFIED_DC_CONSTRAINTS = ("momentum",)
#: Leading singular values written to ``report.json``.
REPORTED_SINGULAR_VALUES = 12


def _choice(ctx: ModelContext, key: str, allowed: tuple[str, ...], default: str | None) -> str | None:
    if key not in ctx.table:
        return default
    v = ctx.table[key]
    if not isinstance(v, str) or v not in allowed:
        raise ConfigError(f"{ctx.where(key)} = {v!r} is unknown; use one of {', '.join(map(repr, allowed))}")
    return v


def _build_identified(ctx: ModelContext) -> BuiltModel:
    """``kind = "identified"``: Ḡ_apx identified from measured (w, v) in ``file``.

    Keys: ``file`` (``.npz`` with arrays w, v, dt and optionally feedthrough), ``order`` (≥ 1; absent:
    chosen from the singular values), ``method`` (``"era"`` default, ``"n4sid"``), ``dc_constraint``
    (``"momentum"``), ``hold`` (``"foh"`` default, ``"zoh"``), ``horizon`` and, for ``era``, ``rcond`` and
    ``arx_order`` (each in its range of :data:`retrofit_control.defaults.RANGES`).  An unstable
    identified model is allowed (Theorem 3.3) and reported with a warning.
    """
    import warnings

    from retrofit_control.envmodels.identification import HOLDS
    from retrofit_control.errors import IdentificationError
    from retrofit_control.files.identification import has_feedthrough, identify_from_file

    if "file" not in ctx.table:
        raise ConfigError(
            f'{ctx.where("file")} is missing: kind = "identified" needs a data file (.npz with arrays w, v, dt)'
        )
    path = ctx.path("file")
    shown = display_path(path)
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
    dcc = _choice(ctx, "dc_constraint", IDENTIFIED_DC_CONSTRAINTS, None)
    if dcc is not None:
        options["dc_constraint"] = dcc
    options["hold"] = _choice(ctx, "hold", HOLDS, "foh")
    rcond = ctx.positive("rcond", bounds=RANGES["rcond"])
    if rcond is not None:
        options["rcond"] = rcond
    for key in ("arx_order", "horizon", "order"):
        value = ctx.integer(key)
        if value is not None:
            number_in_range(value, key, RANGES[key], owner=f"{display_path(ctx.case_file)}: [model] ", integer=True,
                            error=ConfigError)
            if key != "order":
                options[key] = value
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
            "singular_values": [finite_or_none(x) for x in sv[:REPORTED_SINGULAR_VALUES]],
            "stable": bool(ident.stable),
            "max_real": finite_or_none(max_real),
            "fit": [finite_or_none(x) for x in np.atleast_1d(ident.fit)],
            "fit_mean": finite_or_none(np.mean(ident.fit)),
            "dt": float(ident.dt),
            "hold": ident.hold,
            "dc_constraint": ident.dc_constraint,
            "rcond": options.get("rcond"),
            "feedthrough_from_file": has_feedthrough(path),
            "dropped_modes": int(ident.dropped_modes),
            "warnings": list(ident.warnings),
        }
    }
    return BuiltModel(model, model.n_states, file=shown, warnings=list(ident.warnings), info=info)


register_model_kind(ModelKind("none", ("order",), _build_none, "Ḡ_apx = 0, the output rectifier of Prop. 2.2"))
register_model_kind(ModelKind("static", ("order",), _build_static, "the feedthrough D of [environment]"))
register_model_kind(
    ModelKind("balanced_truncation", ("order",), _build_balanced_truncation, "balanced truncation of [environment]")
)
register_model_kind(
    ModelKind("dc_matched", ("order",), _build_dc_matched, "singular-perturbation (DC-matched) reduction of [environment]")
)
register_model_kind(
    ModelKind(
        "grounded", ("order", "margin"), _build_grounded,
        "DC-matched reduction of [environment] with D corrected so that G⁺ has spectral abscissa −margin",
    )
)  # fmt: skip
register_model_kind(ModelKind("file", ("file", "order"), _build_file, "arrays A, B, C, D from a file"))
register_model_kind(ModelKind("identified", IDENTIFIED_KEYS, _build_identified, "identified from measured w, v"))


__all__ = [
    "IDENTIFIED_KEYS",
    "IDENTIFIED_METHOD_KEYS",
    "MARGIN_RANGE",
    "MODEL_KINDS",
    "BuiltModel",
    "ModelContext",
    "ModelKind",
    "register_model_kind",
]
