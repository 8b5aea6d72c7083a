"""Digital implementation of a controller: u[k] = K_d(y[k], w[k], v[k]) at a sample time Ts.

:func:`discretize_controller` maps a continuous-time controller u = +K(y, w, v) (a retrofit controller, eq.
ssK, or any other) to a discrete-time one by a stated method:

==============  ===========================================================================================
``"tustin"``    the bilinear (trapezoidal) map s = (2/Ts)(z − 1)/(z + 1) (Franklin, Powell & Workman,
                Section 6.3.2): the left half plane onto the unit disk, the DC gain kept, every pole and zero
                of K, however fast, mapped inside the disk; the default (measured: ``docs/guide/sampled.md``).
``"prewarp"``   Tustin with the frequency ``prewarp`` (rad/s) matched exactly: s = (ω / tan(ωTs/2))(z − 1)/(z + 1).
``"zoh"``       the zero-order-hold equivalent (step invariance): A_d = e^{A Ts}, B_d = ∫₀^Ts e^{As} ds B.
``"foh"``       the first-order-hold (triangle) equivalent (Franklin, Powell & Workman, Section 6.3.3).
==============  ===========================================================================================

The discretized controller is a :class:`SampledController`: a labelled discrete-time
:class:`control.StateSpace` (``dt`` = Ts) named by G's signals, acting as u = +K_d(y, w, v), keeping the
continuous controller it came from.  Sampling breaks the exact rectification of Theorem 3.3 (the copy x̂ of G's
state is only as exact as the discretization), so the guarantee becomes a check: the sampled-data loop
(continuous G and Ḡ, y, w, v sampled every Ts, u held) is judged exactly at Ts by
:func:`retrofit_control.analysis.sampled.sampled_verdict`.

References
----------
G. F. Franklin, J. D. Powell and M. L. Workman, *Digital Control of Dynamic Systems*, 3rd ed.,
Addison-Wesley, 1998 (Chapter 6: discrete equivalents).
T. Chen and B. A. Francis, *Optimal Sampled-Data Control Systems*, Springer, 1995 (Chapter 3: discretization
of continuous controllers).
"""

from __future__ import annotations

import numpy as np

from retrofit_control.defaults import RANGES
from retrofit_control.errors import ParameterError, SystemTypeError
from retrofit_control.linalg.checks import number_in_range
from retrofit_control.linalg.lti import LTI, describe_ports
from retrofit_control.model.convert import ControllerSystem, as_controller

#: The discretization methods of :func:`discretize_controller`.
METHODS = ("tustin", "prewarp", "zoh", "foh")
#: The default method (measured on the paper's network and the 68-bus grid: the largest stable sample time,
#: docs/guide/sampled.md).
DEFAULT_METHOD = "tustin"
#: Accepted sample times (s).
SAMPLE_TIME_RANGE = RANGES["dt"]


class SampledController(ControllerSystem):
    """A discrete-time controller u[k] = +K_d(y[k], w[k], v[k]) with sample time ``dt`` (from
    :func:`discretize_controller`, or read from a controller file with an array ``dt``).

    A labelled discrete-time :class:`control.StateSpace` (``dt`` = Ts): ``control.forced_response``,
    ``control.bode`` and ``control.interconnect`` with other systems of the same ``dt`` take it as it is.
    Functions that need a continuous-time controller refuse it with a pointer to
    :func:`retrofit_control.analysis.sampled.sampled_verdict` (the sampled-data loop).

    Parameters
    ----------
    lti : LTI
        The discrete-time realization x_K[k+1] = A x_K[k] + B m[k], u[k] = C x_K[k] + D m[k], m = (y, w, v).
    dt : float
        The sample time Ts (s).
    method : str
        How it was obtained (one of :data:`METHODS`, or ``"file"``).
    continuous : ControllerSystem, LTI or None
        The continuous-time controller it discretizes (``None`` when unknown).
    prewarp : float or None
        The prewarp frequency (rad/s) of ``method = "prewarp"``.
    """

    kind = "sampled"

    def __init__(self, lti: LTI, dt: float, method: str, continuous=None, prewarp: float | None = None) -> None:
        super().__init__(lti, {"lti": lti, "dt": dt, "method": method, "continuous": continuous, "prewarp": prewarp})
        self.dt = float(dt)

    @property
    def sample_time(self) -> float:
        """Ts (s)."""
        return float(self._fields["dt"])

    @property
    def method(self) -> str:
        """The discretization method."""
        return self._fields["method"]

    @property
    def continuous(self):
        """The continuous-time controller it discretizes (``None`` when unknown)."""
        return self._fields["continuous"]

    @property
    def prewarp(self) -> float | None:
        """The prewarp frequency (rad/s), for ``method = "prewarp"``."""
        return self._fields["prewarp"]

    def __repr__(self) -> str:
        return (f"<SampledController: {self.n_states} states, Ts = {self.sample_time:g} s ({self.method}), "
                f"{describe_ports(self.lti)}, u = +K_d(inputs)>")

    def to_statespace(self):
        """A plain discrete-time :class:`control.StateSpace` copy (``dt`` = Ts), with the same signal names.

        Returns
        -------
        control.StateSpace
        """
        import control

        lti = self._lti
        return control.ss(lti.A, lti.B, lti.C, lti.D, self.sample_time, inputs=list(lti.inputs) or None,
                          outputs=list(lti.outputs) or None)


def check_sample_time(sample_time: object, *, name: str = "sample_time", owner: str = "") -> float:
    """``sample_time`` as a float in :data:`SAMPLE_TIME_RANGE`, or :class:`~retrofit_control.errors.ParameterError`.

    Parameters
    ----------
    sample_time : object
        The value given.
    name : str
        Its name in the message (``"--sample-time"`` on the command line).
    owner : str
        Prefix of the message.

    Returns
    -------
    float
    """
    return float(number_in_range(sample_time, name, SAMPLE_TIME_RANGE, owner=owner))


def check_method(method: object, *, name: str = "method") -> str:
    """``method`` if it is one of :data:`METHODS`, else :class:`~retrofit_control.errors.ParameterError`.

    Parameters
    ----------
    method : object
        The value given.
    name : str
        Its name in the message.

    Returns
    -------
    str
    """
    if isinstance(method, str) and method in METHODS:
        return method
    raise ParameterError(f"{name} must be one of {', '.join(METHODS)}, got {method!r}")


def discrete_matrices(lti: LTI, sample_time: float, method: str, prewarp: float | None = None):
    """``(A_d, B_d, C_d, D_d)`` of a continuous realization by one of :data:`METHODS` (scipy's ``cont2discrete``).

    Parameters
    ----------
    lti : LTI
        Continuous-time realization.
    sample_time : float
        Ts (s).
    method : str
        One of :data:`METHODS`.
    prewarp : float, optional
        For ``"prewarp"``: the frequency (rad/s) matched exactly, ``0 < ω < π/Ts``.

    Returns
    -------
    tuple of numpy.ndarray
    """
    from scipy.signal import cont2discrete

    T = float(sample_time)
    if method == "prewarp":
        if prewarp is None or not (0 < float(prewarp) < np.pi / T):
            raise ParameterError(f"prewarp must be a frequency in (0, π/Ts) = (0, {np.pi / T:.6g}) rad/s for method "
                                 f"'prewarp', got {prewarp!r}")
        w = float(prewarp)
        T = 2.0 * np.tan(w * T / 2.0) / w  # Tustin at this step matches s = jω exactly
        scipy_method = "bilinear"
    else:
        scipy_method = {"tustin": "bilinear", "zoh": "zoh", "foh": "foh"}[method]
    if lti.n_states == 0:
        return lti.A, lti.B, lti.C, lti.D
    Ad, Bd, Cd, Dd, _ = cont2discrete((lti.A, lti.B, lti.C, lti.D), T, method=scipy_method)
    return Ad, Bd, Cd, Dd


def discretize_controller(
    controller, sample_time: float, method: str = DEFAULT_METHOD, *, prewarp: float | None = None
) -> SampledController:
    """The discrete-time controller u[k] = +K_d(y[k], w[k], v[k]) that implements K at sample time Ts.

    Parameters
    ----------
    controller : RetrofitController, SimpleController, LTI or control.StateSpace
        A continuous-time controller u = +K(y, w, v) (inputs ordered (y, w, v)).
    sample_time : float
        Ts (s), in :data:`SAMPLE_TIME_RANGE`.
    method : str
        One of :data:`METHODS` (default :data:`DEFAULT_METHOD`, ``"tustin"``).
    prewarp : float, optional
        The frequency (rad/s) matched exactly by ``method = "prewarp"`` (e.g. the fastest pole of K̂ that
        matters, or a lightly damped mode of the network).

    Returns
    -------
    SampledController
        ``dt`` = Ts, the same signal names, the continuous controller kept (``.continuous``).

    Raises
    ------
    ParameterError
        A sample time out of range, an unknown method, a prewarp frequency outside (0, π/Ts).
    SystemTypeError
        ``controller`` is not a continuous-time controller (e.g. already discrete).

    Notes
    -----
    The method changes what survives: Tustin maps every stable pole of K inside the unit disk at any Ts, but
    warps frequencies (ω_d = (2/Ts) tan(ωTs/2), Franklin, Powell & Workman, eq. 6.24); ZOH keeps step
    responses at the samples but its numerator can turn a stiff K̂'s fast modes into loop instability
    (measured on the 68-bus grid: docs/guide/sampled.md).  Neither keeps Theorem 3.3's exact rectification;
    judge the sampled-data loop with :func:`retrofit_control.analysis.sampled.sampled_verdict`.

    Examples
    --------
    >>> import numpy as np
    >>> from retrofit_control.linalg.lti import LTI
    >>> Kd = discretize_controller(LTI(np.array([[-1.0]]), np.array([[1.0]]), np.array([[1.0]]), np.array([[0.0]])), 0.1)
    >>> Kd.dt, Kd.method, round(float(Kd.lti.A[0, 0]), 6)
    (0.1, 'tustin', 0.904762)
    """
    if isinstance(controller, SampledController) or getattr(controller, "dt", 0) not in (0, None):
        raise SystemTypeError(
            f"controller: already discrete time (dt = {getattr(controller, 'dt', None)}); discretize_controller "
            "takes the continuous-time controller (e.g. the retrofit controller of retrofit_controller)"
        )
    T = check_sample_time(sample_time)
    method = check_method(method)
    K = as_controller(controller, allow_none=False)
    Ad, Bd, Cd, Dd = discrete_matrices(K, T, method, prewarp)
    lti = LTI(Ad, Bd, Cd, Dd, inputs=K.inputs, outputs=K.outputs)
    return SampledController(lti, T, method, continuous=controller,
                             prewarp=float(prewarp) if method == "prewarp" else None)


def sampled_from_matrices(lti: LTI, sample_time: float, method: str = "file") -> SampledController:
    """A :class:`SampledController` from discrete-time matrices (e.g. a controller file with ``dt``).

    Parameters
    ----------
    lti : LTI
        The discrete-time realization, inputs ordered (y, w, v).
    sample_time : float
        Ts (s).
    method : str
        How it was obtained, as recorded.

    Returns
    -------
    SampledController
    """
    return SampledController(lti, check_sample_time(sample_time, name="dt"), str(method))


def as_sampled_controller(controller, *, argument: str = "controller") -> SampledController | None:
    """``controller`` as a :class:`SampledController` when it is discrete time, ``None`` when continuous.

    Parameters
    ----------
    controller : object
        A :class:`SampledController`, a discrete-time :class:`control.StateSpace` (``dt`` > 0), or anything
        else (``None`` is returned).
    argument : str
        The argument's name, used in error messages.

    Returns
    -------
    SampledController or None

    Raises
    ------
    SystemTypeError
        A discrete-time system with an unspecified sample time (``dt = True``), or a discrete-time transfer
        function (convert it with ``control.ss``).
    """
    if isinstance(controller, SampledController):
        return controller
    dt = getattr(controller, "dt", None)
    if dt is None or dt is False or dt == 0 or isinstance(controller, LTI):
        return None
    import control

    if not isinstance(controller, control.StateSpace):
        raise SystemTypeError(f"{argument}: a discrete-time {type(controller).__name__}; convert it with "
                              "control.ss(...) (inputs y, w, v; outputs u)")
    if dt is True:
        raise SystemTypeError(f"{argument}: a discrete-time system with an unspecified sample time (dt = True); "
                              "give it one, e.g. control.ss(A, B, C, D, Ts)")
    lti = LTI(np.asarray(controller.A), np.asarray(controller.B), np.asarray(controller.C), np.asarray(controller.D),
               inputs=tuple(controller.input_labels), outputs=tuple(controller.output_labels))
    return SampledController(lti, float(dt), "given")


__all__ = ["DEFAULT_METHOD", "METHODS", "SAMPLE_TIME_RANGE", "SampledController", "as_sampled_controller",
           "check_method", "check_sample_time", "discrete_matrices", "discretize_controller", "sampled_from_matrices"]
