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
from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.scaling import balanced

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
    """

    A: np.ndarray
    B: np.ndarray
    L: np.ndarray
    W: np.ndarray
    Gamma: np.ndarray
    S: np.ndarray
    C: np.ndarray
    name: str = "subsystem"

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
        for k in ("B", "L", "W"):
            M = mats[k]
            if M.size == 0:
                M = M.reshape(n, 0)
            expect_shape(M, (n, M.shape[1]), k, owner=owner, hint=f"{k} needs n = {n} rows, one column per input")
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
        if (environment.n_v, environment.n_w) != (d.v, d.w):
            raise ShapeError(
                f"{source or environment.name}: maps {environment.n_w} w signals to {environment.n_v} v signals, "
                f"but {self.name} has dim w = {d.w} (rows of Gamma) and dim v = {d.v} (columns of L); "
                f"its D must have shape ({d.v}, {d.w})"
            )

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
        return Subsystem(A, Bb[:, :i], Bb[:, i:j], Bb[:, j:], Cb[:k], Cb[k:m], Cb[m:], name=self.name)

    # ------------------------------------------------------------ conversion
    def as_lti(self) -> LTI:
        """G as one LTI system with inputs (v, d, u) and outputs (w, z, y) (eq. locsys)."""
        d = self.dims
        names_in = signal_names("v", d.v) + signal_names("d", d.d) + signal_names("u", d.u)
        names_out = signal_names("w", d.w) + signal_names("z", d.z) + signal_names("y", d.y)
        B = np.hstack([self.L, self.W, self.B])
        C = np.vstack([self.Gamma, self.S, self.C])
        return LTI(self.A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=names_in, outputs=names_out)

    def to_statespace(self):
        """G as :class:`control.StateSpace` with named inputs (v, d, u) and outputs (w, z, y)."""
        return self.as_lti().to_statespace()

    def transfer(self, output: str, input: str) -> LTI:
        """Block G_{output,input} of eq. (locsys), e.g. ``transfer("w", "v")`` for G_wv."""
        rows = {"w": self.Gamma, "z": self.S, "y": self.C}
        cols = {"v": self.L, "d": self.W, "u": self.B}
        if output not in rows or input not in cols:
            raise ShapeError(f"unknown block G_{output}{input}; outputs are w, z, y and inputs are v, d, u")
        C, B = rows[output], cols[input]
        return LTI(self.A, B, C, np.zeros((C.shape[0], B.shape[1])))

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

        Parameters
        ----------
        sys : control.StateSpace
            Continuous time, with ``D = 0`` (G is strictly proper in eq. timesys).
        inputs : mapping
            ``{"v": [...], "d": [...], "u": [...]}``: input indices or names of each group.
        outputs : mapping
            ``{"w": [...], "z": [...], "y": [...]}``: output indices or names of each group.
        """
        lti = LTI.from_statespace(sys)
        if np.any(lti.D):
            raise ShapeError(f"{name}: the state-space model has a nonzero D; G must be strictly proper (eq. timesys)")
        idx_in = _group_indices(inputs, SUBSYSTEM_INPUTS, lti.inputs, lti.n_inputs, "inputs", name)
        idx_out = _group_indices(outputs, SUBSYSTEM_OUTPUTS, lti.outputs, lti.n_outputs, "outputs", name)
        return cls(
            A=lti.A,
            B=lti.B[:, idx_in["u"]],
            L=lti.B[:, idx_in["v"]],
            W=lti.B[:, idx_in["d"]],
            Gamma=lti.C[idx_out["w"], :],
            S=lti.C[idx_out["z"], :],
            C=lti.C[idx_out["y"], :],
            name=name,
        )


def signal_names(prefix: str, k: int) -> tuple[str, ...]:
    """Default labels of a signal group: ``("u[0]", …, "u[k-1]")`` for ``prefix = "u"``.

    Examples
    --------
    >>> signalsignal_names("w", 2)
    ('w[0]', 'w[1]')
    """
    return tuple(f"{prefix}[{i}]" for i in range(k))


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
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    name: str = "environment"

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

    @classmethod
    def static(cls, D: np.ndarray, name: str = "environment") -> Environment:
        """A static map v = D w."""
        D = as_matrix(D, "D", owner=name)
        return cls(np.zeros((0, 0)), np.zeros((0, D.shape[1])), np.zeros((D.shape[0], 0)), D, name=name)

    @classmethod
    def zero(cls, n_v: int, n_w: int, name: str = "no model") -> Environment:
        """Ḡ_apx = 0: no environment model (the existing retrofit control of Prop. 2.2)."""
        return cls.static(np.zeros((n_v, n_w)), name=name)

    @classmethod
    def from_statespace(cls, sys, name: str = "environment") -> Environment:
        """From a continuous-time :class:`control.StateSpace` with inputs w and outputs v."""
        lti = LTI.from_statespace(sys)
        return cls(lti.A, lti.B, lti.C, lti.D, name=name)

    @property
    def n_states(self) -> int:
        """State dimension (0 for a static map)."""
        return self.A.shape[0]

    def balanced(self) -> Environment:
        """An equivalent environment with a well-scaled state, or ``self`` when it is well scaled already.

        (:func:`retrofit_control.linalg.scaling.balanced`: a diagonal state scaling; the map w → v is unchanged.)
        """
        A, B, C, d = balanced(self.A, self.B, self.C)
        return self if d is None else Environment(A, B, C, self.D, name=self.name)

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
        """Ḡ as an :class:`LTI` with inputs w and outputs v."""
        return LTI(self.A, self.B, self.C, self.D, inputs=signal_names("w", self.n_w), outputs=signal_names("v", self.n_v))

    def to_statespace(self):
        """Ḡ as :class:`control.StateSpace` with inputs w[i] and outputs v[i]."""
        return self.as_lti().to_statespace()


def require_subsystem(value: object, owner: str, name: str = "subsystem") -> Subsystem:
    """``value`` if it is a :class:`Subsystem`, else :class:`~retrofit_control.errors.ArgumentError`.

    Parameters
    ----------
    value : object
        The argument.
    owner : str
        The function, for the message.
    name : str
        The argument's name.

    Returns
    -------
    Subsystem
    """
    expect_type(value, Subsystem, name, owner=owner)
    return value


def require_environment(value: object, owner: str, name: str = "environment", *, optional: bool = False):
    """``value`` if it is an :class:`Environment` (or ``None`` with ``optional``), else ArgumentError.

    Parameters
    ----------
    value : object
        The argument.
    owner : str
        The function, for the message.
    name : str
        The argument's name.
    optional : bool
        Accept ``None``.

    Returns
    -------
    Environment or None
    """
    if optional and value is None:
        return None
    expect_type(value, Environment, name, owner=owner)
    return value
