"""Scan cases: a validated scan scenario -> per-case scenarios (departure dates x grid x
zip), each with a stable id. See astral.scan for the expansion rules."""
from __future__ import annotations

import copy
import dataclasses
import datetime as _dt
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from typing import Any

from ..tables import iso as _iso
from .schema import exclusive_paths

EXCLUSIVE = exclusive_paths()


@dataclasses.dataclass(frozen=True)
class Case:
    """One scan case: stable ``id``, position ``index``, ``scanned`` values, full scenario."""
    id: str
    index: int
    scanned: dict = dataclasses.field(compare=False, hash=False)
    scenario: dict = dataclasses.field(compare=False, hash=False, repr=False)
    validated: Any = dataclasses.field(default=None, compare=False, hash=False, repr=False)

    @property
    def payload(self):
        """What a solver receives: the validated Scenario when there is one, else the mapping."""
        return self.scenario if self.validated is None else self.validated


def _canon(obj: Any) -> Any:
    """JSON-ready canonical form: dates -> ISO, numbers -> float, tuples -> lists."""
    if isinstance(obj, Mapping):
        return {str(k): _canon(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canon(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (_dt.date, _dt.datetime)):
        return _iso(obj)
    if hasattr(obj, "item") and callable(obj.item):   # numpy scalar
        return _canon(obj.item())
    if isinstance(obj, (int, float)):
        return float(obj)
    return str(obj)


def canonical_json(scenario: Mapping) -> str:
    """Canonical JSON of a per-case scenario (sorted keys, no whitespace) -> str."""
    return json.dumps(_canon(scenario), sort_keys=True, separators=(",", ":"), allow_nan=True)


def case_id(scenario: Mapping) -> str:
    """Stable 16-hex id of a per-case scenario (ignores name, description, scan)."""
    body = {k: v for k, v in scenario.items() if k not in ("name", "description", "scan")}
    return hashlib.sha1(canonical_json(body).encode("utf-8")).hexdigest()[:16]


def _to_datetime(v: Any, key: str) -> _dt.datetime:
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
    raise ValueError(f"scan.departure.{key}: expected an ISO date (YYYY-MM-DD), got {v!r}")


def _as_date_value(t: _dt.datetime) -> _dt.date | _dt.datetime:
    """datetime at midnight -> date; otherwise unchanged."""
    return t.date() if t.time() == _dt.time(0) else t


def departure_dates(spec: Any) -> list:
    """``scan.departure`` ({start, stop, step_days} or a list) -> list of dates."""
    if isinstance(spec, (list, tuple)):
        if not spec:
            raise ValueError("scan.departure: the list of dates is empty")
        return [_as_date_value(_to_datetime(v, f"[{i}]")) for i, v in enumerate(spec)]
    if not isinstance(spec, Mapping):
        raise ValueError("scan.departure: expected {start, stop, step_days} or a list of dates")
    missing = [k for k in ("start", "stop", "step_days") if k not in spec]
    if missing:
        raise ValueError(f"scan.departure: missing {', '.join(missing)}")
    start, stop = _to_datetime(spec["start"], "start"), _to_datetime(spec["stop"], "stop")
    step = spec["step_days"]
    if isinstance(step, bool) or not isinstance(step, (int, float)) or not step > 0 or not math.isfinite(step):
        raise ValueError(f"scan.departure.step_days: expected a number > 0, got {step!r}")
    if stop < start:
        raise ValueError("scan.departure: stop is before start")
    out, k = [], 0
    while True:   # stop inclusive when hit exactly (k*step computed afresh: no drift)
        t = start + _dt.timedelta(days=k * step)
        if t > stop:
            break
        out.append(_as_date_value(t))
        k += 1
    return out


def _set_dotted(tree: dict, dotted: str, value: Any) -> None:
    """Set ``tree[a][b]... = value`` for ``dotted = 'a.b...'`` (creates mappings)."""
    parts = dotted.split(".")
    if not all(parts):
        raise ValueError(f"scan: bad key {dotted!r}")
    node: Any = tree
    for i, p in enumerate(parts[:-1]):
        if isinstance(node, list):
            node = node[int(p)]
            continue
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        elif not isinstance(nxt, (dict, list)):
            raise ValueError(f"scan: cannot set {dotted!r}: {'.'.join(parts[:i + 1])} is not a mapping")
        node = nxt
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
        return
    node[last] = value
    for other in EXCLUSIVE.get(dotted, ()):
        if other.rsplit(".", 1)[0] == dotted.rsplit(".", 1)[0]:
            node.pop(other.rsplit(".", 1)[1], None)


def _factor(section: Any, name: str) -> tuple[list[str], list[tuple]]:
    """``scan.grid`` / ``scan.zip`` mapping -> (keys, list of value tuples)."""
    if section is None:
        return [], [()]
    if not isinstance(section, Mapping):
        raise ValueError(f"scan.{name}: expected a mapping of dotted keys to lists")
    keys = [str(k) for k in section]
    lists = []
    for k in keys:
        v = section[k]
        v = list(v) if isinstance(v, (list, tuple)) else [v]
        if not v:
            raise ValueError(f"scan.{name}.{k}: the list of values is empty")
        lists.append(v)
    if name == "grid":
        return keys, list(itertools.product(*lists))
    lengths = {len(v) for v in lists}
    if len(lengths) > 1:
        raise ValueError("scan.zip: all lists must have the same length, got "
                         + ", ".join(f"{k}: {len(v)}" for k, v in zip(keys, lists)))
    return keys, list(zip(*lists))


def expand_cases(scenario: Mapping) -> list[Case]:
    """Validated scenario mapping -> list of Case (grid x zip outer, dates inner)."""
    scan = scenario.get("scan") or {}
    base = copy.deepcopy({k: v for k, v in scenario.items() if k != "scan"})
    unknown = set(scan) - {"departure", "grid", "zip", "chunk_size"}   # chunk_size: executor option
    if unknown:
        raise ValueError(f"scan: unknown key(s) {sorted(unknown)}; allowed: departure, grid, zip, chunk_size")
    gkeys, gvals = _factor(scan.get("grid"), "grid")
    zkeys, zvals = _factor(scan.get("zip"), "zip")
    both = set(gkeys) & set(zkeys)
    if both:
        raise ValueError(f"scan: key(s) {sorted(both)} are in both grid and zip")
    if "departure.date" in gkeys or "departure.date" in zkeys:
        if "departure" in scan:
            raise ValueError("scan: departure.date is scanned twice (scan.departure and grid/zip)")
    dates = departure_dates(scan["departure"]) if "departure" in scan else [None]
    keys = gkeys + zkeys
    if "departure" in keys:           # a whole departure mapping scanned: the plain way
        return _expand_plain(base, keys, gvals, zvals, dates)
    cases: list[Case] = []
    seen: dict[str, int] = {}
    for g, z in itertools.product(gvals, zvals):
        # one grid x zip point: its mapping and id text built once, the dates put in per case
        # (cases of one point share their sections but for `departure`; ids as case_id)
        combo = copy.deepcopy(base)
        scanned0: dict[str, Any] = {}
        for k, v in zip(keys, g + z):
            _set_dotted(combo, k, copy.deepcopy(v))
            scanned0[k] = v
        body = {k: v for k, v in combo.items() if k not in ("name", "description", "scan")}
        if dates[0] is not None:
            dep = body.get("departure")
            body["departure"] = dict(dep if isinstance(dep, dict) else {}, date=_DATE_SLOT)
        template = canonical_json(body)
        if template in seen:
            raise ValueError(f"scan: cases {seen[template]} and {len(cases)} are identical "
                             f"(repeated values in scan.grid/zip/departure?)")
        seen[template] = len(cases)
        if dates[0] is not None and template.count(_DATE_JSON) != 1:
            return _expand_plain(base, keys, gvals, zvals, dates)
        for d in dates:
            if d is None:
                sc, scanned = combo, dict(scanned0)
                text = template
            else:
                sc = dict(combo)
                dep = combo.get("departure")
                sc["departure"] = dict(dep if isinstance(dep, dict) else {}, date=d)
                scanned = {"departure": _iso(d), **scanned0}
                text = template.replace(_DATE_JSON, json.dumps(_iso(d)))
            cid = hashlib.sha1(text.encode("utf-8")).hexdigest()[:16]
            cases.append(Case(cid, len(cases), scanned, sc))
    return cases


_DATE_SLOT = "\x00astral: the departure date of each case\x00"
_DATE_JSON = json.dumps(_DATE_SLOT)


def _expand_plain(base, keys, gvals, zvals, dates):
    """expand_cases one full copy per case (when `departure` itself is a scanned key)."""
    cases: list[Case] = []
    seen: dict[str, int] = {}
    for g, z in itertools.product(gvals, zvals):
        for d in dates:
            sc = copy.deepcopy(base)
            scanned: dict[str, Any] = {}
            if d is not None:
                dep = sc.get("departure")
                if not isinstance(dep, dict):
                    dep = sc["departure"] = {}
                dep["date"] = d
                scanned["departure"] = _iso(d)
            for k, v in zip(keys, g + z):
                _set_dotted(sc, k, copy.deepcopy(v))
                scanned[k] = v
            cid = case_id(sc)
            if cid in seen:
                raise ValueError(f"scan: cases {seen[cid]} and {len(cases)} are identical "
                                 f"(repeated values in scan.grid/zip/departure?)")
            seen[cid] = len(cases)
            cases.append(Case(cid, len(cases), scanned, sc))
    return cases


def scan_cases(sc, max_problems=20):
    """The cases of a validated scan Scenario, each validated once (Case.validated): a grid
    value out of range is bad input naming the scanned key and the case (ScenarioError),
    before anything runs."""
    from ..errors import ScenarioError
    from .validate import validate_mapping
    if sc.model.scan is None:
        raise ScenarioError(sc.path, [("scan", "a scan needs a scan section (departure dates and/or grid)")])
    raw = dict(sc.raw)
    if sc.model.scan.departure is not None and "departure" not in raw:
        raw["departure"] = {"body": "earth", "date": sc.model.scan.departure.start}
    try:
        cases = expand_cases(raw)
    except ValueError as exc:   # e.g. repeated grid values -> identical cases: bad input, exit 2
        raise ScenarioError(sc.path, [("scan", str(exc))]) from None
    problems, out = [], []
    point, last = None, None      # the grid x zip point of the last case validated in full
    for c in cases:
        here = tuple((k, _canon(v)) for k, v in c.scanned.items() if k != "departure")
        if last is not None and here == point and "departure" in c.scanned:
            # the same point on another date: only departure.date differs, and every date is
            # inside scan.departure's validated start .. stop
            m = last.model
            model = m.model_copy(update={"departure": m.departure.model_copy(
                update={"date": _to_datetime(c.scenario["departure"]["date"], "date").date()})})
            out.append(dataclasses.replace(c, validated=type(last)(model, c.scenario, sc.path)))
            continue
        try:
            last = validate_mapping(c.scenario, sc.path)
            point = here
            out.append(dataclasses.replace(c, validated=last))
        except ScenarioError as exc:
            last = None
            where = ", ".join(f"{k}={v}" for k, v in c.scanned.items())
            problems += [(k, f"{m} (in the case {where})") for k, m in exc.problems]
            if len(problems) > max_problems:
                break
    if problems:
        raise ScenarioError(sc.path, problems)
    return out
