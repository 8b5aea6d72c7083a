"""Matrix files (NumPy ``.npz`` or MATLAB ``.mat``): reading G, Ḡ and controllers, writing controllers.

* :func:`load_matrices` — named real 2-D matrices, refused with a message naming file and matrix;
* :func:`load_subsystem`, :func:`load_environment` — G (eq. timesys) and an environment w → v (eq.
  envsys) from their arrays;
* :func:`subsystem_arrays`, :func:`environment_arrays` — the arrays of a subsystem and of an environment file (what
  :func:`load_subsystem` and :func:`load_environment` read back);
* :func:`controller_arrays`, :func:`npz_bytes`, :func:`mat_bytes`, :func:`save_controller` — the
  controller file format of ``retrofit design`` (arrays A, B, C, D of u = +K(y, w, v), eq. ssK, the
  string arrays ``inputs``, ``outputs``, ``kind`` and ``feedback_sign`` = +1);
* :func:`read_controller` — the one reader of those files (``feedback_sign`` honoured, sizes checked, signals
  matched by name), for ``retrofit check`` (one subsystem or several operators) and ``retrofit grid
  contingencies``; :func:`load_controller` — the same for the Python API (``rc.load_controller``), with a
  subsystem, a case or neither.

``rc.save_controller(path, K)`` and ``rc.load_controller(path, G)`` carry the signal names: a subsystem
file's optional ``labels_<group>`` arrays (:data:`SUBSYSTEM_LABELS`) name G's signals, the controller
designed from it is named after them, its file's ``inputs`` and ``outputs`` arrays hold them, and reading it
back matches them to G's by name.
"""

from __future__ import annotations

import io
import os
import warnings
from pathlib import Path
from typing import Protocol

import numpy as np

from retrofit_control.errors import (
    ControllerFileWarning,
    InputFileError,
    RetrofitError,
    ShapeError,
    SystemTypeError,
    prefixed,
)
from retrofit_control.files.arrays import read_arrays, read_labels
from retrofit_control.files.atomic import atomic_write_bytes
from retrofit_control.files.paths import display_path
from retrofit_control.linalg.checks import real_array
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import FEEDBACK_SIGN, ControllerSystem, as_controller
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.synthesis.retrofit import RetrofitController, SimpleController, controller_lti


class _HasSubsystem(Protocol):
    """Anything that holds a subsystem G, e.g. a :class:`~retrofit_control.files.case.Case` (this module is
    below files.case, which reads its matrix files, so it names no Case type)."""

    subsystem: Subsystem


#: File types of matrix files.
MATRIX_SUFFIXES = (".npz", ".mat")
#: Arrays of a subsystem file (eq. timesys).
SUBSYSTEM_ARRAYS = ("A", "B", "L", "W", "Gamma", "S", "C")
#: Optional string arrays of a subsystem file naming its signals, one name per channel (e.g. ``labels_z =
#: ["Δω13 [pu]"]``); used in reports, figures and controller files, defaults ``z[0]``, … where absent.
SUBSYSTEM_LABELS = ("labels_v", "labels_d", "labels_u", "labels_w", "labels_z", "labels_y")
#: Arrays of an environment file (w → v, eq. envsys).
ENVIRONMENT_ARRAYS = ("A", "B", "C", "D")
#: Arrays of a controller file (u = K(y, w, v), eq. ssK; or K̂ for ``[module_controller] method = "file"``).
CONTROLLER_ARRAYS = ("A", "B", "C", "D")


# ------------------------------------------------------------------------------------- reading
def load_matrices(path: str | os.PathLike, names: tuple[str, ...], *, optional: tuple[str, ...] = ()) -> dict:
    """Read named real matrices from a ``.npz`` or MATLAB ``.mat`` file.

    Only the arrays asked for are read (:func:`retrofit_control.files.arrays.read_arrays`: the file is
    checked first, arrays of Python objects are never loaded, the sizes are checked against the memory
    available); each is then checked by the validator of the Python API
    (:func:`retrofit_control.linalg.checks.real_array`), so that a file and a call refuse the same things.

    Parameters
    ----------
    path : path-like
        The file.
    names : tuple of str
        Arrays that must be present.
    optional : tuple of str
        Arrays read when present.

    Returns
    -------
    dict
        ``name -> numpy.ndarray`` (float, at most 2-D).  Other arrays in the file are not read.

    Raises
    ------
    InputFileError
        Missing, unreadable or wrongly typed file (a folder, a pipe, not a .npz/.mat), or a required
        array is absent.
    ShapeError, NonFiniteError
        An array is not a real matrix (boolean, complex, text, ragged, more than 2-D), or contains
        NaN/inf (the message names file and matrix).
    ResourceLimitError
        The arrays do not fit in memory.
    """
    path = Path(path)
    shown = display_path(path)
    if path.suffix.lower() not in MATRIX_SUFFIXES:
        raise InputFileError(f"{shown}: unsupported file type {path.suffix!r}; use a NumPy .npz or MATLAB .mat file")
    raw = read_arrays(path, names, optional=optional)
    return {n: real_array(v, n, owner=shown) for n, v in raw.items()}


def load_subsystem(path: str | os.PathLike) -> Subsystem:
    """Read the subsystem G (eq. timesys) from a file with arrays A, B, L, W, Gamma, S, C.

    Optional string arrays :data:`SUBSYSTEM_LABELS` (``labels_z``, …) name the signals of a group.

    Parameters
    ----------
    path : path-like
        The ``.npz``/``.mat`` file.

    Returns
    -------
    Subsystem
        Named as the file is shown in messages.

    Raises
    ------
    InputFileError, ShapeError, NonFiniteError
        As :func:`load_matrices`, or inconsistent sizes.
    """
    mats = load_matrices(path, SUBSYSTEM_ARRAYS)
    labels = {k.removeprefix("labels_"): names for k, names in read_labels(path, SUBSYSTEM_LABELS).items()}
    return Subsystem(**{k: mats[k] for k in SUBSYSTEM_ARRAYS}, name=display_path(path), labels=labels or None)


def load_environment(path: str | os.PathLike, subsystem: Subsystem) -> Environment:
    """Read an environment w → v (eq. envsys) from a file with arrays A, B, C, D; check its ports.

    Parameters
    ----------
    path : path-like
        The ``.npz``/``.mat`` file (the true environment Ḡ or a model Ḡ_apx).
    subsystem : Subsystem
        G; the environment must map its w (rows of Gamma) to its v (columns of L).

    Returns
    -------
    Environment
        Named as the file is shown in messages.

    Raises
    ------
    InputFileError, NonFiniteError
        As :func:`load_matrices`.
    ShapeError
        Inconsistent matrices, or D is not (dim v, dim w) of the subsystem.
    """
    shown = display_path(path)
    mats = load_matrices(path, ENVIRONMENT_ARRAYS)
    env = Environment(mats["A"], mats["B"], mats["C"], mats["D"], name=shown)
    d = subsystem.dims
    if (env.n_v, env.n_w) != (d.v, d.w):
        raise ShapeError(
            f"{shown}: matrix D has shape {env.D.shape}, expected ({d.v}, {d.w}) = (dim v, dim w) of the "
            f"subsystem (columns of L, rows of Gamma)"
        )
    return env


def read_controller(
    path: str | os.PathLike, subsystem: Subsystem | None, *, source: str | None = None, sampled: bool = False
) -> LTI:
    """The one reader of controller files: u = K(y, w, v) from a ``.npz``/``.mat`` file with arrays A, B, C, D.

    Every command that reads a controller file goes through here (``retrofit check`` of one subsystem and of
    several operators, ``retrofit grid contingencies``), so that ``feedback_sign`` and the sizes are read
    and refused alike everywhere.

    Parameters
    ----------
    path : path-like
        The controller file, e.g. ``controller.npz`` of ``retrofit design`` (inputs ordered (y, w, v)).
    subsystem : Subsystem or None
        G; it fixes the sizes: (y, w, v) → u, and the file's signal names are matched to G's.  ``None``: the
        controller as the file gives it (sizes unchecked, the file's names kept).
    source : str, optional
        How to name the file in messages (default: the path as shown), e.g. ``"--controller K.npz"``.
    sampled : bool
        Accept a discrete-time controller (a file with an array ``dt``, e.g. ``controller_discrete.npz`` of
        ``retrofit design --sample-time``): it is returned as a
        :class:`~retrofit_control.synthesis.sampled.SampledController`.  Otherwise such a file is refused.

    Returns
    -------
    LTI or SampledController
        u = +K(y, w, v).  A file with ``feedback_sign`` = −1 (a controller written for u = −K(y, w, v),
        the python-control and MATLAB convention) is negated on reading; without the array, +1, with a
        :class:`~retrofit_control.errors.ControllerFileWarning` (once the file has passed every other check).
        The file's ``inputs`` and ``outputs`` arrays name its signals: matched to G's by name (reordered, or
        refused when they differ or do not name every signal; :mod:`retrofit_control.model.signals`).

    Raises
    ------
    InputFileError
        Missing or unreadable file, or missing arrays.
    ShapeError, NonFiniteError
        Inconsistent matrices, NaN/inf, sizes that do not fit the subsystem, or a ``feedback_sign`` other
        than ±1.
    """
    path = Path(path)
    shown = source or display_path(path)
    mats = load_matrices(path, CONTROLLER_ARRAYS, optional=("feedback_sign", "dt"))
    dt = _sample_time(mats.get("dt"), shown, sampled)
    sign = _feedback_sign(mats.get("feedback_sign"), shown)
    try:
        K = LTI(mats["A"], mats["B"], sign * mats["C"], sign * mats["D"])
    except RetrofitError as exc:
        raise prefixed(shown, exc) from exc
    if subsystem is not None:
        d = subsystem.dims
        n_in = d.y + d.w + d.v
        if K.n_inputs != n_in or K.n_outputs != d.u:
            raise ShapeError(
                f"{shown}: matrix D has shape {K.D.shape}, expected ({d.u}, {n_in}): the controller must map "
                f"(y, w, v) of size {d.y} + {d.w} + {d.v} to u of size {d.u}"
            )
    names = read_labels(path, ("inputs", "outputs"))  # matched to G's signals by name (model.signals)
    K = as_controller(K, argument=shown, subsystem=subsystem, inputs=names.get("inputs"), outputs=names.get("outputs"))
    if dt is not None:
        from retrofit_control.synthesis.sampled import sampled_from_matrices

        try:
            method = (read_labels(path, ("method",)).get("method") or ["file"])[0]
        except InputFileError:
            method = "file"
        K = sampled_from_matrices(K, dt, method)
    if "feedback_sign" not in mats:  # after every check: a refused file gets its one line, nothing before it
        warnings.warn(
            f"{shown}: no feedback_sign array; taken as feedback_sign = 1 (u = +K(y, w, v), as retrofit design "
            "writes); add feedback_sign = 1 to the file to state it (or -1 for a controller written for "
            "u = -K(y, w, v))",
            ControllerFileWarning,
            stacklevel=2,
        )
    return K


def _sample_time(value: np.ndarray | None, shown: str, sampled: bool) -> float | None:
    """The ``dt`` of a discrete-time controller file (absent: ``None``, a continuous-time controller)."""
    if value is None:
        return None
    from retrofit_control.synthesis.sampled import SAMPLE_TIME_RANGE

    lo, hi = SAMPLE_TIME_RANGE
    if value.size != 1 or not (lo <= float(value.reshape(-1)[0]) <= hi):
        raise ShapeError(f"{shown}: dt must be one sample time from {lo:g} to {hi:g} s, got {value.reshape(-1).tolist()}")
    dt = float(value.reshape(-1)[0])
    if not sampled:
        raise InputFileError(
            f"{shown}: a discrete-time controller (dt = {dt:g} s); this command needs the continuous-time one "
            "(controller.npz); retrofit check judges the sampled-data loop of a discrete one"
        )
    return dt


def load_controller(
    path: str | os.PathLike, subsystem: Subsystem | _HasSubsystem | None = None, *, sampled: bool = False
) -> LTI:
    """Read a controller file back (``rc.load_controller``), its signals matched to the subsystem's by name.

    :func:`read_controller` for the Python API, the inverse of :func:`save_controller`:
    ``load_controller(path, G)`` gives back the realization with G's signal names, whatever order the file
    lists them in.

    Parameters
    ----------
    path : path-like
        The controller file (``.npz`` or ``.mat``), e.g. ``controller.npz`` of ``retrofit design``.
    subsystem : Subsystem, Case or None
        G (or a case, for its subsystem): the sizes are checked, (y, w, v) → u, and the file's ``inputs`` and
        ``outputs`` names matched to G's signals by name.  ``None``: the controller as the file gives it.
    sampled : bool
        Accept a discrete-time controller file (array ``dt``, returned as a
        :class:`~retrofit_control.synthesis.sampled.SampledController`).

    Returns
    -------
    LTI
        u = +K(y, w, v), named by the file's ``inputs``/``outputs`` (a ``feedback_sign`` = −1 file negated on
        reading; a file without ``feedback_sign`` taken as +1 with a
        :class:`~retrofit_control.errors.ControllerFileWarning`).  ``.to_statespace()`` gives the labelled
        :class:`control.StateSpace`.

    Raises
    ------
    SystemTypeError
        ``subsystem`` is neither a Subsystem, a case nor ``None``.
    InputFileError, ShapeError, NonFiniteError
        As :func:`read_controller`.

    Examples
    --------
    >>> rc.save_controller("K.npz", K)                    # doctest: +SKIP
    >>> K2 = rc.load_controller("K.npz", G)               # doctest: +SKIP
    """
    if subsystem is not None and not isinstance(subsystem, Subsystem):
        inner = getattr(subsystem, "subsystem", None)  # a Case
        if not isinstance(inner, Subsystem):
            raise SystemTypeError(
                f"load_controller: subsystem must be a Subsystem, a case (load_case) or None, got "
                f"{type(subsystem).__name__}"
            )
        subsystem = inner
    return read_controller(path, subsystem, sampled=sampled)


def _feedback_sign(value: np.ndarray | None, shown: str) -> int:
    """+1 or −1 from a file's ``feedback_sign`` array (absent: +1)."""
    if value is None:
        return FEEDBACK_SIGN
    if value.size != 1 or float(value.reshape(-1)[0]) not in (1.0, -1.0):
        raise ShapeError(
            f"{shown}: feedback_sign must be +1 (u = +K(y, w, v), as retrofit design writes) or -1 "
            f"(u = -K(y, w, v)), got {value.reshape(-1).tolist()}"
        )
    return int(value.reshape(-1)[0])


# ------------------------------------------------------------------------------------- writing
def subsystem_arrays(subsystem: Subsystem) -> dict[str, np.ndarray]:
    """The arrays of a subsystem file (eq. timesys): :data:`SUBSYSTEM_ARRAYS` and its signals' names
    (:data:`SUBSYSTEM_LABELS`), as :func:`load_subsystem` reads them.

    Parameters
    ----------
    subsystem : Subsystem
        G.

    Returns
    -------
    dict
    """
    G = subsystem
    return {**{k: np.asarray(getattr(G, k), dtype=float) for k in SUBSYSTEM_ARRAYS},
            **{f"labels_{g}": np.array(names, dtype=str) for g, names in G.labels.items()}}  # fmt: skip


def environment_arrays(system) -> dict[str, np.ndarray]:
    """The arrays of an environment file (w → v, eq. envsys, :data:`ENVIRONMENT_ARRAYS`) of any system with
    ``A, B, C, D`` (an environment, its model, the rest of a network of several operators).

    Parameters
    ----------
    system : Environment or LTI
        The system.

    Returns
    -------
    dict
    """
    return {k: np.asarray(getattr(system, k), dtype=float) for k in ENVIRONMENT_ARRAYS}


def controller_arrays(controller: RetrofitController | SimpleController | LTI) -> dict[str, np.ndarray]:
    """The arrays of a controller file.

    Parameters
    ----------
    controller : RetrofitController, SimpleController or LTI
        u = K(y, w, v) (eq. ssK), or any controller.

    Returns
    -------
    dict
        ``A``, ``B``, ``C``, ``D``, the string arrays ``inputs``, ``outputs`` (signal names; left out for a
        system without names, whose file is then read by position) and ``kind`` (``"controller"`` for a bare
        LTI), and ``feedback_sign`` = +1: the controller acts as
        u = +K(y, w, v) (positive feedback; ``control.feedback(plant, K, sign=1)``).  A discrete-time
        controller (:class:`~retrofit_control.synthesis.sampled.SampledController`) adds ``dt`` (the sample
        time Ts, s) and ``method`` (the discretization).
    """
    kind = getattr(controller, "kind", "controller")
    if getattr(controller, "dt", 0) not in (0, None):  # a SampledController: dt and method recorded
        lti = controller.lti
        extra = {"dt": np.array(float(controller.dt)), "method": np.array(str(getattr(controller, "method", "file")))}
    else:
        lti, extra = controller_lti(controller), {}
    names = {side: np.array(getattr(lti, side), dtype=str) for side in ("inputs", "outputs") if getattr(lti, side)}
    return {  # an unnamed LTI gets no name arrays: its file is read by position (an empty array names nothing)
        "A": lti.A,
        "B": lti.B,
        "C": lti.C,
        "D": lti.D,
        **names,
        "kind": np.array(kind),
        "feedback_sign": np.array(FEEDBACK_SIGN),
        **extra,
    }


def saturated_arrays(saturated, interface=None) -> dict[str, np.ndarray]:
    """The arrays a controller file adds for a controller behind an actuator limit (synthesis.antiwindup).

    With them the controller can be rebuilt exactly as it runs: state x_c, measurement m = (y, w, v),

        x_c' = saturated_A x_c + saturated_B m + saturated_E (u − u_c),   u_c = saturated_C x_c + saturated_D m,
        u = 0 while held, else clip(u_c, −limit, limit)

    (``A``, ``B``, ``C``, ``D`` stay the linear K, what runs while nothing saturates; the saturated form with
    u = u_c and x_aw = 0 is the same system).

    Parameters
    ----------
    saturated : SaturatedRetrofitController
        From :func:`~retrofit_control.synthesis.antiwindup.saturated_controller`.
    interface : InterfaceSpec, optional
        The case's ``[interface]`` (how v is read on a grid).

    Returns
    -------
    dict
        ``limit`` (per u channel, inf: unlimited), ``anti_windup`` (``"model_recovery"`` or ``"none"``),
        ``certificate`` (``"global"``, ``"regional"`` or ``"none"``), ``saturated_A``, ``saturated_B``,
        ``saturated_E``, ``saturated_C``, ``saturated_D``, ``state_sizes`` (x̂ and x_a, x_K, x_aw); with a
        ride-through rule ``ride_through_voltage`` (p.u.) and ``ride_through_hold`` (s); with an interface
        ``interface`` (``"polar"`` or ``"rectangular"``), ``interface_v0`` ((Re, Im) per bus at the operating
        point) and ``interface_map`` (M with v = M (Δabs(V), Δθ) per bus).
    """
    c = saturated
    out = {
        "limit": np.asarray(c.limit, dtype=float),
        "anti_windup": np.array(c.anti_windup),
        "certificate": np.array(c.certificate.kind),
        "saturated_A": c.F,
        "saturated_B": c.G_m,
        "saturated_E": c.G_delta,
        "saturated_C": c.H,
        "saturated_D": c.J,
        "state_sizes": np.array([c.sizes["rectifier"], c.sizes["module_controller"], c.sizes["anti_windup"]]),
    }
    if c.ride_through is not None:
        out["ride_through_voltage"] = np.array(c.ride_through.voltage)
        out["ride_through_hold"] = np.array(c.ride_through.hold)
    out.update(interface_arrays(interface))
    return out


def interface_arrays(interface) -> dict[str, np.ndarray]:
    """The arrays a controller file adds for the case's ``[interface]`` (how v is read on a grid).

    Parameters
    ----------
    interface : InterfaceSpec or None
        The case's ``[interface]``.

    Returns
    -------
    dict
        ``interface`` (``"polar"`` or ``"rectangular"``), ``interface_v0`` ((Re, Im) per bus at the operating
        point) and ``interface_map`` (M with v = M (Δabs(V), Δθ) per bus), as given; empty for ``None``.
    """
    if interface is None:
        return {}
    out = {"interface": np.array(interface.v)}
    if interface.v0 is not None:
        out["interface_v0"] = np.asarray(interface.v0, dtype=float)
        out["interface_map"] = interface.polar_map()
    return out


def npz_bytes(arrays: dict) -> bytes:
    """The bytes of a NumPy ``.npz`` file holding ``arrays`` (uncompressed).

    Parameters
    ----------
    arrays : dict
        ``name -> numpy.ndarray``.

    Returns
    -------
    bytes
    """
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def mat_bytes(arrays: dict) -> bytes:
    """The bytes of a MATLAB ``.mat`` file holding ``arrays``.

    Parameters
    ----------
    arrays : dict
        ``name -> numpy.ndarray``; string arrays become cell arrays (cellstr), string scalars char.

    Returns
    -------
    bytes
    """
    import scipy.io

    mat = {}
    for k, v in arrays.items():
        if v.dtype.kind == "U":  # strings as MATLAB cell arrays (cellstr), scalars as char
            mat[k] = np.array(list(v), dtype=object) if v.ndim else str(v)
        else:
            mat[k] = v
    buf = io.BytesIO()
    scipy.io.savemat(buf, mat, oned_as="row")
    return buf.getvalue()


def save_controller(path: str | os.PathLike, controller: RetrofitController | LTI) -> Path:
    """Write a controller to a ``.npz`` or MATLAB ``.mat`` file (``rc.save_controller``), with its signal names.

    By suffix, atomically: the file ``retrofit design`` writes, readable by ``retrofit check`` and
    :func:`load_controller`: arrays A, B, C, D of u = +K(y, w, v) (eq. ssK), ``feedback_sign`` = 1, ``kind``,
    and the signal names as the string arrays ``inputs`` and ``outputs`` (cell arrays in a ``.mat``).

    Parameters
    ----------
    path : path-like
        The file; ``.mat`` writes MATLAB, ``.npz`` NumPy.
    controller : RetrofitController, SimpleController, SampledController, SaturatedRetrofitController, LTI or StateSpace
        The controller (arrays of :func:`controller_arrays`; a saturated one adds those of
        :func:`saturated_arrays`), acting as u = +K(y, w, v).

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    SystemTypeError
        ``path`` is not a path (e.g. the arguments swapped: the path comes first), or ``controller`` is not a
        controller.
    InputFileError
        A suffix other than ``.npz`` or ``.mat``.
    OutputFileError
        The file cannot be written.
    """
    if not isinstance(path, str | os.PathLike):
        raise SystemTypeError(
            f"save_controller: path must be a file name (.npz or .mat), got {type(path).__name__}; the path comes "
            "first: save_controller(path, controller)"
        )
    path = Path(path)
    if path.suffix.lower() not in MATRIX_SUFFIXES:
        raise InputFileError(f"{display_path(path)}: unsupported file type {path.suffix!r}; use .npz or .mat")
    from retrofit_control.synthesis.antiwindup import SaturatedRetrofitController

    if isinstance(controller, SaturatedRetrofitController):  # K and its saturated form, as retrofit design writes
        arrays = {**controller_arrays(controller.linear), **saturated_arrays(controller)}
    elif isinstance(controller, LTI | ControllerSystem):
        arrays = controller_arrays(controller)
    else:
        lti = as_controller(controller, argument="controller", allow_none=False)  # a control.StateSpace, or refused
        arrays = controller_arrays(lti)
    data = mat_bytes(arrays) if path.suffix.lower() == ".mat" else npz_bytes(arrays)
    atomic_write_bytes(path, data)
    return path


__all__ = [
    "CONTROLLER_ARRAYS",
    "ENVIRONMENT_ARRAYS",
    "MATRIX_SUFFIXES",
    "SUBSYSTEM_ARRAYS",
    "controller_arrays",
    "environment_arrays",
    "load_controller",
    "load_environment",
    "load_matrices",
    "load_subsystem",
    "mat_bytes",
    "npz_bytes",
    "read_controller",
    "interface_arrays",
    "saturated_arrays",
    "save_controller",
    "subsystem_arrays",
]
