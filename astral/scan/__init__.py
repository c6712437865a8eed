"""Batch scans: cases = departure dates x grid (x zip), executors, streaming atomic CSV, resume.

The engine is generic over the per-case solver::

    cases = expand_cases(scenario)                 # scenario: validated YAML mapping
    summary = run_scan(cases, solve, "out/name.csv", workers=2)

``solve(case_scenario: dict) -> dict`` returns one row of result columns (it
must include ``status``); an exception becomes a row ``status='failed'`` with the
exception in ``message`` and the scan goes on.  For process pools and Dask,
``solve`` must be picklable (a top-level function, or an instance of a top-level
class).  It may expose ``solve.solve_many(list_of_scenarios) -> list`` (one row,
or one Exception instance, per scenario): the engine then calls it once per chunk
so a solver can build its NLP once and solve the chunk's cases together (CaseSolver:
astral.optimize.batch, the cases of a Shape as arrays) (if it raises,
the chunk is re-solved one case at a time with ``solve``).  With ``workers`` the
pool uses the *spawn* start method: a user's script that calls ``run_scan`` must
keep it under ``if __name__ == "__main__":`` (the CLI does).  The CSV always has
all the contract's result columns (``RESULT_COLUMNS``, in that order after the
scanned columns and ``arrival``) and ``message`` last, even when every case
failed; a column no row has a value for is empty.  Other columns (``arrival``,
a solver's extras) appear only once some row has them, so a scan whose every
case failed has no ``arrival`` column.

Case expansion (``scan:`` section)
----------------------------------
* ``departure: {start, stop, step_days}``: dates ``start + k*step_days`` for
  k = 0, 1, ... while ``<= stop`` -- start inclusive, stop inclusive when it is
  hit exactly.  ``departure: [date, ...]`` (an explicit list) is accepted too.
* ``grid: {dotted.key: [v, ...]}``: Cartesian product over the keys.
* ``zip: {dotted.key: [v, ...]}``: keys that vary together (equal lengths); the
  zipped tuples are one more factor of the product.
* Iteration order: grid points (first key slowest) x zip tuples, then dates
  innermost, so consecutive cases (one chunk) share a model and differ only in
  the departure date -- the order that suits NLP reuse (rows never depend on it).
* Dotted keys are applied into the nested mapping (``model.alpha`` ->
  ``scenario['model']['alpha']``; an integer segment indexes a list, e.g.
  ``thrust.arcs.0.angle_deg``).  Setting one of a mutually exclusive pair
  removes the other (``model.epsilon`` <-> ``model.accel_mm_s2``, ...:
  ``EXCLUSIVE``).  The per-case scenario has no ``scan`` key.
* Case id: the first 16 hex digits of sha1 of the canonical JSON of the
  per-case scenario without ``name``/``description`` (keys sorted, dates as ISO
  strings, all non-bool numbers as floats so ``2`` and ``2.0`` agree).  It does
  not depend on YAML key order, on the scan ranges, or on the scenario's name.

Output files and atomicity
--------------------------
For ``out_csv = D/name.csv``:

* ``D/name.csv`` is only ever replaced with ``os.replace`` of a fsynced temp file
  in ``D``: at any instant (SIGKILL included) it is the old or the new complete
  CSV, never a torn row.
* Each finished chunk is first written as its own part file
  (``D/.name.csv.parts/part-*.csv``, temp + fsync + rename), so nothing finished
  is lost; parts are folded into ``name.csv`` (rewrite-and-rename) after a chunk
  when the pending rows are >= 25 % of the file, ``FLUSH_S`` seconds passed or
  ``MAX_PENDING`` rows wait (and always at the end, on error and on Ctrl-C).  The
  rewrite cost stays amortised O(rows).  A fold streams the CSV and the pending rows,
  merged in case order, into the new file: memory holds an index of the cases
  (~0.12 KB per row) and the pending rows, never the table.  Folding de-duplicates by ``case`` (the newest row wins),
  so a kill between the rename and the deletion of the parts is harmless.
* ``D/.name.csv.lock`` (flock) keeps two scans from writing the same file; it and an empty
  parts folder are removed when the scan ends (while the lock is held).
* Without ``resume`` an existing output is refused (``ScanError``) unless
  ``force=True``, which deletes it first.  With ``resume`` the file and any
  leftover parts are folded, and cases whose id is present are skipped
  (``retry_failed=True`` re-runs rows whose status is ``failed``).  A file that
  holds a case id which is not one of this scan's cases (another scenario saved
  under the same name, or changed scan ranges) is refused (``ScanError``, files
  untouched): resume never mixes two case sets.
* Every row is one line: newlines inside values are replaced by spaces.
  Floats are written with ``repr`` (shortest round-trip, exact); NaN and None
  are empty cells (as in ``astral optimize`` tables; pandas reads both as NaN).
"""
from ..errors import ScanError
from ..scenario.expand import (
    EXCLUSIVE,
    Case,
    canonical_json,
    case_id,
    departure_dates,
    expand_cases,
)
from ..tables import RESULT_COLUMNS, order_columns
from .engine import run_scan
from .executors import DASK_CONNECT_TIMEOUT_S, default_chunk_size
from .store import ResultStore, done_ids, read_rows
from .summary import ScanSummary, best_and_counts, write_summary

__all__ = [
    "Case", "ResultStore", "ScanSummary", "ScanError", "best_and_counts", "expand_cases", "case_id", "canonical_json",
    "departure_dates", "run_scan", "read_rows", "done_ids", "write_summary", "order_columns",
    "default_chunk_size", "RESULT_COLUMNS", "EXCLUSIVE", "DASK_CONNECT_TIMEOUT_S",
]
