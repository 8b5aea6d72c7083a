"""Shared test set-up: BLAS on one thread for the whole session (OpenBLAS threading makes the many tiny
solves of these tests much slower; the package pins its own hot paths the same way, parallel.blas_pinned)."""

import pytest

from strategies import one_blas_thread


@pytest.fixture(autouse=True, scope="session")
def _one_blas_thread():
    with one_blas_thread():
        yield
