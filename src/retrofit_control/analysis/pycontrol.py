"""Closing the loop in python-control: the user's plant and a controller of the package, by signal name.

Every controller of the package acts as **u = +K(y, w, v)** (eq. contime): positive feedback in
python-control's terms.  ``control.feedback(plant, K)`` (negative feedback, the python-control and MATLAB
default) closes a different, in general unstable, loop; use ``control.feedback(plant, K, sign=1)`` or
:func:`interconnect_controller`, which connects the signals by name with gain +1.
"""

from __future__ import annotations

from collections.abc import Sequence

from retrofit_control.errors import ShapeError, SystemTypeError
from retrofit_control.linalg.lti import LTI
from retrofit_control.model.convert import ControllerSystem, as_controller


def interconnect_controller(
    plant,
    controller,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    name: str | None = None,
):
    """The closed loop of a python-control plant and a controller u = +K(y, w, v), via ``control.interconnect``.

    Signals are connected by name: each input of the controller (the names of G's y, w and v signals) to
    the plant output of that name, each output of the controller (G's u names) to the plant input of that
    name, all with gain +1, as the controllers of the package act (u = +K(y, w, v)).  The plant is the
    whole network, or any model of it: it must have outputs named like the controller's inputs (so it
    exposes the interconnection signals w and v, which the retrofit controller measures, Assumption 2.2)
    and inputs named like its outputs.

    Parameters
    ----------
    plant : control.StateSpace or LTI
        The network, with labelled signals.
    controller : RetrofitController, SimpleController, LTI or control.StateSpace
        u = +K(y, w, v) with labelled signals (the package's controllers carry G's names).
    inputs : sequence of str, optional
        Inputs of the closed loop (default: the plant's inputs that the controller does not drive, e.g. d).
    outputs : sequence of str, optional
        Outputs of the closed loop: plant outputs or controller outputs (default: every plant output,
        then the controller's outputs u).
    name : str, optional
        Name of the closed loop.

    Returns
    -------
    control.StateSpace
        The closed loop, state (plant, controller), with the given signal names.

    Raises
    ------
    SystemTypeError
        ``plant`` or ``controller`` is not a state-space system.
    ShapeError
        A controller signal has no plant signal of that name, or a requested signal does not exist.

    Examples
    --------
    >>> loop = interconnect_controller(network, K, inputs=["d"], outputs=["z1", "z2"])  # doctest: +SKIP
    """
    import control

    if isinstance(plant, LTI):
        plant = plant.to_statespace()
    if not isinstance(plant, control.StateSpace):
        raise SystemTypeError(f"plant: expected a control.StateSpace (or an LTI), got {type(plant).__name__}")
    K = controller if isinstance(controller, ControllerSystem) else as_controller(controller, allow_none=False)
    if isinstance(K, LTI):
        K = K.to_statespace()
    k_in, k_out = list(K.input_labels), list(K.output_labels)
    p_in, p_out = list(plant.input_labels), list(plant.output_labels)
    for missing, side, other in (
        ([n for n in k_in if n not in p_out], "outputs", "inputs"),
        ([n for n in k_out if n not in p_in], "inputs", "outputs"),
    ):
        if missing:
            raise ShapeError(
                f"plant: has no {side} named {missing} (the controller's {other}); the plant's {side} are "
                f"{p_out if side == 'outputs' else p_in}: name them like the subsystem's signals, or relabel "
                "the controller (K.to_statespace() and control.StateSpace(..., inputs=..., outputs=...))"
            )
    inputs = [n for n in p_in if n not in k_out] if inputs is None else list(inputs)
    outputs = p_out + k_out if outputs is None else list(outputs)
    unknown = [n for n in inputs if n not in p_in] + [n for n in outputs if n not in p_out + k_out]
    if unknown:
        raise ShapeError(f"interconnect_controller: no signal named {unknown}; plant inputs {p_in}, outputs {p_out}")
    kwargs = {} if name is None else {"name": name}
    return control.interconnect(
        [plant, K], inplist=inputs, outlist=outputs, inputs=inputs, outputs=outputs, check_unused=False, **kwargs
    )


__all__ = ["interconnect_controller"]
