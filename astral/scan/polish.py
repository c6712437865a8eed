"""The polish pass of a scan of planet targets (a porkchop, a launch window): a case whose answer
is worse than a neighbouring case's -- a worse local optimum, or no solution where a neighbour has
one -- is solved again from the neighbours' optima (CaseSolver.solve_seeded), and the better row
is kept.

Neighbours are the cases one step away along every scanned axis (the scan's grid: each scanned
key's sorted values; 8 in a departure x flight-time map, 2 along a date scan). A case whose value
(the refined objective where refined, +inf without an optimum; smaller is better) is above the
median of its solved neighbours' by more than POLISH_GAIN of it, or that has no solution, is
seeded by its POLISH_SEEDS best neighbours below it. Passes
repeat from the previous pass's table (a patch of worse cells heals from its edge inward), at
most POLISH_PASSES, until one changes nothing. The plan of a pass depends only on the table
before it, so no row depends on chunking, executor or case order. A row keeps which neighbours
were tried on it (column polished_from: case ids) and a row found from a neighbour says so
(column start: 'neighbour <case id>'); a tried pair is not tried again, so a resumed or repeated
scan does not redo the work.

Measured on the 100 x 100 Mars porkchop (benchmarks/reports/porkchop-map.md): 693 of its 9869
optimal cells were above 1.3x the median of their neighbours (3.1x at the median); solved from
their best neighbour's optimum, 12 of 12 sampled ones came down to the neighbours' level, at
0.2-0.4 s each, against 5 of 12 with optimize.multistart: 3 at 1.1-4 s each. The pass over the
whole map: 5.7 min with --workers 2 (the scan 85.5 min), 1301 rows improved, worse local optima
693 -> 0, cells without a solution 131 -> 0."""
from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Callable, Mapping, MutableMapping, Sequence

from ..tables import number

POLISH_GAIN = 0.15    # a case is solved again when its value is above its neighbours' median by this fraction
                      # (the median, not the best neighbour: a map's slope puts a better neighbour next to most
                      # cells -- on the 100 x 100 Mars porkchop the best neighbour is > 15 % below on 1108 of
                      # 9869 cells, the median on 749, every one of them lower after the polish; on a 12 x 9
                      # subgrid of it (18 x 50 days) 69 against 16 cells, 6 of them lower after the polish)
POLISH_MIN = 1e-6     # a row is replaced by one better by more than this (relative): 42 of 1217 rows the first
                      # version replaced (any gain) were the same optimum to 1e-3 (34 of them to 1e-6)
POLISH_SEEDS = 2      # neighbours tried per case and pass (the best ones)
POLISH_PASSES = 12    # passes at most (each ends the loop when it improves nothing): on the 100 x 100 Mars map
                      # 4 passes left 53 cells with an untried better neighbour (51 cells above 1.3x their
                      # neighbours' median), patches of worse cells healing one ring a pass


def planet_cases(cases: Sequence) -> bool:
    """Whether any of the scan's cases has a planet target (target.body in its scenario mapping):
    the only ones the pass solves again."""
    for c in cases:
        t = c.scenario.get("target") if isinstance(c.scenario, Mapping) else None
        if isinstance(t, Mapping) and t.get("body"):
            return True
    return False


MAX_AXES = 4          # scans with more scanned keys have no neighbours (3^n - 1 of them a case: 80 at 4)


def grid_neighbours(cases: Sequence) -> dict[str, list[str]]:
    """case id -> ids of the cases one step away along every scanned axis (the scanned keys'
    sorted distinct values; cases sharing all coordinates are not neighbours); none for a scan
    of more than MAX_AXES scanned keys."""
    keys = list(dict.fromkeys(k for c in cases for k in c.scanned))
    if not keys or len(keys) > MAX_AXES:
        return {c.id: [] for c in cases}
    axes = {}
    for k in keys:
        vals = sorted({_key(c.scanned.get(k)) for c in cases})
        axes[k] = {v: i for i, v in enumerate(vals)}
    coord = {c.id: tuple(axes[k][_key(c.scanned.get(k))] for k in keys) for c in cases}
    at = {}
    for cid, xy in coord.items():
        at.setdefault(xy, []).append(cid)
    out = {}
    for cid, xy in coord.items():
        nb = []
        for d in _offsets(len(keys)):
            nb += at.get(tuple(a + b for a, b in zip(xy, d)), [])
        out[cid] = nb
    return out


def _key(v):
    """A scanned value as a sortable key (numbers by value, anything else by its text)."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (0, float(v), "")
    return (1, 0.0, str(v))


def _offsets(n):
    """The 3^n - 1 steps of -1, 0 or +1 along n axes, not all 0."""
    return [d for d in itertools.product((-1, 0, 1), repeat=n) if any(d)]


def value(row: Mapping) -> float:
    """A row's value for the polish (smaller is better): the refined objective where the row has
    one, else the objective, in its objective's sense; +inf without an optimum
    (astral.optimize.row_value)."""
    from ..optimize import row_value
    return row_value(row, row.get("objective_name") or "", refined=True)


def better(a: float, b: float) -> bool:
    """Value a better than b by more than POLISH_MIN of it (any finite a where b is +inf)."""
    return a < b - POLISH_MIN * abs(b) if math.isfinite(b) else math.isfinite(a)


def tried_of(row: Mapping) -> set[str]:
    """The neighbours already tried on a row (column polished_from)."""
    s = row.get("polished_from") or ""
    return {t for t in str(s).split() if t}


def plan(rows: Mapping[str, Mapping], neighbours: Mapping[str, Sequence[str]],
         fresh: set[str] | frozenset = frozenset()) -> list[tuple[str, list[str]]]:
    """[(case id, neighbour ids to seed it from)] of one pass, in the rows' order: planet-target
    rows (column target_body) whose value is above the median of their solved neighbours' by
    more than POLISH_GAIN of it, or that have no solution, seeded by their POLISH_SEEDS best
    neighbours below them (by more than POLISH_MIN) not tried on them yet (or tried, but with a
    new optimum since: their ids in fresh)."""
    vals = {cid: value(r) for cid, r in rows.items()}
    out = []
    for cid, r in rows.items():
        if not r.get("target_body") and r.get("status") == "optimal":
            continue
        nb = [n for n in neighbours.get(cid, ()) if n in rows and rows[n].get("target_body")]
        solved = [vals[n] for n in nb if math.isfinite(vals[n])]
        if not solved:
            continue
        v, done = vals[cid], tried_of(r) - set(fresh)
        med = statistics.median(solved)
        if math.isfinite(v) and not v - med > POLISH_GAIN * abs(med):
            continue                  # on the map's slope: no worse than its neighbours
        seeds = sorted((n for n in nb if n not in done and better(vals[n], v)), key=lambda n: (vals[n], n))
        if seeds:
            out.append((cid, seeds[:POLISH_SEEDS]))
    return out


def polish(rows: MutableMapping[str, Mapping], neighbours: Mapping[str, Sequence[str]],
           execute: Callable[[list[tuple[str, list[dict]]], Callable[[str, dict], None]], None],
           build: Callable[[str, dict], dict], on_rows: Callable[[list[dict]], None]) -> int:
    """The passes on `rows` (case id -> row, updated in place): each pass's plan solved by
    `execute` (tasks [(case id, seed rows)], and a callback (case id, solver row) it calls as each
    result comes in), a solver row made a table row by `build` (the scan's case and scanned
    columns), the better of old and new kept with its polished_from (and solve_ms the sum of the
    case's solves, the first one's and the pass's) and handed to on_rows at once (so an
    interrupted pass keeps what it finished). -> the number of rows improved."""
    improved, fresh = 0, set()
    for _ in range(POLISH_PASSES):
        todo = plan(rows, neighbours, fresh)
        if not todo:
            break
        seeds_of, got_new = dict(todo), set()

        def result(cid, new):
            old = rows[cid]
            tried = " ".join(sorted(tried_of(old) | set(seeds_of[cid])))
            spent = (number(old, "solve_ms") or 0.0) + (number(new, "solve_ms") or 0.0)   # all of the case's solves
            if better(value(new), value(old)):
                rows[cid] = dict(build(cid, new), polished_from=tried, solve_ms=spent)
                got_new.add(cid)
            else:
                rows[cid] = dict(old, polished_from=tried, solve_ms=spent)
            on_rows([rows[cid]])

        # the seeds are the rows before the pass (each task's list is built here, before any result)
        execute([(cid, [rows[n] for n in seeds]) for cid, seeds in todo], result)
        improved += len(got_new)
        fresh = got_new
        if not got_new:
            break
    return improved
