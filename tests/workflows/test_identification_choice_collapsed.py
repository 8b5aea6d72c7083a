"""What a collapsed kernel means for the choice (workflows/identification_choice.py, ``collapsed=``).

References: the same choice recomputed from the estimate whose posterior already carries the kept prior
(:meth:`KernelEstimate.with_collapsed_prior`) under the rule that draws a collapsed path as it is
(``collapsed="zero"``), and the rule of the refusal read from the JSON rows.
"""

from dataclasses import replace

import numpy as np
import pytest

from identification_cases import Net
from retrofit_control.envmodels.identification import generate_data
from retrofit_control.envmodels.identification.kernel import kernel_impulse_response
from retrofit_control.errors import ParameterError
from retrofit_control.workflows.identification_choice import COLLAPSED_RULES, identification_choice
from strategies import make_case


@pytest.fixture(scope="module")
def flagged():
    """A small admissible case and its kernel estimate with kernel (0, 0) marked collapsed and a kept prior
    of the same mean and three times the posterior spread (the bases and candidates then do not change)."""
    rng = np.random.default_rng(11)
    c = None
    while c is None:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    net = Net(c.G, c.env)
    ex = generate_data(net, 200.0, 0.1, snr_db=40.0, seed=1)
    est = kernel_impulse_response(ex.w, ex.v, ex.dt, n_lags=60, feedthrough=c.env.D)
    collapsed = np.zeros_like(est.collapsed)
    collapsed[0, 0] = True
    kept = {"markov": est.markov.copy(), "covariance_factors": tuple(3.0 * F for F in est.covariance_factors),
            "kernels": [{"output": 0, "input": 0, "reference": [0, 0], "posterior_to_prior": 0.5}]}
    return net, ex, replace(est, collapsed=collapsed, kept_prior=kept)


def _run(net, ex, est, rule):
    out = identification_choice(ex.w, ex.v, ex.dt, net.subsystem, feedthrough=net.environment.D, orders=(2,),
                                n_draws=6, draw_order=6, dc_constraint=None, estimate=est, collapsed=rule)
    for k in ("_choice", "_ensemble", "_candidates"):
        out.pop(k)
    return out


@pytest.mark.slow
def test_prior_rule_draws_from_the_kept_posterior_and_refuse_falls_back(flagged):
    net, ex, est = flagged
    prior = _run(net, ex, est, "prior")
    same = _run(net, ex, est.with_collapsed_prior(), "zero")
    zero = _run(net, ex, est, "zero")
    assert prior["choice"]["candidates"] == same["choice"]["candidates"]
    assert prior["choice"]["chosen"] == same["choice"]["chosen"]
    assert prior["choice"]["candidates"] != zero["choice"]["candidates"]  # wider draws, other intervals
    assert prior["posterior"]["collapsed"] == {"rule": "prior", "kernels": est.kept_prior["kernels"]}
    refused = _run(net, ex, est, "refuse")
    js = refused["choice"]
    assert js["chosen"] == "none" and "collapsed" in js["reason"] and "v[0] ← w[0]" in js["reason"]
    assert not any(r["qualifies"] for r in js["candidates"])
    assert set(js) == set(zero["choice"]) and [r["label"] for r in js["candidates"]] == \
        [r["label"] for r in zero["choice"]["candidates"]]  # fmt: skip
    no_ref = replace(est, kept_prior={**est.kept_prior, "kernels": [dict(est.kept_prior["kernels"][0], reference=None)]})
    js = _run(net, ex, no_ref, "prior")["choice"]
    assert js["chosen"] == "none" and "no prior to keep" in js["reason"]


def test_unknown_rule_is_refused():
    rng = np.random.default_rng(11)
    c = None
    while c is None:
        c = make_case(rng, n=3, ne=2, env_kind="dynamic", model_kind="stable")
    w = rng.standard_normal((100, c.G.dims.w))
    v = rng.standard_normal((100, c.G.dims.v))
    assert COLLAPSED_RULES == ("prior", "refuse", "zero")
    with pytest.raises(ParameterError, match="collapsed"):
        identification_choice(w, v, 0.1, c.G, collapsed="ignore")
