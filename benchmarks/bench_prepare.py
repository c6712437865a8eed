"""Benchmark (not a test): what a large scan costs before its first case is solved, in one run.
Writes benchmarks/reports/prepare.md.

Scenario: big-study's radius targets (alpha 1.4, the thrust angle free in [-60, 60] deg,
max_days 3000) on a grid of N_EPS thrust levels x N_RADII target radii (N cases, no dates: each
case is its own grid point, the expansion's worst case; dates share a point's work).

astral, each size in a fresh process (its peak resident memory is the process's):
* load: `astral.scenario.load` (the schema, then every grid combination validated: what
  `astral validate` and every command does before anything runs);
* cases: `astral.api.scan_cases` (light records: id, index, scanned values; a case's scenario
  is built on demand);
* first chunk: the first CHUNK cases built (`Case.scenario`) and solved by `CaseSolver.solve_many`
  (NLP build included), so the preparation can be read against the solving it precedes.

Baseline, in the same run and process kind: the per-case scenarios materialized and each
validated up front (`validate_mapping` on every case's full mapping, held in a list), the way a
script that prepares its cases before a loop does it (and the way the scan did before).

    python benchmarks/bench_prepare.py [N_EPS] [N_RADII]
"""
import json
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHUNK = 20

CHILD = r"""
import json, resource, sys, time
import numpy as np
import yaml
n_eps, n_rf, mode, path = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
eps = [float(f"{e:.6g}") for e in np.geomspace(0.005, 0.04, n_eps)]
rf = [float(f"{r:.6g}") for r in np.linspace(1.1, 2.5, n_rf)]
sc = {"name": "bench-prepare", "model": {"alpha": 1.4, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
      "initial": {"circular": True}, "target": {"radius": 1.524, "max_days": 3000},
      "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": [-60, 60]}},
      "scan": {"grid": {"model.epsilon": eps, "target.radius": rf}}}
open(path, "w").write(yaml.safe_dump(sc))
from astral.optimize import CaseSolver
from astral.api import scan_cases
from astral.scenario import load, validate_mapping
out = {}
t0 = time.perf_counter()
s = load(path)
out["load_s"] = time.perf_counter() - t0
t1 = time.perf_counter()
_sc, cases = scan_cases(s)
out["cases_s"] = time.perf_counter() - t1
out["n"] = len(cases)
if mode == "baseline":
    t2 = time.perf_counter()
    held = [validate_mapping(c.scenario, path) for c in cases]
    out["materialize_s"] = time.perf_counter() - t2
    payloads = held[:%(chunk)d]
else:
    payloads = [c.scenario for c in cases[:%(chunk)d]]
out["ready_s"] = time.perf_counter() - t0
t3 = time.perf_counter()
rows = CaseSolver().solve_many(payloads)
out["chunk_s"] = time.perf_counter() - t3
out["statuses"] = sorted({r["status"] for r in rows})
out["rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
""" % {"chunk": CHUNK}


def measure(n_eps, n_rf, mode):
    with tempfile.TemporaryDirectory() as d:
        res = subprocess.run([sys.executable, "-c", CHILD, str(n_eps), str(n_rf), mode, str(Path(d) / "s.yaml")],
                             capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(res.stdout.strip().splitlines()[-1])


def main():
    n_eps = int(sys.argv[1]) if len(sys.argv) > 1 else 250
    n_rf = int(sys.argv[2]) if len(sys.argv) > 2 else 400
    sizes = [(max(1, n_eps // 10), n_rf // 4), (n_eps // 2, n_rf // 2), (n_eps, n_rf)]
    lines = ["# Scan preparation benchmark", "",
             f"Machine: {platform.machine()}, Python {platform.python_version()}, 2 cores, shared with "
             "other work running at the same time: ratios within one run are the comparable numbers.", "",
             "Cases: big-study's radius targets on a grid of thrust levels x target radii (no dates: every "
             "case its own grid point). astral: `load` (every grid combination validated) + `scan_cases` "
             "(light records) + the first chunk's payloads; baseline: the same, then every case's scenario "
             "materialized and validated up front (as the scan did before). Each in a fresh process; "
             f"'first chunk' is {CHUNK} cases solved by `CaseSolver.solve_many` (NLP build included).", "",
             "| cases | astral load s | astral cases s | astral ready s | astral peak MB | baseline ready s "
             "| baseline peak MB | ready ratio | memory ratio | prep per case us | first chunk s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for ne, nr in sizes:
        a = measure(ne, nr, "astral")
        b = measure(ne, nr, "baseline")
        lines.append(f"| {a['n']} | {a['load_s']:.1f} | {a['cases_s']:.1f} | {a['ready_s']:.1f} | {a['rss_mb']:.0f} "
                     f"| {b['ready_s']:.1f} | {b['rss_mb']:.0f} | {b['ready_s'] / a['ready_s']:.1f} x "
                     f"| {b['rss_mb'] / a['rss_mb']:.1f} x | {1e6 * a['ready_s'] / a['n']:.0f} "
                     f"| {a['chunk_s']:.1f} |")
        print(lines[-1], flush=True)
    lines += ["", "ready: from the start of `load` to the first chunk's payloads in hand (the first case can "
              "start). The ratios are baseline / astral. 'prep per case' is astral's ready time over the "
              "cases: compare it with the solve time per case (the first chunk's time over its cases, "
              "NLP build included).", "",
              f"Run: `python benchmarks/bench_prepare.py {n_eps} {n_rf}`."]
    (ROOT / "benchmarks" / "reports" / "prepare.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
