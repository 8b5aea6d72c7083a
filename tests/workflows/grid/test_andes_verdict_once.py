"""workflows.grid.andes.andes_split proves each split's pre-existing loop: the same split made again reuses the verdict
(content-keyed on G's and Ḡ's matrices), a split at another machine — another realization of the grid, equal to it
only within rounding — is proven again, and a refusal is never remembered.  ANDES is not needed: the split and its
checks are replaced by stand-ins."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.errors import InadmissibleEnvironmentError
from retrofit_control.workflows.grid import andes as ga


def _grid(A: np.ndarray, name: str = "g") -> SimpleNamespace:
    n = A.shape[0]
    return SimpleNamespace(A=A, x_names=tuple(f"x{i}" for i in range(n)), measurement=(), name=name)


def _blocks(A: np.ndarray, machine: int) -> tuple[SimpleNamespace, SimpleNamespace]:
    """Stand-in G and Ḡ of a split at ``machine``: the grid's matrix with a rounding-size change per machine (another
    realization), cut into blocks."""
    M = A.copy()
    M[0, 0] += machine * np.spacing(M[0, 0])  # a few ulps: another realization
    k = 1
    G = SimpleNamespace(A=M[:k, :k], B=np.ones((k, 1)), L=M[:k, k:], W=np.zeros((k, 1)), Gamma=M[k:, :k].T,
                        S=np.zeros((1, 1)), C=np.eye(k))  # fmt: skip
    E = SimpleNamespace(A=M[k:, k:], B=np.ones((M.shape[0] - k, 1)), C=np.ones((1, M.shape[0] - k)), D=np.zeros((1, 1)))
    return G, E


@pytest.fixture
def proofs(monkeypatch):
    """The splits ``refuse_unstable`` was asked about, as (grid, machine); a grid named ``"bad"`` is refused."""
    asked = []

    def refuse(split):
        asked.append((split.grid, split.bus_number))
        if split.grid.name == "bad":
            raise InadmissibleEnvironmentError("not stable")

    def split_at(grid, generator, *, y=None, z=None):
        mach = SimpleNamespace(model="GENROU", idx=generator)
        G, E = _blocks(grid.A, generator)
        return SimpleNamespace(grid=grid, machine=mach, bus_number=generator, inputs={"d": None}, subsystem=G,
                               environment=E)  # fmt: skip

    monkeypatch.setattr(ga, "refuse_unstable", refuse)
    monkeypatch.setattr(ga, "split_andes_generator", split_at)
    monkeypatch.setattr(ga, "closure_error", lambda split: 0.0)
    monkeypatch.setattr(ga, "input_check", lambda split, key: 0.0)
    monkeypatch.setattr(ga, "AndesGrid", SimpleNamespace)  # the stand-in grids are loaded grids
    monkeypatch.setattr(ga, "_PROVEN", type(ga._PROVEN)())
    return asked


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # state reset
@given(n=st.integers(2, 6), seed=st.integers(0, 2**32 - 1), machines=st.integers(2, 5))
def test_one_proof_per_split_content(proofs, n, seed, machines):
    proofs.clear()
    ga._PROVEN.clear()
    A = np.random.default_rng(seed).standard_normal((n, n)) + 3.0
    grid = _grid(A)
    for k in range(machines):  # every machine of one grid: its own realization, proven each
        ga.andes_split(grid, k + 1)
    assert [m for _, m in proofs] == list(range(1, machines + 1))
    ga.andes_split(_grid(A.copy()), 1)  # the same split of the same content again: no new proof
    ga.andes_split(grid, machines)
    assert len(proofs) == machines
    other = A.copy()
    other[-1, -1] += 1e-12 * max(1.0, abs(other[-1, -1]))  # another state matrix: proven again
    ga.andes_split(_grid(other), 1)
    assert len(proofs) == machines + 1


def test_a_refused_grid_is_refused_at_every_machine(proofs):
    bad = _grid(np.eye(3), name="bad")
    for _ in range(2):
        with pytest.raises(InadmissibleEnvironmentError):
            ga.andes_split(bad, 1)
    assert len(proofs) == 2
    ga.andes_split(_grid(np.eye(3)), 1)  # the same matrices under a grid that is proven stable
    assert len(proofs) == 3
