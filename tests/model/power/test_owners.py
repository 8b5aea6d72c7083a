"""The grid split at several generators (model.power.owners): closure identity, each owner's environment equals
the single-generator split's, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from retrofit_control.envmodels.reduction import modeling_error_hinf
from retrofit_control.errors import ShapeError
from retrofit_control.linalg.norms import hinf_norm
from retrofit_control.model.multi import network_lti
from retrofit_control.model.power.linearize import linearize, split_at_generator
from retrofit_control.model.power.owners import split_at_generators
from retrofit_control.workflows.grid.export import generator_index, nominal_system


@pytest.fixture(scope="module")
def system():
    return nominal_system("ieee68")


@pytest.mark.parametrize("buses", [(13, 16), (1, 9, 15), (13, 14, 15, 16)])
def test_closure_identity_and_each_owners_environment(system, buses):
    idx = [generator_index(system.grid, b) for b in buses]
    owners = split_at_generators(system, idx)
    A_net = network_lti(owners.network).A
    p, s = owners.permutation(), owners.scaling
    A_ref = linearize(system).A[np.ix_(p, p)] * s[None, :] / s[:, None]  # independent: the grid's own matrix
    assert np.max(np.abs(A_net - A_ref)) <= 1e-9 * np.max(np.abs(A_ref))
    for i, k in enumerate(idx):
        single = split_at_generator(system, k)
        G = owners.network.subsystems[i]
        assert np.allclose(G.A, single.subsystem.A, rtol=0, atol=1e-12) and np.array_equal(G.B, single.subsystem.B)
        err = modeling_error_hinf(single.environment, owners.network.environment_of(i))
        assert err <= 1e-9 * hinf_norm(single.environment.as_lti())


def test_refusals(system):
    with pytest.raises(ShapeError, match="at least two"):
        split_at_generators(system, [3])
    with pytest.raises(ShapeError, match="twice"):
        split_at_generators(system, [3, 3])
