"""The Jacobians of an ANDES DAE brought into the form whose Schur complement is the state matrix (numpy only).

ANDES writes the grid as T ẋ = f(x, y), 0 = g(x, y); :func:`~retrofit_control.model.power.andes_case.load_andes_grid`
takes its Jacobians f_x, f_y, g_x, g_y at the operating point and :func:`reduce_jacobians` (this module) folds,
reduces and prunes them as ANDES's own eigenvalue routine does (``andes/routines/eig.py``; Cui, Li and
Tomsovic, IEEE Trans. Power Syst. 36(2), 2021), so that A = T⁻¹(f_x − f_y g_y⁻¹ g_x) is the state matrix of
eq. (presys) of the whole grid:

* **zero time constants** (T_f = 0) make a state algebraic: its row moves from (f_x, f_y) into (g_x, g_y)
  (*folded*);
* **index reduction**: a folded lag that only one state's derivative reads is that derivative
  (:attr:`AndesGrid.reduced`);
* **dead algebraic rows** (norm of the g_y row below :data:`DEAD_TOL`: an equation left without algebraic
  terms, e.g. a folded filter state of a zero time constant) are removed with their variable; a dead row that
  still depends on states is a constraint 0 = C x, which eliminates one state each (x = R x_free, the pivot
  the largest coefficient, as ANDES does);
* **dead algebraic columns** (a variable no equation reads) get a unit diagonal, so that its perturbation
  is zero;
* **measurement-only states** (no path to a machine state) are set aside with a verdict of their own
  (:attr:`AndesGrid.measurement`).

:class:`AndesGrid` holds the result with the case's machines and the ANDES ``System`` it came from.
This module never imports ANDES: it works on numpy arrays and the names ANDES gave the variables.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from retrofit_control.errors import DataError

#: Row-norm threshold of a dead algebraic equation (ANDES's ``EIG.config.gy_tol``).
DEAD_TOL = 1e-6


@dataclass(frozen=True)
class AndesCase:
    """A grid case read by ANDES, named by its files: what ``GRID`` (with ``--dyr``) of every ``retrofit grid``
    verb names when it is a ``.raw``, ``.xlsx`` or ``.json`` file.

    It holds only the paths (it pickles, and a task that carries it is content-addressed by the files' names);
    :func:`~retrofit_control.model.power.andes_case.load_andes_grid` loads it.

    Attributes
    ----------
    path : pathlib.Path
        ``CASE.raw`` (with ``dyr``), ``CASE.xlsx`` or ``CASE.json``.
    dyr : pathlib.Path or None
        The PSS/E dynamic data of a ``.raw`` case.
    """

    path: Path
    dyr: Path | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(os.fspath(self.path)))
        if self.dyr is not None:
            object.__setattr__(self, "dyr", Path(os.fspath(self.dyr)))

    @property
    def name(self) -> str:
        """The case's name (the file's stem, as :attr:`AndesGrid.name`)."""
        return self.path.stem

    def __str__(self) -> str:
        return str(self.path) if self.dyr is None else f"{self.path} --dyr {self.dyr}"


@dataclass(frozen=True, eq=False)
class AndesGrid:
    """An ANDES case at its operating point: the DAE Jacobians ready for the Schur complement.

    Attributes
    ----------
    name : str
        The case (file stem).
    files : tuple of pathlib.Path
        The files read.
    fx, fy, gx, gy : numpy.ndarray
        Dense Jacobians after folding zero time constants and removing dead algebraics (module docstring).
    Tf : numpy.ndarray
        Time constants of the states kept.
    x_names, y_names : tuple of str
        ANDES's names of the states kept and of the algebraic variables (folded states last).
    x_units, y_units : tuple of str
    x_owner, y_owner : tuple of (str, object)
        (model, idx) of the device each variable belongs to.
    x_index, y_index : numpy.ndarray of int
        Position of each kept state in ANDES's ``dae.x``; of each algebraic variable in ``dae.y`` (a folded
        state: ``dae.m`` + its position in ``dae.x``).
    machines : tuple of Machine
    folded, dead, regularized, constrained : tuple of str
        Names of the zero-time-constant states folded, the dead algebraics removed, the columns regularized,
        and the states eliminated by the constraints 0 = C x of dead rows (x = R x_free; ANDES's
        ``EIG._apply_state_constraints``, the same pivots).
    reduced : tuple of (str, str)
        (variable, state) pairs of the index reduction: an algebraic variable (a folded state) that no
        algebraic equation reads and only one state's derivative reads, ẋ_i = … + x_j, is that state's
        derivative; its equation determines the state, which becomes algebraic (module docstring).
    measurement : tuple of str
        States removed because no path leads from them to any machine state (measurement-only dynamics, e.g.
        a bus frequency filter read only by an area-control-error output): A is block triangular, their block
        is judged on its own (:attr:`measurement_verdict`) and G, Ḡ and the rest of A do not change (checked).
    measurement_verdict : StabilityVerdict or None
        The three-valued verdict of that block.
    y_var_index : numpy.ndarray of int
        Position of each algebraic *variable* in (``dae.y``, ``dae.x`` after ``dae.m``); differs from
        :attr:`y_index` (its equation) for the states made algebraic by the index reduction.
    system : object
        The ANDES ``System`` (for the finite differences).
    """

    name: str
    files: tuple
    fx: np.ndarray
    fy: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    Tf: np.ndarray
    x_names: tuple
    y_names: tuple
    x_units: tuple
    y_units: tuple
    x_owner: tuple
    y_owner: tuple
    x_index: np.ndarray
    y_index: np.ndarray
    machines: tuple
    folded: tuple
    dead: tuple
    regularized: tuple
    constrained: tuple
    reduced: tuple
    y_var_index: np.ndarray
    measurement: tuple
    measurement_verdict: object
    system: object = field(repr=False)

    @property
    def A(self) -> np.ndarray:
        """The state matrix T⁻¹(f_x − f_y g_y⁻¹ g_x), states in :attr:`x_names` order."""
        return (self.fx - self.fy @ np.linalg.solve(self.gy, self.gx)) / self.Tf[:, None]

    @property
    def n_states(self) -> int:
        """Number of states kept."""
        return self.fx.shape[0]


def _reduce_index(nz, fx, fy, gx, gy, yn, yo, yu, y_var, x_names, x_owner, x_unit, m):
    """Index reduction of zero-time-constant lags (see :attr:`AndesGrid.reduced`), repeated until none is left.

    A folded state x_j that no algebraic equation reads (zero g_y column) and whose only reader is the
    derivative of one state i (ẋ_i = … + x_j: a second-order lag or lead-lag whose time constants are zero)
    is ẋ_i itself; then the algebraic equation of x_j determines x_i (the block is a gain).  State i becomes
    the algebraic variable of that equation (its g_y column = its old g_x column), its differential equation
    and x_j are dropped.  Without this, regularizing the dead column (ANDES's choice) turns the equation
    0 = K u − x_i into 0 = K u − x_i + x_j and adds a spurious mode at +1/T_f (IEEE 39: +1.03).
    """
    nz = np.asarray(nz)
    reduced = []
    while True:
        coln = np.linalg.norm(gy, axis=0)
        hit = None
        for j in np.flatnonzero(coln < DEAD_TOL):
            readers = np.flatnonzero(np.abs(fy[:, j]) > 0)
            if readers.size == 1 and np.linalg.norm(gx[:, readers[0]]) >= DEAD_TOL:
                hit = (int(j), int(readers[0]))
                break
        if hit is None:
            return nz, fx, fy, gx, gy, reduced
        j, i = hit
        k = int(nz[i])
        reduced.append((yn[j], x_names[k]))
        gy[:, j] = gx[:, i]
        fy[:, j] = fx[:, i]
        keep = np.setdiff1d(np.arange(nz.size), [i])
        fx, fy, gx = fx[np.ix_(keep, keep)], fy[keep], gx[:, keep]
        yn[j], yo[j], yu[j] = x_names[k], x_owner[k], x_unit[k]
        y_var[j] = m + k
        nz = nz[keep]


def _sinks(A: np.ndarray, anchor: np.ndarray) -> np.ndarray:
    """States from which no path of nonzero entries of ``A`` leads to an ``anchor`` state."""
    reach = anchor.copy()
    nzp = A != 0
    while True:
        new = reach | nzp[reach].any(axis=0)  # j reaches i when A[i, j] ≠ 0
        if (new == reach).all():
            return np.flatnonzero(~reach)
        reach = new


def reduce_jacobians(fx, fy, gx, gy, Tf, *, x_names, y_names, x_owner, y_owner, x_units, y_units, machine_models,
                     where="the case") -> dict:
    """Fold zero time constants, reduce the index, remove dead rows and measurement-only states (module docstring).

    Parameters
    ----------
    fx, fy, gx, gy : numpy.ndarray
        Dense Jacobians of f and g at the operating point (ANDES's ``dae.fx`` … with its ``diag_eps`` taken out).
    Tf : numpy.ndarray
        Time constants of the states (ANDES's ``dae.Tf``); zeros are folded.
    x_names, y_names : list of str
        ANDES's names of the states and of the algebraic variables.
    x_owner, y_owner : list of (str, object)
        (model, idx) of the device each variable belongs to (None where unknown).
    x_units, y_units : list of str
        Units of the variables (``"rad"`` or ``"pu"``).
    machine_models : set of str
        ANDES models of the synchronous machines (the group ``SynGen``): the anchors of the measurement-only test.
    where : str
        What the error messages name (the case's path).

    Returns
    -------
    dict
        The fields of :class:`AndesGrid` that come from the Jacobians:
        ``fx, fy, gx, gy, Tf, x_names, y_names, x_units, y_units, x_owner, y_owner, x_index, y_index,
        y_var_index, folded, dead, regularized, constrained, reduced, measurement, measurement_verdict``.

    Raises
    ------
    DataError
        The state constraints of dead equations have no pivot.
    """
    fx, fy, gx, gy = (np.asarray(M, dtype=float) for M in (fx, fy, gx, gy))
    Tf = np.asarray(Tf, dtype=float)
    x_names, y_names = list(x_names), list(y_names)
    x_owner, y_owner, x_unit, y_unit = list(x_owner), list(y_owner), list(x_units), list(y_units)
    n_y = len(y_names)
    # fold zero-time-constant states into the algebraic system (ANDES EIG._fold_zstates)
    zs = np.flatnonzero(Tf == 0)
    nz = np.flatnonzero(Tf != 0)
    fx2, fy2 = fx[np.ix_(nz, nz)], np.hstack([fy[nz], fx[np.ix_(nz, zs)]])
    gx2 = np.vstack([gx[:, nz], fx[np.ix_(zs, nz)]])
    gy2 = np.block([[gy, gx[:, zs]], [fy[zs], fx[np.ix_(zs, zs)]]])
    y_index = np.concatenate([np.arange(n_y), n_y + zs])
    yn = y_names + [x_names[i] for i in zs]
    yo = y_owner + [x_owner[i] for i in zs]
    yu = y_unit + [x_unit[i] for i in zs]
    y_var = y_index.copy()
    nz, fx2, fy2, gx2, gy2, reduced = _reduce_index(nz, fx2, fy2, gx2, gy2, yn, yo, yu, y_var, x_names, x_owner,
                                                    x_unit, n_y)  # fmt: skip
    # dead rows: removed with their variable; a dead row with states in it is a constraint (refused)
    rown = np.linalg.norm(gy2, axis=1)
    dead = np.flatnonzero(rown < DEAD_TOL)
    coupled = dead[np.linalg.norm(gx2[dead], axis=1) >= DEAD_TOL] if dead.size else dead
    Cx = gx2[coupled]  # state constraints 0 = C x of dead rows that read states
    alive = np.setdiff1d(np.arange(gy2.shape[0]), dead)
    fy2, gx2, gy2 = fy2[:, alive], gx2[alive], gy2[np.ix_(alive, alive)]
    coln = np.linalg.norm(gy2, axis=0)
    reg = np.flatnonzero(coln < DEAD_TOL)
    gy2[reg, reg] = 1.0
    keep = [int(i) for i in alive]
    free = np.arange(nz.size)
    if coupled.size:  # x = R x_free (ANDES EIG._apply_state_constraints: the largest unused coefficient is the pivot)
        dep: list[int] = []
        for row in np.abs(Cx):
            piv = next((int(j) for j in np.argsort(-row) if j not in dep and row[j] > 0), None)
            if piv is None:
                raise DataError(f"{where}: the state constraints of dead equations {[yn[i] for i in coupled]} have no "
                                "pivot; check the parameters of those devices")  # fmt: skip
            dep.append(piv)
        free = np.setdiff1d(np.arange(nz.size), dep)
        R = np.zeros((nz.size, free.size))
        R[free, np.arange(free.size)] = 1.0
        R[dep] = -np.linalg.solve(Cx[:, dep], Cx[:, free])
        fx2, fy2, gx2 = fx2[free] @ R, fy2[free], gx2 @ R
    xs = nz[free]
    # measurement-only states: no path to any machine state (e.g. a bus frequency feeding only an ACE output)
    A_all = (fx2 - fy2 @ np.linalg.solve(gy2, gx2)) / Tf[xs][:, None]
    machine = np.array([x_owner[i] is not None and x_owner[i][0] in machine_models for i in xs])
    sink = _sinks(A_all, machine)
    meas_verdict = None
    if sink.size:
        from retrofit_control.linalg.verdicts import judge

        kept = np.setdiff1d(np.arange(xs.size), sink)
        fxk, fyk, gxk = fx2[np.ix_(kept, kept)], fy2[kept], gx2[:, kept]
        Ak = (fxk - fyk @ np.linalg.solve(gy2, gxk)) / Tf[xs[kept]][:, None]
        if np.linalg.norm(Ak - A_all[np.ix_(kept, kept)]) <= 1e-12 * max(1.0, np.linalg.norm(A_all)):
            meas_verdict = judge(A_all[np.ix_(sink, sink)])
            meas_names = tuple(x_names[i] for i in xs[sink])
            fx2, fy2, gx2, xs = fxk, fyk, gxk, xs[kept]
        else:  # pragma: no cover - the algebraic coupling cancels only numerically: keep them
            sink = sink[:0]
    if not sink.size:
        meas_names = ()
    return dict(
        fx=fx2, fy=fy2, gx=gx2, gy=gy2, Tf=Tf[xs],
        x_names=tuple(x_names[i] for i in xs), y_names=tuple(yn[i] for i in keep),
        x_units=tuple(x_unit[i] for i in xs), y_units=tuple(yu[i] for i in keep),
        x_owner=tuple(x_owner[i] for i in xs), y_owner=tuple(yo[i] for i in keep),
        x_index=xs, y_index=y_index[keep], y_var_index=y_var[keep],
        folded=tuple(x_names[i] for i in zs), dead=tuple(yn[i] for i in dead),
        regularized=tuple(yn[keep[i]] for i in reg),
        constrained=tuple(x_names[i] for i in np.setdiff1d(nz, nz[free])), reduced=tuple(reduced), measurement=meas_names,
        measurement_verdict=meas_verdict,
    )  # fmt: skip


def andes_case_of(source: object) -> AndesCase:
    """The :class:`AndesCase` naming a grid's files: the case itself, the files a loaded :class:`AndesGrid` was read
    from (a task carries these, not the ANDES ``System``, which does not pickle), or a case file's path.

    Parameters
    ----------
    source : AndesCase, AndesGrid or path-like
        A case read by ANDES.

    Returns
    -------
    AndesCase
    """
    if isinstance(source, AndesCase):
        return source
    if isinstance(source, AndesGrid):
        return AndesCase(*source.files[:2])
    return AndesCase(source)


__all__ = ["DEAD_TOL", "AndesCase", "AndesGrid", "andes_case_of", "reduce_jacobians"]
