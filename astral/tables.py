"""The only table writer: rows and trajectories -> CSV text, written atomically.

Every CSV astral writes (propagate, compare, optimize and scan tables) goes through
`cell`: floats by repr (the shortest text that reads back to the same float; the
contract asks for >= 12 significant digits), NaN and None as empty cells, dates as ISO
text, one line per row.
"""
import csv
import datetime as _dt
import io
import math
import os
import sys
import tempfile
import threading
from pathlib import Path

import numpy as np

from .constants import days_from_t
from .core.elements import elements_from_state

PROPAGATE_COLUMNS = ["phi", "t", "r", "u", "k", "e", "omega_deg", "f", "psi", "r_au", "t_days"]
RESULT_COLUMNS = ["case", "status", "objective", "angle_deg", "eta", "zeta", "xi", "epsilon", "alpha",
                  "f0", "e0", "omega0_deg", "phi_end", "revs", "t_end", "t_days", "r_end", "miss",
                  "miss_numeric", "solve_ms"]

# planet-target rows: the frame that ran ('3-D' or 'planar') and the heliocentric J2000 ecliptic
# arrival position [AU] (of the refined trajectory where refined), written after arrival_jd
ARRIVAL_STATE_COLUMNS = ["frame", "x_end_au", "y_end_au", "z_end_au"]
FRAME_3D, FRAME_PLANAR = "3-D", "planar"          # the `frame` column's values


def trajectory_frame(traj, r0_au=1.0):
    """The contract's propagate table for a Trajectory (osculating e, omega, f from the
    state), plus extension columns du_dphi, valid (inside the method's domain) and any
    per-point extras (e.g. mass_kg)."""
    import pandas as pd        # here: a scan worker never builds a table (0.34 s of its start-up)
    f, e, om = elements_from_state(traj.u, traj.du, traj.k, traj.phi)
    df = pd.DataFrame({
        "phi": traj.phi, "t": traj.t, "r": 1.0 / traj.u, "u": traj.u, "k": traj.k, "e": e,
        "omega_deg": np.degrees(om), "f": f, "psi": traj.psi,
        "r_au": r0_au / traj.u, "t_days": days_from_t(traj.t, r0_au),
    })
    df["du_dphi"] = traj.du
    df = df + 0.0   # no "-0" in the table
    df["valid"] = traj.valid if traj.valid is not None else True
    for key, val in (traj.extra or {}).items():
        if isinstance(val, np.ndarray) and val.shape == traj.phi.shape:
            df[key] = val
    return df


def write_csv(df, path=None):
    """Write a DataFrame as CSV: to stdout if path is None or '-', else atomically
    (temporary file in the same directory, fsync, rename), so a reader never sees a
    half-written file."""
    text = csv_text(df.to_dict("records"), list(df.columns))
    if path is None or str(path) == "-":
        sys.stdout.write(text)
        return
    write_atomic(path, text)


def _fsync_dir(d):
    """fsync a directory so that a rename in it is durable (best effort)."""
    try:
        fd = os.open(d, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


_UMASK_LOCK = threading.Lock()


def _umask():
    """The process umask (read without changing it for more than an instant)."""
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def temp_beside(path, suffix=".tmp"):
    """(fd, name) of a new temporary file in the folder of `path` (created if needed) whose
    mode honours the umask (0o666 & ~umask, as open() would give; mkstemp alone gives
    0o600), for a write-and-rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
    except BaseException:
        os.close(fd)
        os.unlink(tmp)
        raise
    return fd, tmp


def write_atomic(path, text):
    """Replace `path` with `text` atomically: a temporary file in the same directory,
    fsync, os.replace, fsync of the directory. A reader (or a SIGKILL at any instant)
    sees the old or the new complete file, never a torn one. `text` may also be a callable
    that writes the content to the open text file it is given (streamed, never held whole)."""
    path = Path(path)
    fd, tmp = temp_beside(path)
    try:
        with os.fdopen(fd, "w", newline="") as fh:
            if callable(text):
                text(fh)
            else:
                fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


def iso(d):
    """ISO text of a date, or of a datetime (date only when at midnight)."""
    if isinstance(d, _dt.datetime):
        return d.date().isoformat() if d.time() == _dt.time(0) and d.tzinfo is None else d.isoformat()
    return d.isoformat()


def cell(v):
    """One CSV cell: floats by repr (exact), NaN and None empty, dates ISO, one line."""
    if v is None:
        return ""
    if hasattr(v, "item") and callable(v.item) and not isinstance(v, (str, bytes)):
        try:
            v = v.item()
        except (ValueError, TypeError):
            pass
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        return "" if math.isnan(v) else repr(v)   # empty like `astral optimize` (pandas: NaN)
    if isinstance(v, (_dt.date, _dt.datetime)):
        return iso(v)
    s = v if isinstance(v, str) else str(v)
    return s.replace("\r\n", " ").replace("\n", " ").replace("\r", " ")


def order_columns(columns, scanned=()):
    """Column order (contract: scans add the scanned columns first): scanned keys
    (departure, grid keys), arrival, then the contract's columns from `case` on, extras
    (ARRIVAL_STATE_COLUMNS right after arrival_jd), message."""
    cols = list(dict.fromkeys(columns))
    known = set(RESULT_COLUMNS) | {"message", "arrival"} | set(scanned)
    head = [c for c in scanned if c in cols and c != "case"]
    if "arrival" in cols and "arrival" not in head:
        head.append("arrival")
    head += [c for c in RESULT_COLUMNS if c in cols and c not in head]
    extras = [c for c in cols if c not in known and c not in head]
    if "arrival_jd" in extras:       # planet targets: the arrival state beside its epoch (contract)
        beside = [c for c in ARRIVAL_STATE_COLUMNS if c in extras]
        extras = [c for c in extras if c not in beside]
        at = extras.index("arrival_jd") + 1
        extras[at:at] = beside
    return head + extras + (["message"] if "message" in cols else [])


def number(row, key):
    """A row's cell as a finite float (a CSV string or a number), or None where it is missing,
    empty, not a number, or not finite -- the reading back of `cell`."""
    try:
        v = float(row.get(key))
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def csv_record(values):
    """One CSV record (strings) as csv_text writes it: csv.writer, newline terminated."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(values)
    return buf.getvalue()


def csv_text(rows, columns):
    """Rows (mappings) -> CSV text with a header line; cells by `cell`, records by csv_record."""
    return "".join([csv_record(columns)] + [csv_record([cell(r.get(c)) for c in columns]) for r in rows])
