"""Scan dates: a {start, stop, step_days} range (or a list) of departure or arrival dates ->
the list of dates, the one implementation astral.scenario.expand and .checks share."""
from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Mapping
from typing import Any


def _to_datetime(v: Any, key: str, name: str = "departure") -> _dt.datetime:
    """A YAML date (date, datetime or ISO string) -> naive datetime."""
    if isinstance(v, _dt.datetime):
        return v
    if isinstance(v, _dt.date):
        return _dt.datetime(v.year, v.month, v.day)
    if isinstance(v, str):
        try:
            return _dt.datetime.fromisoformat(v.strip())
        except ValueError:
            pass
    raise ValueError(f"scan.{name}.{key}: expected an ISO date (YYYY-MM-DD), got {v!r}")


def _as_date_value(t: _dt.datetime) -> _dt.date | _dt.datetime:
    """datetime at midnight -> date; otherwise unchanged."""
    return t.date() if t.time() == _dt.time(0) else t


def departure_dates(spec: Any, name: str = "departure") -> list:
    """``scan.departure`` (or ``scan.arrival``: name) ({start, stop, step_days} or a list) -> list of dates."""
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError(f"scan.{name}: the list of dates is empty")
        return [_as_date_value(_to_datetime(v, f"[{i}]", name)) for i, v in enumerate(spec)]
    if not isinstance(spec, Mapping):
        raise ValueError(f"scan.{name}: expected {{start, stop, step_days}} or a list of dates")
    missing = [k for k in ("start", "stop", "step_days") if k not in spec]
    if missing:
        raise ValueError(f"scan.{name}: missing {', '.join(missing)}")
    start, stop = _to_datetime(spec["start"], "start", name), _to_datetime(spec["stop"], "stop", name)
    step = spec["step_days"]
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not step > 0 or not math.isfinite(step):
        raise ValueError(f"scan.{name}.step_days: expected a number > 0, got {step!r}")
    if stop < start:
        raise ValueError(f"scan.{name}: stop is before start")
    out, k = [], 0
    while True:   # stop inclusive when hit exactly (k*step computed afresh: no drift)
        t = start + _dt.timedelta(days=k * step)
        if t > stop:
            break
        out.append(_as_date_value(t))
        k += 1
    return out
