"""Case files of a network with several operators: one ``[[operator]]`` table per subsystem.

A single-subsystem case (:mod:`retrofit_control.files.case`) is unchanged; a file with ``[[operator]]``
tables describes N ≥ 2 subsystems, each with its own model and module controller, and optionally the
rest of the network:

.. code-block:: toml

    [rest]                        # optional: the rest of the network, used only to evaluate
    file = "rest.npz"             # arrays A, B, C, D of w = (w_1, …, w_N) -> v = (v_1, …, v_N), operator order

    [[operator]]
    name = "west"                 # optional (default G1, G2, …); unique; letters, digits, _ - .
    subsystem = "west.npz"        # arrays A, B, L, W, Gamma, S, C of G_i (eq. timesys)
    [operator.model]              # Ḡ_apx,i: the same kinds as [model] of a single case
    kind = "balanced_truncation"  # of Ḡ_i, derived from [rest] and the other subsystems
    order = 8
    [operator.module_controller]  # the same keys as [module_controller] of a single case
    method = "hinf"
    alpha = 0.2

    [[operator]]
    name = "east"
    subsystem = "east.npz"
    [operator.model]
    kind = "none"

Each operator's model kinds see only that operator: its subsystem G_i and, for the kinds computed from
the true environment (``static``, ``balanced_truncation``), Ḡ_i derived from ``[rest]`` and the other
subsystems without controllers (:meth:`~retrofit_control.model.multi.MultiNetwork.environment_of`).
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path

from retrofit_control.defaults import ALPHA, EPS_N, EPS_X, GAP
from retrofit_control.errors import ConfigError, InadmissibleEnvironmentError, InputFileError, RetrofitError, prefixed
from retrofit_control.files.case import METHOD_KEYS, ModuleControllerSpec, read_case_toml
from retrofit_control.files.matrices import load_matrices, load_subsystem
from retrofit_control.files.model_kinds import MODEL_KINDS, BuiltModel, ModelContext
from retrofit_control.files.paths import display_path
from retrofit_control.files.toml_values import path_value, positive_value, reject_unknown_keys, table_value
from retrofit_control.model.interconnect import check_admissible
from retrofit_control.model.multi import MultiNetwork
from retrofit_control.model.systems import Environment, Subsystem

#: Top-level keys of a multi-operator case file.
MULTI_TABLES = ("rest", "operator")
#: Keys of one ``[[operator]]`` table.
OPERATOR_KEYS = ("name", "subsystem", "model", "module_controller")
#: An operator's name: it becomes part of file names (``controller_<name>.npz``) and of ``--controller NAME=FILE``,
#: so only ASCII letters, digits, ``_``, ``-`` and ``.`` (those two not first), 1 to 64 characters.
OPERATOR_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


@dataclass(frozen=True)
class OperatorModelContext(ModelContext):
    """:class:`~retrofit_control.files.model_kinds.ModelContext` of one operator: messages name the operator.

    Attributes
    ----------
    table : dict
        The ``[operator.model]`` table as read (``kind`` included).
    case_file : pathlib.Path
        The case file (paths in the table are relative to its folder).
    subsystem : Subsystem
        The operator's subsystem G_i.
    environment : Environment or None
        Ḡ_i derived from ``[rest]`` and the other subsystems without controllers (``None`` without ``[rest]``).
    operator : str
        The operator's name, used in messages.
    """

    operator: str = ""

    def where(self, key: str) -> str:
        """``"case.toml: [[operator]] west: [model] key"`` for messages.

        Parameters
        ----------
        key : str
            The key of ``[operator.model]``.

        Returns
        -------
        str
        """
        return f"{display_path(self.case_file)}: [[operator]] {self.operator}: [model] {key}"

    def require_environment(self) -> Environment:
        """Ḡ_i, or a :class:`ConfigError` saying that this kind needs ``[rest]``."""
        if self.environment is None:
            raise ConfigError(
                f"{self.where('kind')} = {self.table.get('kind')!r} is computed from the true environment of the "
                'operator, but the case has no [rest] table; add one or use kind = "file", "identified" or "none"'
            )
        return self.environment


@dataclass(frozen=True, eq=False)
class OperatorCase:
    """One ``[[operator]]`` table, validated.

    Attributes
    ----------
    name : str
    subsystem : Subsystem
        G_i.
    model_kind : str
    model : BuiltModel
        Ḡ_apx,i.
    module_controller : ModuleControllerSpec
    file : str
        The subsystem file as shown in messages.
    """

    name: str
    subsystem: Subsystem
    model_kind: str
    model: BuiltModel
    module_controller: ModuleControllerSpec
    file: str


@dataclass(frozen=True, eq=False)
class MultiCase:
    """A validated multi-operator case file.

    Attributes
    ----------
    path : pathlib.Path
    operators : tuple of OperatorCase
    rest : Environment or None
        The rest of the network, checked admissible (the network without control is stable).
    network : MultiNetwork or None
        The subsystems with ``rest`` (``None`` without ``[rest]``).
    rest_file : str or None
    """

    path: Path
    operators: tuple[OperatorCase, ...]
    rest: Environment | None
    network: MultiNetwork | None
    rest_file: str | None

    @property
    def names(self) -> tuple[str, ...]:
        """Operator names, in file order."""
        return tuple(op.name for op in self.operators)

    @property
    def subsystems(self) -> tuple[Subsystem, ...]:
        """G_1 … G_N."""
        return tuple(op.subsystem for op in self.operators)


def is_multi_case(path: str | os.PathLike) -> bool:
    """True when ``path`` is a readable TOML file with ``[[operator]]`` tables (else a single case, or bad input
    that :func:`~retrofit_control.files.case.load_case` reports).

    Parameters
    ----------
    path : path-like
        The case file.

    Returns
    -------
    bool
    """
    try:
        if not Path(path).is_file():  # a FIFO, device or folder is refused by load_case, never opened here
            return False
        return "operator" in read_case_toml(Path(path))
    except (OSError, TypeError, RetrofitError):
        return False


def _module_controller(t_mc: dict, case_file: Path, table: str) -> ModuleControllerSpec:
    shown = display_path(case_file)
    method = t_mc.get("method", "hinf")
    if not isinstance(method, str) or method not in METHOD_KEYS:
        allowed = ", ".join(map(repr, METHOD_KEYS))
        raise ConfigError(f"{shown}: [{table}] method = {method!r} is unknown; use one of {allowed}")
    reject_unknown_keys(t_mc, ("method", *METHOD_KEYS[method]), case_file, table, f" for method = {method!r}")
    if method == "file":
        return ModuleControllerSpec(method, file=path_value(t_mc, "file", case_file, table))
    return ModuleControllerSpec(
        method,
        alpha=positive_value(t_mc, "alpha", case_file, table, ALPHA),
        eps_n=positive_value(t_mc, "eps_n", case_file, table, EPS_N),
        eps_x=positive_value(t_mc, "eps_x", case_file, table, EPS_X),
        gap=positive_value(t_mc, "gap", case_file, table, GAP, below=1.0) if method == "hinf" else None,
    )


def load_multi_case(path: str | os.PathLike) -> MultiCase:
    """Read and validate a multi-operator case file (see the module docstring).

    Parameters
    ----------
    path : path-like

    Returns
    -------
    MultiCase

    Raises
    ------
    InputFileError
        The case file or a file it names is missing or unreadable.
    ConfigError
        TOML syntax, unknown tables or keys, fewer than two operators, duplicate names, bad values.
    ShapeError, NonFiniteError
        A matrix has the wrong shape (e.g. [rest] does not map Σ dim w_i to Σ dim v_i) or NaN/inf.
    InadmissibleEnvironmentError
        The network without control is unstable with [rest].
    """
    case_file = Path(path)
    shown = display_path(case_file)
    if not case_file.is_file():
        raise InputFileError(f"{shown}: case file not found")
    doc = read_case_toml(case_file)
    for key in doc:
        if key not in MULTI_TABLES:
            raise ConfigError(
                f"{shown}: unknown table or key {key!r} in a case with [[operator]] tables; allowed are [rest] and "
                "[[operator]] (each with subsystem, [operator.model], [operator.module_controller])"
            )
    ops = doc.get("operator")
    if not isinstance(ops, list) or not all(isinstance(t, dict) for t in ops):
        raise ConfigError(f"{shown}: operator must be an array of tables [[operator]], got {type(ops).__name__}")
    if len(ops) < 2:
        raise ConfigError(f"{shown}: a case with [[operator]] tables needs at least two; for one subsystem use [subsystem]")
    names: list[str] = []
    subs: list[Subsystem] = []
    files: list[str] = []
    for k, t in enumerate(ops):
        label = f"[[operator]] {k + 1}"
        for key in t:
            if key not in OPERATOR_KEYS:
                raise ConfigError(f"{shown}: {label}: unknown key {key!r}; allowed keys are {', '.join(OPERATOR_KEYS)}")
        name = t.get("name", f"G{k + 1}")
        if not isinstance(name, str) or not OPERATOR_NAME.fullmatch(name):
            raise ConfigError(
                f"{shown}: {label}: name = {name!r}: an operator's name becomes part of file names "
                "(controller_<name>.npz), so it may hold only letters A-Z a-z, digits, '_', '-' and '.' ('-' and '.' "
                "not first), 1 to 64 characters, e.g. name = \"west\""
            )
        if name in names:
            raise ConfigError(f"{shown}: {label}: name = {name!r} must be a name not used by another operator")
        names.append(name)
        p_sub = path_value(t, "subsystem", case_file, f"operator {name}")
        files.append(display_path(p_sub))
        sub = load_subsystem(p_sub)
        subs.append(Subsystem(sub.A, sub.B, sub.L, sub.W, sub.Gamma, sub.S, sub.C, name=name))
    t_rest = table_value(doc, "rest", case_file, required=False)
    rest = network = None
    rest_file = None
    if t_rest is not None:
        reject_unknown_keys(t_rest, ("file",), case_file, "rest")
        p_rest = path_value(t_rest, "file", case_file, "rest")
        rest_file = display_path(p_rest)
        mats = load_matrices(p_rest, ("A", "B", "C", "D"))
        try:
            rest = Environment(mats["A"], mats["B"], mats["C"], mats["D"], name=rest_file)
            network = MultiNetwork(tuple(subs), rest, tuple(names))
        except RetrofitError as exc:
            raise prefixed(f"{shown}: [rest] file = {rest_file}", exc) from exc
        adm = check_admissible(network.stacked(), rest, raise_error=False)
        if not adm.admissible:
            raise InadmissibleEnvironmentError(
                f"{shown}: [rest] file = {rest_file}: the network without control is unstable (largest real part "
                f"{adm.max_real:.3g}); retrofit control needs a stable pre-existing network (Definition 2.1)"
            )
    operators = []
    for k, t in enumerate(ops):
        name, G = names[k], subs[k]
        env = network.environment_of(k) if network is not None else None
        t_model = t.get("model")
        if not isinstance(t_model, dict):
            raise ConfigError(f"{shown}: [[operator]] {name}: the [operator.model] table is missing (kind = ...)")
        kind = t_model.get("kind")
        if not isinstance(kind, str) or kind not in MODEL_KINDS:
            raise ConfigError(
                f"{shown}: [[operator]] {name}: [model] kind = {kind!r} is unknown or missing; use one of "
                f"{', '.join(map(repr, MODEL_KINDS))}"
            )
        mk = MODEL_KINDS[kind]
        reject_unknown_keys(t_model, ("kind", *mk.keys), case_file, f"operator.model of {name}", f" for kind = {kind!r}")
        built = mk.build(OperatorModelContext(dict(t_model), case_file, G, env, operator=name))
        t_mc = t.get("module_controller", {})
        if not isinstance(t_mc, dict):
            raise ConfigError(
                f"{shown}: [[operator]] {name}: module_controller must be a table [operator.module_controller]"
            )
        spec = _module_controller(t_mc, case_file, f"operator.module_controller of {name}")
        operators.append(OperatorCase(name, G, kind, built, spec, files[k]))
    return MultiCase(case_file, tuple(operators), rest, network, rest_file)


__all__ = ["MULTI_TABLES", "OPERATOR_KEYS", "OPERATOR_NAME", "MultiCase", "OperatorCase", "OperatorModelContext",
           "is_multi_case", "load_multi_case"]
