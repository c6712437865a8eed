"""What a run would refuse, checked when a file is loaded (astral.scenario.load), so that
`validate`, `optimize`, `scan` and `plot` refuse the same files with the same messages:

* the scan's expansion: the number of cases (dates x grid x zip, counted without building
  them) against a cap (MAX_CASES unless the caller gives another: `--max-cases N`),
  repeated grid/zip values, and every grid/zip value validated as part of a scenario,
  each value alone first (the clearest message) then every grid x zip combination,
  streamed (one scenario at a time, never the list of cases);
* the optimize section's buildability: the `optimize.vary` names and the `optimize.bounds`
  keys, by the optimizer's own rules (astral.optimize.shape: shape_of, _free_keys), for
  each distinct optimize setup the scan produces.
"""
from __future__ import annotations

import itertools
import json
import math

from ..errors import OptimizeInputError, ScenarioError
from .dates import departure_dates
from .dotted import _canon, _set_dotted
from ..yamlread import EXCERPT, excerpt

#: scans with more cases than this need an explicit larger cap (astral scan --max-cases N)
MAX_CASES = 1_000_000
MAX_PROBLEMS = 20


def case_count(model):
    """(cases, dates, grid points, zip tuples) of a validated ScenarioModel's scan, computed
    from the lengths alone; (1, 1, 1, 1) without a scan."""
    scan = model.scan
    if scan is None:
        return 1, 1, 1, 1
    dates = 1
    if scan.departure is not None:
        d = scan.departure
        dates = (d.stop - d.start).days // int(d.step_days) + 1
    grid = math.prod(len(v) for v in scan.grid.values()) * len(arrival_dates(scan))
    zipped = len(next(iter(scan.zip.values()))) if scan.zip else 1
    return dates * grid * zipped, dates, grid, zipped


def arrival_dates(scan):
    """scan.arrival's dates (a validated ScanSection's; [None]: no arrival scan), by the one date
    range (dates.departure_dates)."""
    a = scan.arrival
    if a is None:
        return [None]
    return departure_dates({"start": a.start, "stop": a.stop, "step_days": a.step_days}, "arrival")


def _key(v):
    return json.dumps(_canon(v), sort_keys=True)


def _repeats(scan):
    out = []
    for k, vals in scan.grid.items():
        seen = {}
        for i, v in enumerate(vals):
            j = seen.setdefault(_key(v), i)
            if j != i:
                out.append((f"scan.grid.{k}", f"the value {excerpt(v)} is repeated ([{j}] and [{i}]): "
                                              "two identical cases"))
                break
    if scan.zip:
        seen = {}
        for i, tup in enumerate(zip(*scan.zip.values())):
            j = seen.setdefault(_key(list(tup)), i)
            if j != i:
                out.append(("scan.zip", f"the tuples [{j}] and [{i}] are the same: two identical cases"))
                break
    return out


def _base(sc):
    """The per-case base mapping of a scan scenario (as astral.scenario.expand.scan_cases)."""
    raw = {k: v for k, v in sc.raw.items() if k != "scan"}
    if sc.model.scan.departure is not None:
        dep = dict(raw.get("departure") or {"body": "earth"})
        dep["date"] = sc.model.scan.departure.start
        raw["departure"] = dep
    return raw


def _with(base, items):
    d = dict(base)
    for k, v in items:
        _set_dotted(d, k, v)        # copy on write: base is shared, never changed
    return d


def check_scenario(sc, max_cases=MAX_CASES):
    """Raise ScenarioError with every problem the run would meet; returns the case count
    (None without a scan)."""
    from .validate import validate_mapping
    problems = []
    n_cases = None
    setups = {_opt_key(sc): sc} if sc.model.optimize is not None else {}
    scan = sc.model.scan
    if scan is not None:
        n_cases, dates, grid, zipped = case_count(sc.model)
        problems += _repeats(scan)
        keys = list(scan.grid) + list(scan.zip)
        if scan.departure is not None and "departure.date" in keys:
            problems.append(("scan", "departure.date is scanned twice (scan.departure and scan.grid/zip)"))
        if max_cases is not None and n_cases > max_cases:
            problems.append(("scan", f"{n_cases} cases ({dates} dates x {grid} grid points x {zipped} zip "
                                     f"tuples) is more than the limit of {max_cases}; give --max-cases "
                                     f"{n_cases} to run it"))
        if problems:
            raise ScenarioError(sc.path, problems)
        base = _base(sc)
        factors = [[(k, v) for v in vals] for k, vals in scan.grid.items()]
        if scan.arrival is not None:         # scan.arrival: scan.grid's last key target.arrival (expand)
            factors.append([("target.arrival", d) for d in arrival_dates(scan)])
        if scan.zip:
            factors.append([list(zip(scan.zip, tup)) for tup in zip(*scan.zip.values())])

        found = {}        # (key, message) -> the cases it was found in (first one, count)

        def one(items, width):
            """Validate a combination; its problems are noted with the case (values quoted up
            to `width` characters)."""
            try:
                return validate_mapping(_with(base, items), sc.path)
            except ScenarioError as exc:
                for pm in exc.problems:
                    if pm in found:
                        found[pm][1] += 1
                    else:
                        found[pm] = [", ".join(f"{k}={excerpt(v, width)}" for k, v in items), 1]
                        problems.append(pm)
            except ValueError as exc:    # a dotted key that cannot be set
                problems.append(("scan", str(exc)))
            return None

        def flush():
            out = []
            for k, m in problems:
                where, n = found.get((k, m), (None, 0))
                more = f" and {n - 1} more cases" if n > 1 else ""
                out.append((k, m if where is None else f"{m} (in the case {where}{more})"))
            raise ScenarioError(sc.path, out)

        for f in factors:                # each value alone: the clearest message
            for i, item in enumerate(f):
                items = item if isinstance(item, list) else [item]
                one(items, EXCERPT)
                if len(problems) >= MAX_PROBLEMS:
                    flush()
        if problems:
            flush()
        setups, seen = {}, set()
        for combo in itertools.product(*factors):     # every combination, streamed
            items = [it for part in combo for it in (part if isinstance(part, list) else [part])]
            s = one(items, 30)
            if s is not None and sc.model.optimize is not None:
                # _opt_key's inputs come from these sections alone: combinations that scan none
                # of them share the setup (one optimize check, not one per combination)
                rel = tuple((k, _key(v)) for k, v in items if k.split(".", 1)[0] in _OPT_SECTIONS)
                if rel not in seen:
                    seen.add(rel)
                    setups.setdefault(_opt_key(s), s)
            if len(problems) >= MAX_PROBLEMS:
                break
        if problems:
            flush()
    if sc.model.optimize is not None and sc.model.target is not None:
        for s in setups.values():
            problems += [p for p in optimize_problems(s) if p not in problems]
        if problems:
            raise ScenarioError(sc.path, problems)
    return n_cases


#: the sections _opt_key reads (the optimize section is validated from its own keys alone)
_OPT_SECTIONS = ("optimize", "departure", "thrust")


def _opt_key(s):
    """What the optimizer's variable checks depend on."""
    m = s.model
    return (_key(m.optimize.model_dump()) if m.optimize else None, m.departure is None,
            tuple(a.coast for a in m.thrust.arcs) if m.thrust.arcs else None)


def optimize_problems(s):
    """(key, message) problems of a Scenario's optimize.vary and optimize.bounds, by the
    optimizer's own rules (no second list of names here)."""
    from ..optimize.shape import _arc_kinds, _free_keys, shape_of
    out = []
    try:
        shape_of(s)
    except OptimizeInputError as exc:
        out.append((exc.key, str(exc)))
    m = s.model
    kinds = _arc_kinds(m)
    for name in m.optimize.bounds:
        probe = m.model_copy(update={"optimize": m.optimize.model_copy(update={"vary": [name]})})
        try:
            _free_keys(probe, kinds)
        except OptimizeInputError as exc:
            out.append((f"optimize.bounds.{name}", str(exc)))
    return out
