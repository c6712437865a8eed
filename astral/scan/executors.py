"""Executors of scan chunks: in-process helpers, a spawn process pool, Dask."""
from __future__ import annotations

import contextlib
import math
import multiprocessing
import os
import re
import signal
import sys
import time
from collections.abc import Callable, Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor
from concurrent.futures import wait as _cf_wait
from concurrent.futures.process import BrokenProcessPool

from ..errors import ScanError

DASK_CONNECT_TIMEOUT_S = 10.0   # give up on an unreachable Dask scheduler after this (s)


def _solve_one(solve: Callable, scenario: dict) -> dict:
    """Call solve on one scenario; exception -> failed row; fills solve_ms."""
    t0 = time.perf_counter()
    try:
        row = solve(scenario)
        if not isinstance(row, Mapping):
            raise TypeError(f"solver returned {type(row).__name__}, not a mapping")
        row = dict(row)
    except Exception as exc:  # noqa: BLE001 -- a failed case is a row, the scan goes on
        row = {"status": "failed", "message": f"{type(exc).__name__}: {exc}"}
    row.setdefault("solve_ms", (time.perf_counter() - t0) * 1e3)
    return _checked(row)


def _checked(row: dict) -> dict:
    """Never a silent number: a row without status becomes 'failed'."""
    if not row.get("status"):
        row["status"] = "failed"
        row["message"] = ((row.get("message") or "") + " solver returned no status").strip()
    return row


def _solve_chunk(solve: Callable, items: list[tuple[str, dict]]) -> list[tuple[str, dict]]:
    """Worker task: solve a chunk's cases in order -> [(case id, row)]."""
    many = getattr(solve, "solve_many", None)
    if many is not None and len(items) > 1:
        t0 = time.perf_counter()
        try:
            rows = list(many([sc for _, sc in items]))
            if len(rows) != len(items):
                raise ValueError(f"solve_many returned {len(rows)} rows for {len(items)} cases")
        except Exception:  # noqa: BLE001 -- fall back to one case at a time
            rows = None
        if rows is not None:
            ms = (time.perf_counter() - t0) * 1e3 / len(items)
            out = []
            for (cid, _), r in zip(items, rows):
                if isinstance(r, BaseException):
                    r = {"status": "failed", "message": f"{type(r).__name__}: {r}"}
                elif not isinstance(r, Mapping):
                    r = {"status": "failed", "message": f"solve_many returned {type(r).__name__}"}
                r = dict(r)
                r.setdefault("solve_ms", ms)
                out.append((cid, _checked(r)))
            return out
    return [(cid, _solve_one(solve, sc)) for cid, sc in items]


def _worker_init(solve: Callable | None = None) -> None:
    """Pool workers ignore SIGINT (the parent alone handles Ctrl-C) and, on Linux, die with the
    parent (prctl PR_SET_PDEATHSIG): a `kill -9` of the scan leaves no orphaned worker. The
    worker process keeps the pool's solver (unpickled once here) for all its chunks
    (_worker_chunk)."""
    multiprocessing.current_process().astral_solve = solve
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGKILL))   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):   # pragma: no cover -- no libc: best effort
            pass
    if os.getppid() == 1:                    # the parent died before prctl took effect
        os._exit(1)


def _worker_chunk(items: list[tuple[str, dict]]) -> list[tuple[str, dict]]:
    """Pool task: a chunk solved by the worker process's own solver (_worker_init), so that its
    caches -- the NLP and batch of each shape, astral.optimize.OptimizerCache -- serve every chunk
    the worker runs: a solver pickled with each chunk arrives with an empty cache and rebuilds
    them (measured 3.5-4 s per chunk on the radius benchmark's shape). No row depends on it
    (nothing is warm-started from another case)."""
    return _solve_chunk(multiprocessing.current_process().astral_solve, items)


CHUNK_MAX = 2000     # most cases per task by default (default_chunk_size)
JOIN_S = 10.0        # longest wait for a terminated pool worker to exit (_Pool.close)


def default_chunk_size(n: int, workers: int | None, batched: bool = True) -> int:
    """Cases per task: in-process all of them, at most CHUNK_MAX; with workers n/k for k chunks,
    k >= 2 workers and a multiple of the workers, at most CHUNK_MAX cases each; >= 1. Chunks are
    large because the batched search pays a fixed cost per numpy call of its model (~6-10 ms for
    a semi3 arc, analytic.semi) and a chunk's Newton makes ~150 calls whatever its size, the more
    so the fewer cases are left in it. Measured in-process on the
    radius benchmark's cases (benchmarks/bench_search.py): 1000 cases at 84 cases/s in chunks of
    200 (n/5, the rule before), 94.5 in chunks of 500, 105 in one chunk of 1000; 10^4 cases at
    112 cases/s in chunks of 500 (the cap before), 128 in chunks of 1000, 132 in chunks of 2000.
    A chunk's rows are written when it ends (an interrupted scan loses at most the chunks
    running: ~15 s of work each at CHUNK_MAX). With workers the count is a multiple of theirs:
    10^4 cases with 2 workers in 5 chunks of 2000 ran 1.43x the in-process rate (3 chunks on one
    worker), 1.80-1.86x in 6 of 1667 (benchmarks/reports/scan-10k.md).

    batched=False (no case gains from sharing a call: planet targets, refine, multistart --
    CaseSolver.batches): one case per task. Such a case costs seconds of its own solves, so
    large chunks only unbalance the workers (the Mars window's 19 dates with 2 workers: 37 s in
    chunks of 5, the 780-day family's five dates of 4-6 s each in the first chunk, against 31 s
    in chunks of 1) and delay every row's write."""
    if not batched:
        return 1
    if not workers:
        return max(1, min(CHUNK_MAX, n))
    k = max(2 * workers, math.ceil(n / CHUNK_MAX))      # chunks: a multiple of the workers,
    k = workers * math.ceil(k / workers)                # so that none waits for a last one
    return max(1, math.ceil(n / k))


@contextlib.contextmanager
def _sigint_held():
    """Hold SIGINT back while child processes are spawned: blocked in this thread, so a child
    spawned now inherits the block and never sees the terminal's Ctrl-C (its initializer then
    ignores it), and a press meanwhile stays pending and reaches this process once the block is
    lifted. (Ignoring it instead, SIG_IGN, lost a press that came during a submit: a 2-worker scan
    ran to the end after its Ctrl-C under a loaded test run.)"""
    import threading
    if threading.current_thread() is not threading.main_thread():
        yield                # not the main thread: nothing to protect
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _quiet_close(name: str = "distributed"):
    """Dask's log records below ERROR held back while a cluster and its client close: a worker
    that exits at once (dask_plugin.FastExit) while the scheduler still sends it a message made
    the scheduler log "Batched Comm Closed" at INFO with a CommClosedError traceback on the scan's
    stderr after its summary (1 in 6 CLI runs of 400 radius cases with --scheduler local,
    measured). The logger's own level is restored afterwards."""
    import logging
    log = logging.getLogger(name)
    old = log.level
    log.setLevel(max(logging.ERROR, log.getEffectiveLevel()))
    try:
        yield
    finally:
        log.setLevel(old)


class _Pool:
    """concurrent.futures spawn process pool."""
    broken = (BrokenProcessPool,)    # a worker process died: the pool must be rebuilt

    def __init__(self, workers: int, solve: Callable):
        ctx = multiprocessing.get_context("spawn")
        self.workers, self.solve = workers, solve
        self.ex = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init,
                                      initargs=(solve,))

    def rebuilt(self):
        """A fresh pool of the same size after a worker died (the broken one is shut down)."""
        try:
            self.ex.shutdown(wait=False, cancel_futures=True)
        except Exception:  # noqa: BLE001
            pass
        return _Pool(self.workers, self.solve)

    def submit_chunk(self, solve, items):
        """A chunk for the workers' own solver (the pool's: `solve` is the one it was built with)."""
        if solve is not self.solve:
            raise ValueError("this pool's workers hold another solver")
        with _sigint_held():   # submit may spawn a worker process
            return self.ex.submit(_worker_chunk, items)

    def wait_any(self, futs):
        done, _ = _cf_wait(futs, timeout=0.5, return_when=FIRST_COMPLETED)
        return done

    def cancel(self, futs):
        for f in futs:
            f.cancel()
        procs = list(getattr(self.ex, "_processes", {}).values())
        self.ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:   # a long chunk must not delay Ctrl-C
            try:
                p.terminate()
            except Exception:  # noqa: BLE001
                pass

    def close(self):
        """Shut the pool down once its results are in: the idle workers are terminated rather
        than left to tear their interpreters down (freeing a worker's CasADi and LLVM objects took
        0.5-1.4 s of the Mars window scan's wall time, after its last row)."""
        procs = list(getattr(self.ex, "_processes", {}).values())
        self.ex.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            try:
                p.terminate()
            except Exception:  # noqa: BLE001 -- already gone
                pass
        for p in procs:          # reaped: none outlives the scan (SIGTERM is handled asynchronously)
            p.join(JOIN_S)
        self.ex.shutdown(wait=True)


class _Dask:
    """dask.distributed: 'local' -> LocalCluster, otherwise Client(address)."""
    broken = ()                      # Dask replaces dead workers itself (KilledWorker after retries)

    def __init__(self, scheduler: str, workers: int | None):
        import logging

        import dask
        from distributed import Client, LocalCluster
        self.cluster = None
        self._solve, self._shared = None, None     # the solver scattered to the workers (submit_chunk)
        if scheduler == "local":
            # the workers without Dask's MALLOC_TRIM_THRESHOLD_=65536 (distributed.nanny.pre-spawn-environ:
            # it hands freed memory back at once, and the model's numpy temporaries then cost 17-24 %
            # more: 200 radius cases in 8.0-8.4 s against 9.8-9.9 s with it, measured in one process);
            # read once per nanny, so a restarted worker keeps it. Its HTTP server on a free port (two
            # scans side by side both start).
            # Its workers' statistical profiler off (a stack sample every 10 ms on the worker's event
            # loop, taking the GIL from the computing thread). Measured with the fast exit below on 3000
            # radius cases in one run: 12.7-14.0 s against 15.0-15.1 s.
            cfg = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                   "distributed.worker.profile.enabled": False}
            with _sigint_held(), dask.config.set(cfg):
                self.cluster = LocalCluster(n_workers=workers or 2, threads_per_worker=1, processes=True,
                                            dashboard_address=":0", silence_logs=logging.ERROR)
            self.client = Client(self.cluster)
            from .dask_plugin import FastExit
            self.client.register_plugin(FastExit(), name=FastExit.name)
        else:
            try:
                self.client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except OSError as exc:   # refused / timed out / unresolvable (TimeoutError is an OSError)
                why = " ".join(str(exc).split()) or type(exc).__name__
                cause = exc.__cause__ or exc.__context__
                if cause is not None and str(cause) and str(cause) not in why:
                    c = re.sub(r"in <[^>]*>:\s*", "", " ".join(str(cause).split()))   # no object reprs
                    why += f" ({c})" if re.match(r"\w+Error: ", c) else f" ({type(cause).__name__}: {c})"
                raise ScanError(f"cannot connect to the Dask scheduler at {scheduler}: {why}") from None

    def size(self):
        """The cluster's worker threads now (0 if it has none yet or cannot say)."""
        try:
            return int(sum(self.client.nthreads().values()))
        except Exception:  # noqa: BLE001
            return 0

    def submit_chunk(self, solve, items):
        """A chunk for the solver scattered once to every worker (Client.scatter, broadcast): each
        worker keeps one copy, its caches serving every chunk it runs (as the pool's _worker_chunk)."""
        if self._solve is not solve:
            self._shared = self.client.scatter(solve, broadcast=True, hash=False)
            self._solve = solve
        return self.client.submit(_solve_chunk, self._shared, items, pure=False)

    def wait_any(self, futs):
        from distributed import wait
        from distributed.client import TimeoutError as _TE  # noqa: N814
        try:
            wait(list(futs), timeout=0.5, return_when="FIRST_COMPLETED")
        except (_TE, TimeoutError):
            pass
        return {f for f in futs if f.done()}

    def cancel(self, futs):
        try:
            self.client.cancel(list(futs))
        except Exception:  # noqa: BLE001
            pass
        self.close()

    def close(self):
        with _quiet_close():
            try:
                self.client.close()
            finally:
                if self.cluster is not None:
                    self.cluster.close()
                    self.cluster = None
