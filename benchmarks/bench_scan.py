"""Benchmark (not a test): `astral scan` rate (cases per second) in-process, with a 2-worker
process pool and on a Dask LocalCluster, against the same cases solved with numerical
integration in the loop, in one run.  Writes benchmarks/reports/scan.md (or the report name given
after the three numbers, e.g. scan-10k.md for `100 100 20 scan-10k.md`).

Cases: min-time radius target from a circular 1 AU orbit, alpha = 1.4, the thrust angle
free in [-60, 60] deg, a grid of eps (log-spaced in [0.008, 0.04]) x r_f (1.2 .. 2.0).
astral: the scan engine (astral.scan.run_scan) around astral.optimize.solve_case (CasADi/IPOPT
NLP on the analytic second approximation + numeric re-check of every optimum), wall time
including pool/cluster start-up, CSV streaming and the summary.
Baseline: per case, scipy.optimize.minimize_scalar (bounded Brent, xatol 1e-6 rad) over
the same angle interval, each evaluation a DOP853 run (astral.propagate.numeric.propagate, rtol =
atol = 1e-12) with a stop_radius event at r_f (the time of arrival is the objective); a
subset of the same cases (it is slow), one process.

    python benchmarks/bench_scan.py [N_EPS] [N_RADII] [N_BASELINE]
"""
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from astral.constants import days_from_t, t_from_days
from astral.propagate.numeric import propagate
from astral.optimize import CaseSolver
from astral.problem import Direction, State, single_arc
from astral.scan import expand_cases, run_scan

ALPHA, MAX_DAYS, BOUNDS_DEG = 1.4, 3000.0, (-60.0, 60.0)
NUMERIC_COLS = ["objective", "angle_deg", "t_days", "r_end", "phi_end", "miss_numeric"]


def study(n_eps, n_rf):
    """The scan scenario mapping (grid eps x r_f)."""
    eps = [float(f"{e:.6g}") for e in np.geomspace(0.008, 0.04, n_eps)]
    rf = [float(f"{r:.6g}") for r in np.linspace(1.2, 2.0, n_rf)]
    return {"name": "bench-scan", "model": {"alpha": ALPHA, "epsilon": 0.01}, "thrust": {"angle_deg": 0},
            "initial": {"circular": True}, "target": {"radius": 1.524, "max_days": MAX_DAYS},
            "optimize": {"objective": "min_time", "vary": ["angle_deg"], "bounds": {"angle_deg": list(BOUNDS_DEG)}},
            "scan": {"grid": {"model.epsilon": eps, "target.radius": rf}}}


def baseline(eps, rf):
    """Numeric in the loop: min over the angle of the DOP853 time to reach r_f -> (deg, days, nfev)."""
    from scipy.optimize import minimize_scalar
    t_max = t_from_days(MAX_DAYS)

    def t_of(beta):
        pr = single_arc(ALPHA, eps, Direction.from_angles(math.degrees(beta)), State(1.0, 0.0, 1.0),
                        phi_end=2 * math.pi * 200, stop_radius=rf)
        tr = propagate(pr, phi=np.array([pr.phi_end]))
        t = float(tr.t[-1])
        return t if tr.status == "stop_radius" and t <= t_max else 1e9
    lo, hi = (math.radians(b) for b in BOUNDS_DEG)
    res = minimize_scalar(t_of, bounds=(lo, hi), method="bounded", options={"xatol": 1e-6})
    return math.degrees(res.x), float(days_from_t(res.fun)), res.nfev


def timed_scan(cases, out, **kw):
    """run_scan wall time, summary, and the steady rate (cases/s after the first chunk came back)."""
    marks = []
    t0 = time.perf_counter()
    s = run_scan(cases, CaseSolver(), out, force=True, quiet=True,
                 progress=lambda done, total: marks.append((time.perf_counter(), done)), **kw)
    wall = time.perf_counter() - t0
    (ta, da), (tb, db) = marks[0], marks[-1]
    steady = (db - da) / (tb - ta) if tb > ta else float("nan")
    return wall, s, steady, ta - t0


def main(n_eps=25, n_rf=40, n_base=20, report="scan.md"):
    cases = expand_cases(study(n_eps, n_rf))
    n = len(cases)
    tmp = Path(tempfile.mkdtemp(prefix="bench-scan-"))
    runs = {}
    for label, kw in [("in-process", {}), ("--workers 2", {"workers": 2}),
                      ("--scheduler local (2 workers)", {"scheduler": "local", "workers": 2})]:
        out = tmp / label.split()[0].strip("-") / "bench-scan.csv"
        wall, s, steady, first = timed_scan(cases, out, **kw)
        df = pd.read_csv(out, dtype={"case": str}).set_index("case").sort_index()
        runs[label] = dict(wall=wall, rate=n / wall, df=df, counts=s.counts, steady=steady, first=first)
        print(f"{label}: {n} cases in {wall:.1f} s = {n / wall:.1f} cases/s {s.counts}", flush=True)
    ref = runs["in-process"]["df"]
    for v in runs.values():
        d = v["df"]
        assert list(d.index) == list(ref.index) and (d["status"] == ref["status"]).all()
        v["maxdiff"] = max(float(np.nanmax(np.abs(d[c] - ref[c]) / np.maximum(1e-300, np.abs(ref[c]))))
                           for c in NUMERIC_COLS)

    # baseline on an evenly spread subset of the same cases
    pick = np.unique(np.linspace(0, n - 1, n_base).round().astype(int))
    tb, dt_rel, dang, dnum, miss = [], [], [], [], []
    for i in pick:
        c = cases[i]
        eps, rf = c.scenario["model"]["epsilon"], c.scenario["target"]["radius"]
        t0 = time.perf_counter()
        ang, days, nfev = baseline(eps, rf)
        tb.append(time.perf_counter() - t0)
        row = ref.loc[c.id]
        if row["status"] == "optimal":
            dt_rel.append(abs(row["t_days"] - days) / days)
            dang.append(abs(row["angle_deg"] - ang))
            dnum.append(abs(row["t_days_numeric"] - days) / days)
            miss.append(row["miss_numeric"] / rf)
        print(f"baseline {i}: eps {eps} r_f {rf}: {tb[-1]:.2f} s ({nfev} propagations), "
              f"t {days:.3f} d vs astral {row['t_days']:.3f} d", flush=True)
    base_rate = len(tb) / sum(tb)
    ip = runs["in-process"]
    med_solve = float(ip["df"]["solve_ms"].median())

    lines = [
        "# astral scan benchmark", "",
        f"Machine: {os.cpu_count()} cores ({platform.machine()}, Python {platform.python_version()}), "
        "shared with other work running at the same time: rates are indicative, ratios within one run "
        "are the comparable numbers.", "",
        f"Cases: {n} min-time radius targets from a circular 1 AU orbit, alpha = {ALPHA}, thrust angle "
        f"free in [{BOUNDS_DEG[0]:g}, {BOUNDS_DEG[1]:g}] deg, max_days = {MAX_DAYS:g}; grid of {n_eps} eps "
        f"(log-spaced 0.008 .. 0.04) x {n_rf} r_f (1.2 .. 2.0 AU). Solver: `astral.optimize.CaseSolver` "
        "(the default semi3 method: grid guess, the batched Newton-SQP with IPOPT for the cases it does not "
        "certify, and the numeric re-check of every optimum by heyoka). "
        "Wall time of `run_scan` including NLP build (once per shape per process), pool / LocalCluster "
        "start-up, CSV streaming and the summary.", "",
        "| executor | wall s | cases / s (wall) | speed-up vs in-process | first chunk back after s | "
        "steady cases / s (after the first chunk) | max rel. diff vs in-process (result columns) | statuses |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, v in runs.items():
        lines.append(f"| {label} | {v['wall']:.1f} | {v['rate']:.1f} | {v['rate'] / ip['rate']:.2f} x | "
                     f"{v['first']:.1f} | {'-- (one chunk)' if v['steady'] != v['steady'] else format(v['steady'], '.1f')} | "
                     f"{v['maxdiff']:.1e} | {v['counts']} |")
    lines += [
        "", f"Baseline, numerical integration in the loop (one process, {len(tb)} of the same cases spread "
        "over the grid): scipy bounded Brent over the angle (xatol 1e-6 rad), each evaluation a DOP853 "
        "propagation (rtol = atol = 1e-12) to the stop_radius event at r_f; "
        f"median {1e3 * statistics.median(tb):.0f} ms per case = {base_rate:.2f} cases / s.", "",
        "| astral executor | cases / s | ratio astral / numeric-in-the-loop |", "|---|---|---|",
    ]
    for label, v in runs.items():
        lines.append(f"| {label} | {v['rate']:.1f} | {v['rate'] / base_rate:.1f} x |")
    lines += [
        "",
        f"Per case, in-process: median solve_ms {med_solve:.0f} ms (grid guess + NLP + the numeric "
        f"re-check) vs {1e3 * statistics.median(tb):.0f} ms for the baseline "
        f"({1e3 * statistics.median(tb) / med_solve:.1f} x). The 2-worker ratios compare 2 processes "
        "with the 1-process baseline (the baseline would also scale ~2x on 2 idle cores).",
        "",
        f"Agreement with the baseline (optimal cases of the subset): optimal time relative difference "
        f"median {statistics.median(dt_rel):.1e}, max {max(dt_rel):.1e}; angle difference median "
        f"{statistics.median(dang):.2f} deg, max {max(dang):.2f} deg (the analytic model's O(eps^2) "
        "error; the time is flat near the optimum, so the angle differs more than the time). astral's own "
        f"numeric re-propagation of its optimum: miss_numeric / r_f median {statistics.median(miss):.1e}, "
        f"max {max(miss):.1e}; its t_days_numeric vs the baseline time: median {statistics.median(dnum):.1e}, "
        f"max {max(dnum):.1e} (t_days is the analytic model's time; refine: true makes it exact).",
        "",
        f"Run: `python benchmarks/bench_scan.py {n_eps} {n_rf} {n_base}"
        + ("" if report == "scan.md" else f" {report}") + "`.",
    ]
    text = "\n".join(lines) + "\n"
    rep = Path(__file__).parent / "reports" / report
    rep.parent.mkdir(parents=True, exist_ok=True)
    rep.write_text(text)
    print(text)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]), *sys.argv[4:5])
