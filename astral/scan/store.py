"""The scan's output files: the CSV and its part files (durable per-chunk writes, atomic
folding, resume), in bounded memory; the summary JSON is astral.scan.summary. See astral.scan
for the guarantees."""
from __future__ import annotations

import csv
import fcntl
import os
import time
from collections.abc import Iterable, Iterator, Mapping, MutableMapping, Sequence
from pathlib import Path

from ..errors import ScanError
from ..tables import RESULT_COLUMNS, cell, csv_record, order_columns
from ..tables import write_atomic as _write_atomic

FLUSH_S = 2.0          # fold parts into the CSV at least this often (s) ...
FLUSH_FRACTION = 0.25  # ... or when pending rows >= this fraction of the file
MAX_PENDING = 50000    # ... or when this many rows wait in memory (~75 MB of 75-column rows at 1.47 KB),
                       # whatever the fold costs (the time rule folds at most once per 20 fold costs)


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
    tracemalloc on 20 000 rows of distinct values). The store's pending rows (at most
    max_pending) and read_rows use it. A row reads back as the dict of its cells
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

    def set_record(self, cid: str, cols: tuple, line: str) -> None:
        """Store a row given as its record `line` (csv_record of its cells) under `cols`."""
        self._d[cid] = (self._cols.setdefault(cols, cols), line)

    def record(self, cid: str, header: tuple) -> str:
        """The row's CSV record under `header` (missing columns empty), as csv_text writes it."""
        cols, line = self._d[cid]
        if cols == header:
            return line
        r = self[cid]                       # its cells (strings, already one line each)
        return csv_record([r.get(c, "") for c in header])


def _paths(out_csv: Path) -> tuple[Path, Path]:
    """(parts dir, lock file) of an output CSV."""
    return (out_csv.with_name(f".{out_csv.name}.parts"), out_csv.with_name(f".{out_csv.name}.lock"))


class ResultStore:
    """The output CSV + its part files: durable per-chunk writes, atomic folding, in bounded
    memory. The CSV on disk holds the folded rows in case order; memory holds only an index
    (case id -> a small int naming its status and column tuple: ~0.1 KB per row, measured in
    tests/test_scan.py) and the rows not folded yet (at most MAX_PENDING, also on disk as part
    files). A fold streams the CSV and the pending rows, merged in case order, into a new file
    (write-and-rename), so a scan at the 10^6-case cap never holds its table in memory."""

    def __init__(self, out_csv: Path, scanned_cols: Sequence[str], order: Mapping[str, int] | None = None,
                 max_pending: int = MAX_PENDING):
        self.csv = out_csv
        self.max_pending = int(max_pending)
        self.order = dict(order or {})    # case id -> case index: the table is in case order
        self.loaded_header: list[str] = []
        self.parts, self.lockfile = _paths(out_csv)
        self.scanned_cols = list(scanned_cols)
        self._lock_fh = None
        self.header: list[str] = []       # the header of the CSV on disk (after load / a fold)
        self.index: dict[str, int] = {}   # case id -> kind (self._kinds), insertion order
        self._kinds: dict[tuple, int] = {}   # (status, column tuple) -> kind
        self._new = Rows()                # rows not yet in the CSV (newest wins)
        self._file_in_order = True        # the CSV on disk is in case order (streamed by a fold)
        self._one_per_line = True         # ... and one record per line (copied line by line)
        self.pending = 0
        self.seq = 0
        self.last_fold = time.monotonic()
        self.fold_cost = 0.0

    # -------------------------------------------------------------- the index
    def _note(self, cid: str, status: str, cols: tuple) -> None:
        key = (status, cols)
        kind = self._kinds.get(key)
        if kind is None:
            kind = self._kinds[key] = len(self._kinds)
        self.index[cid] = kind

    def __contains__(self, cid: object) -> bool:
        return cid in self.index

    def __len__(self) -> int:
        return len(self.index)

    def statuses(self) -> dict[str, str]:
        """case id -> status of every row (file and pending)."""
        status = {k: st for (st, _c), k in self._kinds.items()}
        return {cid: status[k] for cid, k in self.index.items()}

    def iter_rows(self) -> Iterator[dict]:
        """Every row (dict of strings), one at a time: the CSV's (replaced by a pending newer
        row) in file order, then the pending rows that are not in the CSV."""
        seen = set()
        for r in _iter_csv(self.csv):
            cid = r.get("case")
            if not cid:
                continue
            if cid in self._new:
                seen.add(cid)
                yield self._new[cid]
            else:
                yield {k: ("" if v is None else v) for k, v in r.items()}
        for cid in self._new:
            if cid not in seen:
                yield self._new[cid]

    # -------------------------------------------------------------- lock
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

    # -------------------------------------------------------------- reading and writing
    def _key(self, cid: str) -> int:
        return self.order.get(cid, len(self.order) + 1)

    def load(self) -> None:
        """Index the CSV (one streamed pass) and fold any leftover parts into it (crash
        recovery). A case twice in the CSV keeps its last row; a CSV out of case order (not
        written by a scan) is read into memory once and rewritten in order."""
        self.header = _csv_header(self.csv)
        self.loaded_header = list(self.header)
        self.index, self._kinds, self._new = {}, {}, Rows()
        hdr = tuple(self.header)
        last, in_order = -1, True
        for r in _iter_csv(self.csv):
            cid = r.get("case")
            if not cid:
                continue
            k = self._key(cid)
            in_order = in_order and k >= last and cid not in self.index
            last = max(last, k)
            self._note(cid, r.get("status") or "", hdr)
        self._file_in_order = in_order
        self._one_per_line = _records_are_lines(self.csv)
        if not in_order:                  # the old way, once: every row into memory
            for r in _iter_csv(self.csv):
                if r.get("case"):
                    self._new[r["case"]] = r
        leftovers = sorted(self.parts.glob("part-*.csv")) if self.parts.is_dir() else []
        for p in leftovers:
            phdr, prow = _read_csv(p)
            self._merge(phdr, prow)
        if leftovers or not in_order:
            self.fold(force=True, remove=leftovers)

    def _merge(self, hdr: Sequence[str], rows: Iterable[Mapping]) -> None:
        """Merge string rows into the pending rows and the index (newest wins)."""
        for r in rows:
            cid = r.get("case")
            if cid:
                row = {k: ("" if v is None else v) for k, v in r.items()}
                self._new[cid] = row
                self._note(cid, row.get("status") or "", self._new.columns(cid))

    def add(self, rows: Sequence[dict]) -> None:
        """Durably record finished rows (a part file), then fold if due."""
        if not rows:
            return
        cols = tuple(order_columns([c for r in rows for c in r], self.scanned_cols))
        cells = [[cell(r.get(c)) for c in cols] for r in rows]
        lines = [csv_record(v) for v in cells]               # as tables.csv_text writes them
        text = csv_record(cols) + "".join(lines)
        self.parts.mkdir(exist_ok=True)
        self.seq += 1
        part = self.parts / f"part-{time.time_ns():020d}-{os.getpid()}-{self.seq:06d}.csv"
        # rows into memory before the part is on disk: a Ctrl-C (KeyboardInterrupt) between
        # the two must not leave a part that the final fold deletes without its rows
        kc, ks = cols.index("case") if "case" in cols else None, cols.index("status") if "status" in cols else None
        for v, line in zip(cells, lines):
            cid = v[kc] if kc is not None else ""
            if cid:
                self._new.set_record(cid, cols, line)
                self._note(cid, v[ks] if ks is not None else "", self._new.columns(cid))
        self.pending += len(rows)
        _write_atomic(part, text)
        self.fold()

    def _header(self) -> list[str]:
        """The table's header, a function of its rows alone: the loaded file's header, then the
        rows' column tuples in the case order of their first row (each once), then the
        contract's columns (tables.order_columns)."""
        cols = {k: c for (_s, c), k in self._kinds.items()}
        first: dict[tuple, tuple] = {}
        for pos, (cid, k) in enumerate(self.index.items()):
            c = cols[k]
            key = (self._key(cid), pos)
            if c not in first or key < first[c]:
                first[c] = key
        keys = [col for c in sorted(first, key=first.get) for col in c]
        return order_columns(self.loaded_header + keys + list(RESULT_COLUMNS) + ["message"], self.scanned_cols)

    def fold(self, force: bool = False, remove: Sequence[Path] | None = None) -> None:
        """Stream the CSV and the pending rows, merged in case order, into a new CSV
        (write-and-rename), then delete the folded parts."""
        now = time.monotonic()
        if not force:
            if self.pending == 0:
                return
            due = self.pending >= FLUSH_FRACTION * max(1, len(self.index) - self.pending)
            due = due or len(self._new) >= self.max_pending
            due = due or (now - self.last_fold >= max(FLUSH_S, 20 * self.fold_cost))
            if not due:
                return
        parts = list(remove) if remove is not None else (
            sorted(self.parts.glob("part-*.csv")) if self.parts.is_dir() else [])
        if not parts and not force:
            return
        t0 = time.perf_counter()
        header = self._header()
        hdr = tuple(header)
        new_ids = sorted(self._new, key=self._key)
        old_hdr = tuple(self.header)
        stream = self._file_in_order

        def write(fh) -> None:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(header)
            i = 0
            raw = stream and hdr == old_hdr and self._one_per_line and "case" in old_hdr
            rd = (_iter_lines(self.csv, old_hdr.index("case")) if raw else
                  ((dict(zip(old_hdr, rec)).get("case"), rec) for rec in _iter_records(self.csv)) if stream else ())
            for cid, rec in rd:
                if not cid or cid in self._new:
                    continue
                k = self._key(cid)
                while i < len(new_ids) and self._key(new_ids[i]) < k:
                    fh.write(self._new.record(new_ids[i], hdr))
                    i += 1
                if raw:                          # the line as it is (the header did not change)
                    fh.write(rec)
                else:
                    d = dict(zip(old_hdr, rec))
                    w.writerow([cell(d.get(c)) for c in hdr])
            for cid in new_ids[i:]:
                fh.write(self._new.record(cid, hdr))

        _write_atomic(self.csv, write)
        for p in parts:
            try:
                p.unlink()
            except FileNotFoundError:
                pass
        self.header = header
        self._new = Rows()
        self._file_in_order = self._one_per_line = True
        self.fold_cost = time.perf_counter() - t0
        self.last_fold = time.monotonic()
        self.pending = 0


def _csv_header(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            return next(csv.reader(fh), [])
    except FileNotFoundError:
        return []


def _iter_records(path: Path) -> Iterator[list[str]]:
    """The records of a CSV after its header (lists of strings), streamed; missing file: none."""
    try:
        fh = open(path, encoding="utf-8", newline="")
    except FileNotFoundError:
        return
    with fh:
        rd = csv.reader(fh)
        next(rd, None)
        yield from rd


def _records_are_lines(path: Path) -> bool:
    """Whether every record of the CSV is one line (as the store writes them: tables.cell puts
    no line break in a value): then a fold copies its lines as they are."""
    try:
        with open(path, encoding="utf-8", newline="") as fh:
            lines = sum(1 for _ in fh)
    except FileNotFoundError:
        return True
    with open(path, encoding="utf-8", newline="") as fh:
        records = sum(1 for _ in csv.reader(fh))
    return lines == records


def _iter_lines(path: Path, k: int) -> Iterator[tuple[str | None, str]]:
    """(case id, line) of each record of a CSV written one record per line, after its header:
    the id is field k, split off without parsing the line (parsed when a quote precedes it)."""
    try:
        fh = open(path, encoding="utf-8", newline="")
    except FileNotFoundError:
        return
    with fh:
        next(fh, None)
        for line in fh:
            head = line.split(",", k + 1)
            if len(head) <= k or any('"' in h for h in head[:k + 1]):
                rec = next(csv.reader([line]), [])
                yield (rec[k] if len(rec) > k else None), line
            else:
                yield head[k].rstrip("\r\n"), line


def _iter_csv(path: Path) -> Iterator[dict]:
    """The rows of a CSV as dicts (csv.DictReader), streamed; missing file: none."""
    try:
        fh = open(path, encoding="utf-8", newline="")
    except FileNotFoundError:
        return
    with fh:
        yield from csv.DictReader(fh)


def _files(out_csv: Path) -> list[Path]:
    """The CSV, then its unfolded part files (oldest first)."""
    parts_dir, _ = _paths(out_csv)
    return [out_csv] + (sorted(parts_dir.glob("part-*.csv")) if parts_dir.is_dir() else [])


def iter_case_ids(out_csv: str | os.PathLike) -> Iterator[str]:
    """The case ids of a scan output (CSV and unfolded parts), streamed (a case may repeat)."""
    for f in _files(Path(out_csv)):
        for r in _iter_csv(f):
            if r.get("case"):
                yield r["case"]


def read_rows(out_csv: str | os.PathLike) -> list[dict]:
    """All rows of a scan output (CSV + unfolded parts, newest row per case) as string dicts
    (the whole table in memory: for reading a result, not inside a scan)."""
    rows = Rows()
    for f in _files(Path(out_csv)):
        for r in _iter_csv(f):
            if r.get("case"):
                rows[r["case"]] = {k: ("" if v is None else v) for k, v in r.items()}
    return list(rows.values())


def done_ids(out_csv: str | os.PathLike, *, include_failed: bool = True) -> set[str]:
    """Case ids already in a scan output (optionally without status 'failed': the newest row's)."""
    status: dict[str, str] = {}
    for f in _files(Path(out_csv)):
        for r in _iter_csv(f):
            if r.get("case"):
                status[r["case"]] = r.get("status") or ""
    return {c for c, st in status.items() if include_failed or st != "failed"}
