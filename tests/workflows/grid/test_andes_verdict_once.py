"""workflows.grid.andes.andes_split proves each split's pre-existing loop: the same split made again finds its verdict
in network_verdict's memo (keyed on the loop's matrices), a split at another machine — another realization of the
grid, equal to it only within rounding — is proven again, and an unstable split is refused every time.  ANDES is not
needed: the split and its closure and input checks are replaced by stand-ins; refuse_unstable and the verdict are the
package's own."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from retrofit_control.errors import InadmissibleEnvironmentError
from retrofit_control.linalg import verdicts as V
from retrofit_control.model.systems import Environment, Subsystem
from retrofit_control.workflows.grid import andes as ga


def _grid(a: float, m: int, name: str = "g") -> SimpleNamespace:
    """A stand-in loaded grid: its G's own pole ``a`` and an environment of ``m`` states."""
    return SimpleNamespace(a=a, m=m, A=np.zeros((1 + m, 1 + m)), x_names=tuple(f"x{i}" for i in range(1 + m)),
                           measurement=(), measurement_verdict=None, name=name)  # fmt: skip


def _blocks(grid: SimpleNamespace, machine: int) -> tuple[Subsystem, Environment]:
    """G and Ḡ of a split at ``machine``: the same grid with a few ulps' change per machine (another realization)."""
    a = grid.a + machine * np.spacing(grid.a)
    G = Subsystem(np.array([[a]]), np.ones((1, 1)), 0.1 * np.ones((1, 1)), np.ones((1, 1)), 0.1 * np.ones((1, 1)),
                  np.ones((1, 1)), np.ones((1, 1)))  # fmt: skip
    E = Environment(-np.eye(grid.m) - np.diag(np.arange(grid.m)), 0.1 * np.ones((grid.m, 1)), 0.1 * np.ones((1, grid.m)),
                    np.zeros((1, 1)))  # fmt: skip
    return G, E


@pytest.fixture
def proofs(monkeypatch):
    """The matrices the verdict judged (through network_verdict, whose memo is emptied first)."""
    judged = []
    judge = V.judge

    def counting(A, *args, **kw):
        judged.append(np.array(A))
        return judge(A, *args, **kw)

    def split_at(grid, generator, *, y=None, z=None):
        G, E = _blocks(grid, generator)
        return SimpleNamespace(grid=grid, machine=SimpleNamespace(model="GENROU", idx=generator), bus_number=generator,
                               inputs={"d": None}, subsystem=G, environment=E)  # fmt: skip

    monkeypatch.setattr(V, "judge", counting)
    monkeypatch.setattr(ga, "split_andes_generator", split_at)
    monkeypatch.setattr(ga, "closure_error", lambda split: 0.0)
    monkeypatch.setattr(ga, "input_check", lambda split, key: 0.0)
    monkeypatch.setattr(ga, "AndesGrid", SimpleNamespace)  # the stand-in grids are loaded grids
    V.clear_cache()
    yield judged
    V.clear_cache()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])  # state reset
@given(a=st.floats(-5.0, -1.0), m=st.integers(1, 5), machines=st.integers(2, 5))
def test_one_proof_per_split_content(proofs, a, m, machines):
    proofs.clear()
    V.clear_cache()
    grid = _grid(a, m)
    for k in range(machines):  # every machine of one grid: its own realization, proven each
        ga.andes_split(grid, k + 1)
    assert len(proofs) == machines
    assert all(not np.array_equal(proofs[i], proofs[j]) for i in range(machines) for j in range(i))
    ga.andes_split(_grid(a, m), 1)  # the same split of the same content again: no new proof
    ga.andes_split(grid, machines)
    assert len(proofs) == machines
    ga.andes_split(_grid(a, m + 1), 1)  # another state matrix: proven again
    assert len(proofs) == machines + 1


def test_an_unstable_split_is_refused_at_every_machine_and_every_time(proofs):
    bad = _grid(3.0, 2, name="bad")  # G's own pole at +3: the pre-existing loop is unstable
    for k in (1, 1, 2):
        with pytest.raises(InadmissibleEnvironmentError, match="not stable"):
            ga.andes_split(bad, k)
    assert len(proofs) == 2  # machine 1 judged once (its verdict memoized, refused again), machine 2 once
    ga.andes_split(_grid(-3.0, 2), 1)  # a stable grid with the same shape: proven
    assert len(proofs) == 3
