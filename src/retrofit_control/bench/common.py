"""What the benchmark cases of ``retrofit bench`` share: interleaved timing and the paper's networks, cached.

:func:`_interleaved` runs our code and the baseline in turn in the same process (one warm-up each), so that
both see the same machine state; :func:`_network` and :func:`_model` are the paper's 5 × 6 oscillator network
at a coupling k_c and its environment models (none, static, btN) as ``retrofit reproduce`` builds them
(Section 5 of the paper), cached per process; :func:`_regularized_plant` is ``design_hinf``'s regularized
generalized plant of G⁺ (eq. plussys), for the python-control baselines.  Used by
:mod:`retrofit_control.bench.suite` and :mod:`retrofit_control.bench.sweep`.
"""

from __future__ import annotations

import functools
import statistics
import time
from collections.abc import Callable, Sequence

from retrofit_control.linalg.lti import LTI
from retrofit_control.linalg.norms import remove_hidden_marginal_modes
from retrofit_control.model.interconnect import plus_subsystem
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.systems import Environment
from retrofit_control.synthesis.module_controller import Regularization, generalized_plant
from retrofit_control.workflows.reproduce.judge import build_model


def _median(xs: Sequence[float]) -> float:
    return float(statistics.median(xs))


def _interleaved(ours: Callable[[], object], baseline: Callable[[], object] | None, reps: int):
    """Run ``ours`` and ``baseline`` in turn ``reps`` times (one warm-up each); times and the last results."""
    r_ours = ours()
    r_base = baseline() if baseline is not None else None
    t_ours, t_base = [], []
    for _ in range(reps):
        t0 = time.perf_counter()
        r_ours = ours()
        t1 = time.perf_counter()
        t_ours.append(t1 - t0)
        if baseline is not None:
            r_base = baseline()
            t_base.append(time.perf_counter() - t1)
    return t_ours, t_base, r_ours, r_base


def _ratio(base: float | None, ours: float | None) -> float | None:
    if base is None or ours is None or ours <= 0:
        return None
    return float(base / ours)


@functools.lru_cache(maxsize=64)
def _network(kc: float, rows: int = 5, cols: int = 6):
    return paper_network(float(kc), rows=rows, cols=cols)


@functools.lru_cache(maxsize=256)
def _model(kc: float, name: str) -> Environment | None:
    """The sweep's environment model ``name`` (none, static, btN), built as reproduce builds it
    (:func:`~retrofit_control.workflows.reproduce.judge.build_model`, which also catches the near-tied Hankel value
    warning of order 8; reproduce reports it)."""
    rm, _ = build_model(_network(kc).environment, name)
    return rm.model if rm is not None else None


def _projected(lti: LTI) -> tuple[LTI, bool]:
    """``lti`` with the hidden marginal modes removed (what control.norm can handle), and whether it is stable."""
    A, B, C, rep = remove_hidden_marginal_modes(lti.A, lti.B, lti.C)
    return LTI(A, B, C, lti.D), rep.stable


def _regularized_plant(G, model: Environment, alpha: float):
    """``design_hinf``'s regularized generalized plant for G⁺, its sizes, and it as ``control.StateSpace``."""
    import control

    plant, sizes = generalized_plant(plus_subsystem(G, model), alpha, Regularization())
    return plant, sizes, control.ss(plant.A, plant.B, plant.C, plant.D)


__all__: list[str] = []
