"""One BLAS thread while astral computes: the same bits in every process.

OpenBLAS's multithreaded kernels round differently from its one-thread kernels, so a result
can depend on how many BLAS threads the process happens to run with. Measured (2026-12-21,
scenarios/sep-mars-2030.yaml on 2030-07-31 and 08-10): the analytic columns are the same bits,
but the refine (SLSQP and least squares on the numeric judge) took 40 vs 23 SLSQP iterations
and ended 1e-6 d and 0.005 deg apart, with 2 BLAS threads vs 1; so a process whose pools
run at another thread count than a fresh pool worker's wrote other rows (issue 12: rows never
depend on the executor; tests/test_batch.py runs the in-process leg at one thread to show it).
Which of the suite's earlier tests left a pytest worker so, in the one failure seen, is not
known (threadpoolctl limits entered from several threads at once can restore to the wrong
count). Every row is now computed under `one_thread()`; one thread is also the faster choice
for semi's large blocks (astral.analytic.semi's module doc has the measurements), and the
Mars window job took 55 s with it against 58 s before (same machine, one run each).

The BLAS pools belong to the process, so the guard does too: one per process (an lru_cache
factory, like propagate.taylor.default_cache), reference-counted and locked, so threads that
compute at once (a threaded Dask worker) keep one thread until the last of them is done, and
the pools go back to what they were then. threadpoolctl >= 3.8 lets only one Python thread at
a time set OpenBLAS's process-wide limit (the "controlling thread"; the others' calls are
ignored), so the guard, which already serializes its own first set and last restore under its
lock, hands that control to the thread doing them and gives it back after each.
"""
import functools
import threading


class OneBlasThread:
    """Reentrant, thread-safe context: the process's BLAS pools at one thread inside it.
    controller: a factory of threadpoolctl controllers, called at each outermost entry (~1 ms):
    a controller lists the libraries loaded when it is made, so one made once missed a BLAS loaded
    later (measured: scipy's second OpenBLAS, scipy_openblas64_, loaded after the first entry,
    stayed at 2 threads inside the guard, so SLSQP's and least squares' rounding still followed the
    process's threads; tests/test_blas.py)."""

    def __init__(self, controller):
        self._controller = controller
        self._lock = threading.Lock()
        self._depth = 0
        self._limiter = None

    def __enter__(self):
        with self._lock:
            if self._depth == 0:
                _release_control()
                self._limiter = self._controller().limit(limits=1, user_api="blas")
                _release_control()
            self._depth += 1
        return self

    def __exit__(self, *exc):
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                _release_control()
                self._limiter.restore_original_limits()
                self._limiter = None
                _release_control()
        return False


def _release_control():
    """threadpoolctl >= 3.8: no Python thread controls OpenBLAS's limit (older: nothing to do)."""
    import threadpoolctl
    clear = getattr(getattr(threadpoolctl, "OpenBLASController", None), "clear_controlling_thread", None)
    if clear is not None:
        clear(force=True)


@functools.lru_cache(maxsize=1)
def one_thread():
    """The process's OneBlasThread (threadpoolctl's controller, made at each outermost entry)."""
    from threadpoolctl import ThreadpoolController
    return OneBlasThread(ThreadpoolController)
