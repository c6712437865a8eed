"""Scan cases: a validated scan scenario -> per-case scenarios (departure dates x grid x
zip), each with a stable id. See astral.scan for the expansion rules."""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
from collections.abc import Mapping
from typing import Any

from ..tables import iso as _iso
from .dates import departure_dates
from .dotted import EXCLUSIVE, _canon, _set_dotted  # noqa: F401 -- EXCLUSIVE: astral.scan exports it



@dataclasses.dataclass(frozen=True, slots=True)
class Case:
    """One scan case: stable ``id``, position ``index``, ``scanned`` values. Its per-case
    scenario is not stored: ``scenario`` builds it on demand from the scan's shared base mapping
    and the case's items (dotted key, value), in order, so a scan of 10^6 cases holds 10^6
    small records, never 10^6 scenarios. A record keeps the scan's shared key tuple, its grid
    point's value tuple (shared by the point's departure dates) and its date: ~0.2 KB per case
    (measured in tests/test_scan.py; 0.63 KB with a dict of scanned values and a tuple of
    pairs per case). The scenario is what a solver receives (it validates it; the load-time
    checks have validated every grid x zip combination and the dates' range)."""
    id: str
    index: int
    base: dict = dataclasses.field(compare=False, hash=False, repr=False)
    keys: tuple = dataclasses.field(default=(), compare=False, hash=False, repr=False)
    values: tuple = dataclasses.field(default=(), compare=False, hash=False, repr=False)
    date: Any = dataclasses.field(default=None, compare=False, hash=False, repr=False)   # scan.departure's
    date_first: bool = dataclasses.field(default=False, compare=False, hash=False, repr=False)

    @property
    def items(self) -> tuple:
        """(dotted key, value) pairs in the order they are applied (scan.departure's date as
        departure.date)."""
        its = tuple(zip(self.keys, self.values))
        if self.date is None:
            return its
        dep = (("departure.date", self.date),)
        return dep + its if self.date_first else its + dep

    @property
    def scanned(self) -> dict:
        """The scanned values by column name: ``departure`` (ISO date) first when the scan has
        departure dates, then the grid and zip keys."""
        out: dict[str, Any] = {} if self.date is None else {"departure": _iso(self.date)}
        out.update(zip(self.keys, self.values))
        return out

    @property
    def scenario(self) -> dict:
        """The per-case scenario mapping (a fresh top-level mapping; the sections no item sets
        are shared with the other cases: read them, do not mutate them)."""
        sc = dict(self.base)
        for k, v in self.items:
            _set_dotted(sc, k, v)
        return sc


_JSON = {"sort_keys": True, "separators": (",", ":"), "allow_nan": True}


def canonical_json(scenario: Mapping) -> str:
    """Canonical JSON of a per-case scenario (sorted keys, no whitespace) -> str."""
    return json.dumps(_canon(scenario), **_JSON)


def case_id(scenario: Mapping) -> str:
    """Stable 16-hex id of a per-case scenario (ignores name, description, scan)."""
    body = {k: v for k, v in scenario.items() if k not in ("name", "description", "scan")}
    return hashlib.sha1(canonical_json(body).encode("utf-8")).hexdigest()[:16]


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
    unknown = set(scan) - {"departure", "arrival", "grid", "zip", "chunk_size"}   # chunk_size: executor option
    if unknown:
        raise ValueError(f"scan: unknown key(s) {sorted(unknown)}; allowed: departure, arrival, grid, zip, chunk_size")
    gkeys, gvals = _factor(_with_arrivals(scan), "grid")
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
    seen: dict[bytes, int] = {}      # sha1 of a grid point's id text -> its first case
    cbase = _canon({k: v for k, v in base.items() if k not in ("name", "description", "scan")})
    # canonical JSON (as canonical_json) with the sections no case changes encoded once
    tops = {k.split(".", 1)[0] for k in keys} | ({"departure"} if dates[0] is not None else set())
    enc = json.JSONEncoder(**_JSON).encode
    fixed = {k: enc(v) for k, v in cbase.items() if k not in tops}

    def encode(body):
        return "{" + ",".join(f"{enc(k)}:{fixed[k] if k in fixed else enc(body[k])}"
                              for k in sorted(body)) + "}"

    keys = tuple(keys)
    for g, z in itertools.product(gvals, zvals):
        # one grid x zip point: its id text built once (on the canonical base, copy on write),
        # the dates put in per case (ids as case_id)
        values = g + z
        items = tuple(zip(keys, values))
        body = dict(cbase)
        for k, v in items:
            _set_dotted(body, k, _canon(v))
        if dates[0] is not None:
            dep = body.get("departure")
            body["departure"] = dict(dep if isinstance(dep, dict) else {}, date=_DATE_SLOT)
        template = encode(body)
        digest = hashlib.sha1(template.encode("utf-8")).digest()
        if digest in seen:
            raise ValueError(f"scan: cases {seen[digest]} and {len(cases)} are identical "
                             f"(repeated values in scan.grid/zip/departure?)")
        seen[digest] = len(cases)
        if dates[0] is not None and template.count(_DATE_JSON) != 1:
            return _expand_plain(base, keys, gvals, zvals, dates)
        for d in dates:
            text = template if d is None else template.replace(_DATE_JSON, json.dumps(_iso(d)))
            cid = hashlib.sha1(text.encode("utf-8")).hexdigest()[:16]
            cases.append(Case(cid, len(cases), base, keys, values, d))
    return cases


def _with_arrivals(scan: Mapping) -> Any:
    """scan.grid with scan.arrival's dates as its last key, target.arrival: scan.arrival is
    scan.grid: {target.arrival: [the dates]} (the same cases, ids and order)."""
    grid = scan.get("grid")
    if "arrival" not in scan:
        return grid
    if "target.arrival" in (grid or {}):
        raise ValueError("scan: target.arrival is scanned twice (scan.arrival and scan.grid)")
    return {**(grid or {}), "target.arrival": departure_dates(scan["arrival"], "arrival")}


_DATE_SLOT = "\x00astral: the departure date of each case\x00"
_DATE_JSON = json.dumps(_DATE_SLOT)


def _expand_plain(base, keys, gvals, zvals, dates):
    """expand_cases with the id of each case's full scenario (when `departure` itself is a
    scanned key)."""
    cases: list[Case] = []
    seen: dict[str, int] = {}
    keys = tuple(keys)
    for g, z in itertools.product(gvals, zvals):
        for d in dates:
            c = Case("", len(cases), base, keys, g + z, d, True)
            cid = case_id(c.scenario)
            if cid in seen:
                raise ValueError(f"scan: cases {seen[cid]} and {len(cases)} are identical "
                                 f"(repeated values in scan.grid/zip/departure?)")
            seen[cid] = len(cases)
            cases.append(dataclasses.replace(c, id=cid))
    return cases


def scan_cases(sc):
    """The cases of a validated scan Scenario, as light records (Case.scenario is built on
    demand, and validated by the solver that receives it). Every grid x zip combination is
    validated before anything runs by the load-time checks (astral.scenario.checks, run here
    when `sc` does not come from astral.scenario.load), and the dates lie in scan.departure's
    validated start .. stop: a value out of range is bad input naming the scanned key and the
    case (ScenarioError)."""
    from ..errors import ScenarioError
    from .checks import check_scenario
    if sc.model.scan is None:
        raise ScenarioError(sc.path, [("scan", "a scan needs a scan section (departure dates and/or grid)")])
    if sc.n_cases is None:
        sc.n_cases = check_scenario(sc, max_cases=None)
    raw = dict(sc.raw)
    if sc.model.scan.departure is not None and "departure" not in raw:
        raw["departure"] = {"body": "earth", "date": sc.model.scan.departure.start}
    try:
        return expand_cases(raw)
    except ValueError as exc:   # e.g. repeated grid values -> identical cases: bad input, exit 2
        raise ScenarioError(sc.path, [("scan", str(exc))]) from None
