"""The API boundary: systems from python-control (or the package's own types) in, one type out.

Every public function that takes a system converts its arguments here, once, at its top:

=====================  ================================================================================
argument               accepted
=====================  ================================================================================
subsystem G            :class:`~retrofit_control.model.systems.Subsystem` only.  A bare
                       :class:`control.StateSpace` does not say which signals are v, d, u and w, z, y:
                       it is refused with a pointer to :meth:`Subsystem.from_statespace`.
environment Ḡ,         :class:`~retrofit_control.model.systems.Environment`, :class:`~retrofit_control.linalg.lti.LTI`
model Ḡ_apx            or a continuous-time :class:`control.StateSpace` with inputs w and outputs v (named
                       like G's w and v in any order, or unnamed: in G's order).
controller K           a controller of the package (:class:`ControllerSystem`), an
                       :class:`~retrofit_control.linalg.lti.LTI` or a :class:`control.StateSpace` with
                       inputs (y, w, v) and outputs u (named like G's, in any order, or unnamed: in that
                       order), acting as u = +K(y, w, v).
=====================  ================================================================================

Anything else raises :class:`~retrofit_control.errors.SystemTypeError` naming the argument and the types
accepted.  Given the subsystem (``subsystem=G``), the environment's and the controller's signals are matched
to G's by name (:mod:`retrofit_control.model.signals`): reordered where both carry names, refused with a
:class:`~retrofit_control.errors.ShapeError` naming the signals where the names differ.

:class:`ControllerSystem` is the base of the package's controllers: each *is* a labelled
:class:`control.StateSpace`, so ``control.bode(K)``, ``control.forced_response(K, …)`` and
``control.interconnect([plant, K], …)`` take it as it is.

Sign convention: every controller of the package acts as **u = +K(y, w, v)** (eq. contime), positive
feedback in python-control's terms: close a loop with ``control.feedback(plant, K, sign=1)`` or
:func:`retrofit_control.analysis.pycontrol.interconnect_controller`.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np

from retrofit_control.errors import ShapeError, SystemTypeError
from retrofit_control.linalg.lti import LTI, describe_ports
from retrofit_control.model.signals import is_identity, match_signals
from retrofit_control.model.systems import Environment, Subsystem

#: The feedback sign of every controller of the package: u = +K(y, w, v).
FEEDBACK_SIGN = 1

#: class → its control.StateSpace subclass, made on first use (python-control is imported then, not before).
_STATESPACE_CLASSES: dict[type, type] = {}

#: The special methods of control.StateSpace that Python looks up on the type (so ``__getattr__`` never sees
#: them): a controller made before python-control was imported forwards each to StateSpace after its upgrade.
_FORWARDED = ("__add__", "__radd__", "__sub__", "__rsub__", "__mul__", "__rmul__", "__truediv__", "__rtruediv__",
              "__neg__", "__pow__", "__call__", "__getitem__")
#: The special attributes of control.StateSpace read on the instance (numpy's binary operators read
#: ``__array_priority__``): they upgrade a lazy controller; every other ``__dunder__`` is refused at once, as
#: StateSpace has none of them (copy, pickle and numpy probe for several).
_INSTANCE_DUNDERS = frozenset({"__array_priority__"})
#: Attributes of the package's own that a half-made controller may lack (never a reason to import control).
_OWN = frozenset({"_lti", "_fields"})
_UPGRADE_LOCK = threading.RLock()
_SET_CLASS = object.__dict__["__class__"].__set__


def _rebuild(cls: type, fields: dict) -> Any:
    return cls(**fields)


def _control() -> Any:
    """python-control's module if it is imported (completely), else ``None``: never imports it."""
    control = sys.modules.get("control")
    return control if getattr(control, "StateSpace", None) is not None else None


def _statespace_class(cls: type) -> type:
    if cls._plain_class is not None:  # already one (e.g. type(K)(...) of an eager K)
        return cls
    sub = _STATESPACE_CLASSES.get(cls)
    if sub is None:
        import control

        attrs = {"__module__": cls.__module__, "__qualname__": cls.__qualname__, "__doc__": cls.__doc__, "_plain_class": cls}
        for name in _FORWARDED:  # StateSpace's own, not the forwarders of the lazy state (they would recurse)
            if getattr(cls, name) is getattr(ControllerSystem, name):
                attrs[name] = getattr(control.StateSpace, name)
        sub = _STATESPACE_CLASSES[cls] = type(cls.__name__, (cls, control.StateSpace), attrs)
    return sub


def _is_statespace(x: object) -> bool:
    control = _control()  # nothing is a StateSpace before python-control is imported
    return control is not None and isinstance(x, control.StateSpace)


def _forward(name: str):
    def method(self, *args, **kwargs):
        self._upgrade()
        return getattr(type(self), name)(self, *args, **kwargs)

    method.__name__ = method.__qualname__ = name
    method.__doc__ = f"control.StateSpace.{name} (python-control is imported on the first call)."
    return method


class ControllerSystem:
    """A controller of the package: a labelled :class:`control.StateSpace` that keeps its realization.

    Every instance *is* a :class:`control.StateSpace` (``isinstance(K, control.StateSpace)`` is true), so
    python-control's functions take it as it is, without importing python-control (and with it matplotlib and
    scipy.signal) where it is not used:

    * made while python-control is imported, a controller is an instance of a subclass of
      :class:`control.StateSpace` (``cls`` and StateSpace, made once per class);
    * made before (``retrofit design``, which never needs python-control), it is a plain instance of ``cls``
      until it is first used as a StateSpace: then it is upgraded in place to that subclass (its class set,
      :meth:`control.StateSpace.__init__` run, then its own attributes set again, as in the eager order).
      Its ``__class__`` is the StateSpace subclass as soon as python-control is imported, so ``isinstance``
      holds before the upgrade too; an attribute of StateSpace (``K.A``, ``K.nstates``, ``K.feedback``, …)
      and its operators (``K * G``, ``K(s)``, ``K[i, j]``, …) upgrade it.  Only the default name
      (``sys[i]``) differs: python-control numbers it when the StateSpace is made, at the upgrade.

    The package's own attributes (:attr:`lti`, :attr:`n_states`, ``repr``, pickling and copying through the
    constructor arguments) never import python-control.  Subclasses (the module controller K̂, the retrofit and
    the simple controller) pass their realization and their own fields.  The controller acts as
    u = +K(inputs): positive feedback (:data:`FEEDBACK_SIGN`).

    Parameters
    ----------
    lti : LTI
        The realization, with its signal names.
    fields : dict
        The subclass's constructor arguments (``lti`` included), kept for copying and pickling.
    """

    #: What the controller is, as written in reports and controller files.
    kind = "controller"
    #: Continuous time (python-control's ``dt``, which StateSpace sets on the instance): read without an upgrade.
    dt = 0
    #: On the StateSpace subclass: the package's class it was made from (``None`` on that class itself).
    _plain_class: type | None = None

    def __new__(cls, *args: Any, **kwargs: Any):
        return object.__new__(_statespace_class(cls) if _control() is not None else cls)

    def __init__(self, lti: LTI, fields: dict) -> None:
        if not isinstance(lti, LTI):
            raise SystemTypeError(f"{type(self).__name__}: lti must be an LTI, got {type(lti).__name__}")
        if type(self)._plain_class is not None:
            self._init_statespace(lti)
        self._lti = lti
        self._fields = dict(fields)

    def _init_statespace(self, lti: LTI) -> None:
        import control

        kwargs = {"inputs": list(lti.inputs) or None, "outputs": list(lti.outputs) or None}
        control.StateSpace.__init__(self, lti.A, lti.B, lti.C, lti.D, **kwargs)

    def _upgrade(self) -> None:
        """Make a controller made before python-control was imported the StateSpace it stands for (in place;
        nothing when it already is one)."""
        with _UPGRADE_LOCK:
            plain = type(self)
            if plain._plain_class is not None:
                return
            own = dict(self.__dict__)  # what __init__ and the subclass set, set again after StateSpace's
            _SET_CLASS(self, _statespace_class(plain))
            self.__dict__.clear()
            try:
                self._init_statespace(own["_lti"])
            except BaseException:
                _SET_CLASS(self, plain)
                self.__dict__.clear()
                self.__dict__.update(own)
                raise
            for name, value in own.items():
                setattr(self, name, value)

    @property
    def __class__(self):  # isinstance(K, control.StateSpace) before the upgrade
        cls = type(self)
        return _statespace_class(cls) if cls._plain_class is None and _control() is not None else cls

    @__class__.setter
    def __class__(self, cls: type) -> None:
        _SET_CLASS(self, cls)

    def __getattr__(self, name: str) -> Any:
        # Only for attributes not found: StateSpace's, on a controller not yet upgraded.
        if type(self)._plain_class is not None or name in _OWN or (
                name.startswith("__") and name.endswith("__") and name not in _INSTANCE_DUNDERS):
            raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
        self._upgrade()
        return getattr(self, name)

    def __dir__(self) -> list[str]:
        if _control() is not None:
            self._upgrade()
        return object.__dir__(self)

    def __reduce__(self):
        return _rebuild, (type(self)._plain_class or type(self), self._fields)

    def __reduce_ex__(self, protocol: int):
        # Its own, so that whatever tells a class's own pickling by __reduce_ex__ (files.task_cache's keys) takes
        # the constructor arguments: the same for a lazy and an eager controller.
        return self.__reduce__()

    def __repr__(self) -> str:
        """Class, order, signal names (abbreviated beyond a few) and the sign; what the subclass already knows
        (:meth:`_repr_facts`, e.g. a stability verdict proven at design time), never the matrices."""
        facts = "".join(f"; {f}" for f in self._repr_facts())
        return f"<{type(self).__name__}: {self.n_states} states, {describe_ports(self._lti)}, u = +K(inputs){facts}>"

    def _repr_facts(self) -> list[str]:
        """What a ``repr`` adds after the sizes: facts already computed (never a computation of their own)."""
        return []

    def __str__(self) -> str:
        return self.__repr__() + " (to_statespace() prints the matrices)"

    @property
    def lti(self) -> LTI:
        """The realization as an :class:`~retrofit_control.linalg.lti.LTI` (the package's internal type)."""
        return self._lti

    @property
    def n_states(self) -> int:
        """Controller order."""
        return self._lti.n_states

    @property
    def feedback_sign(self) -> int:
        """+1: the controller acts as u = +K(inputs) (positive feedback in python-control's terms)."""
        return FEEDBACK_SIGN

    def to_statespace(self):
        """A plain :class:`control.StateSpace` copy, with the same signal names.

        Returns
        -------
        control.StateSpace
        """
        return self._lti.to_statespace()


for _name in _FORWARDED:
    setattr(ControllerSystem, _name, _forward(_name))
del _name


def _type(x: object) -> str:
    return "None" if x is None else type(x).__name__


#: What to build from a bare NumPy array, by the role of the argument (:func:`_hint`).
_ARRAY_HINTS = {
    "subsystem": "; build G from its matrices with rc.Subsystem(A=..., B=..., L=..., W=..., Gamma=..., S=..., C=...) "
                 "(eq. timesys), or from a control.StateSpace with rc.Subsystem.from_statespace",
    "environment": "; a static environment v = D w is rc.Environment.static(D), a dynamic one "
                   "rc.Environment(A, B, C, D) (or a control.StateSpace w → v)",
    "module": "; a static module controller u = D (ŷ, ŵ) is rc.LTI([], [], [], D), a dynamic one "
              "rc.LTI(A, B, C, D) (or a control.StateSpace)",
    "": "; a static gain u = D (y, w, v) is rc.LTI([], [], [], D), a dynamic controller rc.LTI(A, B, C, D) "
        "(or a control.StateSpace)",
}


def _hint(x: object, want: str = "") -> str:
    """A pointer to the likely fix: convert a transfer function, build the system from an array with the
    right constructor, or pass the attribute that holds ``want``."""
    if type(x).__name__ == "TransferFunction":
        if want == "subsystem":
            return ("; convert it with control.ss(...), then split its signals into v, d, u and w, z, y with "
                    "rc.Subsystem.from_statespace(control.ss(...), inputs={...}, outputs={...})")
        return "; convert it with control.ss(...)"
    if isinstance(x, np.ndarray | np.number | float | int) and not isinstance(x, bool):
        return _ARRAY_HINTS.get(want, _ARRAY_HINTS[""])
    if isinstance(x, ControllerSystem):
        return ""
    attrs = {"environment": ("model", "environment"), "subsystem": ("subsystem",)}.get(want, ())
    kinds = {"model": Environment, "environment": Environment, "subsystem": Subsystem}
    for attr in attrs:
        if isinstance(getattr(x, attr, None), kinds[attr]):
            return f"; pass its {attr}: {_type(x)}.{attr}"
    return ""


def as_subsystem(subsystem: object, *, argument: str = "subsystem") -> Subsystem:
    """The subsystem G of a call, checked.

    Parameters
    ----------
    subsystem : Subsystem
        G (eq. timesys).
    argument : str
        The argument's name, used in error messages.

    Returns
    -------
    Subsystem
        ``subsystem`` itself.

    Raises
    ------
    SystemTypeError
        Anything but a :class:`Subsystem`; for a :class:`control.StateSpace` or an
        :class:`~retrofit_control.linalg.lti.LTI` the message points to :meth:`Subsystem.from_statespace`,
        which splits the signals into the groups v, d, u and w, z, y.
    """
    if isinstance(subsystem, Subsystem):
        return subsystem
    if isinstance(subsystem, LTI | ControllerSystem) or _is_statespace(subsystem):
        raise SystemTypeError(
            f"{argument}: got a bare {_type(subsystem)}, which does not say which signals are v, d, u (inputs) and "
            "w, z, y (outputs); build the subsystem with Subsystem.from_statespace(sys, inputs={'v': [...], "
            "'d': [...], 'u': [...]}, outputs={'w': [...], 'z': [...], 'y': [...]})"
        )
    raise SystemTypeError(f"{argument}: expected a Subsystem, got {_type(subsystem)}{_hint(subsystem, 'subsystem')}")


def as_environment(
    environment: object, *, argument: str = "environment", allow_none: bool = False, subsystem: Subsystem | None = None
) -> Environment | None:
    """An environment Ḡ or a model Ḡ_apx of it (w → v, eq. envsys), converted once.

    Parameters
    ----------
    environment : Environment, LTI or control.StateSpace
        A continuous-time system with inputs w and outputs v.  A :class:`control.StateSpace` is converted
        with :meth:`Environment.from_statespace`.  Unnamed or with default names (``u[0]``, ``w[0]``, …):
        in the order of G's w and v.
    argument : str
        The argument's name, used in error messages and as the name of a converted environment.
    allow_none : bool
        Return ``None`` for ``None`` (e.g. "no model") instead of refusing it.
    subsystem : Subsystem, optional
        G: where both carry names, the environment's inputs and outputs are matched to G's w and v signals
        by name and reordered (:func:`~retrofit_control.model.signals.match_signals`); the result carries
        G's names.

    Returns
    -------
    Environment or None

    Raises
    ------
    SystemTypeError
        Anything else, a controller of the package included.
    ShapeError
        A discrete-time system; with ``subsystem``, names that are not G's w (inputs) or v (outputs).
    """
    E = _as_environment(environment, argument, allow_none)
    if E is None or subsystem is None:
        return E
    return _matched_environment(E, as_subsystem(subsystem), argument)


def _matched_environment(E: Environment, G: Subsystem, argument: str) -> Environment:
    """``E`` with its channels reordered to G's w and v by name (unchanged when positional or in order)."""
    if (E.n_w, E.n_v) != (G.dims.w, G.dims.v):
        return E  # the port check names the sizes
    owner = argument if E.name in ("environment", argument) else f"{argument} ({E.name})"
    pw = match_signals(E.labels[0], G.labels["w"], what="inputs (w)", owner=owner, target=f"the w signals of {G.name}")
    pv = match_signals(E.labels[1], G.labels["v"], what="outputs (v)", owner=owner, target=f"the v signals of {G.name}")
    if is_identity(pw) and is_identity(pv):
        return E
    labels = (G.labels["w"] if pw is not None else E.labels[0], G.labels["v"] if pv is not None else E.labels[1])
    return Environment(E.A, *_permuted(E.B, E.C, E.D, pw, pv), name=E.name, labels=labels)


def _permuted(B, C, D, p_in: tuple[int, ...] | None, p_out: tuple[int, ...] | None):
    """B, C, D with the inputs taken in the order ``p_in`` and the outputs in ``p_out`` (``None``: as they are)."""
    ii = list(range(B.shape[1])) if p_in is None else list(p_in)
    io = list(range(C.shape[0])) if p_out is None else list(p_out)
    return B[:, ii], C[io, :], D[np.ix_(io, ii)]


def _as_environment(environment: object, argument: str, allow_none: bool) -> Environment | None:
    if isinstance(environment, Environment):
        return environment
    if environment is None and allow_none:
        return None
    if isinstance(environment, ControllerSystem):
        raise SystemTypeError(
            f"{argument}: got a {_type(environment)}, a controller; expected the environment (or a model of it), "
            "a system w → v: an Environment, LTI or control.StateSpace"
        )
    if isinstance(environment, LTI):
        return Environment(environment.A, environment.B, environment.C, environment.D, name=argument,
                           labels=(environment.inputs, environment.outputs))
    if _is_statespace(environment):
        return Environment.from_statespace(environment, name=argument)
    accepted = "an Environment, LTI or control.StateSpace (inputs w, outputs v)" + (", or None" if allow_none else "")
    raise SystemTypeError(f"{argument}: expected {accepted}, got {_type(environment)}{_hint(environment, 'environment')}")


def as_controller(
    controller: object,
    *,
    argument: str = "controller",
    allow_none: bool = True,
    subsystem: Subsystem | None = None,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
) -> LTI | None:
    """The realization of a controller u = +K(y, w, v) (eq. contime), converted once.

    Parameters
    ----------
    controller : ControllerSystem, LTI, control.StateSpace or None
        A controller of the package (:class:`ControllerSystem`: its realization), an
        :class:`~retrofit_control.linalg.lti.LTI`, or a continuous-time :class:`control.StateSpace`; acting
        as u = +K(y, w, v).  Unnamed or with default names: inputs ordered (y, w, v), outputs u.
        ``None``: no control.
    argument : str
        The argument's name, used in error messages.
    allow_none : bool
        Accept ``None`` (the network without control).
    subsystem : Subsystem, optional
        G: where both carry names, the controller's inputs are matched to G's (y, w, v) signals and its
        outputs to G's u by name and reordered (:func:`~retrofit_control.model.signals.match_signals`); the
        result carries G's names.
    inputs, outputs : sequence of str, optional
        Names of the controller's inputs and outputs given apart from it (e.g. the ``inputs`` and
        ``outputs`` arrays of a controller file); they must name every input (output) once.

    Returns
    -------
    LTI or None

    Raises
    ------
    SystemTypeError
        Anything else.
    ShapeError
        A discrete-time system; ``inputs`` or ``outputs`` of the wrong length; with ``subsystem``, names that
        are not G's.
    """
    K = _as_controller(controller, argument, allow_none)
    if K is None:
        return None
    if inputs is not None or outputs is not None:
        K = _relabelled(K, inputs, outputs, argument)
    if subsystem is None:
        return K
    return _matched_controller(K, as_subsystem(subsystem), argument)


def _relabelled(K: LTI, inputs, outputs, argument: str) -> LTI:
    """``K`` with the names given apart from it, their number checked."""
    names = {}
    for side, given, size, where in (("inputs", inputs, K.n_inputs, "columns of B and D"),
                                     ("outputs", outputs, K.n_outputs, "rows of C and D")):
        if given is None:
            names[side] = getattr(K, side)
            continue
        given = tuple(str(n) for n in given)
        if len(given) != size:
            raise ShapeError(
                f"{argument}: its {side} array names {len(given)} signals {list(given)}, but the controller has "
                f"{size} {side} ({where}); name every {side[:-1]} once, or leave the names out"
            )
        names[side] = given
    return LTI(K.A, K.B, K.C, K.D, inputs=names["inputs"], outputs=names["outputs"])


def _matched_controller(K: LTI, G: Subsystem, argument: str) -> LTI:
    """``K`` with its inputs reordered to G's (y, w, v) and its outputs to G's u by name."""
    d = G.dims
    if (K.n_inputs, K.n_outputs) != (d.y + d.w + d.v, d.u):
        return K  # the port check names the sizes
    wanted_in, wanted_out = G.names("y", "w", "v"), G.labels["u"]
    pi = match_signals(K.inputs, wanted_in, what="inputs", owner=argument, target=f"the (y, w, v) signals of {G.name}")
    po = match_signals(K.outputs, wanted_out, what="outputs", owner=argument, target=f"the u signals of {G.name}")
    if is_identity(pi) and is_identity(po):
        return K
    return LTI(K.A, *_permuted(K.B, K.C, K.D, pi, po),
               inputs=wanted_in if pi is not None else K.inputs, outputs=wanted_out if po is not None else K.outputs)


def _as_controller(controller: object, argument: str, allow_none: bool) -> LTI | None:
    if controller is None and allow_none:
        return None
    discrete = getattr(controller, "dt", 0) not in (0, None)
    if discrete and (isinstance(controller, ControllerSystem) or _is_statespace(controller)):
        from retrofit_control.errors import DiscreteTimeError

        raise DiscreteTimeError(
            f"{argument}: a discrete-time controller (dt = {controller.dt}) where a continuous-time one is needed; "
            "evaluate_loop(G, E, Kd) and retrofit_control.analysis.sampled.sampled_verdict judge its sampled-data "
            "loop (continuous G and Ḡ, sampled y, w, v, held u), or pass the continuous controller"
        )
    if isinstance(controller, ControllerSystem):
        return controller.lti
    if isinstance(controller, LTI):
        return controller
    if _is_statespace(controller):
        return LTI.from_statespace(controller, argument=argument)
    role = "module" if "module" in argument else ""  # K̂ takes (ŷ, ŵ), a controller (y, w, v)
    ports = "inputs ŷ, ŵ; outputs u" if role else "inputs y, w, v; outputs u"
    accepted = f"a controller of the package, an LTI or a control.StateSpace ({ports})"
    raise SystemTypeError(
        f"{argument}: expected {accepted}" + (" or None" if allow_none else "")
        + f", got {_type(controller)}{_hint(controller, role)}"
    )


__all__ = ["FEEDBACK_SIGN", "ControllerSystem", "as_controller", "as_environment", "as_subsystem"]
