"""What a scan run did (ScanSummary), the best trusted row and the status counts of a table,
and the summary JSON written beside the CSV (streamed: the table is never read whole)."""
from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..tables import write_atomic as _write_atomic
from .store import _csv_header, _iter_csv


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
    polished: int = 0          # rows the polish pass improved (astral.scan.polish)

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


def best_and_counts(rows: Iterable[Mapping]) -> tuple[dict, dict | None]:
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


FINDINGS_COLUMNS = ("case", "status", "valid", "validity", "objective", "objective_name", "valid_refined",
                    "objective_refined", "on_bounds", "r0_au")     # what astral.findings reads
SUMMARY_CHUNK = 5000        # rows per pandas chunk when looking up the best row (~4 MB of a wide table)


def _findings(df) -> dict:
    """astral.findings.summarize of the table, as JSON values (the lines astral scan prints)."""
    from ..findings import summarize, summary_lines
    f = summarize(df)
    return {"optimal": f.optimal, "optimal_outside_domain": f.invalid,
            "reasons": [{"reason": r, "rows": int(n)} for r, n in f.reasons],
            "lines": summary_lines(f)}


def write_summary(csv_path: str | os.PathLike, *, parquet: bool = False,
                  counts_best: tuple[dict, dict | None] | None = None) -> dict:
    """Write ``<stem>.summary.json`` (rows, counts by status, best case, and the findings the
    scan prints: optimal rows outside the analytic domain and why, astral.findings) beside the
    CSV -> dict. ``counts_best``: best_and_counts of the same table when the caller has it
    (run_scan), so the table is not read once more for it.

    ``parquet=True`` also writes ``<stem>.parquet`` when pyarrow or fastparquet
    is installed (``summary['parquet']`` is the path, or the reason it was not).
    """
    import pandas as pd

    csv_path = Path(csv_path)
    header = _csv_header(csv_path)
    # the findings need the scanned columns and a few others: the table is never read whole
    # (a 10^6-row scan's 75 columns would be ~1 GB as a DataFrame); the best row is read in full
    scanned = header[:header.index("case")] if "case" in header else []
    want = set(scanned) | set(FINDINGS_COLUMNS) | {c for c in header if c.endswith("_refined")}
    df = pd.read_csv(csv_path, dtype={"case": str}, usecols=lambda c: c in want)
    counts, best = best_and_counts(_iter_csv(csv_path)) if counts_best is None else counts_best
    best_row = None
    if best is not None:
        for part in pd.read_csv(csv_path, dtype={"case": str}, chunksize=SUMMARY_CHUNK):
            hit = part[part["case"] == best["case"]]
            if len(hit):
                best_row = {k: _jsonable(v) for k, v in hit.iloc[0].items()}
                break
    out = {
        "csv": str(csv_path),
        "rows": int(len(df)),
        "unique_cases": int(df["case"].nunique()) if "case" in df else 0,
        "counts": counts,
        "best": best_row,
        "columns": list(header),
        "findings": _findings(df),
    }
    if parquet:
        pq = csv_path.with_suffix(".parquet")
        try:
            pd.read_csv(csv_path, dtype={"case": str}).to_parquet(pq)     # the whole table
            out["parquet"] = str(pq)
        except ImportError as exc:
            out["parquet"] = f"not written: {exc}".splitlines()[0]
    js = csv_path.with_name(csv_path.stem + ".summary.json")
    _write_atomic(js, json.dumps(out, indent=2, default=str) + "\n")
    out["path"] = str(js)
    return out
