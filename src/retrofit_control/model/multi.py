"""A network with several subsystems G_1 … G_N, one per operator, and the rest of the network.

The paper treats one subsystem G and lumps everything else into its environment Ḡ (eq. prefed).  Here
the network has N subsystems, each with its own ports (eq. timesys)

    ẋ_i = A_i x_i + B_i u_i + L_i v_i + W_i d_i,   w_i = Γ_i x_i,  z_i = S_i x_i,  y_i = C_i x_i,

and the *rest of the network* R : w = (w_1, …, w_N) ↦ v = (v_1, …, v_N), an :class:`Environment` of the
stacked interconnection signals (its state is the rest's own nodes; its feedthrough D holds the direct
couplings between subsystems, D_ik for i ≠ k, and each subsystem's own grounding D_ii).

The environment Ḡ_i of operator i is everything outside G_i: R closed with every G_k, k ≠ i, and with
the controllers the other operators have installed (d_k = 0).  :meth:`MultiNetwork.environment_of` derives
it as an :class:`Environment` w_i → v_i, so everything written for one subsystem (admissibility, G⁺, the
cascade, identification) applies to operator i unchanged.

Controllers are taken as realizations u_k = K_k(y_k, w_k, v_k) (inputs ordered (y, w, v), eq. contime);
an object with an ``lti`` attribute (a retrofit or simple controller) is accepted too.

Builders: the constructor itself (from matrices), and in :mod:`retrofit_control.model.multi_oscillators`
:func:`~retrofit_control.model.multi_oscillators.multi_oscillator_network` (an oscillator graph with several
node sets) and :func:`~retrofit_control.model.multi_oscillators.operators_network` (the enlarged grid of the
study: 2–4 copies of the paper's subsystem on different sides of a larger grid).

Hook for a power-system layer (e.g. the 68-bus system with several generators retrofitted independently):
a builder returns ``MultiNetwork(subsystems=(G_1, …, G_N), rest=R, names=...)``, each G_i a generator's
:class:`Subsystem` with w_i its interconnection outputs (e.g. terminal angle/voltage) and v_i the power flows
into it, R : (w_1, …, w_N) ↦ (v_1, …, v_N) the network and every other machine (static for a Kron-reduced
network, dynamic otherwise).  Everything here and in :mod:`retrofit_control.analysis.multi` then applies
unchanged; nothing in this package depends on such a layer.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from retrofit_control.errors import ParameterError, ShapeError
from retrofit_control.linalg.lti import LTI, block_diag
from retrofit_control.model.systems import Environment, Subsystem, signal_names

#: Signal groups of a subsystem, in the order of :class:`~retrofit_control.model.systems.Dims`.
PORTS = ("x", "u", "v", "d", "w", "z", "y")


def controller_realization(controller) -> LTI:
    """The realization of a controller given as an :class:`LTI` or as an object with an ``lti`` attribute.

    Parameters
    ----------
    controller : LTI or RetrofitController or SimpleController
        u = K(y, w, v), inputs ordered (y, w, v).

    Returns
    -------
    LTI

    Raises
    ------
    ShapeError
        ``controller`` is neither.
    """
    lti = getattr(controller, "lti", controller)
    if not isinstance(lti, LTI):
        raise ShapeError(
            f"a controller must be an LTI or a retrofit/simple controller (with .lti), got {type(controller).__name__}"
        )
    return lti


@dataclass(frozen=True, eq=False)
class MultiNetwork:
    """Subsystems G_1 … G_N of N operators and the rest of the network R : w ↦ v.

    Parameters
    ----------
    subsystems : sequence of Subsystem
        G_1 … G_N (eq. timesys each); at least two.
    rest : Environment
        R : (w_1, …, w_N) ↦ (v_1, …, v_N), the stacked interconnection signals in operator order; static
        (a coupling matrix) or dynamic (the rest's own nodes).
    names : sequence of str, optional
        Operator names (default ``"G1"``, ``"G2"``, …); unique.
    info : dict, optional
        How the network was built (node sets of an oscillator graph, …), JSON-safe.

    Raises
    ------
    ShapeError
        Fewer than two subsystems, or ``rest`` does not map Σ dim w_i to Σ dim v_i.
    ParameterError
        Names are not unique or their count differs from the subsystems'.
    """

    subsystems: tuple[Subsystem, ...]
    rest: Environment
    names: tuple[str, ...] = ()
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        subs = tuple(self.subsystems)
        if len(subs) < 2 or not all(isinstance(G, Subsystem) for G in subs):
            raise ShapeError(f"a network of several operators needs at least two Subsystem objects, got {len(subs)}")
        names = tuple(self.names) or tuple(f"G{k + 1}" for k in range(len(subs)))
        if len(names) != len(subs) or len(set(names)) != len(names):
            raise ParameterError(f"operator names {list(names)} must be unique, one per subsystem ({len(subs)})")
        nw = sum(G.dims.w for G in subs)
        nv = sum(G.dims.v for G in subs)
        if (self.rest.n_v, self.rest.n_w) != (nv, nw):
            raise ShapeError(
                f"{self.rest.name}: the rest of the network maps {self.rest.n_w} w signals to {self.rest.n_v} v "
                f"signals, but the subsystems have Σ dim w = {nw} and Σ dim v = {nv} (in operator order "
                f"{', '.join(names)}); its D must have shape ({nv}, {nw})"
            )
        object.__setattr__(self, "subsystems", subs)
        object.__setattr__(self, "names", names)

    # ------------------------------------------------------------------ sizes
    @property
    def n_operators(self) -> int:
        """Number of subsystems N."""
        return len(self.subsystems)

    def index(self, operator: int | str) -> int:
        """The position of an operator given by index or name.

        Parameters
        ----------
        operator : int or str
            A 0-based index or one of :attr:`names`.

        Returns
        -------
        int

        Raises
        ------
        ParameterError
            Unknown name or index out of range.
        """
        if isinstance(operator, str):
            if operator not in self.names:
                raise ParameterError(f"unknown operator {operator!r}; the operators are {', '.join(self.names)}")
            return self.names.index(operator)
        if isinstance(operator, bool) or not isinstance(operator, int | np.integer) or not 0 <= operator < self.n_operators:
            raise ParameterError(f"operator index {operator!r} out of range 0..{self.n_operators - 1}")
        return int(operator)

    def slices(self, port: str) -> list[slice]:
        """Where each operator's signal ``port`` (one of :data:`PORTS`) sits in the stacked signal.

        Parameters
        ----------
        port : str
            One of ``"x"``, ``"u"``, ``"v"``, ``"d"``, ``"w"``, ``"z"``, ``"y"``.

        Returns
        -------
        list of slice
            One slice per operator, in operator order.

        Raises
        ------
        ParameterError
            Unknown port.

        Examples
        --------
        ``net.slices("w")[1]`` selects w_2 in w = (w_1, …, w_N), i.e. an input block of :attr:`rest`.
        """
        if port not in PORTS:
            raise ParameterError(f"unknown port {port!r}; use one of {', '.join(PORTS)}")
        out, k = [], 0
        for G in self.subsystems:
            n = getattr(G.dims, port)
            out.append(slice(k, k + n))
            k += n
        return out

    def stacked(self) -> Subsystem:
        """All subsystems as one block-diagonal :class:`Subsystem` (ports stacked in operator order).

        Closed with :attr:`rest` it is the pre-existing network; random rests of the network for
        Definition 2.1 are random environments of this subsystem.
        """
        mats = {k: block_diag(*(getattr(G, k) for G in self.subsystems)) for k in ("A", "B", "L", "W", "Gamma", "S", "C")}
        return Subsystem(**mats, name="all subsystems")

    def with_rest(self, rest: Environment) -> MultiNetwork:
        """The same subsystems with another rest of the network (e.g. a random admissible one).

        Parameters
        ----------
        rest : Environment
            The new R : (w_1, …, w_N) ↦ (v_1, …, v_N).

        Returns
        -------
        MultiNetwork
            Same subsystems, names and (a copy of) ``info``.
        """
        return MultiNetwork(self.subsystems, rest, self.names, dict(self.info))

    # ---------------------------------------------------------- derived systems
    def environment_of(self, operator: int | str, controllers: Mapping[int | str, object] | None = None) -> Environment:
        """Ḡ_i : w_i ↦ v_i, everything outside G_i (the rest, the other subsystems, their controllers).

        Parameters
        ----------
        operator : int or str
            i.
        controllers : mapping, optional
            Controllers installed by the *other* operators, ``{k: K_k}`` (u_k = K_k(y_k, w_k, v_k)); operator
            i's own entry, if present, is ignored (it is not part of its environment).

        Returns
        -------
        Environment
            State (x_k for k ≠ i, x_R, x_K of each controller), named ``"environment of <name>"``.
        """
        i = self.index(operator)
        others = {k: c for k, c in self._controllers(controllers).items() if k != i}
        lti = network_lti(self, others, cut=i, outputs=(("v", i),))
        return Environment(lti.A, lti.B, lti.C, lti.D, name=f"environment of {self.names[i]}")

    def operator_view(self, operator: int | str, controllers: Mapping[int | str, object] | None = None) -> OperatorView:
        """Operator i's single-subsystem problem: G_i and Ḡ_i (:meth:`environment_of`).

        Parameters
        ----------
        operator : int or str
            i, by index or name.
        controllers : mapping, optional
            Controllers installed by the other operators, ``{k: K_k}`` (i's own entry is ignored).

        Returns
        -------
        OperatorView
        """
        i = self.index(operator)
        return OperatorView(self.subsystems[i], self.environment_of(i, controllers), self.names[i], i)

    def _controllers(self, controllers: Mapping[int | str, object] | None) -> dict[int, LTI]:
        out: dict[int, LTI] = {}
        for key, c in (controllers or {}).items():
            if c is None:
                continue
            k = self.index(key)
            K = controller_realization(c)
            self.subsystems[k].check_controller(K, source=f"controller of {self.names[k]}")
            out[k] = K
        return out


@dataclass(frozen=True, eq=False)
class OperatorView:
    """One operator's single-subsystem problem (G_i, Ḡ_i), usable wherever a network with ``subsystem`` and
    ``environment`` is (e.g. :func:`~retrofit_control.envmodels.identification.generate_data`).

    Attributes
    ----------
    subsystem : Subsystem
        G_i.
    environment : Environment
        Ḡ_i, derived from the network (with the other operators' controllers, if any).
    name : str
    index : int
    """

    subsystem: Subsystem
    environment: Environment
    name: str
    index: int


# -------------------------------------------------------------------------------- assembly
def network_lti(
    net: MultiNetwork,
    controllers: Mapping[int | str, object] | None = None,
    *,
    cut: int | None = None,
    inputs: Sequence[tuple[str, int]] | None = None,
    outputs: Sequence[tuple[str, int]] = (),
) -> LTI:
    """The network with some controllers, as one LTI with chosen inputs and outputs.

    State (x_k of every subsystem present, x_R, x_K of every controller, in operator order).  Without
    ``cut`` every subsystem is present; with ``cut = i``, G_i is removed and w_i becomes an input (the
    environment of operator i).

    Parameters
    ----------
    net : MultiNetwork
    controllers : mapping, optional
        ``{k: K_k}``, u_k = K_k(y_k, w_k, v_k); a cut operator must not have one.
    cut : int, optional
        Operator whose subsystem is removed.
    inputs : sequence of (port, k), optional
        ``("d", k)`` disturbance d_k, ``("u", k)`` an input added to u_k (for an uncontrolled k: the
        input itself), ``("v", k)`` a signal added to v_k (entering G_k), ``("w", cut)`` the cut w_i.
        Default: ``("w", cut)`` when cutting, else every d_k.
    outputs : sequence of (port, k)
        ``("w"|"v"|"z"|"y"|"u", k)``.

    Returns
    -------
    LTI
        With signal names like ``"G2.z[0]"``.

    Raises
    ------
    ParameterError
        A port is unknown or refers to the cut subsystem wrongly.
    """
    Ks = net._controllers(controllers)
    subs = net.subsystems
    N = net.n_operators
    if cut is not None:
        cut = net.index(cut)
        if cut in Ks:
            raise ParameterError(f"operator {net.names[cut]} is cut out of the network; it cannot have a controller here")
    present = [k for k in range(N) if k != cut]
    if inputs is None:
        inputs = [("w", cut)] if cut is not None else [("d", k) for k in range(N)]
    R = net.rest
    # state layout
    xo: dict[int, slice] = {}
    pos = 0
    for k in present:
        xo[k] = slice(pos, pos + subs[k].n)
        pos += subs[k].n
    xr = slice(pos, pos + R.n_states)
    pos += R.n_states
    ko: dict[int, slice] = {}
    for k in sorted(Ks):
        ko[k] = slice(pos, pos + Ks[k].n_states)
        pos += Ks[k].n_states
    nx_ = pos
    # external inputs
    in_cols: list[tuple[str, int, slice]] = []
    m = 0
    for port, k in inputs:
        k = net.index(k)
        if port == "w":
            if k != cut:
                raise ParameterError(f"input ('w', {k}) is only available for the cut operator")
            size = subs[k].dims.w
        elif port in ("d", "u", "v"):
            if k == cut:
                raise ParameterError(f"operator {net.names[k]} is cut out; input ({port!r}, {k}) does not exist")
            size = getattr(subs[k].dims, port)
        else:
            raise ParameterError(f"unknown input port {port!r}; use 'd', 'u', 'v' or 'w'")
        in_cols.append((port, k, slice(m, m + size)))
        m += size

    def zeros(rows: int) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((rows, nx_)), np.zeros((rows, m))

    def ext(port: str, k: int) -> np.ndarray:
        """Selector of the external input (port, k): (size, m)."""
        size = subs[k].dims.w if port == "w" else getattr(subs[k].dims, port)
        E = np.zeros((size, m))
        for p, kk, sl in in_cols:
            if p == port and kk == k:
                E[:, sl] += np.eye(size)
        return E

    # w (stacked) = Wx x + We e
    wsl = net.slices("w")
    vsl = net.slices("v")
    Wx, We = zeros(R.n_w)
    for k in range(N):
        if k == cut:
            We[wsl[k]] = ext("w", k)
        else:
            Wx[wsl[k], xo[k]] = subs[k].Gamma
    # v (stacked) = C_R x_R + D w (+ injections)
    Vx = R.D @ Wx
    Vx[:, xr] += R.C
    Ve = R.D @ We
    for k in present:
        Ve[vsl[k]] += ext("v", k)
    # measurement m_k = (y_k, w_k, v_k) and u_k
    Ux: dict[int, np.ndarray] = {}
    Ue: dict[int, np.ndarray] = {}
    Mx: dict[int, np.ndarray] = {}
    Me: dict[int, np.ndarray] = {}
    for k in present:
        G = subs[k]
        d = G.dims
        yx, ye = zeros(d.y)
        yx[:, xo[k]] = G.C
        Mx[k] = np.vstack([yx, Wx[wsl[k]], Vx[vsl[k]]])
        Me[k] = np.vstack([ye, We[wsl[k]], Ve[vsl[k]]])
        ux, ue = zeros(d.u)
        ue += ext("u", k)
        if k in Ks:
            K = Ks[k]
            ux = ux + K.D @ Mx[k]
            ux[:, ko[k]] += K.C
            ue = ue + K.D @ Me[k]
        Ux[k], Ue[k] = ux, ue
    A = np.zeros((nx_, nx_))
    B = np.zeros((nx_, m))
    for k in present:
        G = subs[k]
        r = xo[k]
        A[r, r] += G.A
        A[r] += G.B @ Ux[k] + G.L @ Vx[vsl[k]]
        B[r] += G.B @ Ue[k] + G.L @ Ve[vsl[k]] + G.W @ ext("d", k)
    A[xr, xr] += R.A
    A[xr] += R.B @ Wx
    B[xr] += R.B @ We
    for k, K in Ks.items():
        r = ko[k]
        A[r, r] += K.A
        A[r] += K.B @ Mx[k]
        B[r] += K.B @ Me[k]
    # outputs
    Cs, Ds, names_out = [], [], []
    for port, k in outputs:
        k = net.index(k)
        G = subs[k]
        if port == "w":
            cx, ce = Wx[wsl[k]], We[wsl[k]]
        elif port == "v":
            cx, ce = Vx[vsl[k]], Ve[vsl[k]]
        elif port in ("z", "y"):
            if k == cut:
                raise ParameterError(f"operator {net.names[k]} is cut out; output ({port!r}, {k}) does not exist")
            cx, ce = zeros(getattr(G.dims, port))
            cx[:, xo[k]] = G.S if port == "z" else G.C
        elif port == "u":
            if k == cut:
                raise ParameterError(f"operator {net.names[k]} is cut out; output ('u', {k}) does not exist")
            cx, ce = Ux[k], Ue[k]
        else:
            raise ParameterError(f"unknown output port {port!r}; use 'w', 'v', 'z', 'y' or 'u'")
        Cs.append(cx)
        Ds.append(ce)
        names_out += [f"{net.names[k]}.{s}" for s in signal_names(port, cx.shape[0])]
    C = np.vstack(Cs) if Cs else np.zeros((0, nx_))
    D = np.vstack(Ds) if Ds else np.zeros((0, m))
    names_in = []
    for port, k, sl in in_cols:
        names_in += [f"{net.names[k]}.{s}" for s in signal_names(port, sl.stop - sl.start)]
    return LTI(A, B, C, D, inputs=tuple(names_in), outputs=tuple(names_out))


def stacked_controller(net: MultiNetwork, controllers: Mapping[int | str, object]) -> LTI:
    """The controllers of several operators as one block-diagonal controller of :meth:`MultiNetwork.stacked`.

    Inputs ordered (y, w, v) of the stacked subsystem (all y, then all w, then all v), outputs u stacked;
    an operator without a controller gets u_k = 0.  Closed with :meth:`MultiNetwork.stacked` and
    :attr:`MultiNetwork.rest` by :func:`retrofit_control.analysis.closed_loop.closed_loop`, it is the whole
    network with these controllers.

    Parameters
    ----------
    net : MultiNetwork
        The network whose stacked signals the controller uses.
    controllers : mapping
        ``{k: K_k}`` (index or name), u_k = K_k(y_k, w_k, v_k); ``None`` entries are skipped.

    Returns
    -------
    LTI
        (y, w, v) stacked → u stacked, state (x_K of each controller, in operator order).
    """
    Ks = net._controllers(controllers)
    ys, ws, vs, us = net.slices("y"), net.slices("w"), net.slices("v"), net.slices("u")
    ny, nw, nv, nu = (s[-1].stop for s in (ys, ws, vs, us))
    nk = sum(K.n_states for K in Ks.values())
    A = np.zeros((nk, nk))
    B = np.zeros((nk, ny + nw + nv))
    C = np.zeros((nu, nk))
    D = np.zeros((nu, ny + nw + nv))
    p = 0
    for k in sorted(Ks):
        K = Ks[k]
        r = slice(p, p + K.n_states)
        cols = np.r_[np.arange(ys[k].start, ys[k].stop), ny + np.arange(ws[k].start, ws[k].stop),
                     ny + nw + np.arange(vs[k].start, vs[k].stop)]
        A[r, r] = K.A
        B[np.ix_(np.arange(r.start, r.stop), cols)] = K.B
        C[us[k], r] = K.C
        D[np.ix_(np.arange(us[k].start, us[k].stop), cols)] = K.D
        p += K.n_states
    return LTI(A, B, C, D)


__all__ = [
    "PORTS",
    "MultiNetwork",
    "OperatorView",
    "controller_realization",
    "network_lti",
    "stacked_controller",
]
