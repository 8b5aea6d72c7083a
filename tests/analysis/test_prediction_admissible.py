"""The admissible-fraction rule of choose_model (analysis/prediction.py, MIN_ADMISSIBLE).

Reference: the choice with ``min_admissible=0`` on the admissible draws only (the rule's other parts are
unchanged), and the counts of draws with a hidden unstable mode (their pre-existing loop is unstable by
construction).
"""

import numpy as np
import pytest

from retrofit_control.analysis.prediction import MIN_ADMISSIBLE, NONE, choose_model
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.errors import ParameterError
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment


@pytest.fixture(scope="module")
def paper():
    net = paper_network(4.0)
    G, E = net.subsystem, net.environment
    return G, E, balanced_truncation(E, 4).model


def _hidden(E: Environment) -> Environment:
    """A mode at +1 that nothing drives or reads: the pre-existing loop with it is unstable."""
    return Environment(np.array([[1.0]]), np.zeros((1, E.n_w)), np.zeros((E.n_v, 1)), E.D, name="bad")


@pytest.mark.slow
@pytest.mark.parametrize("n_bad", [0, 1, 2, 3])
def test_fewer_admissible_draws_than_min_admissible_choose_none(paper, n_bad):
    G, E, bt = paper
    good = [E, Environment(E.A, E.B, E.C, E.D, name="a copy")]
    ens = good + [_hidden(E)] * n_bad
    c = choose_model(G, {"bt 4": bt}, ens, alpha=0.2)
    ref = choose_model(G, {"bt 4": bt}, good, alpha=0.2, min_admissible=0.0)
    frac = len(good) / len(ens)
    assert c.ensemble["admissible_fraction"] == pytest.approx(frac) and c.ensemble["n_admissible"] == len(good)
    if frac < MIN_ADMISSIBLE:
        assert c.chosen == NONE and "admissible" in c.reason and not any(r["qualifies"] for r in c.rows)
    else:  # the same choice as on the admissible draws alone
        assert c.chosen == ref.chosen
        assert [r["ratio"] for r in c.rows] == [r["ratio"] for r in ref.rows]
    loose = choose_model(G, {"bt 4": bt}, ens, alpha=0.2, min_admissible=0.0)
    assert loose.chosen == ref.chosen


def test_min_admissible_is_checked(paper):
    G, E, bt = paper
    for bad in (-0.1, 1.5, True, "half"):
        with pytest.raises(ParameterError, match="min_admissible"):
            choose_model(G, {"bt 4": bt}, [E], min_admissible=bad)
