"""BLAS thread pinning (linalg/blas.py)."""



def test_blas_pinned_decorator():
    from threadpoolctl import threadpool_info, threadpool_limits

    from retrofit_control.linalg.blas import blas_pinned

    @blas_pinned
    def threads():
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    with threadpool_limits(limits=2, user_api="blas"):
        assert set(threads()) <= {1}
        assert threads.__name__ == "threads"


def test_pinning_covers_slycot_blas_in_a_fresh_process():
    """slycot is imported on the first SLICOT call; the first pinning imports it, so that its own OpenBLAS is
    pinned too (a SLICOT call on two threads rounds differently). Fresh interpreter: nothing loaded slycot yet."""
    import json
    import subprocess
    import sys

    code = (
        "import json, sys\n"
        "from threadpoolctl import threadpool_info, threadpool_limits\n"
        "from retrofit_control.linalg.blas import single_blas_thread\n"
        "before = 'slycot' in sys.modules\n"
        "with threadpool_limits(limits=2, user_api='blas'), single_blas_thread():\n"
        "    import slycot  # noqa: F401\n"
        "    info = [(i['filepath'], i['num_threads']) for i in threadpool_info() if i['user_api'] == 'blas']\n"
        "print(json.dumps([before, info]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    before, info = json.loads(out)
    assert before is False
    assert any("slycot" in path for path, _ in info), info
    assert {n for _, n in info} == {1}, info


def test_nested_pinning_sets_and_restores_once():
    """Only the outermost block pins: inside nested blocks BLAS stays on one thread, and the previous limit is back
    only after the outermost block."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from retrofit_control.linalg import blas

    def threads():
        return {i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}

    with threadpool_limits(limits=2, user_api="blas"):
        before = threads()
        with blas.single_blas_thread():
            with blas.single_blas_thread():
                assert threads() <= {1}
                assert blas._DEPTH == 2
            assert threads() <= {1}
            assert blas._DEPTH == 1
        assert threads() == before
        assert blas._DEPTH == 0
