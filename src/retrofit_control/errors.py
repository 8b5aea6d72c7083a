"""Exceptions raised by :mod:`retrofit_control`.

Every refusal of bad input raises a subclass of :class:`RetrofitError`; its message says what was
wrong and how to fix it.  The CLI prints ``str(error)`` on one line and exits with status 2.  Every
warning class of the package is here too.
"""

from __future__ import annotations


class RetrofitError(Exception):
    """Base class of every error this package raises on purpose."""


class ShapeError(RetrofitError, ValueError):
    """A matrix has the wrong shape for its role (e.g. ``B`` has a different row count than ``A``)."""


class ArgumentError(RetrofitError, TypeError):
    """An argument of a public function has the wrong type (e.g. a string where a Subsystem is expected)."""


class SystemTypeError(ArgumentError):
    """An argument is not of a type the function takes (e.g. a transfer function where a state-space system is expected).

    The message names the argument, the type given and the types accepted, e.g. ``"environment: expected an
    Environment, LTI or control.StateSpace (inputs w, outputs v), got TransferFunction; convert it with
    control.ss(...)"``.
    """


class DiscreteTimeError(SystemTypeError, ShapeError):
    """A discrete-time system where a continuous-time one is needed (G, Ḡ, Ḡ_apx, or a controller outside the
    sampled-data path).

    The plant, its environment and a model of it are continuous time: the sampled-data loop samples them
    exactly (:func:`retrofit_control.analysis.sampled.sampled_verdict`); only a controller may be discrete
    time.  Also a :class:`ShapeError`, which the package raised here before.
    """


class ParameterError(RetrofitError, ValueError):
    """A scalar design parameter is out of range (e.g. α ≤ 0, a negative regularization, a bad model order)."""


class NonFiniteError(RetrofitError, ValueError):
    """A matrix or data array contains NaN or inf."""


class InadmissibleEnvironmentError(RetrofitError):
    """The pre-existing network is not stable (Definition 2.1; in state space, Definition 3.1): retrofit control
    needs it stable."""


class UnstabilizableError(RetrofitError):
    """No controller can stabilize the design model G⁺ (it is not stabilizable or not detectable)."""


class SynthesisError(RetrofitError):
    """A controller synthesis failed (e.g. no feasible γ was found)."""


class NumericalError(RetrofitError):
    """A numerical routine could not produce a trustworthy result (SLICOT did not converge, a certificate declined)."""


class ConfigError(RetrofitError, ValueError):
    """A case file is malformed: syntax error, unknown key, wrong value."""


class TopologyError(RetrofitError, ValueError):
    """A subsystem graph or environment family is malformed (a node outside 1..6, a self-loop, a disconnected
    graph, an unknown family name)."""


class DataError(RetrofitError, ValueError):
    """Measured data are unusable (NaN, too short, mismatched lengths, non-positive sample time)."""


class InputFileError(RetrofitError):
    """A file named by the user is missing or cannot be read."""


class OutputFileError(InputFileError):
    """A file or folder named by the user for output cannot be written or replaced.

    Raised for a target that is not a regular file (a folder, a device, a FIFO, a socket, a symlink to
    one of those or to nothing), an output folder holding entries the run would not replace safely, and
    an operating-system failure while writing (no space left, permission denied), with the path the user
    gave (never a temporary one).
    """


class ResourceLimitError(RetrofitError):
    """A job would need more memory (or another resource) than this machine offers; refused before it starts."""


class IdentificationError(RetrofitError):
    """The identification cannot produce a model from these data and settings."""


class NoBasisError(IdentificationError):
    """No basis order gives a stable, admissible posterior mean: no candidate can be predicted.

    ``no_control`` carries what can still be predicted from the data, the pre-existing network's ‖T_zd‖∞ by the
    least-squares stand-in alone (a ``PerformancePrediction`` of
    :func:`retrofit_control.workflows.posterior_ensemble.no_control_prediction`), or ``None``.
    """

    def __init__(self, message: str, no_control=None):
        super().__init__(message)
        self.no_control = no_control


def prefixed(prefix: str, exc: RetrofitError) -> RetrofitError:
    """The same error again, its message prefixed with where it happened.

    Parameters
    ----------
    prefix : str
        Where the error happened, e.g. ``"case.toml: [module_controller] method = 'hinf'"``.
    exc : RetrofitError
        The error raised there.

    Returns
    -------
    RetrofitError
        A new error of the type of ``exc`` with message ``"prefix: message"``, or with the message
        unchanged when it already starts with ``prefix``.  Raise it ``from exc``.
    """
    msg = str(exc)
    return type(exc)(msg if msg.startswith(prefix) else f"{prefix}: {msg}")


# ------------------------------------------------------------------------------------ warnings
class NormFallbackWarning(UserWarning):
    """SLICOT AB13DD did not converge on the given realization; the norm was computed on an equivalent one."""


class IllConditionedDesignWarning(UserWarning):
    """A module controller is stiff or has an ill-conditioned eigenvector basis.

    Its closed loops are then computed with few correct digits; redesign with a larger ``gamma_margin``
    (H∞) or a larger regularization.
    """


class TruncationWarning(UserWarning):
    """The truncation order cuts between nearly equal Hankel singular values."""


class IdentificationWarning(UserWarning):
    """Something in an identification deserves attention (modes removed, order capped, …)."""


class UnstableModelWarning(IdentificationWarning):
    """The identified environment model is unstable.

    Allowed: a retrofit controller built on it keeps the network stable (Theorem 3.3); it only costs
    performance.
    """


class TaskCacheWarning(UserWarning):
    """An entry of a task cache (``--cache DIR``) is unreadable or not the task's; it is ignored and recomputed."""


class ControllerFileWarning(UserWarning):
    """A controller file is read with an assumption the file does not state.

    A file without a ``feedback_sign`` array (older files, or one written by hand) is taken as
    ``feedback_sign = 1``, u = +K(y, w, v), the package's convention; add the array (``feedback_sign = 1``,
    or ``-1`` for a controller written for u = −K(y, w, v)) to state it and silence the warning.
    """
