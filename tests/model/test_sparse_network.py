"""The sparse oscillator network (model/sparse.py) equals the dense one."""

import numpy as np

from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.sparse import SparseEnvironment, sparse_paper_network


def test_sparse_environment_equals_dense():
    for rows, cols in ((5, 6), (3, 4)):
        dense = paper_network(4.0, rows=rows, cols=cols).environment
        sparse = sparse_paper_network(4.0, rows=rows, cols=cols)
        for k in "ABC":
            np.testing.assert_array_equal(getattr(sparse, k).toarray(), getattr(dense, k))
        np.testing.assert_array_equal(sparse.D, dense.D)
        assert SparseEnvironment.from_dense(dense).to_dense().A.shape == dense.A.shape
