"""The benchmark suite runs and checks itself; sparse simulation equals dense; run_tasks backends agree.

Speed is measured by ``retrofit bench``, never asserted here: these tests run each case on tiny sizes and
check its ``verified`` flag and the JSON contract.
"""

import json

import numpy as np
import pytest

from retrofit_control.analysis.closed_loop import closed_loop
from retrofit_control.analysis.simulation import simulate
from retrofit_control.analysis.sparse import sparse_closed_loop, sparse_impulse_response
from retrofit_control.bench import suite as bench
from retrofit_control.envmodels.reduction import balanced_truncation
from retrofit_control.model.oscillators import paper_network
from retrofit_control.model.sparse import SparseEnvironment, sparse_paper_network
from retrofit_control.synthesis.hinf import design_hinf
from retrofit_control.synthesis.retrofit import retrofit_controller
from retrofit_control.workflows.parallel import run_tasks

KEYS = {"name", "ours_s", "baseline", "baseline_s", "speedup", "verified"}


@pytest.fixture(scope="module")
def retrofit_kc10():
    net = paper_network(10.0)
    with pytest.warns(UserWarning):  # order 8 cuts between nearly tied Hankel singular values
        model = balanced_truncation(net.environment, 8).model
    return net, retrofit_controller(net.subsystem, design_hinf(net.subsystem, model), model)


# ----------------------------------------------------------------------- cases
def test_hinf_synthesis_case_is_verified():
    r = bench.bench_hinf_synthesis(reps=1, order=2, default_threads=False)
    assert KEYS <= set(r) and r["name"] == "hinf_synthesis"
    assert r["verified"] and r["states"] == 14
    assert r["gamma_check"] == pytest.approx(r["gamma"], rel=1e-8)
    assert r["ours_s"] > 0 and r["baseline_s"] > 0


def test_hinf_norm_case_is_verified():
    r = bench.bench_hinf_norm_closed_loop(reps=1, order=2, default_threads=False)
    assert KEYS <= set(r) and r["verified"]
    assert r["value"] == pytest.approx(r["baseline_value"], rel=1e-6)
    assert r["control_norm_unprojected"] == np.inf  # the hidden common-angle mode
    assert r["projected_states"] == r["states"] - 1
    # the cold (cache cleared), whole-loop modal and AB13DD-path timings are reported alongside
    for key in ("ours_cold_s", "generic_modal_s", "ab13dd_path_s"):
        assert r[key] > 0
    assert r["speedup_cold"] == pytest.approx(r["baseline_s"] / r["ours_cold_s"])


def test_sweep_case_is_verified():
    r = bench.bench_sweep(jobs=1, kcs=(10.0,), alphas=(0.2,), models=("static",), baseline_kcs=None)
    assert KEYS <= set(r) and r["verified"]
    assert r["points"] == 1 and r["tasks"] == 2 and not r["baseline_extrapolated"]


def test_scale_case_is_verified():
    r = bench.bench_scale(grids=((5, 6),), reps=1)
    assert KEYS <= set(r) and r["verified"]
    (row,) = r["sizes"]
    assert row["states"] == 112 and row["dense_simulate_max_diff"] <= 1e-6 and row["baseline_max_diff"] <= 1e-6


def test_cli_json_contract(tmp_path, capsys):
    from retrofit_control.cli import main

    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--cases", "scale", "--json", str(out)]) == 0
    data = json.loads(out.read_text(encoding="utf-8"))
    (case,) = data["cases"]
    assert KEYS <= set(case) and case["name"] == "scale" and case["verified"] is True
    assert [s["nodes"] for s in case["sizes"]] == [30, 300]
    assert "scale" in capsys.readouterr().out


def test_unknown_case_is_refused():
    from retrofit_control.errors import ConfigError

    with pytest.raises(ConfigError):
        bench.run_benchmarks(["nope"])


# ------------------------------------------------------------ sparse simulation
def test_sparse_environment_equals_dense():
    for rows, cols in ((5, 6), (3, 4)):
        dense = paper_network(4.0, rows=rows, cols=cols).environment
        sparse = sparse_paper_network(4.0, rows=rows, cols=cols)
        for k in "ABC":
            np.testing.assert_array_equal(getattr(sparse, k).toarray(), getattr(dense, k))
        np.testing.assert_array_equal(sparse.D, dense.D)
        assert SparseEnvironment.from_dense(dense).to_dense().A.shape == dense.A.shape


def test_sparse_loop_and_impulse_equal_dense(retrofit_kc10):
    net, K = retrofit_kc10
    A, B, C = sparse_closed_loop(net.subsystem, sparse_paper_network(10.0), K)
    loop = closed_loop(net.subsystem, net.environment, K)
    np.testing.assert_array_equal(A.toarray(), loop.A)
    np.testing.assert_array_equal(B, loop.B)
    np.testing.assert_array_equal(C.toarray(), loop.C)
    t = np.linspace(0.0, 20.0, 2001)
    for channel in (0, 2):
        ref = simulate(net.subsystem, net.environment, K, t, impulse=channel)
        Y = sparse_impulse_response(A, B, C, t, impulse=channel)
        np.testing.assert_allclose(Y, np.hstack([ref.z, ref.u]), rtol=0, atol=1e-6)


def test_sparse_trapezoidal_is_second_order(retrofit_kc10):
    net, K = retrofit_kc10
    A, B, C = sparse_closed_loop(net.subsystem, net.environment, None)  # dense Environment accepted
    t = np.linspace(0.0, 5.0, 501)
    exact = sparse_impulse_response(A, B, C, t)
    err = [np.max(np.abs(sparse_impulse_response(A, B, C, t[::s], method="trapezoidal") - exact[::s])) for s in (1, 2)]
    assert err[0] < 1e-2 and 3.5 < err[1] / err[0] < 4.5


# -------------------------------------------------------------------- backends
def _tasks():
    return [("kc", kc, ("static", "bt2")) for kc in (1.0, 10.0)] + [("point", 4.0, 0.2, "static")]


def _same(a, b):
    assert json.dumps(a, sort_keys=True, default=str) == json.dumps(b, sort_keys=True, default=str)


@pytest.fixture(scope="module")
def serial():
    return run_tasks(bench._ours_point, _tasks())


def test_joblib_identical_to_serial(serial):
    ticks = []
    _same(run_tasks(bench._ours_point, _tasks(), jobs=2, progress=ticks.append), serial)
    assert sum(ticks) == len(serial)


def test_dask_threads_identical_to_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        ticks = []
        _same(run_tasks(bench._ours_point, _tasks(), scheduler=cl.scheduler_address, progress=ticks.append), serial)
        assert sum(ticks) == len(serial)
        with distributed.Client(cl) as client:  # a Client is accepted too, and left open
            _same(run_tasks(bench._ours_point, _tasks(), scheduler=client), serial)
            assert client.status == "running"


@pytest.mark.slow
def test_dask_processes_identical_to_serial(serial):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        _same(run_tasks(bench._ours_point, _tasks(), scheduler=cl.scheduler_address), serial)


@pytest.mark.slow
def test_unreachable_scheduler_is_a_config_error():
    from retrofit_control.errors import ConfigError

    with pytest.raises(ConfigError):
        run_tasks(bench._ours_point, _tasks()[:1], scheduler="tcp://127.0.0.1:9")


def test_blas_pinned_decorator():
    from threadpoolctl import threadpool_info, threadpool_limits

    from retrofit_control.linalg.blas import blas_pinned

    @blas_pinned
    def threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    with threadpool_limits(limits=2, user_api="blas"):
        assert set(threads()) <= {1}
        assert threads.__name__ == "threads"
