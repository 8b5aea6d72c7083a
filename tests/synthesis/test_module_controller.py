"""Module controllers from matrices (synthesis/module_controller.py)."""

import numpy as np
import pytest

from retrofit_control.errors import UnstabilizableError
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    module_controller_from_matrices,
)
from strategies import make_case


def test_module_controller_from_matrices_round_trip(net):
    G = net.subsystem
    model = net.static_model()
    K = design_hinf(G, model, alpha=0.2)
    lti = K.lti
    K2 = module_controller_from_matrices(G, lti.A, lti.B, lti.C, lti.D, model=model)
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(K2.lti, name), getattr(lti, name))
    assert K2.lti.inputs == lti.inputs and K2.lti.outputs == lti.outputs
    assert K2.lti.inputs[0] == "yhat[0]" and K2.lti.inputs[-1] == f"what[{G.dims.w - 1}]"
    assert K2.method == "matrices"
    # a static controller (A of size 0) is accepted as well
    rng = np.random.default_rng(3)
    c = None
    while c is None:
        c = make_case(rng, n=2, env_kind="static", model_kind="zero")
    nm = c.G.dims.y + c.G.dims.w
    Ks = module_controller_from_matrices(
        c.G, np.zeros((0, 0)), np.zeros((0, nm)), np.zeros((1, 0)), np.zeros((1, nm)), require_stabilizing=False
    )
    assert Ks.n_states == 0 and Ks.lti.D.shape == (1, nm)
    # not stabilizing: refused (the paper network's G has an undamped common angle; K̂ = 0 leaves it)
    with pytest.raises(UnstabilizableError, match="does not stabilize"):
        module_controller_from_matrices(
            G, np.zeros((0, 0)), np.zeros((0, 9)), np.zeros((3, 0)), np.zeros((3, 9))
        )
