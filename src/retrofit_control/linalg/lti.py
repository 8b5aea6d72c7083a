"""A light continuous-time LTI realization (A, B, C, D) used inside the package.

`control.StateSpace` is the type at the API boundary (:meth:`LTI.to_statespace`,
:meth:`LTI.from_statespace`); inside, plain NumPy arrays keep interconnections cheap.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import DiscreteTimeError, ShapeError, SystemTypeError
from retrofit_control.linalg.checks import as_matrix, expect_shape
from retrofit_control.linalg.scaling import balanced


@dataclass(frozen=True, eq=False)
class LTI:
    """State-space realization ``x' = A x + B u``, ``y = C x + D u`` (continuous time).

    Parameters
    ----------
    A, B, C, D : array_like
        Realization matrices.  Shapes ``(n, n)``, ``(n, m)``, ``(p, n)``, ``(p, m)``; ``n`` may be 0.
    inputs, outputs : sequence of str, optional
        Signal names, used when converting to :class:`control.StateSpace`.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...] = field(default=())
    outputs: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        owner = "LTI"
        D = as_matrix(self.D, "D", owner=owner)
        p, m = D.shape
        A = as_matrix(self.A, "A", owner=owner)
        if A.size == 0:
            A = np.zeros((0, 0))
        n = A.shape[0]
        expect_shape(A, (n, n), "A", owner=owner, hint="A must be square")
        B = as_matrix(self.B, "B", owner=owner)
        if n == 0 or m == 0:
            B = B.reshape(n, m)
        C = as_matrix(self.C, "C", owner=owner)
        if n == 0 or p == 0:
            C = C.reshape(p, n)
        expect_shape(B, (n, m), "B", owner=owner, hint="rows of A, columns of D")
        expect_shape(C, (p, n), "C", owner=owner, hint="rows of D, columns of A")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)
        for label, names, size in (("inputs", self.inputs, m), ("outputs", self.outputs, p)):
            names = tuple(names)
            if names and len(names) != size:
                raise ShapeError(f"LTI: {len(names)} {label} names given for {size} {label}")
            object.__setattr__(self, label, names)

    def __repr__(self) -> str:
        """Sizes and signal names, never the matrices (``print(K.A)`` or :meth:`to_statespace` show those)."""
        return f"<LTI: {self.n_states} states, {describe_ports(self)}>"

    # ------------------------------------------------------------------ sizes
    @property
    def n_states(self) -> int:
        """Number of states ``n``."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs ``m``."""
        return self.D.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs ``p``."""
        return self.D.shape[0]

    # ----------------------------------------------------------- evaluation
    def poles(self) -> np.ndarray:
        """Eigenvalues of ``A``."""
        return np.linalg.eigvals(self.A) if self.n_states else np.zeros(0, dtype=complex)

    def freqresp(self, omega: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """Frequency response ``C (jωI − A)⁻¹ B + D``.

        Several frequencies go through SLICOT TB05AD (:func:`~retrofit_control.linalg.slicot.tb05ad_freqresp`,
        called directly: no python-control import), which reduces ``A`` to Hessenberg form once; about 7× faster
        than one dense solve per frequency at 112 states (``python benchmarks/freqresp_hessenberg.py``).

        Returns an array of shape ``(len(omega), p, m)`` (or ``(p, m)`` for a scalar ``omega``).

        Parameters
        ----------
        omega : float or array_like
            Frequencies (rad/s).
        """
        scalar = np.ndim(omega) == 0
        om = np.atleast_1d(np.asarray(omega, dtype=float))
        if not self.n_states:
            out = np.broadcast_to(self.D.astype(complex), (om.size, *self.D.shape)).copy()
        elif om.size > 1 and self.n_inputs and self.n_outputs:
            from retrofit_control.linalg.slicot import tb05ad_freqresp

            out = tb05ad_freqresp(self.A, self.B, self.C, self.D, om)
        else:
            out = np.stack([self.evaluate(1j * w) for w in om]) if om.size else np.zeros(
                (0, self.n_outputs, self.n_inputs), dtype=complex)
        return out[0] if scalar else out

    def evaluate(self, s: complex) -> np.ndarray:
        """Transfer matrix at the complex point ``s``.

        Parameters
        ----------
        s : complex
            The point of the complex plane.
        """
        if not self.n_states:
            return self.D.astype(complex)
        return self.C @ np.linalg.solve(s * np.eye(self.n_states) - self.A, self.B) + self.D

    def balanced(self) -> LTI:
        """An equivalent realization with a well-scaled state (:func:`retrofit_control.linalg.scaling.balanced`),
        or ``self`` when it is well scaled already (the transfer function and the eigenvalues are unchanged)."""
        A, B, C, d = balanced(self.A, self.B, self.C)
        return self if d is None else LTI(A, B, C, self.D, inputs=self.inputs, outputs=self.outputs)

    # ------------------------------------------------------------ structure
    def select(self, outputs: Sequence[int] | slice | None = None, inputs: Sequence[int] | slice | None = None) -> LTI:
        """Sub-system from the chosen input columns to the chosen output rows.

        Parameters
        ----------
        outputs : sequence of int or slice, optional
            Output rows to keep (default all).
        inputs : sequence of int or slice, optional
            Input columns to keep (default all).
        """
        oi = slice(None) if outputs is None else outputs
        ii = slice(None) if inputs is None else inputs
        on = tuple(np.array(self.outputs, dtype=object)[oi]) if self.outputs else ()
        inn = tuple(np.array(self.inputs, dtype=object)[ii]) if self.inputs else ()
        return LTI(self.A, self.B[:, ii], self.C[oi, :], self.D[oi][:, ii], inputs=inn, outputs=on)

    def to_statespace(self):  # -> control.StateSpace
        """Convert to :class:`control.StateSpace`, keeping the signal names."""
        import control

        kwargs = {}
        if self.inputs:
            kwargs["inputs"] = list(self.inputs)
        if self.outputs:
            kwargs["outputs"] = list(self.outputs)
        return control.ss(self.A, self.B, self.C, self.D, **kwargs)

    @classmethod
    def from_statespace(cls, sys, *, argument: str = "system") -> LTI:  # sys: control.StateSpace
        """Build from a continuous-time :class:`control.StateSpace` (names are kept).

        Parameters
        ----------
        sys : control.StateSpace
            Continuous time (``dt = 0``).
        argument : str
            What to call ``sys`` in error messages.

        Returns
        -------
        LTI
            The same matrices, with the signal names of ``sys``.

        Raises
        ------
        SystemTypeError
            ``sys`` is not a :class:`control.StateSpace`.
        DiscreteTimeError
            ``sys`` is discrete time (a :class:`SystemTypeError` and a :class:`ShapeError`).
        """
        import control

        if not isinstance(sys, control.StateSpace):
            raise SystemTypeError(f"{argument}: expected a control.StateSpace, got {_type_name(sys)}")
        if sys.dt not in (0, None):
            raise DiscreteTimeError(
                f"{argument}: a discrete-time system (dt = {sys.dt}) where a continuous-time one (dt = 0) is needed; "
                "G, its environment and a model of it are continuous time (the sampled-data loop samples them "
                "exactly: retrofit_control.analysis.sampled), pass the continuous-time system; only a controller may "
                "be discrete time (evaluate_loop or sampled_verdict judge its sampled-data loop)"
            )
        return cls(
            np.asarray(sys.A),
            np.asarray(sys.B),
            np.asarray(sys.C),
            np.asarray(sys.D),
            inputs=tuple(sys.input_labels),
            outputs=tuple(sys.output_labels),
        )


def _type_name(x: object) -> str:
    return "None" if x is None else type(x).__name__


#: Signal names shown in a ``repr`` before it abbreviates (:func:`short_names`).
REPR_NAMES = 4


def short_names(names: Sequence[str], limit: int = REPR_NAMES) -> str:
    """Signal names for a ``repr``: all of them up to ``limit``, else the first ``limit − 1``, ``…`` and the last.

    Parameters
    ----------
    names : sequence of str
        The names.
    limit : int
        How many to show at most.

    Returns
    -------
    str
        e.g. ``"th1, th2, w, v"`` or ``"y[0], y[1], y[2], …, v[9]"`` (say the count beside it).

    Examples
    --------
    >>> short_names(["a", "b"])
    'a, b'
    >>> short_names([f"y[{i}]" for i in range(30)])
    'y[0], y[1], y[2], …, y[29]'
    """
    names = [str(n) for n in names]
    if len(names) <= limit:
        return ", ".join(names)
    return ", ".join(names[: limit - 1]) + f", …, {names[-1]}"


def describe_ports(system: LTI) -> str:
    """The inputs and outputs of a system in a few words, for a ``repr``: sizes, and names where it has them.

    Parameters
    ----------
    system : LTI
        The system.

    Returns
    -------
    str
        e.g. ``"4 inputs (th1, th2, w, v) → 2 outputs (u1, u2)"``; names abbreviated by :func:`short_names`.
    """

    def side(k: int, names: tuple[str, ...], word: str) -> str:
        text = f"{k} {word}" + ("" if k == 1 else "s")
        return f"{text} ({short_names(names)})" if names else text

    return f"{side(system.n_inputs, system.inputs, 'input')} → {side(system.n_outputs, system.outputs, 'output')}"


def as_lti(system: object, *, argument: str = "system") -> LTI:
    """Any state-space system of the package or of python-control as an :class:`LTI`, converted once.

    Parameters
    ----------
    system : LTI, control.StateSpace or an object of the package
        An :class:`LTI` is returned as it is; a continuous-time :class:`control.StateSpace` (the package's
        controllers are ones) is converted keeping its signal names; an object with an ``as_lti()`` method
        (:class:`~retrofit_control.model.systems.Subsystem`, :class:`~retrofit_control.model.systems.Environment`)
        or an ``lti`` attribute gives that realization.
    argument : str
        The argument's name, used in error messages.

    Returns
    -------
    LTI

    Raises
    ------
    SystemTypeError
        Anything else (a transfer function, an array, ``None``); the message names ``argument``.
    ShapeError
        A discrete-time system.
    """
    if isinstance(system, LTI):
        return system
    lti = getattr(system, "lti", None)
    if isinstance(lti, LTI):
        return lti
    import control

    if isinstance(system, control.StateSpace):
        return LTI.from_statespace(system, argument=argument)
    if callable(getattr(system, "as_lti", None)):
        return system.as_lti()
    hint = "; convert it with control.ss(...)" if isinstance(system, control.TransferFunction) else ""
    if isinstance(system, np.ndarray):
        hint = "; build it from its matrices with rc.LTI(A, B, C, D) (a static gain D: rc.LTI([], [], [], D))"
    raise SystemTypeError(
        f"{argument}: expected a state-space system (an LTI or a control.StateSpace), got {_type_name(system)}{hint}"
    )


def block_diag(*blocks: np.ndarray) -> np.ndarray:
    """Block-diagonal matrix that accepts empty (0×k) blocks.

    Parameters
    ----------
    *blocks : numpy.ndarray
        The diagonal blocks (any may be empty).
    """
    rows = sum(b.shape[0] for b in blocks)
    cols = sum(b.shape[1] for b in blocks)
    out = np.zeros((rows, cols))
    r = c = 0
    for b in blocks:
        out[r : r + b.shape[0], c : c + b.shape[1]] = b
        r += b.shape[0]
        c += b.shape[1]
    return out


def series(first: LTI, second: LTI) -> LTI:
    """``second ∘ first``: the output of ``first`` drives ``second``.  State order (first, second).

    Parameters
    ----------
    first : LTI
        The system whose output drives ``second``.
    second : LTI
        The downstream system.
    """
    if first.n_outputs != second.n_inputs:
        raise ShapeError(f"series: first has {first.n_outputs} outputs, second has {second.n_inputs} inputs")
    n1 = first.n_states
    A = np.block([[first.A, np.zeros((n1, second.n_states))], [second.B @ first.C, second.A]])
    B = np.vstack([first.B, second.B @ first.D])
    C = np.hstack([second.D @ first.C, second.C])
    D = second.D @ first.D
    return LTI(A, B, C, D, inputs=first.inputs, outputs=second.outputs)
