"""The checks of a scenario's time of flight (ScenarioModel's validator): target.days and
target.arrival where they mean something, min_vinf with a launch, and the arrival dates of a
scan (scan.arrival, scan.grid: {target.arrival: [...]}). Each takes the validated model tree and
returns (key, message) problems."""
from __future__ import annotations

MAX_DAYS = 36500     # the longest time of flight (target.days, max_days, target.arrival) [days]


def _times_given(tg):
    """The fixed-time keys a target gives itself, of target.days and target.point.t_days."""
    return [k for k, v in (("target.days", tg.days), ("target.point.t_days", tg.point and tg.point.t_days))
            if v is not None]


def _scan_arrival_problems(m):
    """(key, message) of scan.arrival (the arrival dates scanned): a planet or point target, the
    arrival not also given (target.arrival) or scanned (scan.grid / scan.zip), no other fixed time
    of flight beside it, and an arrival after the first departure date (each case's own flight time
    -- max_days, at most MAX_DAYS, a pair arriving before it departs -- is checked as the grid
    form's: astral.scenario.checks)."""
    sa, tg, sd = m.scan.arrival, m.target, m.scan.departure
    if tg is None or (tg.body is None and tg.point is None):
        return [("scan.arrival", "arrival dates go with a planet (target.body) or a point (target.point) target")]
    if tg.arrival is not None:
        return [("scan.arrival", "target.arrival is given and also scanned here: give it once")]
    scanned = set(m.scan.grid) | set(m.scan.zip)
    if "target.arrival" in scanned:
        where = "scan.grid" if "target.arrival" in m.scan.grid else "scan.zip"
        return [("scan.arrival", f"target.arrival is scanned twice (scan.arrival and {where})")]
    fixed = [k for k in ("target.days", "target.point.t_days") if k in scanned or k in _times_given(tg)]
    if fixed:
        return [("scan.arrival", f"the arrival dates fix the time of flight: do not give {fixed[0]} beside them")]
    first = sd.start if sd is not None else (m.departure.date if m.departure is not None else None)
    if first is None:
        return [("scan.arrival", "arrival dates need departure dates (scan.departure) or a departure date")]
    if sa.stop <= first:
        return [("scan.arrival", f"every arrival date (up to stop = {sa.stop}) is on or before the "
                 f"first departure date ({first}): no case arrives after it departs")]
    return []


def _fixed_time_problems(m):
    """(key, message) of a fixed time of flight (target.days, or target.arrival: arrival -
    departure.date) and of min_vinf, used where they mean nothing."""
    out, tg, opt = [], m.target, m.optimize
    given = [k for k in ("days", "arrival") if tg is not None and getattr(tg, k) is not None]
    for k in given:
        key, what = f"target.{k}", {"days": "a fixed time of flight", "arrival": "a fixed arrival date"}[k]
        if tg.radius is not None or tg.orbit is not None:
            out.append((key, f"{what} goes with a planet (target.body) or a point (target.point) target, "
                        "not with target.radius / target.orbit"))
        others = [o for o in _times_given(tg) if o != key]
        if others:
            out.append((key, f"give the time of flight once: {key} or {others[0]}, not both"))
    if "arrival" in given and not out:
        out += _arrival_problems(m)
    elif given == ["days"] and tg.max_days is not None and tg.max_days < tg.days:
        out.append(("target.max_days", f"{tg.max_days:g} is below the fixed time of flight target.days "
                    f"= {tg.days:g}"))
    if opt is not None and opt.objective == "min_vinf":
        if m.departure is None and (m.scan is None or m.scan.departure is None):
            out.append(("optimize.objective", "min_vinf (the smallest launch excess speed) needs a departure "
                        "section (a launch)"))
        elif tg is not None and tg.body is None:
            out.append(("optimize.objective", "min_vinf (the smallest launch excess speed) goes with a planet "
                        "target (target.body) and a departure section"))
    return out


def _arrival_problems(m):
    """(key, message) of target.arrival's dates: a departure date before it (the departure
    section's, or every date of scan.departure), at most MAX_DAYS of flight, max_days not below
    the longest flight, target.days not scanned beside it."""
    tg = m.target
    sd = m.scan.departure if m.scan is not None else None
    if sd is not None:
        last, where = sd.stop, "the last departure date scan.departure.stop"
    elif m.departure is not None:
        last, where = m.departure.date, "the departure date departure.date"
    else:
        return [("target.arrival", "a fixed arrival date needs a departure date (a departure section or "
                 "scan.departure)")]
    if tg.arrival <= last:
        return [("target.arrival", f"{tg.arrival} is not after {where} ({last})")]
    scanned = set(m.scan.grid) | set(m.scan.zip) if m.scan is not None else set()
    if "target.arrival" in scanned:
        where = "scan.grid" if "target.arrival" in m.scan.grid else "scan.zip"
        return [(where, "target.arrival is given and also scanned here: give it once")]
    if "target.days" in scanned:
        return [("target.arrival", "target.arrival fixes the time of flight: do not scan target.days with it")]
    longest = (tg.arrival - (sd.start if sd is not None else m.departure.date)).days
    if longest > MAX_DAYS:
        return [("target.arrival", f"{tg.arrival} is {longest} days after the {'first ' if sd is not None else ''}"
                 f"departure date: the time of flight is at most {MAX_DAYS} days (as target.days)")]
    if tg.max_days is not None and tg.max_days < longest:
        return [("target.max_days", f"{tg.max_days:g} is below the {'longest ' if sd is not None else ''}"
                 f"fixed time of flight, {longest} days to target.arrival")]
    return []
