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


def test_solve_scenario_runs_at_one_blas_thread(monkeypatch):
    """`astral optimize` (optimize_table -> solve_scenario) computes under one BLAS thread as a scan's
    rows do, so both commands give a case the same row: with the process's threads a 3-D porkchop cell
    (2030-07-21, 650 d, orbit frame) whose refine starts 0.24 AU off Mars was refined, and failed in
    the scan (SLSQP and least squares round differently; measured). Run after the tests above, it
    also showed the guard's controller, made once, missing scipy's second OpenBLAS loaded later
    ({1, 2} threads inside): the controller is now made at each outermost entry."""
    from astral import optimize as O
    from astral.optimize.optimizer import Optimizer
    from astral.scenario import validate_mapping
    seen = []
    solve = Optimizer.solve
    monkeypatch.setattr(Optimizer, "solve", lambda self, *a, **k: (seen.append(_blas_threads()), solve(self, *a, **k))[1])
    scn = validate_mapping({"name": "r", "model": {"alpha": 1.4, "epsilon": 0.02}, "thrust": {"angle_deg": 0},
                            "initial": {"circular": True}, "target": {"radius": 1.3, "max_days": 2000},
                            "optimize": {"objective": "min_time", "vary": ["angle_deg"]}}, "<r>")
    with threadpool_limits(2, user_api="blas"):
        row = O.solve_scenario(scn)
        assert _blas_threads() == {2}
    assert row["status"] == "optimal" and seen == [{1}]
