"""Several owners on a grid read by ANDES (model/power/andes_owners.py): the closure identity against the grid's own
state matrix, each owner's environment against its single split's Ḡ (frequency responses), for any owners in any
order, and the refusals."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

andes = pytest.importorskip("andes", reason="ANDES (the optional extra: pip install 'retrofit-control[andes]') is not "
                            "installed")  # fmt: skip

from retrofit_control.errors import DataError, ShapeError  # noqa: E402
from retrofit_control.model.multi import network_lti  # noqa: E402
from retrofit_control.model.power.andes_case import AndesCase, load_andes_grid, split_andes_generator  # noqa: E402
from retrofit_control.model.power.andes_owners import owners_closure_error, split_andes_owners  # noqa: E402

FREQUENCIES = (0.0, 0.3, 1.0, 4.0, 25.0)  # rad/s


def _response(E, w: float) -> np.ndarray:
    return E.C @ np.linalg.solve(1j * w * np.eye(E.n_states) - E.A, E.B) + E.D


def _relative_response_error(E, F) -> float:
    return max(np.linalg.norm(_response(E, w) - _response(F, w)) / np.linalg.norm(_response(F, w)) for w in FREQUENCIES)


@pytest.fixture(scope="module")
def kundur():
    grid = load_andes_grid(AndesCase(andes.get_case("kundur/kundur_full.xlsx")))
    return grid, [split_andes_generator(grid, m) for m in grid.machines]


def _check(grid, splits) -> None:
    owners = split_andes_owners(grid, splits)
    net = owners.network
    assert owners_closure_error(owners) < 1e-9
    # independent of the permutation and scaling: the same spectrum as the whole DAE's Schur complement
    lam, ref = np.sort_complex(np.linalg.eigvals(network_lti(net).A)), np.sort_complex(np.linalg.eigvals(grid.A))
    assert np.max(np.abs(lam - ref) / np.maximum(1.0, np.abs(ref))) < 1e-8
    assert sorted(owners.permutation()) == list(range(grid.n_states))
    for i, s in enumerate(splits):
        assert net.subsystems[i] is s.subsystem
        assert _relative_response_error(net.environment_of(i), s.environment) < 1e-9


def test_kundur_two_and_four_owners_close_to_the_grid_and_keep_each_single_environment(kundur):
    grid, splits = kundur
    _check(grid, splits[:2])
    _check(grid, splits)
    owners = split_andes_owners(grid, splits)
    assert owners.network.rest.n_states == 0 and owners.buses == (1, 2, 3, 4)  # every machine owned: R is static


def test_portable_owners_pickle_and_keep_everything_but_the_andes_system(kundur):
    grid, splits = kundur
    owners = split_andes_owners(grid, splits[1:3])
    with pytest.raises((AttributeError, TypeError, pickle.PicklingError)):  # the ANDES System does not pickle
        pickle.dumps(owners)
    again = pickle.loads(pickle.dumps(owners.portable()))
    assert again.grid.system is None and again.grid.name == grid.name
    assert np.array_equal(network_lti(again.network).A, network_lti(owners.network).A)
    assert owners_closure_error(again) == owners_closure_error(owners)


@settings(max_examples=8, deadline=None)
@given(st.data())
def test_any_owners_in_any_order(kundur, data):
    grid, splits = kundur
    order = data.draw(st.permutations(range(len(splits))))
    k = data.draw(st.integers(2, len(splits)))
    _check(grid, [splits[i] for i in order[:k]])


def test_refusals(kundur):
    grid, splits = kundur
    with pytest.raises(ShapeError, match="at least two"):
        split_andes_owners(grid, splits[:1])
    with pytest.raises(ShapeError, match="twice"):
        split_andes_owners(grid, [splits[0], splits[1], splits[0]])
    with pytest.raises(ShapeError, match="of the grid"):
        split_andes_owners(replace(grid, name="another"), splits[:2])
    unbalanced = split_andes_generator(grid, grid.machines[1], balance=False)
    with pytest.raises(ShapeError, match="coordinates"):
        split_andes_owners(grid, [splits[0], unbalanced])


def test_owners_that_touch_each_other_directly_are_refused(kundur):
    """A machine whose equation reads another owner's state meets it outside the network: no rest R can hold that."""
    grid, _ = kundur
    i = grid.x_names.index("omega GENROU 2")
    j = grid.x_names.index("delta GENROU 1")
    fx = grid.fx.copy()
    fx[i, j] += 1e-3
    touched = replace(grid, fx=fx)
    splits = [split_andes_generator(touched, m) for m in touched.machines[:2]]
    with pytest.raises(DataError, match="touch each other"):
        split_andes_owners(touched, splits)


@pytest.mark.slow
def test_ieee14_two_and_five_owners():
    grid = load_andes_grid(AndesCase(andes.get_case("ieee14/ieee14.raw"), andes.get_case("ieee14/ieee14.dyr")))
    splits = [split_andes_generator(grid, m) for m in grid.machines if m.exciter is not None]
    _check(grid, splits[:2])
    _check(grid, splits)
