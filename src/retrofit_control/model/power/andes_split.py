"""The split of an ANDES grid's Jacobians at one synchronous machine into G and its environment Ḡ (numpy only).

:func:`split_jacobians` splits the DAE of :class:`~.AndesGrid` at one
machine (eqs. timesys and envsys of the paper): G is the machine with its exciter, governor and PSS (and the
frequency measurements its PSS reads), with the algebraic variables of those devices eliminated inside G; Ḡ is
everything else.  :func:`~retrofit_control.model.power.andes_case.split_andes_generator` is the entry point: it
finds the machine's setpoints in the ANDES case and its input columns by finite differences, then calls
:func:`split_jacobians`.  The signals:

* **v** = what G reads of the grid: the terminal bus voltage angle θ_k and magnitude V_k (ANDES's
  ``a`` and ``v`` of the bus; any other variable of the rest that G's equations read is added to v, named);
* **w** = what the rest of the grid reads of G: the machine's active and reactive power injected into
  its bus *at the operating-point voltage*, ΔP = −∂g_a/∂x_G·Δx_G and ΔQ likewise (the Norton source in
  power coordinates: ANDES writes the bus equations as power balances).  The machine's dependence of its
  injection on the terminal voltage at fixed states (its Norton admittance) is part of Ḡ, as generator
  k's stator equation is part of Ḡ in :func:`~retrofit_control.model.power.linearize.split_at_generator`;
* **u** = the exciter's voltage reference (ANDES setpoint ``vref``, parameter ``vref0``, pu);
* **d** = the governor's power reference (setpoint ``pref``, parameter ``pref0``, pu on the system base),
  or the machine's mechanical power ``tm0`` where it has no governor;
* **z** = the rotor speed deviation Δω (pu), **y** = every state of G.

G with Ḡ gives back A (the closure identity, :func:`closure_error`), and :func:`refuse_unstable` refuses a grid
that is not proven stable (Definition 2.1), naming its unstable modes (:func:`unstable_modes`).  Like the
GUILDA split, G and Ḡ are realized in the balanced coordinates of the whole A (powers of 2); y, w and z read
physical deviations, u, d and v are unscaled.  This module never imports ANDES.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from retrofit_control.errors import ConfigError, DataError, InadmissibleEnvironmentError
from retrofit_control.linalg.lti import LTI, as_lti
from retrofit_control.model.power.andes_reduction import AndesGrid
from retrofit_control.model.systems import Environment, Subsystem


@dataclass(frozen=True)
class Machine:
    """A synchronous machine of an ANDES case and the controls attached to it.

    Attributes
    ----------
    idx : str or int
        Its ANDES idx.
    model : str
        Its ANDES model (``GENROU``, ``GENCLS``).
    bus : int or str
        The idx of its bus (the bus number of a PSS/E case).
    devices : tuple of (str, object)
        (model, idx) of the machine, its exciter, governor and PSS.
    exciter : (str, object) or None
    governor : (str, object) or None
    """

    idx: object
    model: str
    bus: object
    devices: tuple
    exciter: tuple | None
    governor: tuple | None



def resolve_generator(machines: Sequence[Machine], key: object) -> Machine:
    """The machine that ``--generator KEY`` names: a bus number, or an ANDES idx (``idx:NAME`` forces it).

    Parameters
    ----------
    machines : sequence of Machine
        The case's machines (:attr:`~.AndesGrid.machines`).
    key : int or str
        A bus number (the machine on that bus), or the ANDES idx of the machine; ``"idx:NAME"`` reads it as an
        idx only.

    Returns
    -------
    Machine

    Raises
    ------
    ConfigError
        No machine matches, or the bus holds several (the message lists their idx).
    """
    text = str(key).strip()
    listing = "; ".join(f"bus {m.bus}: idx {m.idx} ({m.model})" for m in machines)
    if text.startswith("idx:"):
        hits = [m for m in machines if str(m.idx) == text[4:]]
        if not hits:
            raise ConfigError(f"--generator {text}: no machine has ANDES idx {text[4:]!r}; machines are {listing}")
        return hits[0]
    on_bus = [m for m in machines if str(m.bus) == text]
    if len(on_bus) == 1:
        return on_bus[0]
    if len(on_bus) > 1:
        raise ConfigError(
            f"--generator {text}: bus {text} holds {len(on_bus)} machines, "
            + ", ".join(f"idx {m.idx} ({m.model})" for m in on_bus)
            + f"; give the machine's idx, e.g. --generator idx:{on_bus[0].idx}"
        )
    by_idx = [m for m in machines if str(m.idx) == text]
    if by_idx:
        return by_idx[0]
    raise ConfigError(f"--generator {text}: no machine at bus {text} and none with idx {text!r}; machines are {listing}")



@dataclass(frozen=True, eq=False)
class AndesSplit:
    """An ANDES grid split at one machine: G (machine, exciter, governor, PSS) and its environment Ḡ.

    Attributes
    ----------
    subsystem : Subsystem
        G of eq. (timesys), signals named with units (module docstring).
    environment : Environment
        Ḡ : w → v of eq. (envsys).
    grid : AndesGrid
    machine : Machine
    bus_number : int or str
        The machine's bus.
    subsystem_states, environment_states : numpy.ndarray of int
        Positions of G's and Ḡ's states in :attr:`~.AndesGrid.x_names`.
    state_names : tuple of str
        ANDES names of G's states.
    y_states, z_states : tuple of str
        What y and z measure.
    scaling : numpy.ndarray
        Physical state = scaling × realization state, for (x_G, x_Ḡ).
    inputs : dict
        ``{"u": (model, idx, parameter), "d": (...)}``: the setpoints u and d perturb.
    input_columns : dict
        ``{"u": (p_f, p_g), "d": ...}``: ∂f/∂p and ∂g/∂p of the whole DAE (finite differences, exact for the
        affine setpoint equations).
    """

    subsystem: Subsystem
    environment: Environment
    grid: AndesGrid
    machine: Machine
    bus_number: object
    subsystem_states: np.ndarray
    environment_states: np.ndarray
    state_names: tuple
    y_states: tuple
    z_states: tuple
    scaling: np.ndarray
    inputs: dict
    input_columns: dict

    def permutation(self) -> np.ndarray:
        """Whole-state positions of the closed loop's state (x_G, x_Ḡ) of eq. (timepre)."""
        return np.concatenate([self.subsystem_states, self.environment_states])


#: Physical symbols of ANDES variable names in signal labels.
SYMBOLS = {"a": "θ", "v": "V", "omega": "ω", "delta": "δ"}


def _label(name: str, unit: str, role: str = "") -> str:
    var, *rest = name.split(" ")
    return f"Δ{SYMBOLS.get(var, var)} {' '.join(rest)}{role} [{unit}]".replace("  ", " ")


def split_jacobians(
    grid: AndesGrid,
    machine: Machine,
    inputs: dict,
    input_columns: Callable,
    *,
    companions: Sequence[str] = (),
    y: Sequence[str] | None = None,
    z: Sequence[str] | None = None,
    balance: bool = True,
) -> AndesSplit:
    """Split the grid's Jacobians at ``machine`` into G and Ḡ (module docstring).

    Parameters
    ----------
    grid : AndesGrid
        The reduced DAE (:func:`~retrofit_control.model.power.andes_case.load_andes_grid`).
    machine : Machine
        The machine; its :attr:`Machine.devices` are G's devices.
    inputs : dict
        ``{"u": (model, idx, parameter), "d": (model, idx, parameter)}``: the setpoints u and d perturb.
    input_columns : callable
        ``input_columns(model, idx, parameter) -> (p_f, p_g)``: ∂f/∂p and ∂g/∂p of the whole DAE in the rows of
        ``grid`` (:func:`~retrofit_control.model.power.andes_case.parameter_columns`).
    companions : sequence of str
        Models whose devices belong to G when G's devices read them (ANDES's ``FreqMeasurement`` group: the
        PSS's transducer).
    y : sequence of str, optional
        ANDES names of G's states measured by y (default all of G's states).
    z : sequence of str, optional
        G's states in z (default the machine's ``omega``).
    balance : bool
        Realize G and Ḡ in the balanced coordinates of the whole A; physical ones with ``False``.

    Returns
    -------
    AndesSplit

    Raises
    ------
    ConfigError
        An unknown state name in ``y`` or ``z``.
    DataError
        G's internal algebraic equations are singular, or a setpoint reaches equations outside G's devices.
    """
    mach = machine
    u_sp, d_sp = inputs["u"], inputs["d"]
    devs = set(mach.devices)
    fm_models = set(companions)
    while True:
        xg = np.array([i for i, o in enumerate(grid.x_owner) if o in devs], dtype=int)
        yg = np.array([i for i, o in enumerate(grid.y_owner) if o in devs], dtype=int)
        rows_x, rows_y = np.zeros(grid.n_states, bool), np.zeros(len(grid.y_names), bool)
        rows_x[xg], rows_y[yg] = True, True
        dep_x = (np.abs(grid.fx[xg]).sum(0) + np.abs(grid.gx[yg]).sum(0)) > 0
        dep_y = (np.abs(grid.fy[xg]).sum(0) + np.abs(grid.gy[yg]).sum(0)) > 0
        ext = [grid.x_owner[i] for i in np.flatnonzero(dep_x & ~rows_x)]
        ext += [grid.y_owner[i] for i in np.flatnonzero(dep_y & ~rows_y)]
        more = {o for o in ext if o is not None and o[0] in fm_models} - devs
        if not more:
            break
        devs |= more
    xo = np.setdiff1d(np.arange(grid.n_states), xg)
    yn = np.setdiff1d(np.arange(len(grid.y_names)), yg)
    vx = np.flatnonzero(dep_x & ~rows_x)  # environment states G reads (rare)
    vy = np.flatnonzero(dep_y & ~rows_y)  # environment algebraics G reads: the bus's a, v
    # G: T ẋ = Fxx x + Fxy y_G + Fv v, 0 = Gxx x + Gyy y_G + Gv v
    Fxx, Fxy = grid.fx[np.ix_(xg, xg)], grid.fy[np.ix_(xg, yg)]
    Gxx, Gyy = grid.gx[np.ix_(yg, xg)], grid.gy[np.ix_(yg, yg)]
    Fv = np.hstack([grid.fx[np.ix_(xg, vx)], grid.fy[np.ix_(xg, vy)]])
    Gv = np.hstack([grid.gx[np.ix_(yg, vx)], grid.gy[np.ix_(yg, vy)]])
    try:
        lu = sla.lu_factor(Gyy) if yg.size else None
    except (ValueError, np.linalg.LinAlgError) as exc:  # pragma: no cover - lu_factor warns rather than raises
        raise DataError(f"machine {mach.idx}: its devices' algebraic equations are singular ({exc})") from exc

    def inside(M):  # G_yy⁻¹ M
        return sla.lu_solve(lu, M) if yg.size else np.zeros((0, M.shape[1]))

    Tg = grid.Tf[xg][:, None]
    A = (Fxx - Fxy @ inside(Gxx)) / Tg
    L = (Fv - Fxy @ inside(Gv)) / Tg
    cols = {}
    BW = []
    for key, sp in (("u", u_sp), ("d", d_sp)):
        pf, pg = input_columns(*sp)
        if np.abs(pf[xo]).max(initial=0) > 0 or np.abs(pg[yn]).max(initial=0) > 0:
            raise DataError(f"{sp[0]} {sp[1]}.{sp[2]} reaches equations outside the machine's devices")
        cols[key] = (pf, pg)
        BW.append(((pf[xg] - Fxy @ inside(pg[yg][:, None]).ravel()) / Tg.ravel())[:, None])
    B, W = BW
    # what the rest reads of G: its equations' coupling to (x_G, y_G), y_G eliminated
    Kx = np.vstack([grid.fx[np.ix_(xo, xg)], grid.gx[np.ix_(yn, xg)]])
    Ky = np.vstack([grid.fy[np.ix_(xo, yg)], grid.gy[np.ix_(yn, yg)]])
    Mx = Kx - Ky @ inside(Gxx)  # rows: (x_o, y_N) equations; w = −M x_G on the bus rows
    Mv = -Ky @ inside(Gv)  # the machine's Norton admittance, moved into Ḡ
    tol = 1e-12 * max(1.0, np.abs(Mx).max(initial=0))
    wrows = np.flatnonzero(np.abs(Mx).max(axis=1) > tol)
    sign = np.array([-1.0 if (r >= xo.size and grid.y_names[yn[r - xo.size]].split(" ")[0] in ("a", "v")
                              and grid.y_owner[yn[r - xo.size]][0] == "Bus") else 1.0 for r in wrows])  # fmt: skip
    Gamma = sign[:, None] * Mx[wrows]
    # Ḡ: T_o ẋ_o = Fo [x_o; y_N] + Ew w, 0 = Go [x_o; y_N] + Ew w; v = [x_o; y_N] selected
    no, nn = xo.size, yn.size
    full = np.vstack([np.hstack([grid.fx[np.ix_(xo, xo)], grid.fy[np.ix_(xo, yn)]]),
                      np.hstack([grid.gx[np.ix_(yn, xo)], grid.gy[np.ix_(yn, yn)]])])  # fmt: skip
    vpos = np.concatenate([np.searchsorted(xo, vx), no + np.searchsorted(yn, vy)]).astype(int)
    full[:, vpos] += Mv
    Ew = np.zeros((no + nn, wrows.size))
    Ew[wrows, np.arange(wrows.size)] = sign
    Gnn = full[no:, no:]
    sol = np.linalg.solve(Gnn, np.hstack([full[no:, :no], Ew[no:]]))
    To = grid.Tf[xo][:, None]
    Ae = (full[:no, :no] - full[:no, no:] @ sol[:, :no]) / To
    Be = (Ew[:no] - full[:no, no:] @ sol[:, no:]) / To
    Sel = np.zeros((vpos.size, no + nn))
    Sel[np.arange(vpos.size), vpos] = 1.0
    Ce = Sel[:, :no] - Sel[:, no:] @ sol[:, :no]
    De = -Sel[:, no:] @ sol[:, no:]
    # signals
    names = [grid.x_names[i] for i in xg]
    units = [grid.x_units[i] for i in xg]
    omega = [n for i, n in zip(xg, names, strict=True)
             if grid.x_owner[i] == (mach.model, mach.idx) and n.split(" ")[0] == "omega"]  # fmt: skip
    iz = _pick(z, names, "z", omega)
    iy = _pick(y, names, "y", names)
    if balance:
        perm = np.concatenate([xg, xo])
        scale_full = sla.matrix_balance(grid.A, permute=False, separate=True)[1][0]
        scale = scale_full[perm]
    else:
        scale = np.ones(grid.n_states)
    tg, te = scale[: xg.size], scale[xg.size :]
    A, B, L, W = A * tg[None, :] / tg[:, None], B / tg[:, None], L / tg[:, None], W / tg[:, None]
    Gamma = Gamma * tg[None, :]
    Ae, Be, Ce = Ae * te[None, :] / te[:, None], Be / te[:, None], Ce * te[None, :]
    eye = np.diag(tg)
    vnames = [grid.x_names[i] for i in vx] + [grid.y_names[i] for i in vy]
    vunits = [grid.x_units[i] for i in vx] + [grid.y_units[i] for i in vy]
    wlabels = []
    for r, s in zip(wrows, sign, strict=True):
        eq = grid.x_names[xo[r]] if r < no else grid.y_names[yn[r - no]]
        if s < 0:
            kind, bus = eq.split(" ")[0], " ".join(eq.split(" ")[1:])
            wlabels.append(f"Δ{'P' if kind == 'a' else 'Q'} into {bus} at fixed V (w) [pu]")
        else:
            wlabels.append(f"Δ(equation of {eq}) from G (w)")
    upar = f"{u_sp[0]} {u_sp[1]} {u_sp[2]}"
    dpar = f"{d_sp[0]} {d_sp[1]} {d_sp[2]}" if d_sp else "none"
    labels = {
        "v": tuple(_label(n, u) for n, u in zip(vnames, vunits, strict=True)),
        "w": tuple(wlabels),
        "u": (f"Δvref {upar.rsplit(' ', 1)[0]} [pu]",),
        "d": (f"Δ{dpar.split(' ')[-1]} {' '.join(dpar.split(' ')[:2])} [pu]",),
        "z": tuple(_label(names[i], units[i]) for i in iz),
        "y": tuple(_label(names[i], units[i], " (y)") for i in iy),
    }
    G = Subsystem(A=A, B=B, L=L, W=W, Gamma=Gamma, S=eye[iz], C=eye[iy],
                  name=f"generator {mach.model} {mach.idx} (bus {mach.bus})", labels=labels)  # fmt: skip
    env = Environment(Ae, Be, Ce, De, name=f"{grid.name} seen from {mach.model} {mach.idx}")
    return AndesSplit(
        subsystem=G, environment=env, grid=grid, machine=mach, bus_number=mach.bus, subsystem_states=xg,
        environment_states=xo, state_names=tuple(names), y_states=tuple(names[i] for i in iy),
        z_states=tuple(names[i] for i in iz), scaling=np.concatenate([tg, te]),
        inputs={"u": u_sp, "d": d_sp}, input_columns=cols,
    )  # fmt: skip


def _pick(chosen, names: list, what: str, default) -> list[int]:
    chosen = list(default) if chosen is None else list(chosen)
    out = []
    for c in chosen:
        hits = [i for i, n in enumerate(names) if n == c or n.split(" ")[0] == c]
        if not hits:
            raise ConfigError(f"--{what}: unknown state {c!r}; the generator's states are {', '.join(names)}")
        if len(hits) > 1:
            several = ", ".join(names[i] for i in hits)
            raise ConfigError(f"--{what}: {c!r} names several states ({several}); give the full name")
        if hits[0] in out:
            raise ConfigError(f"--{what}: state {c!r} is given twice; name each state once")
        out.append(hits[0])
    if not out:
        raise ConfigError(f"--{what}: give at least one state")
    return out


def closure_error(split: AndesSplit, reference: np.ndarray | None = None) -> float:
    """Relative distance of G closed with Ḡ (eq. timepre) from the grid's state matrix, in the split's order.

    Parameters
    ----------
    split : AndesSplit
    reference : numpy.ndarray, optional
        The state matrix to compare with, states of :attr:`~.AndesGrid.x_names` (default :attr:`~.AndesGrid.A`,
        the Schur complement of the whole DAE; :func:`~.andes_state_matrix` gives ANDES's own where its
        states are the same).

    Returns
    -------
    float
        ‖S⁻¹ loop S − A[p, p]‖_F / ‖A‖_F with S the scaling and p :meth:`AndesSplit.permutation`.
    """
    from retrofit_control.model.interconnect import loop_matrices

    if reference is None:
        reference = split.grid.A
    p = split.permutation()
    t = split.scaling
    loop = loop_matrices(split.subsystem, split.environment)
    phys = loop * t[:, None] / t[None, :]
    Ap = np.asarray(reference)[np.ix_(p, p)]
    return float(np.linalg.norm(phys - Ap) / np.linalg.norm(Ap))


def unstable_modes(A: np.ndarray, names: Sequence[str], tol: float = 0.0, top: int = 3) -> list[dict]:
    """The eigenvalues of ``A`` with Re λ > ``tol``, their frequency, damping and dominant states.

    Participation factors abs(v_ki·w_ik), normalized per mode (Kundur 1994, §12.3).

    Parameters
    ----------
    A : numpy.ndarray
        A state matrix.
    names : sequence of str
        Its states' names.
    tol : float
        Real parts above this count as unstable.
    top : int
        States listed per mode.

    Returns
    -------
    list of dict
        ``eigenvalue``, ``frequency_hz``, ``damping``, ``dominant_states`` (name, share), one per mode
        (a complex pair once), largest real part first.
    """
    lam, V = np.linalg.eig(A)
    W = np.linalg.inv(V).T
    out = []
    for j in np.argsort(-lam.real):
        if lam[j].real <= tol:
            break
        if lam[j].imag < 0:
            continue
        p = np.abs(V[:, j] * W[:, j])
        p = p / p.sum()
        order = np.argsort(-p)[:top]
        mag = abs(lam[j])
        out.append({"eigenvalue": complex(lam[j]), "frequency_hz": float(abs(lam[j].imag) / (2 * np.pi)),
                    "damping": float(-lam[j].real / mag) if mag else 0.0,
                    "dominant_states": [(str(names[i]), float(p[i])) for i in order]})  # fmt: skip
    return out


def refuse_unstable(split: AndesSplit) -> None:
    """Refuse a split whose pre-existing grid is not proven stable (Definition 2.1), naming its unstable modes.

    Parameters
    ----------
    split : AndesSplit

    Raises
    ------
    InadmissibleEnvironmentError
        The three-valued verdict of :func:`~retrofit_control.model.interconnect.check_admissible` is not
        *stable*; the message lists each mode with Re λ ≥ −1e-9 (frequency, damping ratio, the three states of
        largest participation).
    """
    from retrofit_control.model.interconnect import check_admissible

    mv = split.grid.measurement_verdict
    if mv is not None and mv.status != "stable":
        raise InadmissibleEnvironmentError(
            f"{split.grid.name}: the measurement-only states {', '.join(split.grid.measurement)} are not proven stable "
            f"({mv.status}: {mv.reason}); retrofit control needs a stable pre-existing grid (Definition 2.1)"
        )
    adm = check_admissible(split.subsystem, split.environment, raise_error=False)
    if adm.admissible:
        return
    modes = unstable_modes(split.grid.A, split.grid.x_names, tol=-1e-9)
    modes = [m for m in modes if abs(m["eigenvalue"]) > 1e-9] or modes
    text = "; ".join(
        f"λ = {m['eigenvalue'].real:.4g}{m['eigenvalue'].imag:+.4g}j ({m['frequency_hz']:.3g} Hz, ζ = {m['damping']:.3g}; "
        + ", ".join(f"{n} {s:.2f}" for n, s in m["dominant_states"]) + ")"
        for m in modes[:5]
    )
    if not text:  # undecided: no eigenvalue at or right of -1e-9 in double precision
        text = f"no eigenvalue with Re λ ≥ −1e-9 in double precision, but {adm.message}"
    more = f" and {len(modes) - 5} more" if len(modes) > 5 else ""
    raise InadmissibleEnvironmentError(
        f"{split.grid.name}: the pre-existing grid is not stable ({adm.verdict.status if adm.verdict else 'unstable'}, "
        f"largest Re λ = {adm.max_real:.3g}): {text}{more}. Retrofit control needs a stable pre-existing grid "
        "(Definition 2.1); fix the case's dynamic data (or its operating point) first"
    )


def installed_controller(controller, subsystem: Subsystem) -> LTI | None:
    """The controller as it is installed on a case read by ANDES: it forms w from its measurement y.

    On a case read by ANDES, w is not a signal of its own: it is the power G's states inject *at the operating
    point's voltage*, w = Γ Δx_G (module docstring), and y is every state of G.  A device therefore computes w from
    y with the Γ of the point it was designed at, w = Γ C⁻¹ y (the co-simulation does the same,
    :mod:`~retrofit_control.model.power.andes_cosim`).  At the design point this is exactly the controller
    u = K(y, w, v) of the paper (Theorem 3.3, eq. (ssK)); after a contingency that moves the machine's operating
    point, Γ changes with the point (the rows of Γ are ∂g/∂x_G at the new voltage) and a controller fed the new
    split's Γ x would read a signal no device has: under a common rotation of all angles it would see the change
    of the Norton term, (N' − N) e_θ, and drive the grid's common-angle mode (on Kundur's two-area system that
    made the loop unstable after 5 of 13 outages, a 0.16 Hz mode; with w formed from y it is stable after all 13).
    The returned controller reads the same inputs (y, w, v) and ignores w.

    Parameters
    ----------
    controller : LTI, RetrofitController, SimpleController, control.StateSpace or None
        u = K(y, w, v) designed for ``subsystem``; ``None`` gives ``None``.
    subsystem : Subsystem
        The G the controller was designed for (its C maps states to y, its Γ to w).

    Returns
    -------
    LTI or None
        u = K(y, M y, v) with M = Γ C⁺, a realization with the same state and zero columns for w.

    Raises
    ------
    DataError
        w is not a function of y (C does not see every state Γ reads), or the controller's inputs are not
        (y, w, v) of ``subsystem``.
    """
    if controller is None:
        return None
    K = as_lti(controller, argument="controller")
    C, Gam = np.asarray(subsystem.C, dtype=float), np.asarray(subsystem.Gamma, dtype=float)
    ny, nw = C.shape[0], Gam.shape[0]
    nv = K.B.shape[1] - ny - nw
    if nv < 0 or nv != subsystem.L.shape[1]:
        raise DataError(f"the controller has {K.B.shape[1]} inputs; (y, w, v) of this G are {ny} + {nw} + "
                        f"{subsystem.L.shape[1]}: give the controller designed for this subsystem")  # fmt: skip
    M = Gam @ np.linalg.pinv(C)
    scale = max(float(np.max(np.abs(Gam), initial=0.0)), 1e-300)
    if float(np.max(np.abs(M @ C - Gam), initial=0.0)) > 1e-9 * scale:
        raise DataError("w = Γx is not a function of the measurement y = Cx (y does not see every state Γ reads), "
                        "so a device cannot form it; measure every state of G in y")  # fmt: skip

    def fold(X: np.ndarray) -> np.ndarray:
        out = np.array(X, dtype=float, copy=True)
        out[:, :ny] += X[:, ny : ny + nw] @ M
        out[:, ny : ny + nw] = 0.0
        return out

    return LTI(K.A, fold(K.B), K.C, fold(K.D), inputs=K.inputs, outputs=K.outputs)


__all__ = [
    "SYMBOLS",
    "AndesSplit",
    "Machine",
    "closure_error",
    "installed_controller",
    "refuse_unstable",
    "resolve_generator",
    "split_jacobians",
    "unstable_modes",
]
