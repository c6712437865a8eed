"""The polish pass of a scan of planet targets (a porkchop, a launch window): a case whose answer
is worse than a neighbouring case's -- a worse local optimum, or no solution where a neighbour has
one -- is solved again from the neighbours' optima (CaseSolver.solve_seeded), and the better row
is kept.

Neighbours are the cases one step away along every scanned axis (the scan's grid: each scanned
key's sorted values; 8 in a departure x flight-time map, 2 along a date scan). A case is seeded
by its POLISH_SEEDS best neighbours whose value (the refined objective where refined, +inf
without an optimum; smaller is better) is below its own by more than POLISH_GAIN of it. Passes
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
whole map: 7.0 min with --workers 2 (the scan 85.5 min), 1348 rows improved, worse local optima
693 -> 0, cells without a solution 131 -> 0."""
from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence

POLISH_GAIN = 0.15    # a neighbour seeds a case when its value is below the case's by this fraction: above
                      # the map's slopes -- on the 100 x 100 Mars porkchop a cell's smallest neighbour is
                      # below it by > 1 % on 8757 of 9869 cells, > 5 % on 3539, > 10 % on 1467, > 17 % on
                      # ~1070, > 23 % on 997 (the worse local optima: 3.1x their neighbours at the median)
POLISH_SEEDS = 2      # neighbours tried per case and pass (the best ones)
POLISH_PASSES = 4     # passes at most


def grid_neighbours(cases: Sequence) -> dict[str, list[str]]:
    """case id -> ids of the cases one step away along every scanned axis (the scanned keys'
    sorted distinct values; cases sharing all coordinates are not neighbours)."""
    keys = list(dict.fromkeys(k for c in cases for k in c.scanned))
    if not keys:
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
    one, else the objective; maximized objectives negated; +inf without an optimum."""
    if row.get("status") != "optimal":
        return math.inf
    for k in ("objective_refined", "objective"):
        try:
            v = float(row.get(k))
        except (TypeError, ValueError):
            continue
        if math.isfinite(v):
            return -v if row.get("objective_name") == "max_radius" else v
    return math.inf


def tried_of(row: Mapping) -> set[str]:
    """The neighbours already tried on a row (column polished_from)."""
    s = row.get("polished_from") or ""
    return {t for t in str(s).split() if t}


def plan(rows: Mapping[str, Mapping], neighbours: Mapping[str, Sequence[str]],
         fresh: set[str] | frozenset = frozenset()) -> list[tuple[str, list[str]]]:
    """[(case id, neighbour ids to seed it from)] of one pass, in the rows' order: planet-target
    rows (column target_body) with a neighbour better by POLISH_GAIN that was not tried on it
    (or was, but has a new optimum since: its id in fresh)."""
    vals = {cid: value(r) for cid, r in rows.items()}
    out = []
    for cid, r in rows.items():
        if not r.get("target_body") and r.get("status") == "optimal":
            continue
        v, done = vals[cid], tried_of(r) - set(fresh)
        better = [n for n in neighbours.get(cid, ()) if n in rows and n not in done and rows[n].get("target_body")
                  and vals[n] < (v - POLISH_GAIN * abs(v) if math.isfinite(v) else math.inf)]
        better.sort(key=lambda n: (vals[n], n))
        if better:
            out.append((cid, better[:POLISH_SEEDS]))
    return out


def polish(rows: dict[str, dict], neighbours: Mapping[str, Sequence[str]],
           execute: Callable[[list[tuple[str, list[dict]]], Callable[[str, dict], None]], None],
           build: Callable[[str, dict], dict], on_rows: Callable[[list[dict]], None]) -> int:
    """The passes on `rows` (case id -> row, updated in place): each pass's plan solved by
    `execute` (tasks [(case id, seed rows)], and a callback (case id, solver row) it calls as each
    result comes in), a solver row made a table row by `build` (the scan's case and scanned
    columns), the better of old and new kept with its polished_from and handed to on_rows at
    once (so an interrupted pass keeps what it finished). -> the number of rows improved."""
    improved, fresh = 0, set()
    for _ in range(POLISH_PASSES):
        todo = plan(rows, neighbours, fresh)
        if not todo:
            break
        seeds_of, got_new = dict(todo), set()

        def result(cid, new):
            old = rows[cid]
            vo = value(old)
            vn = value(new) if new is not None else math.inf
            tried = " ".join(sorted(tried_of(old) | set(seeds_of[cid])))
            if vn < vo - 1e-9 * abs(vo) if math.isfinite(vo) else math.isfinite(vn):
                rows[cid] = dict(build(cid, new), polished_from=tried)
                got_new.add(cid)
            else:
                rows[cid] = dict(old, polished_from=tried)
            on_rows([rows[cid]])

        # the seeds are the rows before the pass (each task's list is built here, before any result)
        execute([(cid, [rows[n] for n in seeds]) for cid, seeds in todo], result)
        improved += len(got_new)
        fresh = got_new
        if not got_new:
            break
    return improved
