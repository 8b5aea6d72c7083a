"""The fall-back basis orders of kernel_ensemble (workflows/posterior_ensemble.py): tried only when no order of
BASIS_ORDERS is accepted, only below every order tried, marked in ``tried``; otherwise the ensemble is unchanged.

The rejection of the large orders is forced by wrapping the module's own basis judge (a real record rarely fails
at exactly the orders a test wants); the accepted fall-back bases are compared with the judge run on those orders
directly, an independent call.
"""

import numpy as np
import pytest

from identification_cases import noisy_siso_records
from retrofit_control.envmodels.identification.kernel import kernel_impulse_response
from retrofit_control.errors import IdentificationError, ParameterError
from retrofit_control.workflows import posterior_ensemble as pe


@pytest.fixture(scope="module")
def record():
    env, w, v = noisy_siso_records()
    return env, w, v, kernel_impulse_response(w, v, 0.1, n_lags=40, feedthrough=env.D)


def _rejecting_above(limit, calls):
    real = pe._bases

    def judge(est, G, orders, *args):
        calls.append(tuple(orders))
        keep = [r for r in orders if r <= limit]
        bases, tried = real(est, G, keep, None, *args[1:]) if keep else ([], [])
        rejected = [{"order": int(r), "accepted": False, "reason": "rejected by the test"} for r in orders if r > limit]
        return bases, sorted(rejected + tried, key=lambda t: -t["order"])

    return judge


def test_fallback_orders_only_when_no_basis_order_is_accepted(record, monkeypatch):
    env, w, v, est = record
    kw = dict(feedthrough=env.D, dc_constraint=None, estimate=est)
    calls: list = []
    monkeypatch.setattr(pe, "_bases", _rejecting_above(8, calls))
    ens = pe.kernel_ensemble(w, v, 0.1, basis_orders=(24, 20, 16, 12), fallback_orders=(10, 8, 6, 4), **kw)
    assert calls == [(24, 20, 16, 12), (10, 8, 6, 4)]
    monkeypatch.undo()
    direct, _ = pe._bases(est, None, (8, 6, 4), None, None, "foh", env.D, {}, True)
    assert [b.order for b in ens.bases] == [b.order for b in direct] and ens.bases
    for a, b in zip(ens.bases, direct, strict=True):
        np.testing.assert_array_equal(a.A, b.A)
    fb = [t for t in ens.tried if t.get("fallback")]
    assert [t["order"] for t in fb] == [10, 8, 6, 4]
    assert [t["accepted"] for t in fb] == [False, True, True, True]
    assert not any(t.get("fallback") for t in ens.tried if t["order"] in (24, 20, 16, 12))

    calls.clear()
    monkeypatch.setattr(pe, "_bases", _rejecting_above(8, calls))
    with pytest.raises(IdentificationError, match="no basis order"):
        pe.kernel_ensemble(w, v, 0.1, basis_orders=(24, 20, 16, 12), fallback_orders=(), **kw)
    assert calls == [(24, 20, 16, 12)]
    # only orders below every order tried, and at most max_order
    calls.clear()
    pe.kernel_ensemble(w, v, 0.1, basis_orders=(24, 12), fallback_orders=(16, 10, 6), max_order=14, **kw)
    assert calls == [(24, 12), (10, 6)]


def test_an_accepted_basis_order_leaves_the_ensemble_as_without_fallback(record):
    env, w, v, est = record
    kw = dict(feedthrough=env.D, dc_constraint=None, estimate=est, basis_orders=(6, 4))
    a = pe.kernel_ensemble(w, v, 0.1, fallback_orders=(3, 2), **kw)
    b = pe.kernel_ensemble(w, v, 0.1, fallback_orders=(), **kw)
    assert [t["order"] for t in a.tried] == [t["order"] for t in b.tried] == [6, 4]
    for x, y in zip(a.environments(6, 1), b.environments(6, 1), strict=True):
        np.testing.assert_array_equal(x.C, y.C)


@pytest.mark.parametrize("bad", [(8, 0), (8.0,), 8, (True,), "8"])
def test_bad_fallback_orders_are_refused(record, bad):
    env, w, v, est = record
    with pytest.raises(ParameterError, match="fallback_orders"):
        pe.kernel_ensemble(w, v, 0.1, feedthrough=env.D, estimate=est, fallback_orders=bad)
