"""Memory and time of a large scan's bookkeeping: astral's run_scan against the way a user
without astral keeps a batch's results (rows in a list, one pandas DataFrame written at the end).

Both runs solve the same N cases with a trivial solver (a 75-column row from the case's values,
no physics), each in a fresh process, so what is measured is the scan's own cost: case
expansion, chunks, part files, folds (astral) or the list and DataFrame (baseline). Peak memory
is the process's maximum resident set (getrusage), minus that of the same process before the
scan (imports): the bookkeeping's own peak.

Run: python benchmarks/bench_store.py [N] -> benchmarks/reports/store.md
"""
from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
N_COLS = 75


def scenario(n):
    n_eps = max(1, n // 400)
    return {"name": "bench-store", "model": {"alpha": 1.4, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
            "initial": {"circular": True}, "target": {"radius": 1.5, "max_days": 3000},
            "scan": {"grid": {"model.alpha": [0.0, 1.0, 1.4, 2.0],
                              "model.epsilon": [0.005 + 1e-5 * i for i in range(n_eps)],
                              "target.radius": [1.1 + 0.005 * i for i in range(100)]}}}


def row_of(sc):
    """A 75-column row of distinct float values (what an optimum row carries), from the case."""
    a, e, r = sc["model"]["alpha"], sc["model"]["epsilon"], sc["target"]["radius"]
    row = {"status": "optimal", "objective": a + e + r, "message": ""}
    row.update({f"col{i}": (a + 1.0) * e * r * (i + 1) / 7.0 for i in range(N_COLS - 3)})
    return row


def _rss_mb():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child(kind, n, out):
    sys.path.insert(0, str(HERE))
    from astral.scan import expand_cases, run_scan    # imported before the baseline memory
    import pandas as pd                                  # noqa: F401 (both sides pay the import)
    before = _rss_mb()
    t0 = time.perf_counter()
    if kind == "astral":
        cases = expand_cases(scenario(n))
        s = run_scan(cases, row_of, Path(out) / "bench-store.csv", quiet=True, progress=False,
                     summary=os.environ.get("BENCH_SUMMARY", "1") == "1")
        rows = s.done
    else:                                    # the plain way: every row in a list, one DataFrame at the end
        import itertools
        grid = scenario(n)["scan"]["grid"]
        results = []
        for a, e, r in itertools.product(*grid.values()):
            sc = {"model": {"alpha": a, "epsilon": e}, "target": {"radius": r}}
            results.append({"model.alpha": a, "model.epsilon": e, "target.radius": r, **row_of(sc)})
        pd.DataFrame(results).to_csv(Path(out) / "baseline.csv", index=False)
        rows = len(results)
    wall = time.perf_counter() - t0
    print(json.dumps({"kind": kind, "rows": rows, "wall_s": wall, "peak_mb": _rss_mb() - before}))


def run(kind, n):
    with tempfile.TemporaryDirectory() as d:
        p = subprocess.run([sys.executable, __file__, "--child", kind, str(n), d], capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=str(HERE.parent)))
        if p.returncode:
            raise RuntimeError(p.stderr[-2000:])
        return json.loads(p.stdout.strip().splitlines()[-1])


def main(n=100_000):
    res = {k: run(k, n) for k in ("astral", "baseline")}
    a, b = res["astral"], res["baseline"]
    lines = [
        "# Scan bookkeeping at scale: memory and time",
        "",
        f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}), shared with "
        "other work: times are indicative; the two runs are from the same invocation.",
        "",
        f"{n} cases of a 3-key grid, each row {N_COLS} columns of distinct floats from a trivial solver (no physics): "
        "the scan's own cost. astral: `expand_cases` + `run_scan` in one process (default chunks, part files, "
        "folds streamed into the CSV in case order, summary JSON). Baseline: the rows in a list and one "
        "`pandas.DataFrame(...).to_csv` at the end (nothing on disk until then, no resume). Peak: the process's "
        "maximum resident set above its level after the imports.",
        "",
        "| run | rows | wall s | peak MB | peak KB per row |",
        "|---|---|---|---|---|",
    ]
    for k, r in res.items():
        lines.append(f"| {k} | {r['rows']} | {r['wall_s']:.1f} | {r['peak_mb']:.0f} | {1024 * r['peak_mb'] / r['rows']:.2f} |")
    lines += ["", f"astral / baseline: memory {a['peak_mb'] / b['peak_mb']:.2f} x, time {a['wall_s'] / b['wall_s']:.2f} x "
              "(astral also writes every chunk durably as it finishes, and a killed run resumes).",
              "", f"Run: `python benchmarks/bench_store.py {n}`."]
    (HERE / "reports" / "store.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        child(sys.argv[2], int(sys.argv[3]), sys.argv[4])
    else:
        main(*(int(a) for a in sys.argv[1:2]))
