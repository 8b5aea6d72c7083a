"""Model order from singular values (envmodels/identification/order.py)."""

from __future__ import annotations

from retrofit_control.envmodels.identification import (
    select_order,
)


def test_select_order_rule():
    assert select_order([10, 5, 0.2, 0.05, 0.001], sv_rtol=1e-2) == 3  # no gap ≥ 100: σ ≥ 0.1
    assert select_order([10, 5, 0.2, 0.05, 0.001], sv_rtol=1e-2, max_order=2) == 2
    assert select_order([1.0, 1e-9]) == 1
    assert select_order([1.0, 0.5, 0.4, 1e-6, 1e-7]) == 3  # clear gap wins over the threshold
