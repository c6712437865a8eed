"""The false-infeasible audit (issue 12) on >= 1000 random radius, orbit and planet cases:
every `infeasible` row is checked by the brute-force numeric judge (astral.audit), and the
report docs/audit-infeasible.md is written (counts by kind, the cases found, timings).

    PYTHONPATH=. python scripts/audit_infeasible.py                      # the committed report
    PYTHONPATH=. python scripts/audit_infeasible.py --radius 40 --orbit 20 --planet 10 -o /tmp/a.md

--json PATH also writes the per-case records as JSON lines, chunk by chunk; --from-records PATH
writes the report from such a file (an interrupted run's cases so far); --skip N continues an
interrupted run at its case N (appending to the --json file).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from astral import audit  # noqa: E402


def _table(c):
    keys = ("cases", "optimal", "bad_optimal", "failed", "infeasible", "confirmed", "false", "domain",
            "outside_domain", "od_reachable", "od_unreachable", "min_time_checked", "late_optimal")
    lines = ["| kind | " + " | ".join(keys) + " |", "|" + "---|" * (len(keys) + 1)]
    tot = {k: 0 for k in keys}
    for kind in sorted(c):
        lines.append(f"| {kind} | " + " | ".join(str(c[kind][k]) for k in keys) + " |")
        for k in keys:
            tot[k] += c[kind][k]
    lines.append("| **all** | " + " | ".join(f"**{tot[k]}**" for k in keys) + " |")
    return "\n".join(lines), tot


def _case_lines(recs, cls):
    out = []
    for r in recs:
        if r["class"] != cls:
            continue
        m, v = r["mapping"], r["verdict"]
        tg = {k: v_ for k, v_ in m.get("target", {}).items()}
        judge = "" if v is None else f"; judge best {v.best:.6g} at {tuple(round(x, 5) for x in v.where)}"
        if "earliest_days" in r:
            judge += f"; t_days {r['row']['t_days']:.6g}, the judge's earliest arrival {r['earliest_days']:.6g} d"
        out.append(f"- `{r['case']}` ({r['kind']}): model {m['model']}, target {tg}, bounds "
                   f"{m['optimize'].get('bounds')}, start {m.get('initial', m.get('departure'))}: "
                   f"row `{r['status']}` ({r['row'].get('solver_status', '')}){judge}")
    return out


def _append(path, part):
    """Append a chunk's records as JSON lines (the --json file; --from-records reads it)."""
    with open(path, "a") as fh:
        for r in part:
            row = {k: v for k, v in r["row"].items() if isinstance(v, (str, int, float, bool, type(None)))}
            fh.write(json.dumps({"kind": r["kind"], "case": r["case"], "status": r["status"], "class": r["class"],
                                 "mapping": r["mapping"], "solve_s": r["solve_s"], "judge_s": r["judge_s"],
                                 "row": row, "verdict": None if r["verdict"] is None else vars(r["verdict"]),
                                 **({"earliest_days": r["earliest_days"]} if "earliest_days" in r else {})},
                                default=float) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=int, default=600)
    ap.add_argument("--orbit", type=int, default=300)
    ap.add_argument("--planet", type=int, default=150)
    ap.add_argument("--timed", type=int, default=0, help="fixed-time planet flybys (porkchop cells)")
    ap.add_argument("--free", type=int, default=0, help="radius targets with free initial elements or "
                    "a thrust-coast-thrust schedule")
    ap.add_argument("--min-time", action="store_true", help="also check every optimal min-time radius row "
                    "against the judge's earliest arrival (astral.audit.earliest_arrival)")
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--chunk", type=int, default=25)
    ap.add_argument("-o", "--out", default=str(ROOT / "docs" / "audit-infeasible.md"))
    ap.add_argument("--json", default=None)
    ap.add_argument("--label", default="this branch")
    ap.add_argument("--skip", type=int, default=0, help="start at case N of the seed's list (to continue "
                    "an interrupted run: --json records are then appended)")
    ap.add_argument("--from-records", default=None, help="write the report from a --json file of a "
                    "(possibly interrupted) run instead of running")
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    if a.from_records:
        recs = [json.loads(line) for line in Path(a.from_records).read_text().splitlines() if line.strip()]
        for r in recs:
            r["verdict"] = None if r["verdict"] is None else audit.Verdict(**r["verdict"])
        wall = sum(r["solve_s"] + r["judge_s"] for r in recs)
    else:
        cases = audit.random_cases({"radius": a.radius, "orbit": a.orbit, "planet": a.planet, "timed": a.timed,
                                    "free": a.free},
                                   seed=a.seed)
        cases = cases[a.skip:]
        sink = None
        if a.json:
            if not a.skip:
                Path(a.json).write_text("")
            sink = lambda part: _append(a.json, part)
        recs = audit.run(cases, chunk=a.chunk, sink=sink, min_time=a.min_time,
                         log=lambda s: print(s, f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True))
        wall = time.perf_counter() - t0
    c = audit.counts(recs)
    table, tot = _table(c)
    solve = sum(r["solve_s"] for r in recs)
    judge = sum(r["judge_s"] for r in recs)
    n_inf = max(tot["infeasible"], 1)
    cmd = (f"PYTHONPATH=. python scripts/audit_infeasible.py --radius {a.radius} --orbit {a.orbit} "
           f"--planet {a.planet} --timed {a.timed} --free {a.free} --seed {a.seed}" + (" --min-time" if a.min_time else ""))
    text = [f"## Audit run ({a.label}): {len(recs)} cases, seed {a.seed}", "", table, "",
            f"Time {wall:.0f} s (2 cores shared with other jobs): optimizer {solve:.0f} s "
            f"({1e3 * solve / len(recs):.0f} ms per case, NLP builds included), judge {judge:.0f} s "
            f"({judge / n_inf:.2f} s per infeasible row).", "", f"Command: `{cmd}`", ""]
    for cls, title in (("false", "False infeasible (the judge reaches the target inside the box)"),
                       ("domain", "Infeasible rows the analytic domain explains (reachable past the arc bound)"),
                       ("bad_optimal", "Valid optimal rows whose numeric re-check misses by more than "
                                       f"{audit.BAD_MISS}"),
                       ("late_optimal", "Valid min-time optima later than the judge's earliest arrival by more "
                                        f"than {100 * audit.LATE_REL:g} %")):
        lines = _case_lines(recs, cls)
        text += [f"### {title}: {len(lines)}", ""] + (lines or ["none"]) + [""]
    Path(a.out).write_text("\n".join(text))
    print(table)
    return 0 if tot["false"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
