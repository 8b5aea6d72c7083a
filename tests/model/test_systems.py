"""The data model (model/systems.py; eq. timesys): Subsystem, Dims, Environment."""

import control
import numpy as np
import pytest

from retrofit_control.errors import ShapeError
from retrofit_control.model.systems import Dims, Environment, Subsystem
from strategies import fr_blocks, random_subsystem


def test_subsystem_dims_and_blocks():
    G = random_subsystem()
    assert G.n == 4
    assert G.dims == Dims(x=4, u=2, v=2, d=1, w=2, z=1, y=3)
    lti = G.as_lti()
    assert lti.inputs == ("v[0]", "v[1]", "d[0]", "u[0]", "u[1]")
    assert lti.outputs == ("w[0]", "w[1]", "z[0]", "y[0]", "y[1]", "y[2]")
    ref = fr_blocks(G, 0.7)
    for a in "wzy":
        for b in "vdu":
            np.testing.assert_allclose(G.transfer(a, b).freqresp(0.7), ref[a + b], rtol=1e-12, atol=1e-14)
    ss = G.to_statespace()
    assert list(ss.input_labels) == list(lti.inputs) and list(ss.output_labels) == list(lti.outputs)


def test_from_statespace_by_names_round_trip():
    G = random_subsystem(1)
    ss = G.to_statespace()
    d = G.dims
    names_in = {k: [f"{k}[{i}]" for i in range(getattr(d, k))] for k in ("v", "d", "u")}
    names_out = {k: [f"{k}[{i}]" for i in range(getattr(d, k))] for k in ("w", "z", "y")}
    G2 = Subsystem.from_statespace(ss, inputs=names_in, outputs=names_out, name="again")
    for k in ("A", "B", "L", "W", "Gamma", "S", "C"):
        np.testing.assert_array_equal(getattr(G2, k), getattr(G, k))
    assert G2.name == "again"


def test_from_statespace_by_indices_with_permuted_and_custom_labels():
    """Signals in an arbitrary order, with the user's own names, split by index or by name."""
    rng = np.random.default_rng(2)
    n = 3
    A, Bm, Cm = rng.standard_normal((n, n)), rng.standard_normal((n, 4)), rng.standard_normal((4, n))
    ss = control.ss(A, Bm, Cm, np.zeros((4, 4)), inputs=["force", "dist", "tie", "ctrl"],
                    outputs=["angle", "speed", "tieout", "perf"])
    G = Subsystem.from_statespace(ss, inputs={"u": [3, 0], "d": [1], "v": [2]}, outputs={"y": [0, 1], "w": [2], "z": [3]})
    np.testing.assert_array_equal(G.B, Bm[:, [3, 0]])
    np.testing.assert_array_equal(G.W, Bm[:, [1]])
    np.testing.assert_array_equal(G.L, Bm[:, [2]])
    np.testing.assert_array_equal(G.C, Cm[[0, 1]])
    np.testing.assert_array_equal(G.Gamma, Cm[[2]])
    np.testing.assert_array_equal(G.S, Cm[[3]])
    Gn = Subsystem.from_statespace(
        ss, inputs={"u": ["ctrl", "force"], "d": ["dist"], "v": ["tie"]},
        outputs={"y": ["angle", "speed"], "w": ["tieout"], "z": ["perf"]},
    )
    for k in ("A", "B", "L", "W", "Gamma", "S", "C"):
        np.testing.assert_array_equal(getattr(Gn, k), getattr(G, k))
    # a signal in no group is refused; a missing d or y group is empty: still a valid subsystem
    with pytest.raises(ShapeError, match=r"inputs \['dist', 'ctrl'\] are in no group"):
        Subsystem.from_statespace(ss, inputs={"u": [0], "v": [2]}, outputs={"w": [2], "z": [3]})
    G0 = Subsystem.from_statespace(ss[[2, 3], [0, 2]], inputs={"u": [0], "v": [1]}, outputs={"w": [0], "z": [1]})
    assert G0.dims.d == 0 and G0.dims.y == 0 and G0.W.shape == (n, 0) and G0.C.shape == (0, n)
    # the round trip through as_lti keeps G0's (empty) blocks
    assert G0.as_lti().n_inputs == 2 and G0.as_lti().n_outputs == 2


def test_subsystem_accepts_lists_and_vectors():
    G = Subsystem(A=[[-1.0, 0.0], [0.0, -2.0]], B=[1.0, 0.0], L=[[0.0], [1.0]], W=[[1.0], [1.0]],
                  Gamma=[[0.0, 1.0]], S=[1.0, 1.0], C=np.array([1.0, 0.0]))
    assert G.B.shape == (2, 1) and G.B.dtype == float  # a 1-D input matrix is one input (a column)
    assert G.S.shape == (1, 2) and G.C.shape == (1, 2)  # a 1-D output matrix is one output (a row)
    assert isinstance(G.A, np.ndarray)


def test_environment_static_and_dynamic():
    D = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    E = Environment.static(D, name="gain")
    assert E.is_static and E.n_states == 0 and (E.n_v, E.n_w) == (3, 2)
    assert E.A.shape == (0, 0) and E.B.shape == (0, 2) and E.C.shape == (3, 0)
    np.testing.assert_array_equal(E.as_lti().freqresp(3.0), D)
    assert E.as_lti().inputs == ("w[0]", "w[1]") and E.as_lti().outputs == ("v[0]", "v[1]", "v[2]")
    Z = Environment.zero(2, 3)
    assert Z.is_static and not np.any(Z.D) and Z.D.shape == (2, 3)
    dyn = Environment([[-1.0]], [[2.0]], [[3.0]], [[0.5]])
    assert not dyn.is_static
    assert dyn.as_lti().freqresp(0.0)[0, 0] == pytest.approx(6.5)
    back = Environment.from_statespace(dyn.to_statespace())
    for k in "ABCD":
        np.testing.assert_array_equal(getattr(back, k), getattr(dyn, k))
    # unstable models are allowed (Theorem 3.3 does not need a stable Ḡ_apx)
    assert Environment([[3.0]], [[1.0]], [[1.0]], [[0.0]]).n_states == 1
