"""ANDES's time-domain simulation stepped with a controller outside it (load_andes_simulation, with
model.power.andes_cosim's AndesStepper and loop, on Kundur's case): u ≡ 0 is ANDES's own run, a restart is the
same run again, a small disturbance agrees with the linear loop of the split and the discrete controller, and the
limit holds in a fault. Skipped without the ``andes`` extra; slow (each loads the case, 3–5 s)."""

import warnings

import numpy as np
import pytest

andes = pytest.importorskip("andes")

from retrofit_control.envmodels.reduction import balanced_truncation  # noqa: E402
from retrofit_control.model.power.andes_cosim import (  # noqa: E402
    AndesFault,
    SetpointStep,
    andes_stepper,
    cosimulate,
    linear_samples,
    measurement_map,
)
from retrofit_control.model.power.andes_reduction import AndesCase  # noqa: E402
from retrofit_control.synthesis.hinf import design_hinf  # noqa: E402
from retrofit_control.synthesis.retrofit import retrofit_controller  # noqa: E402
from retrofit_control.synthesis.sampled import discretize_controller  # noqa: E402
from retrofit_control.workflows.grid.andes import andes_split  # noqa: E402

pytestmark = pytest.mark.slow
H = 0.01


@pytest.fixture(scope="module")
def kundur():
    case = AndesCase(andes.get_case("kundur/kundur_full.xlsx"))
    split, _ = andes_split(case, 1)
    G, E = split.subsystem, split.environment
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        M = balanced_truncation(E, 8).model
        K = retrofit_controller(G, design_hinf(G, M, alpha=0.05), M)
    L = discretize_controller(K, H).lti
    return case, split, measurement_map(split), (L.A, L.B, L.C, L.D)


def _zero(cmap):
    n = cmap.matrix.shape[0]
    return np.zeros((0, 0)), np.zeros((0, n)), np.zeros((1, 0)), np.zeros((1, n))


def test_zero_control_is_andes_own_run_and_a_restart_repeats_it(kundur):
    case, split, cmap, ctrl = kundur
    d = cmap.d
    step = [SetpointStep(d[0], d[1], d[2], 0.05, 0.5)]
    s = andes_stepper(case, steps=step, tstep=H)
    r0 = cosimulate(s, cmap, *_zero(cmap), h=H, t_end=2.0)
    s.restart()
    r1 = cosimulate(s, cmap, *ctrl, h=H, t_end=2.0)
    s.restart()
    r2 = cosimulate(s, cmap, *_zero(cmap), h=H, t_end=2.0)
    assert r0.failed is None and np.array_equal(r2.omega, r0.omega)  # restart: the same run again
    assert np.max(np.abs(r1.omega - r0.omega)) > 1e-3 * np.max(np.abs(r0.omega))  # the controller does act
    plain = andes_stepper(case, steps=step, tstep=H)
    plain.system.TDS.config.save_every = 1
    assert plain.advance(2.0)  # one call: ANDES's own run
    ts = plain.system.dae.ts
    t, x = np.asarray(ts.t), np.asarray(ts.x)
    om = [plain.variable(m[0], m[1], "omega") for m in cmap.machines]
    ref = np.column_stack([np.interp(r0.t, t, x[:, j]) for j in om]) - 1.0
    # ANDES steps to 1e-4 s before and after the switch time, so its own grid is shifted by 1e-4 s after it
    assert np.max(np.abs(r0.omega - ref)) <= 2e-3 * np.max(np.abs(ref))
    early = r0.t < 0.49
    assert np.max(np.abs(r0.omega[early] - ref[early])) <= 1e-12


def test_small_disturbance_agrees_with_the_linear_loop(kundur):
    """Δω of the machine after a step of d, against the split's G, Ḡ closed with the discrete controller (exact
    ZOH): within 2 % at the smallest step (the trapezoid's error at 10 ms: measured 0.75 %), and the nonlinear
    remainder r(4ε)/(4ε) − r(ε)/ε is first order in ε (falls about 4× when ε does)."""
    case, split, cmap, ctrl = kundur
    d = cmap.d
    eps = (0.2, 0.05, 0.0125)
    runs = {}
    for e in eps:
        s = andes_stepper(case, steps=[SetpointStep(d[0], d[1], d[2], e, 0.5)], tstep=H)
        runs[e] = cosimulate(s, cmap, *ctrl, h=H, t_end=3.0)
    lin = linear_samples(split, *ctrl, h=H, t_end=3.0, d_step=1.0, t_step=0.5)
    k = cmap.controlled
    z = {e: runs[e].omega[:, k] / e for e in eps}
    peak = np.max(np.abs(lin["z"]))
    assert np.max(np.abs(z[eps[-1]] - lin["z"])) <= 0.02 * peak
    assert np.max(np.abs(runs[eps[-1]].u / eps[-1] - lin["u"])) <= 0.02 * np.max(np.abs(lin["u"]))
    rem = [np.max(np.abs(z[a] - z[b])) for a, b in zip(eps, eps[1:], strict=False)]
    assert rem[1] < 0.4 * rem[0], rem
    assert np.max(np.abs(z[eps[0]] - lin["z"])) > 0.01 * peak  # the nonlinear grid is not the linear loop


def test_the_limit_is_never_exceeded_in_a_fault(kundur):
    case, split, cmap, ctrl = kundur
    s = andes_stepper(case, faults=[AndesFault(5, 0.5, 0.6)], tstep=H)
    r = cosimulate(s, cmap, *ctrl, h=H, t_end=2.0, limit=0.02)
    assert r.failed is None
    assert np.max(np.abs(r.u)) <= 0.02 and np.max(np.abs(r.u_raw)) > 0.02  # clipped, so the check can fail
    assert np.min(r.vabs[:, cmap.controlled]) < 0.8 and np.isfinite(r.efd).all()
