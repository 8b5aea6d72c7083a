"""workflows.operators.point: the verdicts reused from the subsets give what judging every loop again gives."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from hypothesis import HealthCheck, assume, given, settings

from multi_strategies import draws
from retrofit_control.analysis.multi_loops import evaluate_subsets
from retrofit_control.workflows.operators import mixed_assignments


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(draws(max_operators=3))
def test_mixed_assignments_with_reused_verdicts_equal_rejudging_every_loop(d):
    """Random networks of 2–3 operators, each with its retrofit and simple controller: the mixed assignments
    computed from the subsets' verdicts equal the ones that judge every assignment's loop anew."""
    assume(d is not None)
    designs = [SimpleNamespace(retrofit=r, simple=s) for r, s in zip(d.retrofit, d.simple)]
    retro = evaluate_subsets(d.net, dict(enumerate(d.retrofit)), blocks=False, norm=False)
    simple = evaluate_subsets(d.net, dict(enumerate(d.simple)), blocks=False, norm=False)
    reused = mixed_assignments(d.net, designs, retrofit=retro, simple=simple)
    assert reused == mixed_assignments(d.net, designs)
    N = d.net.n_operators
    assert reused["assignments"] == 3**N - 2**N


def test_a_wrong_reused_verdict_shows_in_the_count():
    """The reuse is not decorative: a flipped retrofit verdict handed in turns an agreement into a disagreement."""
    from multi_strategies import make_network

    d = make_network(np.random.default_rng(8), 2)
    designs = [SimpleNamespace(retrofit=r, simple=s) for r, s in zip(d.retrofit, d.simple)]
    retro = evaluate_subsets(d.net, dict(enumerate(d.retrofit)), blocks=False, norm=False)
    flipped = [SimpleNamespace(members=c.members, stable=not c.stable) if c.members == (0, 1) else c for c in retro]
    good = mixed_assignments(d.net, designs, retrofit=retro)
    bad = mixed_assignments(d.net, designs, retrofit=flipped)
    assert bad["agree"] == good["agree"] - 1
