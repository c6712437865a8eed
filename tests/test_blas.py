"""astral.blas.one_thread: the BLAS pools at one thread while rows are computed, restored after
the last of several threads (or nested uses) leaves, whatever the order they leave in."""
import threading

from threadpoolctl import threadpool_info, threadpool_limits

from astral.blas import one_thread


def _blas_threads():
    return {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}


def test_one_thread_is_reentrant_and_restores_the_pools():
    with threadpool_limits(2, user_api="blas"):
        assert _blas_threads() == {2}
        with one_thread():
            assert _blas_threads() == {1}
            with one_thread():
                assert _blas_threads() == {1}
            assert _blas_threads() == {1}       # the inner exit does not restore
        assert _blas_threads() == {2}


def test_threads_keep_one_thread_until_the_last_leaves():
    """A enters, B enters, A leaves (B must still see one thread: threadpoolctl's own limit,
    entered per thread, would have put the pools back to 2 under B), B leaves (restored)."""
    seen = {}
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()

    def a():
        with one_thread():
            a_in.set()
            b_in.wait(10)
        a_out.set()

    def b():
        a_in.wait(10)
        with one_thread():
            b_in.set()
            a_out.wait(10)
            seen["b_after_a_left"] = _blas_threads()

    with threadpool_limits(2, user_api="blas"):
        ts = [threading.Thread(target=f) for f in (a, b)]
        for t in ts:
            t.start()
        for t in ts:
            t.join(20)
        assert a_out.is_set() and seen["b_after_a_left"] == {1}
        assert _blas_threads() == {2}
