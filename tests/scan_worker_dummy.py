"""Cheap top-level dummy solvers for tests/test_scan.py (picklable for spawn pools and Dask)."""
import datetime as dt
import os
import time


def _date(sc):
    """Departure date of a per-case scenario (date object or ISO string) -> date."""
    d = sc.get("departure", {}).get("date")
    if d is None:
        return dt.date(2030, 1, 1)
    return d if isinstance(d, dt.date) else dt.date.fromisoformat(str(d))


def objective(alpha, eps, date):
    """The dummy objective: smooth in alpha, eps and the day of the year."""
    return (alpha - 1.0) ** 2 + 10.0 * eps + date.timetuple().tm_yday / 365.0


def solve_fast(sc):
    """objective = objective(alpha, eps, date); arrival = departure + 100 days."""
    a, e, d = sc["model"]["alpha"], sc["model"]["epsilon"], _date(sc)
    return {"status": "optimal", "objective": objective(a, e, d), "alpha": a, "epsilon": e,
            "arrival": d + dt.timedelta(days=100), "t_days": 100.0, "iters": 3}


def solve_flaky(sc):
    """solve_fast, but raises for alpha == 1.4 on 2030-01-06, and 'infeasible' for eps > 0.04, alpha 0."""
    if sc["model"]["alpha"] == 1.4 and _date(sc) == dt.date(2030, 1, 6):
        raise ValueError("dummy failure\nwith a second line, and a comma")
    row = solve_fast(sc)
    if sc["model"]["alpha"] == 0 and sc["model"]["epsilon"] > 0.04:
        row.update(status="infeasible", objective=float("nan"))
    return row


def solve_slow(sc):
    """solve_fast after sleeping SCAN_DUMMY_SLEEP seconds (default 0.03)."""
    time.sleep(float(os.environ.get("SCAN_DUMMY_SLEEP", "0.03")))
    return solve_fast(sc)


def solve_slow_exit(sc):
    """solve_fast, and the process that ran it takes 60 s to exit (an atexit hook: a stand-in for
    a worker's interpreter teardown, which frees CasADi's and LLVM's objects)."""
    import atexit
    if not os.environ.get("SCAN_DUMMY_SLOW_EXIT"):
        os.environ["SCAN_DUMMY_SLOW_EXIT"] = "1"      # once per process
        atexit.register(time.sleep, 60.0)
    return solve_fast(sc)


def solve_teardown_marker(sc):
    """solve_fast, and the process that ran it leaves a file in $SCAN_DUMMY_MARKER_DIR when its
    interpreter tears down (an atexit hook, once per process): a worker that was made to exit at
    once leaves none."""
    import atexit
    if not os.environ.get("SCAN_DUMMY_MARKED"):
        os.environ["SCAN_DUMMY_MARKED"] = "1"
        path = os.path.join(os.environ["SCAN_DUMMY_MARKER_DIR"], f"teardown-{os.getpid()}")
        atexit.register(lambda: open(path, "w").close())
    return solve_fast(sc)


def solve_interrupt(sc):
    """solve_fast, but Ctrl-C (KeyboardInterrupt) on 2030-01-16."""
    if _date(sc) == dt.date(2030, 1, 16):
        raise KeyboardInterrupt
    return solve_fast(sc)


def solve_swallowing_interrupt(sc):
    """Like a solver whose library swallows KeyboardInterrupt (CasADi inside IPOPT callbacks): on
    2030-01-10 a Ctrl-C arrives during the solve, the 'library' catches it and returns a row."""
    if _date(sc) == dt.date(2030, 1, 10):
        import signal
        try:
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)                      # the handler runs here and raises
        except KeyboardInterrupt:
            return {"status": "failed", "message": "NonIpopt_Exception_Thrown"}
    return solve_fast(sc)


def solve_killing_worker(sc):
    """solve_fast, but the worker process kills itself (SIGKILL): once in all (the first case of
    2030-01-05 to arrive, marker file SCAN_DUMMY_KILL_ONCE), and every time on the date
    SCAN_DUMMY_KILL_ALWAYS."""
    import signal
    d = _date(sc).isoformat()
    if d == os.environ.get("SCAN_DUMMY_KILL_ALWAYS"):
        os.kill(os.getpid(), signal.SIGKILL)
    marker = os.environ.get("SCAN_DUMMY_KILL_ONCE")
    if d == "2030-01-05" and marker:
        try:
            fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            return solve_fast(sc)
        os.close(fd)
        os.kill(os.getpid(), signal.SIGKILL)
    return solve_fast(sc)


def solve_trivial(sc):
    """The cheapest possible row (overhead benchmark)."""
    return {"status": "optimal", "objective": 0.0}


class Batched:
    """A solver with solve_many: one call per chunk; the case with alpha 1.4 on 2030-01-06 fails."""

    calls = 0

    def __call__(self, sc):
        return solve_flaky(sc)

    def solve_many(self, scenarios):
        """One row (or an Exception) per scenario."""
        type(self).calls += 1
        out = []
        for sc in scenarios:
            try:
                out.append(solve_flaky(sc))
            except ValueError as exc:
                out.append(exc)
        return out


class CountingSolver:
    """solve_fast, with the worker's process id and how many cases this copy of the solver has
    solved (a copy unpickled per chunk would restart the count at each chunk)."""

    def __init__(self):
        self.solved = 0

    def __call__(self, sc):
        self.solved += 1
        return dict(solve_fast(sc), pid=os.getpid(), solved_by_copy=self.solved)


def solve_env(sc):
    """solve_fast, with the worker's MALLOC_TRIM_THRESHOLD_ and OMP_NUM_THREADS ('' when unset)."""
    return dict(solve_fast(sc), malloc_trim=os.environ.get("MALLOC_TRIM_THRESHOLD_", ""),
                omp=os.environ.get("OMP_NUM_THREADS", ""))


class Unbatched(Batched):
    """A Batched solver whose cases gain nothing from sharing a call (batches -> False, as
    CaseSolver says of planet targets): the scan's default chunks hold one case each."""

    def batches(self, sc):
        return False
