"""run_scan: cases -> chunks -> executor -> rows streamed atomically (astral.scan)."""
from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

from ..errors import ScanError
from ..scenario.expand import Case
from .executors import _Dask, _Pool, _solve_chunk, _solve_one, default_chunk_size
from .store import ResultStore, iter_case_ids
from .summary import ScanSummary, best_and_counts, write_summary


BATCH_SAMPLE = 20  # cases asked whether the scan's cases are solved batched (_batched)
WORKER_TRIES = 2    # a chunk lost with a dead worker is tried this often, then case by case


class _InterruptWatch:
    """Records a Ctrl-C press even where a library swallows the KeyboardInterrupt (CasADi inside
    an IPOPT callback): the engine calls check() after each case, which raises it again, so an
    interrupted case never becomes a row."""

    def __init__(self):
        self.pressed, self._old = False, None

    def _handler(self, signum, frame):
        self.pressed = True
        raise KeyboardInterrupt

    def __enter__(self):
        try:
            self._old = signal.signal(signal.SIGINT, self._handler)
        except ValueError:           # not the main thread: nothing to watch
            self._old = None
        return self

    def __exit__(self, *exc):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)

    def check(self):
        if self.pressed:
            raise KeyboardInterrupt


class _Suspects:
    """Chunks lost with a dead worker process. They run one at a time, alone in the pool, so a
    loss is attributable: a lone chunk that kills its worker is split into its cases, and a lone
    case that kills its worker WORKER_TRIES times is a failed row saying why (bounded retries; the
    other cases are not blamed)."""

    def __init__(self):
        self.queue, self.tries = [], {}

    def lost(self, chunks, alone):
        """Chunks lost at once; `alone`: the only chunk in flight (so it is the culprit)."""
        failed = []
        for ch in chunks:
            if not alone:
                self.queue.append(ch)              # not proven guilty: run it again, alone
                continue
            if len(ch) > 1:
                self.queue.extend([c] for c in ch)
                continue
            key = ch[0][0]
            self.tries[key] = n = self.tries.get(key, 0) + 1
            if n < WORKER_TRIES:
                self.queue.append(ch)
            else:
                failed.append((key, {"status": "failed", "message":
                                     f"the worker process died {n} times while solving this case alone "
                                     f"(killed or out of memory); the case is skipped"}))
        return failed


def _batched(solve: Callable, todo: list) -> bool:
    """Whether cases of this scan gain from being solved together (the solver's `batches(case)`,
    asked of up to BATCH_SAMPLE cases spread over the scan; True when it cannot say). Only the
    default chunk size follows from it: no row depends on the chunking."""
    ask = getattr(solve, "batches", None)
    if ask is None or not todo:
        return True
    step = max(1, len(todo) // BATCH_SAMPLE)
    try:
        return any(ask(c.scenario) for c in todo[::step][:BATCH_SAMPLE])
    except Exception:  # noqa: BLE001 -- a case the solver cannot read fails as its own row later
        return True


def _cluster_size(scheduler, ex):
    """Workers a scan's chunks are counted for when --workers is not given: None in-process, 2 for
    --scheduler local (its LocalCluster's default), a remote cluster's worker threads (5 while it
    has none yet: a cluster of unknown size)."""
    if scheduler is None:
        return None
    if scheduler == "local":
        return 2
    n = ex.size() if ex is not None else 0
    return n or 5


POLISH_MAX_ROWS = 100_000   # larger scans are not polished: the pass holds every row (as its CSV
                            # record, store.Rows: ~1.5 KB a row, 150 MB at this size) for its plans


def _polish(cases, by_id, store, run_chunks, watch, chunk_size, bar_of=None):
    """The polish passes (astral.scan.polish) over the finished table of a scan of planet targets,
    its payloads (astral.optimize.seeds.Seeded) solved on the scan's executor in chunks of
    chunk_size (1 by default: each is a few planet solves), a progress bar per pass from
    bar_of(total, pass) (or none) -> rows improved."""
    from ..optimize.seeds import Seeded
    from .polish import grid_neighbours, planet_cases, polish
    from .store import Rows
    if len(store) > POLISH_MAX_ROWS or not planet_cases(cases):
        return 0
    rows = Rows()
    for r in store.iter_rows():
        if r.get("case") in by_id:
            rows[r["case"]] = r
    nb = grid_neighbours([c for c in cases if c.id in rows])
    cs = int(chunk_size) if chunk_size else 1

    passes = [0]

    def execute(tasks, result):
        items = [(cid, Seeded(by_id[cid].scenario, tuple(seeds))) for cid, seeds in tasks]
        passes[0] += 1
        bar = bar_of(len(items), passes[0]) if bar_of is not None else None

        def done(res):
            for cid, r in res:
                result(cid, r)
            if bar is not None:
                bar.update(len(res))
        try:
            run_chunks([items[i:i + cs] for i in range(0, len(items), cs)], done, watch)
        finally:
            if bar is not None:
                bar.close()

    def build(cid, r):
        row = {"case": cid, **by_id[cid].scanned}
        row.update({k: v for k, v in r.items() if k not in row})
        return row

    return polish(rows, nb, execute, build, store.add)


def run_scan(cases: Sequence[Case], solve: Callable[[dict], dict], out_csv: str | os.PathLike, *,
             workers: int | None = None, scheduler: str | None = None, resume: bool = False,
             force: bool = False, retry_failed: bool = False, chunk_size: int | None = None,
             progress: bool | Callable[[int, int], Any] | None = None, quiet: bool = False,
             summary: bool = True, parquet: bool = False, polish: bool = True) -> ScanSummary:
    """Solve all cases (skipping those already in out_csv on resume), streaming rows -> ScanSummary.

    Executor: in-process (default); ``workers=N`` -> spawn ProcessPoolExecutor;
    ``scheduler='local'`` -> Dask LocalCluster (``workers`` or 2 processes, 1 thread
    each); ``scheduler='tcp://host:port'`` -> that Dask scheduler (unreachable for
    ``DASK_CONNECT_TIMEOUT_S`` -> ScanError, nothing written).  ``progress``:
    None = tqdm on stderr when it is a TTY and not ``quiet``; True/False force it;
    a callable ``progress(done, total)`` is called after each chunk instead.
    Ctrl-C stops submitting, keeps finished rows and returns with
    ``interrupted=True`` (message printed on stderr).  Output exists and neither
    ``resume`` nor ``force`` -> ScanError (nothing is touched).  ``polish``: once every case
    has its row, planet-target cases worse than a neighbour in the scan's grid are solved again
    from the neighbours' optima on the same executor (astral.scan.polish; the solver's
    solve_seeded), the better row kept.
    """
    t_start = time.perf_counter()
    out_csv = Path(out_csv)
    cases = list(cases)
    by_id = {c.id: c for c in cases}
    if len(by_id) != len(cases):
        raise ValueError("run_scan: duplicate case ids")
    scanned_cols = list(dict.fromkeys(k for c in cases for k in c.scanned))
    if workers is not None and (isinstance(workers, bool) or int(workers) < 1):
        raise ValueError(f"workers: expected an integer >= 1, got {workers!r}")

    # a remote scheduler is connected to first: if it is unreachable nothing is written
    # (ScanError after DASK_CONNECT_TIMEOUT_S)
    ex = _Dask(scheduler, workers) if scheduler not in (None, "local") else None
    store = ResultStore(out_csv, scanned_cols, {c.id: c.index for c in cases})
    interrupted, error = False, None
    solved = polished = 0
    bar = None
    try:
        store.lock()
        if store.exists() and not resume:
            if not force:
                raise ScanError(f"{out_csv} exists; use --resume to continue it or --force to replace it")
            store.remove()
        if resume and store.exists():
            # before load() (which folds leftover parts): a refusal leaves the files untouched
            foreign = set(iter_case_ids(out_csv)) - set(by_id)
            if foreign:
                raise ScanError(
                    f"{out_csv} holds {len(foreign)} row(s) of cases that are not in this scan "
                    f"(another scenario, or other scan ranges?); refusing to merge them: use --force "
                    f"to replace the table or another -o directory")
        store.load()
        if retry_failed:
            done = {cid for cid, st in store.statuses().items() if st != "failed"}
        else:
            done = set(store.index)
        todo = [c for c in cases if c.id not in done]
        skipped = len(cases) - len(todo)
        cs = int(chunk_size) if chunk_size else default_chunk_size(
            len(todo), workers or _cluster_size(scheduler, ex),
            _batched(solve, todo))
        chunks = [todo[i:i + cs] for i in range(0, len(todo), cs)]

        callback = progress if callable(progress) else None
        show = (not quiet and sys.stderr.isatty()) if progress is None else (progress is True)
        if show and todo:
            from tqdm import tqdm
            bar = tqdm(total=len(todo), file=sys.stderr, unit="case", dynamic_ncols=True,
                       desc=out_csv.stem, smoothing=0.1)

        def finish(chunk_rows: list[tuple[str, dict]]) -> None:
            nonlocal solved
            rows = []
            for cid, r in chunk_rows:
                c = by_id[cid]
                row = {"case": cid, **c.scanned}
                row.update({k: v for k, v in r.items() if k not in row})
                rows.append(row)
            store.add(rows)
            solved += len(rows)
            if bar is not None:
                bar.update(len(rows))
            if callback is not None:
                callback(solved, len(todo))

        def polish_bar(total, k):
            """The polish pass's progress bar (where the scan shows one)."""
            if not show:
                return None
            from tqdm import tqdm
            return tqdm(total=total, file=sys.stderr, unit="case", dynamic_ncols=True,
                        desc=f"{out_csv.stem}: polish {k}", smoothing=0.1)

        def items(chunk):
            return [(c.id, c.scenario) for c in chunk]

        def run_chunks(chunks, done, watch):
            """Solve chunks of (case id, payload) on this scan's executor, each chunk's rows to done."""
            nonlocal ex
            if scheduler is None and workers is None:
                for chunk in chunks:
                    if getattr(solve, "solve_many", None) is not None:
                        res = _solve_chunk(solve, chunk)
                        watch.check()          # a press swallowed inside the solver: no rows
                        done(res)
                        continue
                    got: list[tuple[str, dict]] = []
                    try:
                        for cid, payload in chunk:
                            row = _solve_one(solve, payload)
                            watch.check()      # a press swallowed inside the solver: not an answer
                            got.append((cid, row))
                    finally:   # on Ctrl-C keep the cases of this chunk already solved
                        done(got)
                return
            if ex is None:
                ex = _Dask(scheduler, workers) if scheduler is not None else _Pool(int(workers), solve)
            n_exec = workers or 2
            window = max(2, 2 * n_exec)
            queue = list(reversed(chunks))
            inflight: dict[Any, list] = {}
            suspects = _Suspects()
            running_alone = [None]

            def lose(extra, exc):
                """The pool broke: everything in flight is lost; rebuild, note the suspects."""
                nonlocal ex
                lost = extra + [inflight.pop(g) for g in list(inflight)]
                ex = ex.rebuilt()
                failed = suspects.lost(lost, alone=len(lost) == 1 and lost[0] is running_alone[0])
                if failed:
                    done(failed)

            try:
                while queue or inflight or suspects.queue:
                    if suspects.queue:             # suspects run alone, one at a time
                        if not inflight:
                            ch = suspects.queue.pop(0)
                            running_alone[0] = ch
                            try:
                                inflight[ex.submit_chunk(solve, ch)] = ch
                            except ex.broken:
                                lose([ch], None)
                                continue
                    else:
                        running_alone[0] = None
                        while queue and len(inflight) < window:
                            ch = queue.pop()
                            try:
                                inflight[ex.submit_chunk(solve, ch)] = ch
                            except ex.broken as exc:     # the pool broke before we noticed
                                lose([ch], exc)
                                break
                    for f in ex.wait_any(set(inflight)):
                        ch = inflight.pop(f)
                        try:
                            res = f.result()
                        except ex.broken as exc:
                            # a worker process died (killed, out of memory): every chunk in
                            # flight is lost with the pool; rebuild it, retry the chunks
                            lose([ch], exc)
                            break
                        except Exception as exc:  # noqa: BLE001 -- task-level failure
                            msg = f"task failed: {type(exc).__name__}: {exc}"
                            res = [(cid, {"status": "failed", "message": msg}) for cid, _p in ch]
                        done(res)
            except KeyboardInterrupt:
                for f in [f for f in inflight if f.done() and not f.cancelled()]:
                    ch = inflight.pop(f)
                    try:
                        done(f.result())
                    except Exception:  # noqa: BLE001
                        pass
                ex.cancel(set(inflight))
                ex = None
                raise

        try:
            with _InterruptWatch() as watch:
                run_chunks([items(ch) for ch in chunks], finish, watch)
                if polish and getattr(solve, "solve_seeded", None) is not None:
                    polished = _polish(cases, by_id, store, run_chunks, watch, chunk_size, bar_of=polish_bar)
        except KeyboardInterrupt:
            interrupted = True
        except BrokenProcessPool as exc:
            error = exc
    finally:
        if bar is not None:
            bar.close()
        if ex is not None:
            try:
                ex.close()
            except Exception:  # noqa: BLE001
                pass
        try:
            if store.header or store.index:
                store.fold(force=True)
        finally:
            store.unlock()

    counts, best = best_and_counts(store.iter_rows())      # streamed from the CSV, one row at a time
    n_done = sum(1 for c in cases if c.id in store)
    if interrupted or error is not None:
        why = "interrupted" if interrupted else f"stopped ({type(error).__name__}: {error})"
        message = (f"scan {why}: {n_done} of {len(cases)} cases done, saved in {out_csv}; "
                   f"run again with --resume to continue")
    else:
        message = f"scan complete: {n_done} of {len(cases)} cases in {out_csv} ({solved} solved now" + (
            f"; {polished} improved from a neighbour's optimum)" if polished else ")")
    js = None
    if summary and out_csv.exists():
        js = write_summary(out_csv, parquet=parquet, counts_best=(counts, best))["path"]
    res = ScanSummary(str(out_csv), len(cases), skipped, solved, counts,
                      None if best is None else dict(best), interrupted,
                      time.perf_counter() - t_start, message, js, polished)
    if error is not None:
        raise ScanError(message) from error
    return res
