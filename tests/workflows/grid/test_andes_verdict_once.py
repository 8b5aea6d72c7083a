"""workflows.grid.andes.andes_split proves a loaded grid's pre-existing system once: the splits of the same grid at
other machines reuse the verdict (content-keyed), a grid with another state matrix is proven again, and a refusal is
never remembered.  ANDES is not needed: the split and its checks are replaced by stand-ins."""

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


@pytest.fixture
def proofs(monkeypatch):
    """The grids ``refuse_unstable`` was asked about; a grid named ``"bad"`` is refused."""
    asked = []

    def refuse(split):
        asked.append(split.grid)
        if split.grid.name == "bad":
            raise InadmissibleEnvironmentError("not stable")

    def split_at(grid, generator, *, y=None, z=None):
        mach = SimpleNamespace(model="GENROU", idx=generator)
        return SimpleNamespace(grid=grid, machine=mach, bus_number=generator, inputs={"d": None})

    monkeypatch.setattr(ga, "refuse_unstable", refuse)
    monkeypatch.setattr(ga, "split_andes_generator", split_at)
    monkeypatch.setattr(ga, "closure_error", lambda split: 0.0)
    monkeypatch.setattr(ga, "input_check", lambda split, key: 0.0)
    monkeypatch.setattr(ga, "AndesGrid", SimpleNamespace)  # the stand-in grids are loaded grids
    monkeypatch.setattr(ga, "_PROVEN", type(ga._PROVEN)())
    return asked


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # state reset
@given(n=st.integers(2, 6), seed=st.integers(0, 2**32 - 1), machines=st.integers(2, 5))
def test_one_proof_per_grid_content(proofs, n, seed, machines):
    proofs.clear()
    ga._PROVEN.clear()
    A = np.random.default_rng(seed).standard_normal((n, n))
    grid = _grid(A)
    for k in range(machines):  # every machine of one grid: one proof
        ga.andes_split(grid, k + 1)
    assert proofs == [grid]
    same = _grid(A.copy())  # the same content loaded again: no new proof
    ga.andes_split(same, 1)
    assert proofs == [grid]
    other = A.copy()
    other[0, -1] += 1e-12 * max(1.0, abs(other[0, -1]))  # another state matrix: proven again
    ga.andes_split(_grid(other), 1)
    assert len(proofs) == 2


def test_a_refused_grid_is_refused_at_every_machine(proofs):
    bad = _grid(np.eye(3), name="bad")
    for k in (1, 2):
        with pytest.raises(InadmissibleEnvironmentError):
            ga.andes_split(bad, k)
    assert proofs == [bad, bad]
    ga.andes_split(_grid(np.eye(3)), 1)  # the same matrix under a grid that is proven stable
    assert len(proofs) == 3
