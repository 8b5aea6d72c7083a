"""model.oscillators.chain_network: a chain of masses split into a subsystem (the first masses) and the rest."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chain_network import chain, environment_ss  # the python-control chain of the README
from retrofit_control.errors import ShapeError
from retrofit_control.model.oscillators import chain_network
from strategies import match_eigenvalues, plus_matrices


def test_it_is_the_chain_written_in_python_control():
    """Masses 0–2 of tests/chain_network.py (springs to the ground k0 = 0.5): the same G.A and the same Ḡ."""
    net = chain_network(10, 3, ground=0.5)
    G, E = net.subsystem, net.environment
    ref = environment_ss()
    assert np.array_equal(G.A, chain(3))
    assert np.allclose(E.A, ref.A) and np.allclose(E.B, ref.B) and np.allclose(E.C, ref.C) and np.allclose(E.D, ref.D)
    assert net.boundary_nodes == (3,) and net.environment_nodes == tuple(range(4, 11))
    assert G.dims.u == G.dims.d == G.dims.z == 3 and G.dims.y == 6 and G.dims.w == G.dims.v == 1


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 12), data=st.data(), ground=st.sampled_from([0.0, 0.3, 2.0]),
       coupling=st.floats(0.2, 5.0), damping=st.floats(0.05, 1.0))
def test_g_closed_with_its_environment_is_the_whole_chain(n, data, ground, coupling, damping):
    """The pre-existing network (G with Ḡ, stacked by hand) has the spectrum of the n-mass chain written as one
    matrix, whatever the split; without ground springs it has the momentum null mode, else none."""
    s = data.draw(st.integers(1, n - 1))
    net = chain_network(n, s, coupling=coupling, damping=damping, ground=ground)
    pre = plus_matrices(net.subsystem, net.environment)[0]
    whole = chain(n, k=coupling, k0=ground, c=damping)
    assert match_eigenvalues(np.linalg.eigvals(pre), np.linalg.eigvals(whole)) < 1e-8 * max(1.0, np.linalg.norm(whole))
    smallest = np.min(np.abs(np.linalg.eigvals(pre)))
    assert (smallest < 1e-9) == (ground == 0.0)


@pytest.mark.parametrize("args, match", [
    ((1, 1), "n_masses must be an integer ≥ 2"),
    ((10, 0), "from 1 to 9"),
    ((10, 10), "the environment needs a mass"),
    ((10.0, 2), "n_masses"),
    ((10, True), "subsystem_masses"),
])
def test_bad_sizes_are_refused(args, match):
    with pytest.raises(ShapeError, match=match):
        chain_network(*args)


@pytest.mark.parametrize("ground", [-1.0, float("nan"), "0.5"])
def test_a_bad_ground_stiffness_is_refused(ground):
    with pytest.raises(ShapeError, match="ground must be a non-negative finite stiffness"):
        chain_network(10, 2, ground=ground)
