"""One design's record of a prediction over an ensemble (analysis/ensemble_table.py): its quantiles against numpy's
on the same draws (loops not proven stable count as inf), and the admissible draws it keeps from a table."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from retrofit_control.analysis.ensemble_table import PerformancePrediction, column_prediction, finite_or_none, verdict_counts

BIG = 1e300  # stands in for inf in the reference: a quantile interpolating towards it is astronomically large


def _reference(values, q: float) -> float:
    r = float(np.quantile(np.where(np.isinf(values), BIG, values), q))
    return np.inf if r > 1e200 else r


@settings(max_examples=40, deadline=None)
@given(finite=st.lists(st.floats(0.01, 100.0), min_size=1, max_size=30), n_inf=st.integers(0, 5),
       level=st.sampled_from([0.5, 0.8, 0.9, 0.95]))  # fmt: skip
def test_intervals_are_numpys_quantiles_with_unproven_loops_as_inf(finite, n_inf, level):
    samples = np.array(finite + [np.inf] * n_inf)
    rng = np.random.default_rng(len(finite) + 7 * n_inf)
    samples = samples[rng.permutation(samples.size)]
    no_control = rng.uniform(0.5, 2.0, samples.size)
    p = PerformancePrediction(label="K", level=level, samples=samples, no_control=no_control,
                              draws=np.arange(samples.size), preexisting={"stable": samples.size, "unstable": 0,
                                                                          "undecided": 0}, loop={})  # fmt: skip
    a = (1 - level) / 2
    np.testing.assert_allclose(p.median, _reference(samples, 0.5), rtol=1e-12)
    np.testing.assert_allclose(p.interval, [_reference(samples, a), _reference(samples, 1 - a)], rtol=1e-12)
    np.testing.assert_allclose(p.ratio_interval, [_reference(samples / no_control, a),
                                                  _reference(samples / no_control, 1 - a)], rtol=1e-12)  # fmt: skip
    js = p.as_json()
    assert js["hinf"]["high"] == finite_or_none(p.high) and js["n_admissible"] == samples.size


def test_column_prediction_keeps_the_admissible_draws_and_lists_the_others():
    pre_status = ["stable", "unstable", "stable", "undecided", "stable"]
    pre_reason = ["", "λ = +0.1", "", "no proof", ""]
    nc = np.array([1.0, np.nan, 2.0, np.nan, 4.0])
    column = np.array([0.5, np.nan, np.inf, np.nan, 2.0])
    loop = np.array(["stable", "", "unstable", "", "stable"], dtype=object)
    p = column_prediction("bt 8", 0.9, pre_status, pre_reason, nc, column, loop)
    np.testing.assert_array_equal(p.draws, [0, 2, 4])
    np.testing.assert_array_equal(p.samples, [0.5, np.inf, 2.0])
    np.testing.assert_array_equal(p.ratios, [0.5, np.inf, 0.5])
    assert p.excluded == ((1, "unstable", "λ = +0.1"), (3, "undecided", "no proof"))
    assert p.preexisting == {"stable": 3, "unstable": 1, "undecided": 1} == verdict_counts(pre_status)
    assert p.loop == {"stable": 2, "unstable": 1, "undecided": 0}
    assert p.n_draws == 5 and p.n_admissible == 3
