"""Validation of identified models against the network (envmodels/identification/validation.py)."""

from __future__ import annotations

import numpy as np

from retrofit_control.envmodels.identification import (
    generate_data,
    identify_environment,
    momentum_residual,
    validate_model,
)
from retrofit_control.model.oscillators import paper_network


def test_network_identification_and_validation():
    net = paper_network(1.0, rows=2, cols=3)
    ex = generate_data(net, 200.0, 0.1, seed=1)
    va = generate_data(net, 60.0, 0.1, seed=2)
    ident = identify_environment(ex.w, ex.v, ex.dt, order=6, feedthrough=net.environment.D, dc_constraint="momentum")
    res = validate_model(ident.model, va.w, va.v, va.dt, truth=net.environment)
    # measured, not exact: the ARX path is regularized for the nearly collinear angle regressors
    assert res["fit_mean"] > 0.6
    assert res["hinf_error"] is not None and np.isfinite(res["hinf_error"])
    assert momentum_residual(ident.model) < 1e-10
    truth = validate_model(net.environment, va.w, va.v, va.dt)
    assert truth["fit_mean"] > 0.99  # FOH conversion of the smooth angle signal
