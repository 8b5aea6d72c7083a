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
