"""Data model: the subsystem G, its environment Ḡ and the pre-existing system (eq. prefed, timesys).

``Subsystem``   ẋ = A x + B u + L v + W d,  w = Γ x,  z = S x,  y = C x      (eq. timesys)
``Environment`` v = Ḡ w, realized as ẋₑ = Aₑ xₑ + Bₑ w, v = Cₑ xₑ + Dₑ w, or static v = Dₑ w.
The same ``Environment`` type holds an approximate model Ḡ_apx, which need not be stable.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from retrofit_control.errors import ShapeError
from retrofit_control.linalg.checks import as_matrix, expect_shape, expect_type
from retrofit_control.linalg.lti import LTI, describe_ports, short_names
from retrofit_control.linalg.scaling import balanced
from retrofit_control.model.signals import is_identity, match_signals

SUBSYSTEM_INPUTS = ("v", "d", "u")
SUBSYSTEM_OUTPUTS = ("w", "z", "y")


@dataclass(frozen=True)
class Dims:
    """Sizes of a subsystem's state and signals, eq. (timesys).

    Attributes
    ----------
    x : int
        States of G.
    u, v, d : int
        Inputs: control, interconnection from Ḡ, disturbance.
    w, z, y : int
        Outputs: interconnection to Ḡ, performance, measurement.
    """

    x: int
    u: int
    v: int
    d: int
    w: int
    z: int
    y: int

    def as_dict(self) -> dict[str, int]:
        """The sizes as a JSON-ready ``{"x": …, "u": …, …}``, in the order x, u, v, d, w, z, y."""
        return dataclasses.asdict(self)


@dataclass(frozen=True, eq=False)
class Subsystem:
    """The subsystem of interest G (eq. timesys).

    Parameters
    ----------
    A : array_like, (n, n)
    B : array_like, (n, m_u)   control input u
    L : array_like, (n, m_v)   interconnection input v (from the environment)
    W : array_like, (n, m_d)   disturbance d
    Gamma : array_like, (m_w, n)  interconnection output w (to the environment)
    S : array_like, (p_z, n)   performance output z
    C : array_like, (p_y, n)   measurement y
    name : str
        Used in error messages.
    labels : mapping, optional
        Signal names by group, e.g. ``{"u": ["f2", "f3"], "y": ["theta2", "theta3"]}``; a group left out
        gets the default names ``u[0]``, ``u[1]``, ….  Kept by :meth:`to_statespace` and by everything
        built from G (controllers, closed loops).  :meth:`from_statespace` fills them from the
        :class:`control.StateSpace`.

    Attributes
    ----------
    labels : dict
        Names of every group ``v, d, u, w, z, y`` (tuples of str).
    """

    A: np.ndarray
    B: np.ndarray
    L: np.ndarray
    W: np.ndarray
    Gamma: np.ndarray
    S: np.ndarray
    C: np.ndarray
    name: str = "subsystem"
    labels: Mapping[str, Sequence[str]] | None = None

    def __post_init__(self) -> None:
        expect_type(self.name, str, "name", owner="Subsystem")
        owner = self.name
        mats = {k: as_matrix(getattr(self, k), k, owner=owner) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}
        for k in ("Gamma", "S", "C"):  # a 1-D output matrix of n entries is one output (a row), not a column
            if np.ndim(getattr(self, k)) == 1 and mats[k].size and mats[k].size == mats["A"].shape[0]:
                mats[k] = mats[k].reshape(1, -1)
        A = mats["A"]
        if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
            raise ShapeError(f"{owner}: matrix A has shape {A.shape}; it must be square and non-empty (n × n)")
        n = A.shape[0]
        given = dict(self.labels or {}) if isinstance(self.labels, Mapping) else {}
        for k, group in (("B", "u"), ("L", "v"), ("W", "d")):
            M = mats[k]
            if M.size == 0:
                M = M.reshape(n, 0)
            if M.shape[0] != n:  # the shape expected: n rows, and as many columns as the group has signals
                transposed = M.shape[1] == n
                cols = len(given[group]) if group in given else (M.shape[0] if transposed else M.shape[1])
                raise ShapeError(
                    f"{owner}: matrix {k} has shape {M.shape}, expected ({n}, {cols}): {k} needs n = {n} rows (the "
                    f"states of A), one column per {group} signal" + ("; did you pass its transpose?" if transposed else "")
                )
            mats[k] = M
        for k in ("Gamma", "S", "C"):
            M = mats[k]
            if M.size == 0:
                M = M.reshape(0, n)
            if M.shape[0] == n and M.shape[1] != n:
                raise ShapeError(
                    f"{owner}: matrix {k} has shape {M.shape}, expected (outputs, {n}); did you pass its transpose?"
                )
            expect_shape(M, (M.shape[0], n), k, owner=owner, hint=f"{k} needs n = {n} columns, one row per output")
            mats[k] = M
        for k, M in mats.items():
            object.__setattr__(self, k, M)
        object.__setattr__(self, "labels", _check_labels(self.labels, self.dims, owner))

    def __repr__(self) -> str:
        """Name, sizes and signal names of each group, never the matrices (``G.A``, … hold those)."""

        def groups(keys: tuple[str, ...]) -> str:
            return ", ".join(f"{g}: {len(self.labels[g])}" + (f" ({short_names(self.labels[g])})" if self.labels[g] else "")
                             for g in keys)  # fmt: skip

        return (f"<Subsystem {self.name!r}: {self.n} states; inputs {groups(SUBSYSTEM_INPUTS)}; "
                f"outputs {groups(SUBSYSTEM_OUTPUTS)}>")

    # ------------------------------------------------------------------ sizes
    @property
    def n(self) -> int:
        """State dimension of G."""
        return self.A.shape[0]

    @property
    def dims(self) -> Dims:
        """Sizes of the state and the signals (x, u, v, d, w, z, y)."""
        return Dims(
            x=self.n,
            u=self.B.shape[1],
            v=self.L.shape[1],
            d=self.W.shape[1],
            w=self.Gamma.shape[0],
            z=self.S.shape[0],
            y=self.C.shape[0],
        )

    # ------------------------------------------------------------ port checks
    def check_environment(self, environment: Environment, *, source: str | None = None) -> None:
        """Raise :class:`ShapeError` unless ``environment`` maps w of G to v of G (eq. envsys).

        Parameters
        ----------
        environment : Environment
            Ḡ or a model Ḡ_apx of it.
        source : str, optional
            What to name in the message (a file, a table); default the environment's name.
        """
        d = self.dims
        owner = source or environment.name
        if (environment.n_v, environment.n_w) != (d.v, d.w):
            raise ShapeError(
                f"{owner}: maps {environment.n_w} w signals to {environment.n_v} v signals, "
                f"but {self.name} has dim w = {d.w} (rows of Gamma) and dim v = {d.v} (columns of L); "
                f"its D must have shape ({d.v}, {d.w})"
            )
        _same_order(environment.labels[0], self.labels["w"], "inputs (w)", owner, f"the w signals of {self.name}")
        _same_order(environment.labels[1], self.labels["v"], "outputs (v)", owner, f"the v signals of {self.name}")

    def check_controller(self, controller: LTI, *, source: str | None = None) -> None:
        """Raise :class:`ShapeError` unless ``controller`` maps (y, w, v) of G to u of G (eq. contime).

        Parameters
        ----------
        controller : LTI
            The controller u = K(y, w, v), inputs ordered (y, w, v).
        source : str, optional
            What to name in the message (a file); default ``"controller"``.
        """
        d = self.dims
        size = d.y + d.w + d.v
        if controller.n_inputs != size or controller.n_outputs != d.u:
            raise ShapeError(
                f"{source or 'controller'}: maps {controller.n_inputs} inputs to {controller.n_outputs} outputs "
                f"(D has shape {controller.D.shape}); it must map (y, w, v) of size {d.y} + {d.w} + {d.v} = {size} "
                f"to u of size {d.u} (inputs ordered y, w, v; D must be {d.u} × {size})"
            )
        owner = source or "controller"
        _same_order(controller.inputs, self.names("y", "w", "v"), "inputs", owner, f"the (y, w, v) signals of {self.name}")
        _same_order(controller.outputs, self.labels["u"], "outputs", owner, f"the u signals of {self.name}")

    def check_module_controller(self, module_controller: LTI, *, source: str | None = None) -> None:
        """Raise :class:`ShapeError` unless ``module_controller`` maps (ŷ, ŵ) of G to u of G (eq. modcons).

        Parameters
        ----------
        module_controller : LTI
            K̂, inputs ordered (ŷ, ŵ).
        source : str, optional
            What to name in the message; default ``"module controller"``.
        """
        d = self.dims
        size = d.y + d.w
        if module_controller.n_inputs != size or module_controller.n_outputs != d.u:
            raise ShapeError(
                f"{source or 'module controller'}: maps {module_controller.n_inputs} inputs to "
                f"{module_controller.n_outputs} outputs; for {self.name} it must map (ŷ, ŵ) of size "
                f"{d.y} + {d.w} = {size} to u of size {d.u} (D must be {d.u} × {size})"
            )

    def balanced(self) -> Subsystem:
        """An equivalent G with a well-scaled state, or ``self`` when it is well scaled already.

        The state is scaled by a diagonal D (:func:`retrofit_control.linalg.scaling.balanced` on A with all
        inputs (B, L, W) and outputs (Γ, S, C)): every transfer function and eigenvalue is unchanged, and
        the package's verdicts (admissibility, stabilizability, closed-loop stability) are computed on it,
        so that they do not depend on how the user's realization scales its states.
        """
        Ball = np.hstack([self.B, self.L, self.W])
        Call = np.vstack([self.Gamma, self.S, self.C])
        A, Bb, Cb, d = balanced(self.A, Ball, Call)
        if d is None:
            return self
        d_ = self.dims
        i, j = d_.u, d_.u + d_.v
        k, m = d_.w, d_.w + d_.z
        return Subsystem(A, Bb[:, :i], Bb[:, i:j], Bb[:, j:], Cb[:k], Cb[k:m], Cb[m:], name=self.name,
                         labels=self.labels)

    # ------------------------------------------------------------ conversion
    def names(self, *groups: str) -> tuple[str, ...]:
        """The signal names of ``groups`` in order, e.g. ``names("y", "w", "v")``: a controller's inputs.

        Parameters
        ----------
        *groups : str
            Group names among ``v, d, u, w, z, y``.

        Returns
        -------
        tuple of str
        """
        return tuple(n for g in groups for n in self.labels[g])

    def as_lti(self) -> LTI:
        """G as one LTI system with inputs (v, d, u) and outputs (w, z, y) (eq. locsys), with its signal names."""
        B = np.hstack([self.L, self.W, self.B])
        C = np.vstack([self.Gamma, self.S, self.C])
        D = np.zeros((C.shape[0], B.shape[1]))
        return LTI(self.A, B, C, D, inputs=self.names("v", "d", "u"), outputs=self.names("w", "z", "y"))

    def to_statespace(self):
        """G as a :class:`control.StateSpace`: inputs (v, d, u), outputs (w, z, y), named by :attr:`labels`."""
        return self.as_lti().to_statespace()

    def transfer(self, output: str, input: str) -> LTI:
        """Block G_{output,input} of eq. (locsys), e.g. ``transfer("w", "v")`` for G_wv.

        Parameters
        ----------
        output : {"w", "z", "y"}
            The output group.
        input : {"v", "d", "u"}
            The input group.

        Returns
        -------
        LTI
            With the signal names of the two groups.

        Raises
        ------
        ShapeError
            An unknown group.
        """
        rows = {"w": self.Gamma, "z": self.S, "y": self.C}
        cols = {"v": self.L, "d": self.W, "u": self.B}
        if output not in rows or input not in cols:
            raise ShapeError(f"unknown block G_{output}{input}; outputs are w, z, y and inputs are v, d, u")
        C, B = rows[output], cols[input]
        return LTI(self.A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=self.labels[input], outputs=self.labels[output])

    @classmethod
    def from_statespace(
        cls,
        sys,
        *,
        inputs: Mapping[str, Sequence[int | str]],
        outputs: Mapping[str, Sequence[int | str]],
        name: str = "subsystem",
    ) -> Subsystem:
        """Build G from a :class:`control.StateSpace` whose signals are split into groups.

        A bare state-space model does not say which of its inputs is the interconnection v, the
        disturbance d or the control u (nor which output is w, z or y), so every function that takes a
        subsystem refuses one and points here.  The signal names of ``sys`` are kept
        (:attr:`labels`): the controllers and closed loops built from G carry them.

        Parameters
        ----------
        sys : control.StateSpace
            Continuous time, with ``D = 0`` (G is strictly proper in eq. timesys).
        inputs : mapping
            ``{"v": [...], "d": [...], "u": [...]}``: input indices or names of each group.
        outputs : mapping
            ``{"w": [...], "z": [...], "y": [...]}``: output indices or names of each group.
        name : str
            Used in error messages.

        Returns
        -------
        Subsystem

        Raises
        ------
        SystemTypeError
            ``sys`` is not a :class:`control.StateSpace`.
        ShapeError
            Nonzero D; an unknown group, index or name; a signal in two places; a signal of ``sys`` in no
            group; or an empty v, w or u group (without them G is not coupled to the network, or not
            controlled).  The message names the signals.
        """
        lti = LTI.from_statespace(sys, argument=name)
        if np.any(lti.D):
            raise ShapeError(f"{name}: the state-space model has a nonzero D; G must be strictly proper (eq. timesys)")
        idx_in = _group_indices(inputs, SUBSYSTEM_INPUTS, lti.inputs, lti.n_inputs, "inputs", name)
        idx_out = _group_indices(outputs, SUBSYSTEM_OUTPUTS, lti.outputs, lti.n_outputs, "outputs", name)
        for idx, labels, what in ((idx_in, lti.inputs, "inputs"), (idx_out, lti.outputs, "outputs")):
            _check_partition(idx, labels, what, name)
        labels = {g: tuple(lti.inputs[i] for i in idx_in[g]) for g in SUBSYSTEM_INPUTS}
        labels.update({g: tuple(lti.outputs[i] for i in idx_out[g]) for g in SUBSYSTEM_OUTPUTS})
        return cls(
            A=lti.A,
            B=lti.B[:, idx_in["u"]],
            L=lti.B[:, idx_in["v"]],
            W=lti.B[:, idx_in["d"]],
            Gamma=lti.C[idx_out["w"], :],
            S=lti.C[idx_out["z"], :],
            C=lti.C[idx_out["y"], :],
            name=name,
            labels=labels,
        )


def _same_order(given, wanted, what: str, owner: str, target: str) -> None:
    """Refuse names that match G's only in another order (:func:`~retrofit_control.model.signals.match_signals`
    refuses names that do not match at all) where nothing reordered them."""
    order = match_signals(given, wanted, what=what, owner=owner, target=target)
    if not is_identity(order):
        raise ShapeError(
            f"{owner}: its {what} {list(given)} are {target} in another order ({list(wanted)}); reorder them, or "
            "pass the system to a function that connects signals by name (evaluate_loop, evaluate_retrofit, "
            "check_admissible, closed_loop, …)"
        )


def signal_names(prefix: str, k: int) -> tuple[str, ...]:
    """Default labels of a signal group: ``("u[0]", …, "u[k-1]")`` for ``prefix = "u"``.

    Parameters
    ----------
    prefix : str
        The group, e.g. ``"u"``.
    k : int
        Its size.

    Examples
    --------
    >>> signal_names("w", 2)
    ('w[0]', 'w[1]')
    """
    return tuple(f"{prefix}[{i}]" for i in range(k))


#: Groups that :meth:`Subsystem.from_statespace` refuses to leave empty.
REQUIRED_GROUPS = ("v", "u", "w")


def _check_partition(idx: dict[str, list[int]], labels: Sequence[str], what: str, owner: str) -> None:
    """Every signal in exactly one group, and the groups of :data:`REQUIRED_GROUPS` not empty."""
    seen: dict[int, str] = {}
    for group, items in idx.items():
        for i in items:
            if i in seen:
                where = f"group {group!r} twice" if seen[i] == group else f"groups {seen[i]!r} and {group!r}"
                raise ShapeError(f"{owner}: {what} signal {labels[i]!r} (index {i}) is in {where}; name each signal once")
            seen[i] = group
    missing = [g for g in idx if g in REQUIRED_GROUPS and not idx[g]]
    if missing:
        raise ShapeError(
            f"{owner}: {what} group(s) {missing} are missing or empty; a subsystem needs its interconnection "
            "signals v (from the environment) and w (to it) and a control input u: name at least one signal for each"
        )
    unassigned = [labels[i] for i in range(len(labels)) if i not in seen]
    if unassigned:
        raise ShapeError(
            f"{owner}: {what} {unassigned} are in no group; assign each to one of {list(idx)}, or remove them "
            "from the model first (e.g. sys[outputs, inputs] with the indices to keep)"
        )


def _check_labels(labels, dims: Dims, owner: str) -> dict[str, tuple[str, ...]]:
    """The labels of every group (defaults where none are given), checked against the sizes."""
    given = dict(labels or {})
    unknown = set(given) - set(SUBSYSTEM_INPUTS + SUBSYSTEM_OUTPUTS)
    if unknown:
        raise ShapeError(f"{owner}: labels for unknown group(s) {sorted(unknown)}; groups are v, d, u, w, z, y")
    out = {}
    for g in SUBSYSTEM_INPUTS + SUBSYSTEM_OUTPUTS:
        size = getattr(dims, g)
        names = tuple(given[g]) if g in given else signal_names(g, size)
        if len(names) != size or not all(isinstance(n, str) and n for n in names):
            raise ShapeError(f"{owner}: labels[{g!r}] must be {size} non-empty names (dim {g} = {size}), got {list(names)}")
        out[g] = names
    for side, groups in (("input", SUBSYSTEM_INPUTS), ("output", SUBSYSTEM_OUTPUTS)):
        names = [n for g in groups for n in out[g]]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ShapeError(f"{owner}: {side} name(s) {dup} used twice; each {side} signal needs its own name")
    return out


def _group_indices(groups, keys, labels, size, what, owner) -> dict[str, list[int]]:
    unknown = set(groups) - set(keys)
    if unknown:
        raise ShapeError(f"{owner}: unknown {what} group(s) {sorted(unknown)}; use {list(keys)}")
    out: dict[str, list[int]] = {}
    for key in keys:
        idx = []
        for item in groups.get(key, ()):
            if isinstance(item, str):
                if item not in labels:
                    raise ShapeError(f"{owner}: {what} name {item!r} not found; names are {list(labels)}")
                idx.append(labels.index(item))
            else:
                i = int(item)
                if not 0 <= i < size:
                    raise ShapeError(f"{owner}: {what} index {i} out of range 0..{size - 1}")
                idx.append(i)
        out[key] = idx
    return out


@dataclass(frozen=True, eq=False)
class Environment:
    """The environment Ḡ : w → v, or an approximate model Ḡ_apx of it (eq. envsys).

    ``x_e' = A x_e + B w``, ``v = C x_e + D w``.  A static map has ``A`` of size 0 × 0.
    Nothing requires stability: an approximate model may be unstable (Theorem 3.3).

    Parameters
    ----------
    A, B, C, D : array_like
        Realization; ``D`` has shape ``(dim v, dim w)``.
    name : str
        Used in error messages and reports.
    labels : tuple of (sequence of str, sequence of str), optional
        Names of the inputs w and the outputs v, kept by :meth:`to_statespace` (default ``w[i]``, ``v[i]``);
        :meth:`from_statespace` takes them from the :class:`control.StateSpace`.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    name: str = "environment"
    labels: tuple[tuple[str, ...], tuple[str, ...]] | None = None

    def __post_init__(self) -> None:
        expect_type(self.name, str, "name", owner="Environment")
        owner = self.name
        D = as_matrix(self.D, "D", owner=owner)
        nv, nw = D.shape
        A = as_matrix(self.A, "A", owner=owner)
        if A.size == 0:
            A = np.zeros((0, 0))
        n = A.shape[0]
        expect_shape(A, (n, n), "A", owner=owner, hint="A must be square")
        B = as_matrix(self.B, "B", owner=owner)
        C = as_matrix(self.C, "C", owner=owner)
        if n == 0:
            B = B.reshape(0, nw) if B.size == 0 else B
            C = C.reshape(nv, 0) if C.size == 0 else C
        expect_shape(B, (n, nw), "B", owner=owner, hint="rows of A, columns of D (one per w signal)")
        expect_shape(C, (nv, n), "C", owner=owner, hint="rows of D (one per v signal), columns of A")
        for k, M in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, k, M)
        names_w, names_v = self.labels if self.labels is not None else ((), ())
        names_w = tuple(names_w) or signal_names("w", nw)
        names_v = tuple(names_v) or signal_names("v", nv)
        if len(names_w) != nw or len(names_v) != nv:
            raise ShapeError(
                f"{owner}: labels name {len(names_w)} inputs and {len(names_v)} outputs; the environment has "
                f"{nw} inputs w and {nv} outputs v"
            )
        object.__setattr__(self, "labels", (names_w, names_v))

    @classmethod
    def static(cls, D: np.ndarray, name: str = "environment") -> Environment:
        """A static map v = D w.

        Parameters
        ----------
        D : array_like, (dim v, dim w)
            The gain.
        name : str
            Used in error messages and reports.

        Returns
        -------
        Environment
        """
        D = as_matrix(D, "D", owner=name)
        return cls(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D, name=name)

    @classmethod
    def zero(cls, n_v: int, n_w: int, name: str = "no model") -> Environment:
        """Ḡ_apx = 0: no environment model (the existing retrofit control of Prop. 2.2).

        Parameters
        ----------
        n_v, n_w : int
            dim v and dim w.
        name : str
            Used in error messages and reports.

        Returns
        -------
        Environment
        """
        return cls.static(np.zeros((n_v, n_w)), name=name)

    @classmethod
    def from_statespace(cls, sys, name: str = "environment") -> Environment:
        """From a continuous-time :class:`control.StateSpace` with inputs w and outputs v (eq. envsys).

        Parameters
        ----------
        sys : control.StateSpace
            Ḡ or Ḡ_apx; its inputs are the w signals of G in order, its outputs the v signals.
        name : str
            Used in error messages and reports.

        Returns
        -------
        Environment
        """
        lti = LTI.from_statespace(sys, argument=name)
        return cls(lti.A, lti.B, lti.C, lti.D, name=name, labels=(lti.inputs, lti.outputs))

    def __repr__(self) -> str:
        """Name, order and signal names, never the matrices (``E.A``, … hold those)."""
        order = "static" if self.is_static else f"{self.n_states} states"
        return f"<Environment {self.name!r}: {order}, {describe_ports(self.as_lti())}>"

    @property
    def n_states(self) -> int:
        """State dimension (0 for a static map)."""
        return self.A.shape[0]

    def balanced(self) -> Environment:
        """An equivalent environment with a well-scaled state, or ``self`` when it is well scaled already.

        (:func:`retrofit_control.linalg.scaling.balanced`: a diagonal state scaling; the map w → v is unchanged.)
        """
        A, B, C, d = balanced(self.A, self.B, self.C)
        return self if d is None else Environment(A, B, C, self.D, name=self.name, labels=self.labels)

    @property
    def is_static(self) -> bool:
        """True for a static map."""
        return self.n_states == 0

    @property
    def n_w(self) -> int:
        """Number of inputs w."""
        return self.D.shape[1]

    @property
    def n_v(self) -> int:
        """Number of outputs v."""
        return self.D.shape[0]

    def as_lti(self) -> LTI:
        """Ḡ as an :class:`LTI` with inputs w and outputs v, named by :attr:`labels`."""
        return LTI(self.A, self.B, self.C, self.D, inputs=self.labels[0], outputs=self.labels[1])

    def to_statespace(self):
        """Ḡ as a :class:`control.StateSpace`, inputs w and outputs v named by :attr:`labels` (default w[i], v[i])."""
        return self.as_lti().to_statespace()

