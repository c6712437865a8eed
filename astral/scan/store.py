"""The scan's output files: the CSV and its part files (durable per-chunk writes,
atomic folding, resume), and the summary JSON. See astral.scan for the guarantees."""
from __future__ import annotations

import csv
import dataclasses
import fcntl
import io
import json
import math
import os
import time
from collections.abc import Iterable, Iterator, Mapping, MutableMapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import ScanError
from ..tables import RESULT_COLUMNS, cell, csv_record, order_columns
from ..tables import csv_text as _csv_text
from ..tables import write_atomic as _write_atomic

FLUSH_S = 2.0          # fold parts into the CSV at least this often (s) ...
FLUSH_FRACTION = 0.25  # ... or when pending rows >= this fraction of the file


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    """CSV -> (header, rows as dicts of strings); missing file -> ([], [])."""
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            rd = csv.DictReader(fh)
            rows = [dict(r) for r in rd]
            return list(rd.fieldnames or []), rows
    except FileNotFoundError:
        return [], []


class Rows(MutableMapping):
    """case id -> row (a dict of strings), in insertion order, each row kept as its CSV record
    (one string) and its column tuple (shared by the rows that have the same columns): 1.47 KB per row
    of the Mars window's 75 columns instead of 6.4 KB as a dict of strings (measured with
    tracemalloc on 20 000 rows of distinct values), so a scan at the 1 000 000-case cap holds
    its table in ~1.5 GB instead of ~6.4 GB. A row reads back as the dict of its cells
    (tables.cell of each value: strings unchanged but for line breaks, None empty)."""

    def __init__(self) -> None:
        self._d: dict[str, tuple[tuple, str]] = {}
        self._cols: dict[tuple, tuple] = {}

    def __setitem__(self, cid: str, row: Mapping) -> None:
        cols = tuple(row)
        cols = self._cols.setdefault(cols, cols)
        self._d[cid] = (cols, csv_record([cell(row[c]) for c in cols]))

    def __getitem__(self, cid: str) -> dict:
        cols, line = self._d[cid]
        return dict(zip(cols, next(csv.reader([line]))))

    def __delitem__(self, cid: str) -> None:
        del self._d[cid]

    def __iter__(self) -> Iterator[str]:
        return iter(self._d)

    def __len__(self) -> int:
        return len(self._d)

    def __contains__(self, cid: object) -> bool:
        return cid in self._d

    def columns(self, cid: str) -> tuple:
        return self._d[cid][0]

    def record(self, cid: str, header: tuple) -> str:
        """The row's CSV record under `header` (missing columns empty), as csv_text writes it."""
        cols, line = self._d[cid]
        if cols == header:
            return line
        r = self[cid]
        return csv_record([cell(r.get(c)) for c in header])


def _paths(out_csv: Path) -> tuple[Path, Path]:
    """(parts dir, lock file) of an output CSV."""
    return (out_csv.with_name(f".{out_csv.name}.parts"), out_csv.with_name(f".{out_csv.name}.lock"))


class ResultStore:
    """The output CSV + its part files: durable per-chunk writes, atomic folding."""

    def __init__(self, out_csv: Path, scanned_cols: Sequence[str], order: Mapping[str, int] | None = None):
        self.csv = out_csv
        self.order = dict(order or {})    # case id -> case index: the table is in case order
        self.loaded_header: list[str] = []
        self.parts, self.lockfile = _paths(out_csv)
        self.scanned_cols = list(scanned_cols)
        self._lock_fh = None
        self.header: list[str] = []
        self.rows = Rows()                # case id -> row (strings), file order
        self.pending = 0
        self.seq = 0
        self.last_fold = time.monotonic()
        self.fold_cost = 0.0

    def lock(self) -> None:
        """Take the output's exclusive lock or raise ScanError. The lock file is removed when
        the scan ends (unlock), so a lock taken on a file that was just unlinked by the scan
        before us is taken again on the new file (same inode check)."""
        self.csv.parent.mkdir(parents=True, exist_ok=True)
        for _attempt in range(100):
            fh = open(self.lockfile, "a+")
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                raise ScanError(f"{self.csv}: another scan is writing this file (lock {self.lockfile})")
            try:
                same = os.stat(self.lockfile).st_ino == os.fstat(fh.fileno()).st_ino
            except FileNotFoundError:
                same = False
            if same:
                self._lock_fh = fh
                return
            fh.close()          # the previous owner removed it: lock the new one
        raise ScanError(f"{self.csv}: could not take the lock {self.lockfile}")

    def unlock(self) -> None:
        """Remove the empty parts folder and the lock file while still holding the lock, then
        release it: a finished scan leaves only its results (leftover parts stay for
        --resume)."""
        if self._lock_fh is None:
            return
        try:
            try:
                self.parts.rmdir()          # only when empty
            except OSError:
                pass
            try:
                os.unlink(self.lockfile)
            except OSError:
                pass
        finally:
            self._lock_fh.close()
            self._lock_fh = None

    def exists(self) -> bool:
        """True if the CSV or leftover parts exist."""
        return self.csv.exists() or (self.parts.is_dir() and any(self.parts.glob("part-*.csv")))

    def remove(self) -> None:
        """Delete the CSV and leftover parts (force)."""
        for p in sorted(self.parts.glob("part-*.csv")) if self.parts.is_dir() else []:
            p.unlink()
        if self.csv.exists():
            self.csv.unlink()

    def load(self) -> None:
        """Read the CSV and fold any leftover parts into it (crash recovery)."""
        self.header, rows = _read_csv(self.csv)
        self.loaded_header = list(self.header)
        self.rows = Rows()
        for r in rows:
            if r.get("case"):
                self.rows[r["case"]] = r
        leftovers = sorted(self.parts.glob("part-*.csv")) if self.parts.is_dir() else []
        for p in leftovers:
            hdr, prow = _read_csv(p)
            self._merge(hdr, prow)
        if leftovers or len(rows) != len(self.rows):
            self.fold(force=True, remove=leftovers)

    def _merge(self, hdr: Sequence[str], rows: Iterable[Mapping]) -> None:
        """Merge string rows into memory (newest wins, first position kept)."""
        self.header = order_columns(list(self.header) + list(hdr) + ["case", "status", "message"],
                                    self.scanned_cols)
        for r in rows:
            cid = r.get("case")
            if cid:
                self.rows[cid] = {k: ("" if v is None else v) for k, v in r.items()}

    def add(self, rows: Sequence[dict]) -> None:
        """Durably record finished rows (a part file), then fold if due."""
        if not rows:
            return
        cols = order_columns([c for r in rows for c in r], self.scanned_cols)
        text = _csv_text(rows, cols)
        self.parts.mkdir(exist_ok=True)
        self.seq += 1
        part = self.parts / f"part-{time.time_ns():020d}-{os.getpid()}-{self.seq:06d}.csv"
        # rows into memory before the part is on disk: a Ctrl-C (KeyboardInterrupt) between
        # the two must not leave a part that the final fold deletes without its rows
        self._merge(cols, (dict(zip(cols, rec)) for rec in list(csv.reader(io.StringIO(text)))[1:]))
        self.pending += len(rows)
        _write_atomic(part, text)
        self.fold()

    def fold(self, force: bool = False, remove: Sequence[Path] | None = None) -> None:
        """Rewrite-and-rename the CSV with all rows, then delete the folded parts."""
        now = time.monotonic()
        if not force:
            if self.pending == 0:
                return
            due = self.pending >= FLUSH_FRACTION * max(1, len(self.rows) - self.pending)
            due = due or (now - self.last_fold >= max(FLUSH_S, 20 * self.fold_cost))
            if not due:
                return
        parts = list(remove) if remove is not None else (
            sorted(self.parts.glob("part-*.csv")) if self.parts.is_dir() else [])
        if not parts and not force:
            return
        t0 = time.perf_counter()
        # rows in case order and the header derived from them (after an existing file's own
        # header on resume): the same table whatever the executor or completion order
        big = len(self.order) + 1
        ids = sorted(self.rows, key=lambda c: self.order.get(c, big))
        seen, keys = set(), []
        for c in ids:                      # the rows' columns in row order (each column tuple once)
            cols = self.rows.columns(c)
            if id(cols) not in seen:
                seen.add(id(cols))
                keys += cols
        header = order_columns(self.loaded_header + keys + list(RESULT_COLUMNS) + ["message"], self.scanned_cols)
        self.header = header
        hdr = tuple(header)
        _write_atomic(self.csv, "".join([csv_record(header)] + [self.rows.record(c, hdr) for c in ids]))
        for p in parts:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
        self.fold_cost = time.perf_counter() - t0
        self.last_fold = time.monotonic()
        self.pending = 0


def read_rows(out_csv: str | os.PathLike) -> list[dict]:
    """All rows of a scan output (CSV + unfolded parts, newest row per case) as string dicts."""
    out_csv = Path(out_csv)
    st = ResultStore(out_csv, ())
    st.header, rows = _read_csv(out_csv)
    for r in rows:
        if r.get("case"):
            st.rows[r["case"]] = r
    parts_dir, _ = _paths(out_csv)
    for p in sorted(parts_dir.glob("part-*.csv")) if parts_dir.is_dir() else []:
        st._merge(*_read_csv(p))
    return list(st.rows.values())


def done_ids(out_csv: str | os.PathLike, *, include_failed: bool = True) -> set[str]:
    """Case ids already in a scan output (optionally without status 'failed')."""
    return {r["case"] for r in read_rows(out_csv)
            if include_failed or r.get("status") != "failed"}


@dataclasses.dataclass
class ScanSummary:
    """What a run did: counts, best case, interruption, timing."""
    out_csv: str
    total: int                 # cases of this scan
    skipped: int               # already in the file (resume)
    solved: int                # rows written by this run
    counts: dict               # status -> rows (whole file)
    best: dict | None          # lowest objective among status == 'optimal'
    interrupted: bool
    elapsed_s: float
    message: str
    summary_json: str | None = None

    @property
    def done(self) -> int:
        """Cases of this scan now in the file."""
        return self.skipped + self.solved


def _jsonable(v: Any) -> Any:
    """pandas/numpy value -> JSON value (NaN -> None)."""
    if hasattr(v, "item") and callable(v.item) and not isinstance(v, str):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def best_and_counts(rows: Sequence[Mapping]) -> tuple[dict, dict | None]:
    """(status counts, best trusted row by lowest objective) of string rows: status optimal and
    valid (or valid_refined: refined to an exact numeric answer) when the table has those columns."""
    counts: dict[str, int] = {}
    best, best_obj = None, math.inf
    for r in rows:
        s = r.get("status") or ""
        counts[s] = counts.get(s, 0) + 1
        trusted = "valid" not in r or "True" in (str(r.get("valid")), str(r.get("valid_refined")))
        if s == "optimal" and trusted:
            try:
                obj = float(r.get("objective") or "nan")
            except ValueError:
                continue
            if obj < best_obj:
                best, best_obj = r, obj
    return dict(sorted(counts.items())), best


def _findings(df) -> dict:
    """astral.findings.summarize of the table, as JSON values (the lines astral scan prints)."""
    from ..findings import summarize, summary_lines
    f = summarize(df)
    return {"optimal": f.optimal, "optimal_outside_domain": f.invalid,
            "reasons": [{"reason": r, "rows": int(n)} for r, n in f.reasons],
            "lines": summary_lines(f)}


def write_summary(csv_path: str | os.PathLike, *, parquet: bool = False) -> dict:
    """Write ``<stem>.summary.json`` (rows, counts by status, best case, and the findings the
    scan prints: optimal rows outside the analytic domain and why, astral.findings) beside the
    CSV -> dict.

    ``parquet=True`` also writes ``<stem>.parquet`` when pyarrow or fastparquet
    is installed (``summary['parquet']`` is the path, or the reason it was not).
    """
    import pandas as pd

    csv_path = Path(csv_path)
    df = pd.read_csv(csv_path, dtype={"case": str})
    str_rows = [{k: ("" if (isinstance(v, float) and math.isnan(v)) else v) for k, v in r.items()}
                for r in df.to_dict("records")]
    counts, best = best_and_counts([{k: str(v) for k, v in r.items()} for r in str_rows])
    out = {
        "csv": str(csv_path),
        "rows": int(len(df)),
        "unique_cases": int(df["case"].nunique()) if "case" in df else 0,
        "counts": counts,
        "best": None if best is None else {k: _jsonable(v) for k, v in
                                           df[df["case"] == best["case"]].iloc[0].items()},
        "columns": list(df.columns),
        "findings": _findings(df),
    }
    if parquet:
        pq = csv_path.with_suffix(".parquet")
        try:
            df.to_parquet(pq)
            out["parquet"] = str(pq)
        except ImportError as exc:
            out["parquet"] = f"not written: {exc}".splitlines()[0]
    js = csv_path.with_name(csv_path.stem + ".summary.json")
    _write_atomic(js, json.dumps(out, indent=2, default=str) + "\n")
    out["path"] = str(js)
    return out
