"""The H2 module-controller design (synthesis/h2.py)."""

import numpy as np

from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.h2 import design_h2
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.module_controller import (
    DEFAULT_GAP,
)
from strategies import loop_with_controller, paper_models, plus_matrices, regularized_loop


def test_h2_design_stabilizes_plus(net):
    G = net.subsystem
    for which, model in paper_models(net).items():
        K = design_h2(G, model, alpha=0.2)
        M = model if model is not None else Environment.zero(G.dims.v, G.dims.w)
        Ap, Bp, Cm = plus_matrices(G, M)
        assert np.max(np.linalg.eigvals(loop_with_controller(Ap, Bp, Cm, K.lti)).real) < 0, which
        assert K.method == "h2" and np.isfinite(K.j_alpha)
        # the H∞-optimal design is no worse in the H∞ sense than the H2 one (on the regularized plant)
        Kinf = design_hinf(G, model, alpha=0.2)
        h2_loop = regularized_loop(G, model, K.lti, 0.2, K.regularization)
        assert hinf_norm(h2_loop) >= Kinf.gamma * (1 - DEFAULT_GAP)
